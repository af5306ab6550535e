"""One run: the optimiser from the task's demonstration DMP through ``iterations`` updates
(``execute_run``) and its record (``RUN_FORMAT``; JSON-able, written whole by the caller);
reading a stored record back (``read_run_record``, ``load_stored_run``, ``validate_run``); and
the smaller facts of a run: its success, a note on a large task, the versions it ran with.

A record depends only on its RunSpec (its seed included, see ``plan.derive_seed``), so it is the
same whichever process or machine performs the run.
"""

from __future__ import annotations

import json
import math
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable

import numpy as np

import pi2kcca
from pi2kcca.errors import ExperimentError
from pi2kcca.files import to_jsonable
from pi2kcca.plan import RunSpec, _new_optimizer, config_to_dict
from pi2kcca.task_files import task_of

RUN_FORMAT = "pi2kcca.run"
# A run of a baseline (pi2kcca.baselines): the same structure, another optimiser.
BASELINE_RUN_FORMAT = "pi2kcca.baseline_run"
# The version of the run records and of the package's other formats, which take it from here
# (plan.json, results.json, a failed attempt's file).
FORMAT_VERSION = 1


# --- One run ----------------------------------------------------------------------------------


def policy_trajectory(task, weights) -> "pi2kcca.Trajectory":
    """The movement of the task's DMP with other weights (D x M), on the task's grid."""
    return task.dmp.rollout(task.grid, np.asarray(weights, dtype=float))


def execute_run(spec: RunSpec,
                on_iteration: Callable[[int, Any], None] | None = None,
                should_stop: Callable[[], bool] | None = None,
                until_success: bool = False) -> dict[str, Any]:
    """Performs one run and returns its record (JSON-able). on_iteration(p, optimizer) is called
    after update p = 1..P (the command line's `run` prints the learning curve with it). If
    should_stop() is true after an update p < P, the run ends there: its record is of the p
    updates made, with ``interrupted_after_iteration`` = p (`run` after Ctrl-C). With
    ``until_success``, the run ends after the first update whose noise-free mean meets the
    task's tolerances (the SuccessTracker's first_iteration), with ``stopped_at_success`` = p
    in its record (`run --until-success`); a run that never meets them does all P updates,
    and a demonstration that meets them already gets one update."""
    task = task_of(spec.task)
    optimizer = _new_optimizer(task, spec.algorithm, spec.seed, dict(spec.options))
    wanted = set(spec.snapshot_iterations)
    snapshots = {}
    if 0 in wanted:
        snapshots["0"] = optimizer.mean
    success = pi2kcca.SuccessTracker(task, optimizer.n_rollouts)
    success.observe(0, optimizer.mean)
    stopped = succeeded = None
    for p in range(1, spec.iterations + 1):
        optimizer.step()
        success.observe(p, optimizer.mean)
        if p in wanted:
            snapshots[str(p)] = optimizer.mean
        if on_iteration is not None:
            on_iteration(p, optimizer)
        if until_success and success.first_iteration is not None:
            succeeded = p
            break
        if should_stop is not None and p < spec.iterations and should_stop():
            stopped = p
            break
    final_cost = float(optimizer.evaluate_mean())
    history = {k: to_jsonable(v) for k, v in optimizer.history.items()}
    # history["noise_free_cost"][p] is J of the mean iteration p sampled around, i.e. after p
    # updates; the final J completes the curve.
    curve = [float(c) for c in optimizer.history["noise_free_cost"]] + [final_cost]
    final_weights = optimizer.mean
    report = task.evaluate(policy_trajectory(task, final_weights))
    evaluation = report.to_dict()
    j0 = curve[0]
    record = {
        "format": RUN_FORMAT, "format_version": FORMAT_VERSION,
        "pi2kcca_version": pi2kcca.__version__,
        **spec.settings(),
        "options": config_to_dict(optimizer.config),
        "initial_cost": j0,
        "final_cost": final_cost,
        "decline_rate": (j0 - final_cost) / j0 if j0 > 0 else None,
        "learning_curve": curve,
        "via_errors_mm": list(report.via_errors_mm),
        "end_error_mm": float(report.end_error_mm),
        "within_tolerances": bool(report.within_tolerances),
        "success": success_record(success, task),
        "joint_limit_violations": len(report.joint_limit_violations),
        "velocity_limit_violations": len(report.velocity_limit_violations),
        "evaluation": evaluation,
        "history": history,
        "final_weights": final_weights,
        "snapshots": snapshots,
    }
    if stopped is not None:
        record["interrupted_after_iteration"] = stopped
    if succeeded is not None:
        record["stopped_at_success"] = succeeded
    return to_jsonable(record)


