"""An output folder of ``reproduce`` or ``sweep``: whether it can be written
(``check_output_dir``), its lock (``output_lock``), the temporary files of killed writers, its
plan.json (``write_plan``) and what it holds, however its writer ended (``output_status``,
``describe_status``)."""

from __future__ import annotations

import contextlib
import json
import os
import shlex
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pi2kcca
from pi2kcca.errors import ExperimentError
from pi2kcca.files import _FILE_MODE, to_jsonable, write_json_atomic
from pi2kcca.plan import RunSpec
from pi2kcca.records import read_run_record
from pi2kcca.runs import FORMAT_VERSION


def check_output_dir(output: Path) -> None:
    """ExperimentError (one line) unless the output folder can be created and written."""
    try:
        output.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=output, prefix=".write-test.", delete=True)
        probe.close()
    except OSError as error:
        reason = error.strerror or str(error)
        raise ExperimentError(f"cannot write to the output directory {output}: {reason}") from None


# --- The output folder: its lock, temporary files, plan and status --------------------------
#
# What survives a crash: every file is written whole or not at all (``atomic_file``), so a
# process killed at any moment (SIGKILL, the out-of-memory killer, a power cut of the process)
# leaves finished runs, at most some temporary files beside them, and nothing half-written
# under a real name. plan.json, written before the first run, names every run of the
# experiment or sweep, so that ``output_status`` can tell which are finished and which are
# missing; results.json (sweep.json for a sweep) is written once every run is, before the
# files drawn from it (report.write_all: a failure never leaves a report without its results),
# and report.md (sweep.md) last.

PLAN_FILE = "plan.json"
PLAN_FORMAT = "pi2kcca.plan"
LOCK_FILE = ".pi2kcca.lock"

# Locks held by this process: resolved folder -> [descriptor, depth]. Re-entrant, so that the
# command line can hold the lock over a whole command and run_experiment take it again.
_HELD_LOCKS: dict[str, list[int]] = {}


@contextlib.contextmanager
def output_lock(output: str | os.PathLike):
    """Holds the output folder for this process: ExperimentError (one line) if another process
    holds it, since two writers would redo the same runs and remove each other's temporary
    files. The lock (flock on OUTPUT/.pi2kcca.lock) goes with the process however it ends, so
    a killed run never leaves the folder locked. Where the file system cannot lock, the folder
    is used unlocked. Yields True if the lock is held."""
    output = Path(output)
    key = str(output.resolve())
    if key in _HELD_LOCKS:
        _HELD_LOCKS[key][1] += 1
        try:
            yield True
        finally:
            _HELD_LOCKS[key][1] -= 1
        return
    try:
        import fcntl
    except ImportError:  # not POSIX
        yield False
        return
    output.mkdir(parents=True, exist_ok=True)
    path = output / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT, _FILE_MODE)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
            raise ExperimentError(
                f"{output} is in use by another pi2kcca process"
                + (f" (pid {holder})" if holder.isdigit() else "")
                + "; wait for it to finish, or use another --output") from None
        except OSError:  # e.g. a network file system without locks
            yield False
            return
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        _HELD_LOCKS[key] = [fd, 1]
        try:
            yield True
        finally:
            del _HELD_LOCKS[key]
    finally:
        os.close(fd)  # releases the flock


def is_temporary_file(path: Path) -> bool:
    """The temporary files of the atomic writes: ``.NAME.XXXXXXXX.tmp`` (Python's atomic_file),
    ``NAME.tmp.PID`` (the C++ core's, e.g. a DMP's dmp.json) and check_output_dir's probe
    ``.write-test.XXXXXXXX``."""
    name = path.name
    return ((name.startswith(".") and name.endswith(".tmp") and name.count(".") >= 3)
            or name.startswith(".write-test.")
            or (".tmp." in name and name.rsplit(".tmp.", 1)[1].isdigit()))


# Where pi2kcca writes in an output folder: the folder itself, and below it these (the folder may
# be a user's own directory, e.g. --output .: nothing else of it is looked at).
_OUTPUT_SUBFOLDERS = ("runs", "figures", "learned")


def temporary_files(output: str | os.PathLike) -> list[Path]:
    """Temporary files left in the output folder by writers that were killed mid-write."""
    output = Path(output)
    if not output.is_dir():
        return []
    found = [p for p in output.iterdir() if p.is_file() and is_temporary_file(p)]
    for sub in _OUTPUT_SUBFOLDERS:
        if (output / sub).is_dir():
            found += [p for p in (output / sub).rglob("*") if p.is_file() and is_temporary_file(p)]
    return sorted(found)


