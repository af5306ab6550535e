"""The experiment runner: the paper's evaluation (Section 5) as a list of independent runs.

A run is one (task, algorithm, repeat): the optimiser starts from the task's demonstration DMP
and performs ``iterations`` updates. Runs are independent, so they are spread over worker
processes or a Ray cluster (``pi2kcca.executors``); each run's seed is derived from the base seed and the run's names alone (not from
its position in the list or the worker that runs it), so the results do not depend on the
number of workers, on the order of the runs, or on which subset is run in one go.

Each finished run is written at once, atomically, by the calling process, as its own JSON file
under ``runs/`` of the output directory (``executors.perform_runs``, shared with sweeps): an
interrupted experiment keeps every finished run, and ``resume=True`` skips them. ``results.json`` aggregates the runs of the plan at the end.

Definitions (also in ``results.json`` under ``definitions`` and in docs/experiments.md):

- the *learning curve* of a run is the noise-free cost J (Eq. (17)) of the mean weights after
  p = 0, 1, ..., P updates (P + 1 values; p = 0 is the demonstration's DMP);
- the *final cost* is J after the last update, J_P (``Optimizer.evaluate_mean()``);
- the *decline rate* is (J_0 - J_P) / J_0, the paper's "cost reduction from the first to the
  last iteration" (Table 5 averages it over the repeats).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import platform
import shlex
import signal
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

import pi2kcca

ALGORITHMS = ("pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca")
ALGORITHM_LABELS = {
    "pi2": "PI2",
    "pi2_cma": "PI2-CMA",
    "pi2_kcca": "PI2-KCCA",
    "pi2_cma_kcca": "PI2-CMA-KCCA",
}
# The iteration at which the paper shows each task's joint trajectories: Figures 3, 5 and 7.
# Section 5.1's text says 35, the caption of its Figure 3 says 30; we follow the text.
PAPER_FIGURE_ITERATION = {"scara-one-via": 35, "scara-two-via": 50, "sawyer-one-via": 60}
# The paper's figure and table numbers per preset, for captions.
PAPER_NUMBERS = {
    "scara-one-via": {"table": 2, "learning_figure": 2, "joint_figure": 3},
    "scara-two-via": {"table": 3, "learning_figure": 4, "joint_figure": 5},
    "sawyer-one-via": {"table": 4, "learning_figure": 6, "joint_figure": 7},
}

RESULTS_FORMAT = "pi2kcca.results"
RUN_FORMAT = "pi2kcca.run"
FORMAT_VERSION = 1

DEFINITIONS = {
    "learning_curve": "noise-free cost J (Eq. (17)) of the mean weights after p = 0..P updates "
    "(P + 1 values; p = 0 is the demonstration's DMP)",
    "final_cost": "J of the mean weights after the last update, J_P",
    "decline_rate": "(J_0 - J_P) / J_0: the cost reduction from the first to the last iteration",
    "via_errors_mm": "Cartesian distance of the tip from each via point at its time, mm, for "
    "the final mean",
    "end_error_mm": "Cartesian distance of the tip at the last step from the end point, mm, "
    "for the final mean",
    "snapshots": "mean weights (D x M) after p updates, for the iterations p the figures use",
    "success": "whether the noise-free mean met the task's tolerances (via_mm at every via "
    "point, end_mm at the end, orientation_deg at every via orientation): the first iteration "
    "p that did, rollouts_to_success = p K (the K perturbed roll-outs per iteration; the "
    "noise-free evaluations are not counted), at_end for the final mean, and the largest via "
    "error and the end error after every iteration (mm)",
    "success_rate": "fraction of the repeats whose final mean meets the tolerances",
    "median_rollouts_to_success": "median over the repeats of rollouts_to_success, a repeat "
    "that never met the tolerances counting as infinite (None: fewer than half met them)",
    "best": "lowest final cost of the repeats (what the paper's Tables 2-4 show)",
    "q1, median, q3": "quartiles of the final cost over the repeats (numpy linear percentiles)",
    "average_decline_rate": "mean decline rate over the repeats (the paper's Table 5)",
}

# Optimiser options that are not plain scalars, or that the runner sets itself.
_SET_BY_RUNNER = ("algorithm", "seed")


class ExperimentError(ValueError):
    """A user mistake in an experiment's settings or output directory (one line)."""