def task_of_run_folder(directory: Path, name: Any, task: str | None = None):
    """The task a run folder's movement was made for (`pi2kcca animate`, `pi2kcca simulate`):
    ``task`` if given (a preset or a task file), when it is the run's (``_given_task``); else, for learned/TASK/ALGORITHM/ of
    `reproduce`, the TOML its results.json holds; else the preset called ``name`` (the task its
    trajectory.json or run.json names), if run.json (when there) says it is that preset.
    ValueError when the folder does not identify its task."""
    from pi2kcca.task_files import resolve_task

    directory = Path(directory)
    if task is not None:
        return task_of(_given_task(directory, name, resolve_task(task), task))
    if not isinstance(name, str):
        raise ValueError(  # noqa: TRY004  (the file's content, not an argument)
            f"{directory / 'trajectory.json'} names no task: give it with --task")
    stored = _results_task(directory, name)
    if stored is not None:
        return task_of(stored)
    if name not in list(pi2kcca.task_names()):
        raise ValueError(f"the run's task '{name}' is not a preset: give its task file with "
                         "--task FILE")
    source = resolve_task(name)
    sha = _run_task_sha256(directory)
    if sha is not None and sha != source.sha256:
        raise ValueError(f"the run's task is named '{name}' but is not that preset (run.json "
                         "holds another task_sha256): give its task file with --task FILE")
    return task_of(source)


def _results_task(directory: Path, name: str):
    """For learned/TASK/ALGORITHM/ of `reproduce`: the TaskSource its results.json holds for
    the task ``name``; None for another folder."""
    from pi2kcca.task_files import TaskSource

    results = directory.parent.parent.parent / "results.json"
    if directory.parent.name != name or not results.is_file():
        return None
    try:
        info = json.loads(results.read_text(encoding="utf-8"))["tasks"][name]
        return TaskSource(name, info["toml"], info.get("base_dir", "."),
                          info.get("origin", name))
    except (OSError, ValueError, KeyError, TypeError):
        return None  # not a results.json that knows the task: try the presets


def _run_task_sha256(directory: Path) -> str | None:
    """The task_sha256 of the folder's run.json (`pi2kcca run`), None without one."""
    run = directory / "run.json"
    if not run.is_file():
        return None
    try:
        return json.loads(run.read_text(encoding="utf-8")).get("task_sha256")
    except (OSError, ValueError, AttributeError) as error:
        raise ValueError(f"cannot read {run}: {error}") from None


def _given_task(directory: Path, name: Any, source, given: str):
    """The task given with --task, if it can be the run's: one of the run's name, or of
    another name but the very content the run recorded (its task_sha256, or the TOML of
    results.json). A task of another name was taken before (issue 27): its error named the
    run's task, or, with the same joints, the run was scored against the other task without
    a word."""
    if not isinstance(name, str) or source.name == name:
        return source  # the folder names no task, or the same one: the user's word counts
    stored = _results_task(directory, name)
    recorded = stored.sha256 if stored is not None else _run_task_sha256(directory)
    if recorded is not None and recorded == source.sha256:
        return source
    record = "run.json" if (directory / "run.json").is_file() else "trajectory.json"
    raise ValueError(f"--task {given} is the task '{source.name}', but this run is of the task "
                     f"'{name}' (its {record}): give '{name}' or its task file (a task of "
                     "another name is accepted only with the same content)")


# Above this many time steps a task's runs and files are large enough to say so up front (the
# presets have 301 to 501).
LARGE_TASK_STEPS = 100_000
# Bytes per value of trajectory.csv plus trajectory.json, measured on a 1,000,001-step SCARA
# movement (151 MB + 232 MB for 10 values per step).
_TRAJECTORY_BYTES_PER_VALUE = 38


def large_task_note(task, n_rollouts: int, trajectories: int = 1) -> str | None:
    """For a task of more than LARGE_TASK_STEPS steps: what its runs will take, so that a long
    wait or a large file does not come without a word; None for a smaller task.
    ``trajectories`` is how many learned movements will be written (trajectory.csv and .json)."""
    n = task.grid.n_steps
    if n <= LARGE_TASK_STEPS:
        return None
    mb = n * (1 + 3 * task.n_joints) * _TRAJECTORY_BYTES_PER_VALUE * trajectories / 1e6
    files = "trajectory.csv and trajectory.json" + (f" ({trajectories} of each)"
                                                     if trajectories > 1 else "")
    return (f"{task.name} has {n} time steps (the presets have 301 to 501): every iteration "
            f"integrates {n_rollouts} roll-outs of them, and {files} will take about "
            f"{mb:.0f} MB and minutes to write")


def tolerances_of(task) -> dict[str, float]:
    """A task's success tolerances as plain values (run records, results.json, events)."""
    t = task.tolerances
    return {"via_mm": t.via_mm, "end_mm": t.end_mm, "orientation_deg": t.orientation_deg}