def remove_temporary_files(output: str | os.PathLike) -> list[Path]:
    """Removes the leftovers of killed writers (call it with the folder's lock held: another
    writer's file in progress looks the same). They are never read, so this only frees space."""
    removed = []
    for path in temporary_files(output):
        with contextlib.suppress(OSError):
            path.unlink()
            removed.append(path)
    return removed


# What `reproduce` and `sweep` write in their folder besides plan.json and the subfolders.
_PRODUCTS = ("results.json", "report.md", "summary.csv", "runs.csv", "learning_curves.csv",
             "sweep.json", "sweep.md")


def check_same_experiment(output: Path, kind: str, jobs: Sequence[tuple[RunSpec, Path]],
                          force: bool = False, resume: bool = False) -> None:
    """Before a `reproduce` or `sweep` writes into ``output``: ExperimentError (one line) if the
    folder holds another experiment, which writing would leave half replaced (issue 27: a
    one-task report over a 480-run one, figures that nothing points to): a plan.json of
    another kind, or one naming runs that this plan does not (a plan that names all of them
    and more extends it, e.g. --resume after a subset; one of the same runs with other
    settings redoes every one of them). With ``resume`` a plan of the same kind continues the
    folder whatever runs it names (the report then shows this plan's; the others stay under
    runs/ for a later --resume). With ``force`` the other experiment's files are removed
    instead: its products, figures/ and learned/, and the runs this plan does not name. Call it
    with the folder's lock held."""
    path = output / PLAN_FILE
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
        old_kind, old_files = old["kind"], {r["file"] for r in old["runs"]}
    except FileNotFoundError:
        return
    except (OSError, ValueError, KeyError, TypeError):
        old_kind, old_files = None, None  # a damaged plan.json: not this experiment's
    files = {spec.file(runs_dir).relative_to(output).as_posix() for spec, runs_dir in jobs}
    if old_kind == kind and old_files is not None and (resume or old_files <= files):
        return
    if not force:
        what = (f"another {old_kind} ({len(old_files - files)} of its {len(old_files)} runs "
                "not in this one)" if old_files is not None else "an unreadable plan.json")
        raise ExperimentError(f"{output} holds {what}: writing this one there would mix the "
                              "two; use another --output, or --force to replace it")
    for name in _PRODUCTS:
        (output / name).unlink(missing_ok=True)
    for sub in ("figures", "learned"):
        shutil.rmtree(output / sub, ignore_errors=True)
    if (output / "runs").is_dir():
        for run in (output / "runs").rglob("*.json"):
            if run.relative_to(output).as_posix() not in files:
                run.unlink(missing_ok=True)
        for folder in sorted((output / "runs").rglob("*"), reverse=True):  # deepest first
            if folder.is_dir() and not any(folder.iterdir()):
                folder.rmdir()


def remove_stale_products(output: Path, figures: list[Path], learned: list[Path]) -> None:
    """Removes the figures and learned policies of an earlier report in the same folder that
    this one did not write (e.g. of a task that --resume of a smaller plan left out), so that
    figures/ and learned/ hold exactly what report.md points to (issue 27 item 6)."""
    drawn = {p.resolve() for p in figures}
    for path in (output / "figures").glob("*"):
        if path.is_file() and path.suffix in (".png", ".gif", ".mp4") and (
                path.resolve() not in drawn):
            path.unlink(missing_ok=True)
    kept = {p.resolve() for p in learned}
    for task in (output / "learned").glob("*"):
        for directory in (task.glob("*") if task.is_dir() else []):
            if directory.is_dir() and directory.resolve() not in kept:
                shutil.rmtree(directory, ignore_errors=True)
        if task.is_dir() and not any(task.iterdir()):
            task.rmdir()


def write_plan(output: Path, kind: str, jobs: Sequence[tuple[RunSpec, Path]],
               description: dict[str, Any], command: str | None = None,
               configurations: Sequence[str | None] | None = None) -> Path:
    """OUTPUT/plan.json: every run the experiment (kind "reproduce") or sweep (kind "sweep")
    will perform, with its file and settings, written before the first run, so that an
    interrupted folder says what is missing (``output_status``)."""
    runs = []
    for i, (spec, runs_dir) in enumerate(jobs):
        entry = {"key": spec.key, "file": spec.file(runs_dir).relative_to(output).as_posix(),
                 "settings": spec.settings()}
        if configurations is not None:
            entry["configuration"] = configurations[i]
        runs.append(entry)
    plan = {"format": PLAN_FORMAT, "format_version": FORMAT_VERSION, "kind": kind,
            "pi2kcca_version": pi2kcca.__version__, "command": command,
            "description": to_jsonable(description), "runs": runs}
    path = output / PLAN_FILE
    write_json_atomic(path, plan, indent=1)
    return path


