"""One run, the one run loop of the library (``run``): an optimiser (``pi2kcca.optimizers``)
improves a task's DMP, the roll-outs measured by an evaluator (``pi2kcca.evaluators``: the
task's cost on the model, MuJoCo, or a user's function), for ``iterations`` updates; its record
is a ``pi2kcca.records.RunRecord``. ``pi2kcca run``, ``reproduce``, ``sweep``, the comparison,
the baselines and learning with MuJoCo in the loop all run through it, and ``write_run_folder``
writes a run's folder as ``pi2kcca run`` does (run.json, the policy files, the figures).

Also here: reading a stored record back (``load_stored_run``), and the smaller facts of a run:
the task of a run folder, a note on a large task, the versions it ran with.

A record depends only on its RunSpec and evaluator (its seed included, see
``plan.derive_seed``), so it is the same whichever process or machine performs the run.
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
from pi2kcca.evaluators import Evaluator, default_evaluator, totals
from pi2kcca.files import to_jsonable
from pi2kcca.optimizers import make_optimizer
from pi2kcca.plan import RunSpec, recorded_options
from pi2kcca.records import RunRecord, Success, read_run_record
from pi2kcca.starts import start_weights
from pi2kcca.task_files import TaskSource, task_of


# --- One run ----------------------------------------------------------------------------------


def policy_trajectory(task, weights) -> pi2kcca.Trajectory:
    """The movement of the task's DMP with other weights (D x M), on the task's grid."""
    return task.dmp.rollout(task.grid, np.asarray(weights, dtype=float))


# on_iteration(p, cost, details): J of the mean after p updates, and of the iteration that
# rolled out around that mean its entries of the optimiser's history (best_cost, mode, ...;
# empty for the final mean, around which nothing is rolled out).
OnIteration = Callable[[int, float, dict[str, Any]], None]


def run(spec: RunSpec, evaluator: Evaluator | None = None, *,
        on_iteration: OnIteration | None = None,
        should_stop: Callable[[], bool] | None = None,
        until_success: bool = False, task: Any = None,
        initial_weights: np.ndarray | None = None) -> RunRecord:
    """Performs one run and returns its record.

    ``evaluator`` measures the roll-outs (default: the task's cost on the model, which the
    paper's four algorithms compute themselves in one C++ call per iteration). Every iteration
    rolls out the K samples and the mean they are drawn around (K + 1 evaluations: the mean's is
    the learning curve, so no iteration evaluates it twice); the final mean is evaluated once
    more, and told to the optimiser (``conclude``: an elitist one ends at its best mean). ``on_iteration`` (see OnIteration) is called for p = 0, 1, ..., as soon as J of the
    mean after p updates is known. If should_stop() is true after an update p < P, the run ends
    there: its record is of the p updates made, with ``interrupted_after_iteration`` = p (`run`
    after Ctrl-C). With ``until_success``, the run ends after the first update whose
    noise-free mean meets the task's tolerances, with ``stopped_at_success`` = p (`run
    --until-success`); a run that never meets them does all P updates, and a demonstration that
    meets them already gets one update. ``task``: the built task of spec.task (default: built
    from it); ``initial_weights`` (D, M): where the search starts (default: spec.start, else the
    task's own start: the demonstration's DMP unless its file asks for a warm start).
    """
    task = task_of(spec.task) if task is None else task
    evaluator = (default_evaluator(task, spec.resolved_robot_seed()) if evaluator is None
                 else evaluator)
    if initial_weights is None:
        start, initial_weights = start_weights(task, spec.start)
    else:
        start = "given"
    optimizer = make_optimizer(spec.algorithm, task, spec.seed, dict(spec.options),
                               cost=evaluator.cost, initial_weights=initial_weights)
    # Optional in the protocol (pi2kcca.optimizers.PolicyOptimizer): absent means False.
    measures = bool(getattr(optimizer, "needs_measurements", False))
    if measures and not callable(getattr(evaluator, "measure", None)):
        raise ExperimentError(
            f"{spec.algorithm} learns from where the robot's tool was: it needs an evaluator "
            "with measure(weights) (the tool's positions at the via times and the end, e.g. "
            f"the robot evaluator of a task with [robot.actual]); the {evaluator.name} "
            "evaluator has none")
    mean = optimizer.mean
    wanted = set(spec.snapshot_iterations)
    snapshots = {"0": mean} if 0 in wanted else {}
    success = evaluator.success_tracker(optimizer.n_rollouts)
    success.observe(0, mean)
    curve: list[float] = []  # curve[p]: J of the mean after p updates
    stopped = succeeded = None
    # The last update's mean is observed after conclude() (below), which may bring an elitist
    # optimiser's best mean back.
    last = None
    for p in range(1, spec.iterations + 1):
        if optimizer.has_step:
            cost = optimizer.step()
        else:
            samples = optimizer.ask()
            costs = evaluator.costs(np.concatenate([samples, mean[None]]))
            cost = float(totals(costs[-1:])[0])
            if measures:  # where the tool was in each trial, as a tracker on the robot reports
                optimizer.tell(costs[:-1], cost,
                               measured=[evaluator.measure(w) for w in samples])
            else:
                optimizer.tell(costs[:-1], cost)
        curve.append(cost)
        if on_iteration is not None:
            on_iteration(p - 1, cost, optimizer.last_iteration())
        mean = optimizer.mean
        if p == spec.iterations:
            last = p
            break
        if should_stop is not None and should_stop():
            stopped = last = p
            break
        success.observe(p, mean)
        if p in wanted:
            snapshots[str(p)] = mean
        if until_success and success.first_iteration is not None:
            succeeded = p
            break
    final_cost = (optimizer.evaluate_mean() if optimizer.has_step
                  else float(totals(evaluator.costs(mean[None]))[0]))
    if succeeded is None:
        # A run stopped at success ends with the mean that met the tolerances; otherwise an
        # elitist optimiser ends at its best evaluated mean (docs/algorithms.md, "Converging
        # and holding").
        final_cost = optimizer.conclude(final_cost)
        mean = optimizer.mean
    if last is not None:
        success.observe(last, mean)
        if last in wanted:
            snapshots[str(last)] = mean
    curve.append(final_cost)
    if on_iteration is not None:
        on_iteration(len(curve) - 1, final_cost, {})
    report, measured = evaluator.report(mean)
    j0 = curve[0]
    settings = spec.settings()
    settings.pop("start", None)  # the record's own fields, below
    settings.pop("robot_seed", None)
    return RunRecord(
        **settings,
        options=optimizer.options(),
        initial_cost=j0, final_cost=final_cost,
        decline_rate=(j0 - final_cost) / j0 if j0 > 0 else None,
        learning_curve=curve,
        via_errors_mm=[float(e) for e in report.via_errors_mm],
        end_error_mm=float(report.end_error_mm),
        within_tolerances=bool(report.within_tolerances),
        success=success_of(success, task),
        joint_limit_violations=len(report.joint_limit_violations),
        velocity_limit_violations=len(report.velocity_limit_violations),
        evaluation=to_jsonable(report.to_dict()),
        history=optimizer.history(),
        final_weights=to_jsonable(mean),
        snapshots=to_jsonable(snapshots),
        pi2kcca_version=pi2kcca.__version__,
        evaluator=evaluator.name,
        start=None if start in ("demonstration", "given") else start,
        robot_seed=getattr(evaluator, "robot_seed", None),  # optional (evaluators.Evaluator)
        interrupted_after_iteration=stopped, stopped_at_success=succeeded,
        measured=to_jsonable(measured) if measured is not None else None)


# The previous release's name of run() (pi2kcca.experiment re-exports it).
execute_run = run


def learn(task, algorithm: str = "pi2_cma_kcca", iterations: int | None = None, seed: int = 0,
          evaluator: Evaluator | None = None, start: str | None = None,
          until_success: bool = False, **options: Any) -> RunRecord:
    """run() on a built task (pi2kcca.load_task(...)), for scripts: ``algorithm`` (one of
    pi2kcca.optimizers.optimizer_names()), the task's iterations unless given, the optimiser's
    options by name, the roll-outs measured by ``evaluator`` (default: the task's robot),
    from ``start`` (pi2kcca.starts.STARTS; default: the task's own); ``until_success``: stop
    after the first update whose mean meets the task's tolerances (`run --until-success`)."""
    iterations = task.iterations if iterations is None else iterations
    if not isinstance(iterations, int) or isinstance(iterations, bool) or iterations < 1:
        raise ValueError(f"iterations must be a whole number >= 1, got {iterations!r}")
    source = TaskSource(task.name, task.toml, ".", task.name)
    spec = RunSpec(source, algorithm, 0, seed, iterations, tuple(sorted(options.items())), (),
                   start)
    return run(spec, evaluator, task=task, until_success=until_success)


def success_of(tracker, task) -> Success:
    """A run's Success from its tracker (pi2kcca.SuccessTracker's interface): the task's
    tolerances, the first iteration and roll-outs (K per iteration; the noise-free evaluations
    of the mean are not counted) at which the noise-free mean met them, whether the final mean
    does, and the tool's errors after every iteration (docs/tasks.md, "Success")."""
    return Success(tolerances=tolerances_of(task), first_iteration=tracker.first_iteration,
                   rollouts_to_success=tracker.rollouts_to_success,
                   at_end=bool(tracker.at_end),
                   max_via_error_curve_mm=[float(e) for e in tracker.max_via_error_curve_mm],
                   end_error_curve_mm=[float(e) for e in tracker.end_error_curve_mm])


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


# The version of the package's formats other than the run record's (plan.json, results.json, a
# failed attempt's file; records.RUN_FORMAT_VERSION is the run record's).
FORMAT_VERSION = 1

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


def versions() -> dict[str, str]:
    import matplotlib

    return {"pi2kcca": pi2kcca.__version__, "numpy": np.__version__,
            "matplotlib": matplotlib.__version__, "python": platform.python_version(),
            "platform": platform.platform()}


# --- Stored runs ------------------------------------------------------------------------------


# Optimiser options added after records were first written, with the value that does what the
# library did before them (docs/algorithms.md, "Converging and holding (issue 26)").
OPTIONS_ADDED = {"mean_acceptance": "always", "step_size_max": 1.0}


def load_stored_run(spec: RunSpec, runs_dir: Path) -> RunRecord | None:
    """The stored record of a run if there is one made with the same settings; None if there is
    none (or it is unreadable, e.g. from a disk that filled up: the run is simply redone).
    ExperimentError if it was made with other settings, which resume must not mix in."""
    path = spec.file(runs_dir)
    record = read_run_record(path)
    if record is None:
        return None
    expected = spec.settings()
    # The library's version and the optimiser's full configuration count too: a stored run
    # from another version, or made when a default was different, is not this run.
    expected["pi2kcca_version"] = pi2kcca.__version__
    expected["options"] = recorded_options(spec)
    options = record.options
    if isinstance(options, dict):
        # A record from before an option existed was made with what its default does now.
        options = {**{k: v for k, v in OPTIONS_ADDED.items() if k in expected["options"]},
                   **options}
    stored = {**record.settings(), "pi2kcca_version": record.pi2kcca_version,
              "options": options}
    # The options asked for by name need not be the same, only what they made: a run of a
    # default that is an option now (--paper-update for a run of the previous default) is this
    # run when the full options agree.
    if stored.get("options") == expected["options"]:
        stored.pop("option_overrides", None)
        expected.pop("option_overrides", None)
    for key in [*expected, *(k for k in stored if k not in expected)]:
        value = expected.get(key)
        if stored.get(key) != value:
            old = stored.get(key)
            shown = (f"{key} {old!r}, not {value!r}"
                     if key != "options" or not isinstance(old, dict) else
                     "optimiser options " + ", ".join(
                         f"{k} {old.get(k)!r}, not {v!r}" for k, v in value.items()
                         if old.get(k) != v))
            raise ExperimentError(
                f"{path} was made with other settings ({shown}); use another --output, or run "
                "without --resume to redo it")
    return record
