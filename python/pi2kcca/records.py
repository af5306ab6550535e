"""The run record: what one run did, as a typed value (``RunRecord``, with its ``Success``) that
every way of running writes and reads: ``pi2kcca run``, ``reproduce``, ``sweep``, the
comparison, the baselines, learning with MuJoCo in the loop (``pi2kcca.runs.run``) and the C++
demo (``pi2kcca_demo --output DIR``).

On disk a record is the JSON object of ``RunRecord.to_json`` (format ``RUN_FORMAT``, version
``RUN_FORMAT_VERSION``); ``RunRecord.from_json`` checks it and reads it back, and reads the
records of the previous release as well (``READABLE_FORMATS``: "pi2kcca.run" and
"pi2kcca.baseline_run", version 1), so that their folders still resume, report and animate.
Version 2 added ``evaluator`` (what measured the costs: "model", "robot" (a task's actual
robot), "mujoco" or "external"; a version 1 record was measured on the model), ``start`` and ``wall_time_s``, and gave the baselines' runs
the same format as the four algorithms'.

The definitions of the fields are in ``pi2kcca.results.DEFINITIONS`` and docs/experiments.md.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from pi2kcca.files import to_jsonable

RUN_FORMAT = "pi2kcca.run"
RUN_FORMAT_VERSION = 2
# (format, version) pairs that from_json reads: this release's and the previous release's.
READABLE_FORMATS = {(RUN_FORMAT, 1), ("pi2kcca.baseline_run", 1), (RUN_FORMAT, 2)}
# What measured a run's costs (RunRecord.evaluator; pi2kcca.evaluators).
EVALUATORS = ("model", "robot", "mujoco", "external")


def _need(obj: Any, key: str, kind: Any, where: str) -> Any:
    """obj[key], checked to be of ``kind``; ValueError naming the place otherwise."""
    if not isinstance(obj, dict) or key not in obj:
        raise ValueError(f"{where}: missing '{key}'")
    value = obj[key]
    if isinstance(value, bool) and kind is not bool or not isinstance(value, kind):
        raise ValueError(f"{where}.{key}: expected {kind}, got {type(value).__name__}")
    return value


_NUMBER = (int, float)
_OPTIONAL_INT = (int, type(None))


@dataclasses.dataclass(frozen=True)
class Success:
    """Whether the noise-free mean met the task's tolerances (docs/tasks.md, "Success"): the
    tolerances, the first iteration p that did and p K roll-outs (the noise-free evaluations of
    the mean are not counted), whether the final mean does, and the largest via error and the
    end error after every iteration (mm, P + 1 values)."""

    tolerances: dict[str, float]
    first_iteration: int | None
    rollouts_to_success: int | None
    at_end: bool
    max_via_error_curve_mm: list[float]
    end_error_curve_mm: list[float]

    @property
    def reached(self) -> bool:
        """The mean met the tolerances after some update (or before any)."""
        return self.first_iteration is not None

    @property
    def kept(self) -> bool:
        """It met them at some point and still meets them at the end."""
        return self.reached and self.at_end

    def to_json(self) -> dict[str, Any]:
        return to_jsonable(dataclasses.asdict(self))

    @classmethod
    def from_json(cls, data: Any, where: str = "success") -> Success:
        for key, kind in (("tolerances", dict), ("first_iteration", _OPTIONAL_INT),
                          ("rollouts_to_success", _OPTIONAL_INT), ("at_end", bool),
                          ("max_via_error_curve_mm", list), ("end_error_curve_mm", list)):
            _need(data, key, kind, where)
        return cls(**{f.name: data[f.name] for f in dataclasses.fields(cls)})


@dataclasses.dataclass
class RunRecord:
    """One run: its settings (what resume compares, ``RunSpec.settings``), the optimiser's
    options, its results and its history. ``final_weights`` (D x M) and ``snapshots`` (the mean
    after p updates for the figures' iterations, by str(p)) are nested lists, as in JSON."""

    # The settings (RunSpec.settings()).
    task: str
    task_sha256: str | None
    algorithm: str
    repeat: int
    seed: int
    iterations: int
    option_overrides: dict[str, Any]
    snapshot_iterations: list[int]
    # What the optimiser ran with: its full configuration (the four algorithms) or pycma's.
    options: dict[str, Any]
    # The results.
    initial_cost: float
    final_cost: float
    decline_rate: float | None
    learning_curve: list[float]
    via_errors_mm: list[float]
    end_error_mm: float
    within_tolerances: bool
    success: Success
    joint_limit_violations: int
    velocity_limit_violations: int
    evaluation: dict[str, Any]  # TaskReport.to_dict() of the final mean
    history: dict[str, list[Any]]  # one value per iteration, by name
    final_weights: list[list[float]]
    snapshots: dict[str, Any]
    pi2kcca_version: str
    evaluator: str = "model"
    # Where the run started when not at the demonstration's DMP: "model" or "kinematic", a warm
    # start (pi2kcca.starts); None for the demonstration, as in the paper.
    start: str | None = None
    # The draw of the task's actual robot that executed the roll-outs (evaluator "robot", or
    # "mujoco" on a task with an actual robot).
    robot_seed: int | None = None
    # Set when the run ended early: Ctrl-C after that many updates, or --until-success.
    interrupted_after_iteration: int | None = None
    stopped_at_success: int | None = None
    # What the evaluator measured of the final movement beyond the task's report (MuJoCo: the
    # simulation's report), the command that made the run, and how long it took.
    measured: dict[str, Any] | None = None
    command: str | None = None
    wall_time_s: float | None = None

    @property
    def format(self) -> str:
        return RUN_FORMAT

    @property
    def updates(self) -> int:
        """The updates the run made (fewer than ``iterations`` when it ended early)."""
        return len(self.learning_curve) - 1

    def settings(self) -> dict[str, Any]:
        """The fields resume compares with a RunSpec's settings()."""
        out = {k: getattr(self, k) for k in ("task", "task_sha256", "algorithm", "repeat",
                                             "seed", "iterations", "option_overrides",
                                             "snapshot_iterations")}
        for key in ("start", "robot_seed"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out

    def to_json(self) -> dict[str, Any]:
        """The record as a JSON object (format RUN_FORMAT, version RUN_FORMAT_VERSION); the keys
        of the optional fields only where they are set."""
        out: dict[str, Any] = {"format": RUN_FORMAT, "format_version": RUN_FORMAT_VERSION}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if value is None and field.default is None:
                continue
            out[field.name] = value.to_json() if isinstance(value, Success) else value
        return to_jsonable(out)

    @classmethod
    def from_json(cls, data: Any, where: str = "run") -> RunRecord:
        """A record from its JSON object (this release's or the previous one's); ValueError
        naming the first problem."""
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected a JSON object, got {type(data).__name__}")
        kind = (data.get("format"), data.get("format_version"))
        if kind not in READABLE_FORMATS:
            raise ValueError(f"{where}: format {kind[0]!r} version {kind[1]!r} is not a run "
                             f"record this release reads ({RUN_FORMAT!r} version 1 or 2)")
        for key, kinds in (("task", str), ("algorithm", str), ("repeat", int), ("seed", int),
                           ("iterations", int), ("final_cost", _NUMBER),
                           ("initial_cost", _NUMBER), ("decline_rate", (*_NUMBER, type(None))),
                           ("learning_curve", list), ("via_errors_mm", list),
                           ("end_error_mm", _NUMBER), ("success", dict), ("options", dict),
                           ("history", dict), ("final_weights", list), ("snapshots", dict),
                           ("evaluation", dict)):
            _need(data, key, kinds, where)
        curve, updates = data["learning_curve"], data["iterations"]
        for early in ("interrupted_after_iteration", "stopped_at_success"):
            if data.get(early) is not None:
                updates = _need(data, early, int, where)
        if len(curve) != updates + 1:
            raise ValueError(f"{where}.learning_curve: {len(curve)} values, expected the "
                             f"updates made + 1 = {updates + 1}")
        if curve[-1] != data["final_cost"]:
            raise ValueError(f"{where}: final_cost is not the last learning_curve value")
        for key, values in data["history"].items():
            if not isinstance(values, list) or len(values) != updates:
                raise ValueError(f"{where}.history.{key}: expected one value per update "
                                 f"({updates})")
        _need(data["options"], "algorithm", str, f"{where}.options")
        evaluator = data.get("evaluator", "model")
        if evaluator not in EVALUATORS:
            raise ValueError(f"{where}.evaluator: expected one of {', '.join(EVALUATORS)}, got "
                             f"{evaluator!r:.60}")
        fields = {f.name: data.get(f.name, f.default) for f in dataclasses.fields(cls)
                  if f.default is not dataclasses.MISSING}
        required = {f.name: data.get(f.name) for f in dataclasses.fields(cls)
                    if f.default is dataclasses.MISSING}
        required["success"] = Success.from_json(data["success"], f"{where}.success")
        # Version 1 records of the baselines and of other entry points lacked some fields.
        for key, default in (("option_overrides", {}), ("snapshot_iterations", []),
                             ("within_tolerances", required["success"].at_end),
                             ("joint_limit_violations", 0), ("velocity_limit_violations", 0),
                             ("pi2kcca_version", "")):
            if required.get(key) is None:
                required[key] = default
        fields["evaluator"] = evaluator
        if fields.get("start") not in (None, "model", "kinematic"):
            raise ValueError(f"{where}.start: expected 'model', 'kinematic' or none, got "
                             f"{fields['start']!r:.60}")
        return cls(**required, **fields)


def read_run_record(path: str | Path) -> RunRecord | None:
    """The complete run record in the file at ``path``; None if there is none, or if the file is
    not one: unreadable, not JSON, cut short (e.g. by a full disk, or by an editor or a copy that
    was interrupted), another kind of file, or a record with parts missing."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    try:
        return RunRecord.from_json(data)
    except (ValueError, TypeError):
        return None


def validate_run(data: Any, where: str = "run") -> None:
    """Checks the structure of one run record's JSON object; ValueError naming the first
    problem (RunRecord.from_json without keeping the record)."""
    RunRecord.from_json(data, where)