def resume_command(command: str | None, output: str | os.PathLike) -> str | None:
    """The command that finishes the folder ``output``: the recorded ``command`` with
    ``--resume`` and with its output folder replaced by ``output``, since the folder may have
    been copied or moved since it was written. None without a recorded command, or one that
    is not a pi2kcca command line."""
    if not command:
        return None
    try:
        words = shlex.split(command)
    except ValueError:
        return None
    kept = []
    skip = False
    for word in words:
        if skip:
            skip = False
        elif word in ("--output", "-o"):
            skip = True
        elif not (word.startswith("--output=") or (word.startswith("-o") and word != "-o")):
            kept.append(word)
    if not kept or kept[0] != "pi2kcca":
        return None
    if "--resume" not in kept:
        kept.append("--resume")
    return " ".join(shlex.quote(w) for w in kept + ["--output", str(output)])


def _check_plan(plan: Any, path: Path) -> None:
    """ExperimentError naming plan.json and the entry at fault unless ``plan`` has the layout
    write_plan gives it: a plan.json edited by hand or cut short by another program must not
    end in a KeyError."""
    if not isinstance(plan, dict) or plan.get("format") != PLAN_FORMAT:
        raise ExperimentError(f"{path} is not a pi2kcca plan")
    for key, kind in (("kind", str), ("pi2kcca_version", str), ("runs", list)):
        if not isinstance(plan.get(key), kind):
            raise ExperimentError(f"{path} is not a complete pi2kcca plan: expected '{key}' "
                                  f"({kind.__name__}), got {plan.get(key)!r:.60}")
    if plan["kind"] not in ("reproduce", "sweep"):
        raise ExperimentError(f"{path}: kind must be 'reproduce' or 'sweep', got "
                              f"{plan['kind']!r:.60}")
    if not isinstance(plan.get("description", {}), dict):
        raise ExperimentError(f"{path}: 'description' must be an object")
    for i, run in enumerate(plan["runs"]):
        file = run.get("file") if isinstance(run, dict) else None
        settings = run.get("settings") if isinstance(run, dict) else None
        if not (isinstance(run, dict) and isinstance(run.get("key"), str)
                and isinstance(file, str) and isinstance(settings, dict) and "seed" in settings):
            raise ExperimentError(f"{path}: runs[{i}] must be an object with 'key', 'file' and "
                                  f"'settings' (with 'seed'), got {run!r:.80}")
        if Path(file).is_absolute() or ".." in Path(file).parts:
            raise ExperimentError(f"{path}: runs[{i}] names the file {file!r:.80}, which is "
                                  "not inside the folder")


