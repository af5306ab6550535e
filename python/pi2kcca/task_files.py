"""Task sources: a preset's name or a task file, read once by the calling process and rebuilt
from the same TOML text in every worker (``TaskSource``, ``resolve_task``, ``task_of``); how a
task named like a preset differs from it (``preset_differences``); and the presets an
experiment runs by default (``default_tasks``)."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Any

import pi2kcca
from pi2kcca.errors import ExperimentError
from pi2kcca.files import toml_module
from pi2kcca.paper import PAPER_NUMBERS


@dataclasses.dataclass(frozen=True)
class TaskSource:
    """How a worker process rebuilds a task: the TOML text itself (read once by the parent, so
    that every worker uses the same text) and the folder its relative paths refer to."""

    name: str
    toml: str
    base_dir: str
    origin: str  # the preset name or the path the user gave

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.toml.encode("utf-8")).hexdigest()


_TASK_CACHE: dict[tuple[str, str], Any] = {}


def resolve_task(name_or_path: str) -> TaskSource:
    """A preset name or a task file path; ExperimentError (one line) if it is neither."""
    names = list(pi2kcca.task_names())
    if name_or_path in names:
        return _source_of(pi2kcca.preset_toml(name_or_path), ".", name_or_path)
    path = Path(name_or_path)
    if not name_or_path or not path.exists():  # (Path('') is '.', which exists)
        raise ExperimentError(
            f"unknown task '{name_or_path}': neither a preset ({', '.join(names)}) nor a file")
    if path.is_dir():
        raise ExperimentError(f"the task file {path} is a directory; expected a preset "
                              f"({', '.join(names)}) or a task file (.toml)")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ExperimentError(f"cannot read the task file {path}: "
                              f"{error.strerror or error}") from None
    except UnicodeDecodeError:
        raise ExperimentError(f"cannot read the task file {path}: not UTF-8 text") from None
    return _source_of(text, str(path.resolve().parent), str(path))


def preset_differences(source: TaskSource) -> list[str] | None:
    """For a task named like a preset: the keys in which it differs from the preset, dotted
    (e.g. ``["via", "learning.exploration"]``); [] if it is the preset, whatever its comments
    and layout. None for a task not named like a preset. An edited copy of a preset that kept
    the name must not pass for it: it is not compared with the paper's tables."""
    if source.name not in pi2kcca.task_names():
        return None
    preset = pi2kcca.preset_toml(source.name)
    if source.toml == preset:
        return []
    tomllib = toml_module()
    if tomllib is None:  # Python < 3.11 without tomli
        return ["the file's text (install tomli to name the keys)"]
    return _differences(tomllib.loads(source.toml), tomllib.loads(preset), "")


def _differences(ours: dict[str, Any], theirs: dict[str, Any], prefix: str) -> list[str]:
    keys = []
    for key in sorted(set(ours) | set(theirs)):
        a, b = ours.get(key), theirs.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            keys += _differences(a, b, f"{prefix}{key}.")
        elif a != b:
            keys.append(prefix + key)
    return keys


def _source_of(text: str, base_dir: str, origin: str) -> TaskSource:
    task = _build_task(text, base_dir, origin)
    return TaskSource(task.name, text, base_dir, origin)


def _build_task(text: str, base_dir: str, origin: str):
    key = (text, base_dir)
    if key not in _TASK_CACHE:
        try:
            _TASK_CACHE[key] = pi2kcca.Task.from_toml(text, base_dir, origin)
        except TypeError:  # a Task.from_toml without the source argument
            _TASK_CACHE[key] = pi2kcca.Task.from_toml(text, base_dir)
    return _TASK_CACHE[key]


def task_of(source: TaskSource):
    """The built task of a source, once per process (IK and the DMP fit are done once)."""
    return _build_task(source.toml, source.base_dir, source.origin)


def default_tasks() -> list[str]:
    """The paper's three presets in the paper's order, then their task-space twins in the same
    order. The reality-gap presets (``*-gap``, executed by a robot that differs from its model)
    run only when asked for by name."""
    names = list(pi2kcca.task_names())
    paper = [n for n in PAPER_NUMBERS if n in names]
    twins = [n + "-task" for n in paper if n + "-task" in names]
    return paper + twins