class Interrupted(Exception):
    """The experiment was stopped (Ctrl-C); the finished runs are kept on disk."""

    def __init__(self, finished: int, total: int, runs_dir: Path):
        super().__init__(f"{finished} of {total} runs finished")
        self.finished, self.total, self.runs_dir = finished, total, runs_dir


# --- JSON ------------------------------------------------------------------------------------


def to_jsonable(value: Any) -> Any:
    """Plain JSON values: arrays become lists, NaN and infinities None (JSON has neither)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, (bool, int, str)):
        return value
    return str(value)


def _default_file_mode() -> int:
    # mkstemp creates files readable by their owner only; results are ordinary files, so they
    # get the mode open() would give them (0666 less the umask).
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _default_file_mode()


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, binary: bool = False):
    """A file to write that appears at ``path`` only when complete: written to a temporary file
    in the same folder, then renamed over ``path``. A reader, or a run interrupted by Ctrl-C,
    never sees half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, _FILE_MODE)
        with os.fdopen(fd, "wb" if binary else "w",
                       **({} if binary else {"encoding": "utf-8", "newline": ""})) as stream:
            yield stream
        os.replace(tmp, path)
    except BaseException as error:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(error, OSError) and error.filename is None:
            # A write that fails (a full disk: "[Errno 28] No space left on device") names no
            # file; the error then names the one that was being written.
            raise OSError(error.errno, error.strerror, str(path)) from error
        raise


def write_json_atomic(path: Path, data: Any, indent: int | None = None) -> None:
    with atomic_file(path) as stream:
        json.dump(data, stream, indent=indent, allow_nan=False)
        stream.write("\n")


def write_text_atomic(path: Path, text: str) -> None:
    with atomic_file(path) as stream:
        stream.write(text)


# --- Optimiser options ----------------------------------------------------------------------


def optimizer_option_defaults() -> dict[str, Any]:
    """Every option of ``pi2kcca.OptimizerConfig`` by name, with its default (read from the
    bindings, so options added to the core appear here without a change)."""
    config = pi2kcca.OptimizerConfig()
    out = {}
    for name in dir(type(config)):
        if name.startswith("_") or name in _SET_BY_RUNNER:
            continue
        if isinstance(getattr(type(config), name), property):
            out[name] = getattr(config, name)
    return out


def option_help(name: str) -> str:
    doc = getattr(type(pi2kcca.OptimizerConfig()), name).__doc__ or ""
    # pybind11 prepends a signature line to property docstrings only for methods; keep the text.
    return " ".join(doc.split())


def config_to_dict(config: "pi2kcca.OptimizerConfig") -> dict[str, Any]:
    """Every option of a config, JSON-able (the record of what a run used)."""
    out = {}
    for name in sorted(dir(type(config))):
        if not name.startswith("_") and isinstance(getattr(type(config), name), property):
            out[name] = to_jsonable(getattr(config, name))
    return out


def _prepare_options(options: dict[str, Any], dmp: "pi2kcca.Dmp") -> dict[str, Any]:
    """Options as the Optimizer takes them; a scalar control_cost r means R = r I_M (the
    command line's form of Eq. (3)'s R)."""
    out = dict(options)
    r = out.get("control_cost")
    if isinstance(r, (int, float)) and not isinstance(r, bool):
        out["control_cost"] = float(r) * np.eye(dmp.n_basis)
    return out


# --- Tasks ----------------------------------------------------------------------------------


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
    if not path.exists():
        raise ExperimentError(
            f"unknown task '{name_or_path}': neither a preset ({', '.join(names)}) nor a file")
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
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        try:
            import tomli as tomllib
        except ImportError:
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


# --- The plan -------------------------------------------------------------------------------