def output_status(output: str | os.PathLike) -> dict[str, Any]:
    """What an output folder of ``reproduce`` or ``sweep`` holds, however its writer ended
    (finished, interrupted, killed): from plan.json, each planned run is ``finished`` (a
    complete record with the planned settings), ``missing``, ``unreadable`` (a file that is not
    a complete record: it is redone), ``failed`` (its last attempt raised; see the
    .failed.json) or ``other_settings`` (a record made with other settings: --resume refuses
    it). Also the leftover temporary files (never read) and whether the final file
    (results.json or sweep.json) is written and belongs to this plan. ExperimentError (one
    line) if the folder has no plan.json."""
    output = Path(output)
    try:
        plan = json.loads((output / PLAN_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ExperimentError(f"{output} has no {PLAN_FILE}: not an output folder of "
                              "`pi2kcca reproduce` or `pi2kcca sweep` (or one made before "
                              "they wrote it)") from None
    except (OSError, ValueError) as error:
        raise ExperimentError(f"cannot read {output / PLAN_FILE}: {error}") from None
    _check_plan(plan, output / PLAN_FILE)
    groups: dict[str, list[dict[str, Any]]] = {
        "finished": [], "missing": [], "unreadable": [], "failed": [], "other_settings": []}
    for run in plan["runs"]:
        path = output / run["file"]
        entry = {"key": run["key"], "file": run["file"], "seed": run["settings"]["seed"]}
        if "configuration" in run:
            entry["configuration"] = run["configuration"]
        failed = path.with_name(path.stem + ".failed.json")
        record = read_run_record(path)
        if record is not None:
            expected = {**run["settings"], "pi2kcca_version": plan["pi2kcca_version"]}
            stored = {**record.settings(), "pi2kcca_version": record.pi2kcca_version}
            same = all(stored.get(k) == v for k, v in expected.items())
            groups["finished" if same else "other_settings"].append(entry)
        elif path.exists():
            groups["unreadable"].append(entry)
        elif failed.exists():
            try:
                attempt = json.loads(failed.read_text(encoding="utf-8"))
                entry["error"] = attempt.get("error")
            except (OSError, ValueError):
                entry["error"] = None
            entry["failed_file"] = str(failed.relative_to(output).as_posix())
            groups["failed"].append(entry)
        else:
            groups["missing"].append(entry)
    final_name = "results.json" if plan["kind"] == "reproduce" else "sweep.json"
    final = output / final_name
    try:
        written = json.loads(final.read_text(encoding="utf-8"))
        if not isinstance(written, dict):
            raise ValueError("not a JSON object")
        if plan["kind"] == "reproduce":
            current = written.get("plan") == plan["description"].get("plan")
        else:
            current = written.get("sweep", {}).get("definition") == \
                plan["description"].get("definition")
        state = "complete" if current else "stale"
    except FileNotFoundError:
        state = "missing"
    except (OSError, ValueError):
        state = "unreadable"
    complete = len(groups["finished"]) == len(plan["runs"])
    # The report is drawn after the results (report.write_all): a writer killed in between
    # leaves the results without it, which `pi2kcca report DIR` completes.
    report_name = "report.md" if plan["kind"] == "reproduce" else "sweep.md"
    return {"output": str(output), "kind": plan["kind"], "command": plan.get("command"),
            "resume_command": resume_command(plan.get("command"), output),
            "planned": len(plan["runs"]), **groups, "complete": complete,
            "final_file": final_name, "final_state": state, "report_file": report_name,
            "report_written": (output / report_name).is_file(),
            "temporary_files": [str(p.relative_to(output).as_posix())
                                for p in temporary_files(output)]}


def describe_status(status: dict[str, Any], limit: int = 20) -> str:
    """The status of an output folder (``output_status``) for people."""
    lines = []
    counts = ", ".join(f"{len(status[g])} {g.replace('_', ' ')}"
                       for g in ("finished", "missing", "unreadable", "failed", "other_settings")
                       if status[g] or g in ("finished", "missing"))
    lines.append(f"{status['output']}: {status['kind']}, {status['planned']} runs planned: "
                 f"{counts}")
    notes = {"missing": "not run yet", "unreadable": "not a complete record; redone by --resume",
             "failed": "the last attempt failed", "other_settings":
             "made with other settings; --resume refuses them"}
    for group, note in notes.items():
        runs = status[group]
        if not runs:
            continue
        lines.append(f"{group.replace('_', ' ')} runs ({note}):")
        for run in runs[:limit]:
            where = (f"{run['configuration']} " if run.get("configuration") else "")
            error = f": {run['error']}" if run.get("error") else ""
            lines.append(f"  {where}{run['key']} (seed {run['seed']})  {run['file']}{error}")
        if len(runs) > limit:
            lines.append(f"  ... and {len(runs) - limit} more")
    final = {"complete": "written, with every run",
             "missing": "not written yet",
             "stale": "from another experiment (it will be replaced)",
             "unreadable": "unreadable"}[status["final_state"]]
    lines.append(f"{status['final_file']}: {final}")
    if status["temporary_files"]:
        lines.append(f"{len(status['temporary_files'])} temporary files of interrupted writes "
                     "(never read; removed by the next run in this folder)")
    if not status["complete"] or status["final_state"] != "complete":
        lines.append("to finish: " + (status["resume_command"] or
                                      "the same command again, with --resume"))
    elif not status["report_written"]:
        lines.append(f"{status['report_file']}: not written yet")
        lines.append(f"to finish: pi2kcca report {shlex.quote(status['output'])}")
    return "\n".join(lines)


def is_finished(status: dict[str, Any]) -> bool:
    """Whether an output folder (its ``output_status``) holds everything: every run, the
    results and the report."""
    return status["complete"] and status["final_state"] == "complete" and \
        status["report_written"]