def median_rollouts_to_success(rollouts: Sequence[int | None]) -> float | None:
    """The median of the runs' roll-outs to success, a run that never succeeded (None) counting
    as infinitely many; None when fewer than half of the runs succeeded."""
    median = float(np.median([math.inf if n is None else n for n in rollouts]))
    return None if math.isinf(median) else median


def success_record(tracker: "pi2kcca.SuccessTracker", task) -> dict[str, Any]:
    """The ``success`` part of a run record, from the run's SuccessTracker: the task's
    tolerances, the first iteration and roll-outs (K per iteration; the noise-free evaluations
    of the mean are not counted) at which the noise-free mean met them, whether the final mean
    does, and the tool's errors after every iteration (docs/tasks.md, "Success")."""
    return {
        "tolerances": tolerances_of(task),
        "first_iteration": tracker.first_iteration,
        "rollouts_to_success": tracker.rollouts_to_success,
        "at_end": bool(tracker.at_end),
        "max_via_error_curve_mm": list(tracker.max_via_error_curve_mm),
        "end_error_curve_mm": list(tracker.end_error_curve_mm),
    }


def versions() -> dict[str, str]:
    import matplotlib

    return {"pi2kcca": pi2kcca.__version__, "numpy": np.__version__,
            "matplotlib": matplotlib.__version__, "python": platform.python_version(),
            "platform": platform.platform()}


# --- Stored runs ------------------------------------------------------------------------------


def read_run_record(path: Path) -> dict[str, Any] | None:
    """A complete run record from ``path``; None if there is none, or if the file is not one:
    unreadable, not JSON, cut short (e.g. by a full disk, or by an editor or a copy that was
    interrupted), another kind of file, or a record with parts missing."""
    try:
        record = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("format") not in (RUN_FORMAT,
                                                                     BASELINE_RUN_FORMAT):
        return None
    try:
        validate_run(record)
    except ValueError:
        return None
    return record


def load_stored_run(spec: RunSpec, runs_dir: Path,
                    options: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """The stored record of a run if there is one made with the same settings; None if there is
    none (or it is unreadable, e.g. from a disk that filled up: the run is simply redone).
    ExperimentError if it was made with other settings, which resume must not mix in.
    ``options``: the options the run's record would hold (default: the optimiser's full
    configuration; a baseline's come from ``baselines.recorded_options``)."""
    path = spec.file(runs_dir)
    record = read_run_record(path)
    if record is None:
        return None
    expected = spec.settings()
    # The library's version and the optimiser's full configuration count too: a stored run
    # from another version, or made when a default was different, is not this run.
    expected["pi2kcca_version"] = pi2kcca.__version__
    expected["options"] = options if options is not None else config_to_dict(_new_optimizer(
        task_of(spec.task), spec.algorithm, spec.seed, dict(spec.options)).config)
    for key, value in expected.items():
        if record.get(key) != value:
            stored = record.get(key)
            shown = (f"{key} {stored!r}, not {value!r}"
                     if key != "options" or not isinstance(stored, dict) else
                     "optimiser options " + ", ".join(
                         f"{k} {stored.get(k)!r}, not {v!r}" for k, v in value.items()
                         if stored.get(k) != v))
            raise ExperimentError(
                f"{path} was made with other settings ({shown}); use another --output, or run "
                "without --resume to redo it")
    return record


# --- The structure of a record ----------------------------------------------------------------


def _need(obj, key, kind, where):
    if not isinstance(obj, dict) or key not in obj:
        raise ValueError(f"{where}: missing '{key}'")
    if isinstance(obj[key], bool) and kind is not bool or not isinstance(obj[key], kind):
        raise ValueError(f"{where}.{key}: expected {kind}, got {type(obj[key]).__name__}")
    return obj[key]


def validate_run(run: dict[str, Any], where: str = "run") -> None:
    """Checks the structure of one run record; ValueError naming the first problem."""
    number = (int, float)
    for key, kind in (("task", str), ("algorithm", str), ("repeat", int), ("seed", int),
                      ("iterations", int), ("final_cost", number), ("initial_cost", number),
                      ("decline_rate", (*number, type(None))), ("learning_curve", list),
                      ("via_errors_mm", list), ("end_error_mm", number),
                      ("success", dict),
                      ("options", dict), ("history", dict), ("final_weights", list),
                      ("snapshots", dict), ("evaluation", dict)):
        _need(run, key, kind, where)
    if len(run["learning_curve"]) != run["iterations"] + 1:
        raise ValueError(f"{where}.learning_curve: {len(run['learning_curve'])} values, "
                         f"expected iterations + 1 = {run['iterations'] + 1}")
    if run["learning_curve"][-1] != run["final_cost"]:
        raise ValueError(f"{where}: final_cost is not the last learning_curve value")
    for key, values in run["history"].items():
        if not isinstance(values, list) or len(values) != run["iterations"]:
            raise ValueError(f"{where}.history.{key}: expected one value per iteration")
    _need(run["options"], "algorithm", str, f"{where}.options")