def derive_seed(base_seed: int, task: str, algorithm: str, repeat: int) -> int:
    """A 64-bit seed from the base seed and the run's names: the same run always gets the same
    seed, whatever else is run with it and in whatever order."""
    text = f"pi2kcca-run/{base_seed}/{task}/{algorithm}/{repeat}".encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:8], "little")


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run of the plan: everything its result depends on."""

    task: TaskSource
    algorithm: str
    repeat: int
    seed: int
    iterations: int
    options: tuple[tuple[str, Any], ...]  # optimiser options beyond the defaults, sorted
    snapshot_iterations: tuple[int, ...]

    @property
    def key(self) -> str:
        return f"{self.task.name}/{self.algorithm}/{self.repeat}"

    def file(self, runs_dir: Path) -> Path:
        return runs_dir / _safe(self.task.name) / self.algorithm / f"repeat-{self.repeat:03d}.json"

    def settings(self) -> dict[str, Any]:
        """What a stored run must match to be reused by resume."""
        return to_jsonable({
            "task": self.task.name, "task_sha256": self.task.sha256,
            "algorithm": self.algorithm, "repeat": self.repeat, "seed": self.seed,
            "iterations": self.iterations, "option_overrides": dict(self.options),
            "snapshot_iterations": list(self.snapshot_iterations),
        })


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "task"


@dataclasses.dataclass
class ExperimentPlan:
    """Tasks x algorithms x repeats, with the settings that apply to all of them."""

    tasks: list[TaskSource]
    algorithms: list[str]
    repeats: dict[str, int]
    iterations: dict[str, int]
    seed: int
    options: dict[str, Any]
    figure_iterations: dict[str, int]

    def runs(self) -> list[RunSpec]:
        options = tuple(sorted(self.options.items()))
        out = []
        for task in self.tasks:
            snapshots = (self.figure_iterations[task.name],)
            for algorithm in self.algorithms:
                for repeat in range(self.repeats[task.name]):
                    out.append(RunSpec(task, algorithm, repeat,
                                       derive_seed(self.seed, task.name, algorithm, repeat),
                                       self.iterations[task.name], options, snapshots))
        return out

    def describe(self) -> dict[str, Any]:
        return to_jsonable({
            "tasks": [t.name for t in self.tasks], "algorithms": self.algorithms,
            "repeats": self.repeats, "iterations": self.iterations, "seed": self.seed,
            "option_overrides": self.options, "figure_iterations": self.figure_iterations,
        })


def default_tasks() -> list[str]:
    """Every preset: the paper's three in the paper's order, then their task-space twins in
    the same order, then any other."""
    names = list(pi2kcca.task_names())
    paper = [n for n in PAPER_NUMBERS if n in names]
    twins = [n + "-task" for n in paper if n + "-task" in names]
    return paper + twins + [n for n in names if n not in paper + twins]


def make_plan(tasks: Sequence[str] | None = None, algorithms: Sequence[str] | None = None,
              repeats: int | None = None, iterations: int | None = None, seed: int = 0,
              options: dict[str, Any] | None = None,
              figure_iterations: dict[str, int] | int | None = None) -> ExperimentPlan:
    """The plan of an experiment. Defaults: every preset, the four algorithms, each task's own
    repeats and iterations (the paper's 20 and 80), the paper's figure iterations."""
    sources = [resolve_task(t) for t in (tasks or default_tasks())]
    names = [s.name for s in sources]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ExperimentError(f"task '{duplicates[0]}' is given more than once")
    algorithms = list(algorithms or ALGORITHMS)
    for a in algorithms:
        if a not in ALGORITHMS:
            raise ExperimentError(
                f"unknown algorithm '{a}'; expected one of {', '.join(ALGORITHMS)}")
    if len(set(algorithms)) != len(algorithms):
        raise ExperimentError("an algorithm is given more than once")
    if repeats is not None and repeats < 1:
        raise ExperimentError(f"repeats must be >= 1, got {repeats}")
    if iterations is not None and iterations < 1:
        raise ExperimentError(f"iterations must be >= 1, got {iterations}")
    if seed < 0:
        raise ExperimentError(f"seed must be >= 0, got {seed}")
    options = dict(options or {})
    built = {s.name: task_of(s) for s in sources}
    reps = {n: repeats or built[n].repeats for n in names}
    its = {n: iterations or built[n].iterations for n in names}
    figs = {}
    for n in names:
        if isinstance(figure_iterations, int):
            wanted = figure_iterations
        elif isinstance(figure_iterations, dict) and n in figure_iterations:
            wanted = figure_iterations[n]
        else:
            # A task-space twin shows the iteration of the paper's task it is the twin of.
            wanted = PAPER_FIGURE_ITERATION.get(n, PAPER_FIGURE_ITERATION.get(
                n.removesuffix("-task"), its[n]))
        if wanted < 0:
            raise ExperimentError(f"figure iteration must be >= 0, got {wanted}")
        given = isinstance(figure_iterations, int) or (
            isinstance(figure_iterations, dict) and n in figure_iterations)
        if given and wanted > its[n]:
            raise ExperimentError(f"figure iteration {wanted} for '{n}' is beyond its "
                                  f"{its[n]} iterations")
        # A short experiment (e.g. a test with 5 iterations) shows its last iteration instead
        # of the paper's (a default, not a request).
        figs[n] = min(wanted, its[n])
    if isinstance(figure_iterations, dict):
        stray = sorted(set(figure_iterations) - set(names))
        if stray:
            raise ExperimentError(f"figure iteration given for '{stray[0]}', which is not run")
    # Check the options once here, in the parent, so that a bad value is one clear error and
    # not a failure in every worker.
    for task in built.values():
        for a in algorithms:
            check_options(task, a, options)
    return ExperimentPlan(sources, algorithms, reps, its, seed, options, figs)


def check_options(task, algorithm: str, options: dict[str, Any]) -> None:
    """ExperimentError (one line) unless the optimiser accepts these options on this task."""
    unknown = sorted(set(options) - set(optimizer_option_defaults()) - {"exploration"})
    if unknown:
        raise ExperimentError(f"unknown optimiser option '{unknown[0]}'")
    try:
        _new_optimizer(task, algorithm, 0, options)
    except (TypeError, ValueError, RuntimeError) as error:
        raise ExperimentError(f"bad optimiser option: {error}") from None


# --- One run ----------------------------------------------------------------------------------


def _new_optimizer(task, algorithm: str, seed: int, options: dict[str, Any]):
    opts = _prepare_options(options, task.dmp)
    opts.setdefault("exploration", task.exploration)
    return pi2kcca.Optimizer(task.dmp, task.cost, algorithm=algorithm, seed=seed, **opts)


def policy_trajectory(task, weights) -> "pi2kcca.Trajectory":
    """The movement of the task's DMP with other weights (D x M), on the task's grid."""
    return task.dmp.rollout(task.grid, np.asarray(weights, dtype=float))


def execute_run(spec: RunSpec,
                on_iteration: Callable[[int, Any], None] | None = None,
                should_stop: Callable[[], bool] | None = None) -> dict[str, Any]:
    """Performs one run and returns its record (JSON-able). on_iteration(p, optimizer) is called
    after update p = 1..P (the command line's `run` prints the learning curve with it). If
    should_stop() is true after an update p < P, the run ends there: its record is of the p
    updates made, with ``interrupted_after_iteration`` = p (`run` after Ctrl-C)."""
    task = task_of(spec.task)
    optimizer = _new_optimizer(task, spec.algorithm, spec.seed, dict(spec.options))
    wanted = set(spec.snapshot_iterations)
    snapshots = {}
    if 0 in wanted:
        snapshots["0"] = optimizer.mean
    success = pi2kcca.SuccessTracker(task, optimizer.n_rollouts)
    success.observe(0, optimizer.mean)
    for p in range(1, spec.iterations + 1):
        optimizer.step()
        success.observe(p, optimizer.mean)
        if p in wanted:
            snapshots[str(p)] = optimizer.mean
        if on_iteration is not None:
            on_iteration(p, optimizer)
        if should_stop is not None and p < spec.iterations and should_stop():
            stopped = p
            break
    else:
        stopped = None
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
    return to_jsonable(record)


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


def pool_context():
    """The multiprocessing context of every worker pool (runs, figures, comparisons): the
    platform's default (fork on Linux, which needs no ``if __name__ == "__main__"`` guard in a
    user's script), except in a process that has loaded gRPC, as Ray does even after
    ``ray.shutdown()``. A fork of such a process can abort in gRPC's fork handlers, at random
    (grpc/grpc doc/fork_support.md; seen here as a worker dying right after a Ray test), so its
    workers come from a fork server instead: a fresh process that never loaded gRPC."""
    import multiprocessing

    if sys.platform.startswith("linux") and any(m in sys.modules for m in ("ray", "grpc")):
        return multiprocessing.get_context("forkserver")
    return None


def init_worker(parent: int | None = None) -> None:
    """The initializer of every worker process (runs and figures); ``parent`` is the pid of
    the process that starts the pool.

    Ctrl-C reaches the whole process group: the workers finish (and store) the run they are on
    while the parent stops handing out new ones. A worker also dies with its parent: without
    that, a parent killed alone (SIGKILL, the out-of-memory killer) would leave its idle
    workers waiting for work forever. And a worker lets go of the parent's lock of the output
    folder, which it inherited (a copy of the descriptor; the parent's lock stays)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent(parent)
    for fd, _count in _HELD_LOCKS.values():
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD_LOCKS.clear()


def _die_with_parent(parent: int | None) -> None:
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        return
    # The parent may have died before prctl: then this process is already an orphan. (With
    # the forkserver start method the parent of a worker is the fork server, so the pool's
    # process is asked directly whether it is still there.)
    if parent is not None and os.getppid() != parent:
        try:
            os.kill(parent, 0)
        except ProcessLookupError:
            os._exit(1)
        except OSError:  # alive, but another user's: not ours to judge
            pass


def read_run_record(path: Path) -> dict[str, Any] | None:
    """A complete run record from ``path``; None if there is none, or if the file is not one:
    unreadable, not JSON, cut short (e.g. by a full disk, or by an editor or a copy that was
    interrupted), another kind of file, or a record with parts missing."""
    try:
        record = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("format") != RUN_FORMAT:
        return None
    try:
        validate_run(record)
    except ValueError:
        return None
    return record


def load_stored_run(spec: RunSpec, runs_dir: Path) -> dict[str, Any] | None:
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
    expected["options"] = config_to_dict(_new_optimizer(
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


# --- The experiment -------------------------------------------------------------------------


def versions() -> dict[str, str]:
    import matplotlib

    return {"pi2kcca": pi2kcca.__version__, "numpy": np.__version__,
            "matplotlib": matplotlib.__version__, "python": platform.python_version(),
            "platform": platform.platform()}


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
# missing; results.json (sweep.json for a sweep) is written last, once everything else is.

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
    if not isinstance(plan, dict) or plan.get("format") != PLAN_FORMAT:
        raise ExperimentError(f"{output / PLAN_FILE} is not a pi2kcca plan")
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
            same = all(record.get(k) == v for k, v in expected.items())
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
    return {"output": str(output), "kind": plan["kind"], "command": plan.get("command"),
            "resume_command": resume_command(plan.get("command"), output),
            "planned": len(plan["runs"]), **groups, "complete": complete,
            "final_file": final_name, "final_state": state,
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
    return "\n".join(lines)


def run_experiment(plan: ExperimentPlan, output: str | os.PathLike, workers: int | None = None,
                   resume: bool = False,
                   on_run: Callable[[dict[str, Any], int, int, bool], None] | None = None,
                   on_start: Callable[[int, int], None] | None = None,
                   executor: Any = None, retries: int = 1,
                   on_failure: Callable[[dict[str, Any]], None] | None = None,
                   execute: Callable[[RunSpec], dict[str, Any]] | None = None,
                   command: str | None = None,
                   on_interrupt: Callable[[int], None] | None = None) -> dict[str, Any]:
    """Performs every run of the plan not already stored (with ``resume``), writing each to
    OUTPUT/runs/ as it finishes, then returns the aggregate (see ``aggregate``); it does not
    write results.json (``write_results`` does). First it locks the folder against other
    writers (``output_lock``), removes temporary files of killed writers and writes
    OUTPUT/plan.json (every planned run; ``command`` is recorded there, for the hint how to
    resume), so that an interrupted folder tells what is missing (``output_status``).

    ``executor`` is a ``pi2kcca.executors`` executor (default: local processes, ``workers`` of
    them); a run that raises is retried ``retries`` more times, and if it still fails, the
    other runs are finished and stored and ``executors.RunsFailed`` lists the failures.
    on_start(total, already_done) is called once; on_run(record, done, total, reused) after
    each run; on_failure(failure) after each failed attempt. Ctrl-C raises Interrupted after
    the runs in progress are stored (on_interrupt(n) first, n runs in progress; a second
    Ctrl-C gives them up). ``execute`` replaces ``execute_run`` (a test hook).
    """
    from pi2kcca import executors

    output = Path(output)
    check_output_dir(output)
    runs_dir = output / "runs"
    specs = plan.runs()
    jobs = [(spec, runs_dir) for spec in specs]
    with output_lock(output):
        remove_temporary_files(output)
        write_plan(output, "reproduce", jobs, {"plan": plan.describe()}, command)
        if executor is None:
            executor = executors.LocalExecutor(max(1, min(workers or os.cpu_count() or 1,
                                                          len(specs) or 1)))
        records, failures = executors.perform_runs(
            jobs, executor, resume=resume, retries=retries, execute=execute,
            on_start=on_start, on_run=on_run, on_failure=on_failure,
            on_interrupt=on_interrupt)
    if failures:
        raise executors.RunsFailed(failures, len(specs))
    return aggregate(plan, records)


# --- Aggregation ------------------------------------------------------------------------------


def _quartiles(values: Iterable[float]) -> tuple[float, float, float]:
    a = np.asarray(list(values), dtype=float)
    q1, median, q3 = np.percentile(a, [25, 50, 75])
    return float(q1), float(median), float(q3)


def summarise(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The statistics of one (task, algorithm) over its repeats."""
    finals = [r["final_cost"] for r in runs]
    declines = [r["decline_rate"] for r in runs if r["decline_rate"] is not None]
    best = min(range(len(runs)), key=lambda i: finals[i])
    q1, median, q3 = _quartiles(finals)
    via = [max(r["via_errors_mm"]) if r["via_errors_mm"] else 0.0 for r in runs]
    ends = [r["end_error_mm"] for r in runs]
    to_success = [r["success"]["rollouts_to_success"] for r in runs]
    return {
        "repeats": len(runs),
        "best": finals[best], "best_repeat": runs[best]["repeat"],
        "q1": q1, "median": median, "q3": q3,
        "mean": float(np.mean(finals)), "worst": float(np.max(finals)),
        "average_decline_rate": float(np.mean(declines)) if declines else None,
        "median_decline_rate": float(np.median(declines)) if declines else None,
        "median_max_via_error_mm": float(np.median(via)),
        "best_run_via_errors_mm": runs[best]["via_errors_mm"],
        "best_run_end_error_mm": runs[best]["end_error_mm"],
        "median_end_error_mm": float(np.median(ends)),
        "success_rate": sum(bool(r["success"]["at_end"]) for r in runs) / len(runs),
        "successes_at_end": sum(bool(r["success"]["at_end"]) for r in runs),
        "successes_reached": sum(n is not None for n in to_success),
        "median_rollouts_to_success": median_rollouts_to_success(to_success),
        "tolerances": runs[0]["success"]["tolerances"],
    }


def paper_tables() -> dict[str, Any]:
    """The paper's published Tables 2-5 (package data, with its source)."""
    path = Path(__file__).with_name("data") / "paper_tables.json"
    return json.loads(path.read_text(encoding="utf-8"))


def paper_key(task_name: str) -> str:
    return task_name.replace("-", "_")


def paper_values(task_name: str, tables: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """The paper's values for a preset: per algorithm the final cost as published (a number, or
    the list of five for PI2-CMA-KCCA), its best, and the average decline rate. None for a task
    that is not one of the paper's."""
    tables = tables or paper_tables()
    key = paper_key(task_name)
    if key not in tables["final_cost"]:
        return None
    out = {}
    for a in ALGORITHMS:
        published = tables["final_cost"][key][a]
        values = published if isinstance(published, list) else [published]
        out[a] = {"final_cost": published, "best": min(values),
                  "average_decline_rate": tables["average_decline_rate"][key][a]}
    return out


def paper_ordering_reproduced(stats: dict[str, dict[str, Any]], field: str) -> bool | None:
    """Whether PI2-CMA-KCCA < PI2-KCCA < PI2-CMA < PI2 holds for ``field`` of the final cost;
    None if not all four algorithms were run."""
    if any(a not in stats for a in ALGORITHMS):
        return None
    values = [stats[a][field] for a in reversed(ALGORITHMS)]
    return all(x < y for x, y in zip(values, values[1:]))


def describe_task(source: TaskSource, figure_iteration: int) -> dict[str, Any]:
    task = task_of(source)
    return to_jsonable({
        "name": task.name, "description": task.description, "origin": source.origin,
        "preset_differences": preset_differences(source),
        "base_dir": source.base_dir,
        "toml_sha256": source.sha256, "toml": source.toml,
        "joint_names": list(task.joint_names), "duration_s": task.grid.duration,
        "dt_s": task.grid.dt, "n_steps": task.grid.n_steps,
        "start_q": task.start_q, "end_q": task.end_q,
        "start_position_m": getattr(task, "start_position", None),
        "end_position_m": task.end_position,
        "via_points": [{"time_s": v.time, "q": v.q, "position_m": v.position}
                       for v in task.via_points],
        "exploration_default": task.exploration, "figure_iteration": figure_iteration,
        "cost_space": task.cost_space,
        "tolerances": tolerances_of(task),
    })


def aggregate(plan: ExperimentPlan, records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The content of results.json: the plan, the tasks, every run and the summaries beside the
    paper's values. Deterministic: the same plan gives the same aggregate, whatever the
    workers (timings go under ``execution``, added by the caller)."""
    tables = paper_tables()
    summary = {}
    for source in plan.tasks:
        stats = {}
        for a in plan.algorithms:
            runs = [r for r in records if r["task"] == source.name and r["algorithm"] == a]
            stats[a] = summarise(runs)
        # An edited copy of a preset that kept its name is not the paper's task.
        paper = paper_values(source.name, tables) if not preset_differences(source) else None
        summary[source.name] = {
            "algorithms": stats,
            "paper": paper,
            "ordering_reproduced_best": paper_ordering_reproduced(stats, "best"),
            "ordering_reproduced_median": paper_ordering_reproduced(stats, "median"),
        }
    return {
        "format": RESULTS_FORMAT, "format_version": FORMAT_VERSION,
        "versions": versions(),
        "definitions": DEFINITIONS,
        "paper": {"source": tables["source"], "note": tables["note"]},
        "plan": plan.describe(),
        "default_options": to_jsonable(optimizer_option_defaults()),
        "tasks": {s.name: describe_task(s, plan.figure_iterations[s.name]) for s in plan.tasks},
        "summary": summary,
        "runs": list(records),
    }


def write_results(results: dict[str, Any], output: str | os.PathLike) -> Path:
    path = Path(output) / "results.json"
    write_json_atomic(path, results)
    return path


def load_results(output: str | os.PathLike) -> dict[str, Any]:
    path = Path(output)
    path = path / "results.json" if path.is_dir() else path
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise ExperimentError(f"cannot read results from {path}: {error}") from None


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


def validate_results(results: dict[str, Any]) -> None:
    """Checks the structure of results.json; ValueError naming the first problem."""
    need, number = _need, (int, float)

    if results.get("format") != RESULTS_FORMAT:
        raise ValueError(f"format is {results.get('format')!r}, not {RESULTS_FORMAT!r}")
    need(results, "format_version", int, "results")
    for key in ("pi2kcca", "numpy", "python", "platform"):
        need(need(results, "versions", dict, "results"), key, str, "versions")
    plan = need(results, "plan", dict, "results")
    tasks = need(plan, "tasks", list, "plan")
    algorithms = need(plan, "algorithms", list, "plan")
    need(plan, "seed", int, "plan")
    runs = need(results, "runs", list, "results")
    expected = sum(plan["repeats"][t] for t in tasks) * len(algorithms)
    if len(runs) != expected:
        raise ValueError(f"runs: {len(runs)} records, expected {expected}")
    for i, run in enumerate(runs):
        validate_run(run, f"runs[{i}]")
    summary = need(results, "summary", dict, "results")
    for t in tasks:
        stats = need(need(summary, t, dict, "summary"), "algorithms", dict, f"summary.{t}")
        for a in algorithms:
            s = need(stats, a, dict, f"summary.{t}.algorithms")
            for key in ("best", "median", "q1", "q3"):
                need(s, key, number, f"summary.{t}.algorithms.{a}")
            if not s["q1"] <= s["median"] <= s["q3"] or s["best"] > s["q1"]:
                raise ValueError(f"summary.{t}.algorithms.{a}: quartiles out of order")
        need(need(results, "tasks", dict, "results"), t, dict, "tasks")
