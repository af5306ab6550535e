"""The plan of an experiment, tasks x algorithms x repeats (``make_plan``, ``ExperimentPlan``),
each of its runs a ``RunSpec``, and what a run of a spec records as its options
(``recorded_options``). The optimisers' options themselves (defaults, checks) belong to
``pi2kcca.optimizers``; the names plans use are re-exported here.

Runs are independent, so they are spread over worker processes or a Ray cluster
(``pi2kcca.executors``); each run's seed is derived from the base seed and the run's names
alone (``derive_seed``; not from its position in the list or the worker that runs it), so the
results do not depend on the number of workers, on the order of the runs, or on which subset
is run in one go.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pi2kcca.errors import ExperimentError
from pi2kcca.files import to_jsonable
from pi2kcca.optimizers import (  # noqa: F401  (re-exported: the names plans use)
    BASELINE_OPTIONS,
    BASELINE_POPULATION,
    BASELINES,
    baseline_settings,
    config_to_dict,
    make_optimizer,
    optimizer_info,
    option_help,
    optimizer_option_defaults,
    outer_loop_reading,
    rollouts_per_iteration,
    update_reading,
)
from pi2kcca.paper import ALGORITHMS, PAPER_FIGURE_ITERATION
from pi2kcca.starts import STARTS, resolve_start
from pi2kcca.task_files import TaskSource, default_tasks, resolve_task, task_of

# The most iterations (and repeats, seeds) a run or experiment takes: what task files allow.
MAX_ITERATIONS = 1_000_000

BASELINE_LABELS = {name: label for name, (label, _) in BASELINES.items()}


def require_baseline(name: str) -> None:
    """ExperimentError (one line) unless `name` is one of BASELINES."""
    if name not in BASELINES:
        raise ExperimentError(f"unknown baseline '{name}'; expected one of "
                              + ", ".join(BASELINES))


def baseline_options(options: dict[str, Any]) -> dict[str, Any]:
    """The options of a plan that its baseline runs take (BASELINE_OPTIONS)."""
    return {k: v for k, v in options.items() if k in BASELINE_OPTIONS}


def check_options(task, algorithm: str, options: dict[str, Any]) -> None:
    """ExperimentError (one line) unless the optimiser ``algorithm`` (one of the four or a
    baseline) accepts these options on this task."""
    try:
        info = optimizer_info(algorithm)
    except ValueError as error:
        raise ExperimentError(str(error)) from None
    info.check(task, options)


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
    # Where the run starts (pi2kcca.starts.STARTS); None: where the task's file says (the
    # demonstration unless its [learning] warm_start names another).
    start: str | None = None
    # The draw of the task's actual robot (pi2kcca.evaluators.RobotEvaluator) for a task that
    # has one; None: the run's seed. A plan gives every algorithm the same robot per repeat.
    robot_seed: int | None = None

    @property
    def key(self) -> str:
        return f"{self.task.name}/{self.algorithm}/{self.repeat}"

    def file(self, runs_dir: Path) -> Path:
        # The task-file parser allows only names that are plain folder names (docs/tasks.md).
        return runs_dir / self.task.name / self.algorithm / f"repeat-{self.repeat:03d}.json"

    def resolved_start(self) -> str:
        """Where the run starts: ``start``, else the task's own (pi2kcca.starts)."""
        return resolve_start(task_of(self.task), self.start)

    def settings(self) -> dict[str, Any]:
        """What a stored run must match to be reused by resume; "start" only for a run that
        does not start at the demonstration (so that such runs' settings are as before)."""
        out = {
            "task": self.task.name, "task_sha256": self.task.sha256,
            "algorithm": self.algorithm, "repeat": self.repeat, "seed": self.seed,
            "iterations": self.iterations, "option_overrides": dict(self.options),
            "snapshot_iterations": list(self.snapshot_iterations),
        }
        start = self.resolved_start()
        if start != "demonstration":
            out["start"] = start
        if task_of(self.task).has_actual_robot:
            out["robot_seed"] = self.resolved_robot_seed()
        return to_jsonable(out)

    def resolved_robot_seed(self) -> int:
        return self.seed if self.robot_seed is None else self.robot_seed


# What recorded_options found, per (task, algorithm, options): resume asks once per distinct run
# configuration, not once per stored run.
_RECORDED: dict[str, dict[str, Any]] = {}


def recorded_options(spec: RunSpec) -> dict[str, Any]:
    """The ``options`` a run of ``spec`` records (its optimiser's full configuration, or a
    baseline's pycma settings): what resume compares with a stored run."""
    key = json.dumps([spec.task.sha256, spec.task.base_dir, spec.algorithm,
                      to_jsonable(dict(spec.options))], sort_keys=True)
    if key not in _RECORDED:
        task = task_of(spec.task)
        _RECORDED[key] = make_optimizer(spec.algorithm, task, 0, dict(spec.options),
                                        cost=task.cost).options()
    options = dict(_RECORDED[key])
    if "seed" in options:  # the one entry that differs between the repeats: the run's seed
        options["seed"] = spec.seed
    return options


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
    # pycma's optimisers run beside the four algorithms (reproduce --baselines): the same
    # tasks, repeats, iterations, K and seed derivation, with only BASELINE_OPTIONS of options.
    baselines: list[str] = dataclasses.field(default_factory=list)
    # Where every run starts (pi2kcca.starts.STARTS); None: where each task's file says.
    start: str | None = None

    def baseline_options(self) -> dict[str, Any]:
        """The options of the plan a baseline run takes (exploration, n_rollouts)."""
        return baseline_options(self.options)

    def runs(self) -> list[RunSpec]:
        options = tuple(sorted(self.options.items()))
        baseline_options = tuple(sorted(self.baseline_options().items()))
        out = []
        for task in self.tasks:
            snapshots = (self.figure_iterations[task.name],)
            for algorithm in self.algorithms + self.baselines:
                given = baseline_options if algorithm in BASELINES else options
                for repeat in range(self.repeats[task.name]):
                    # Every algorithm meets the same robot in a repeat (the robot's draw
                    # is the repeat's, not the algorithm's).
                    out.append(RunSpec(task, algorithm, repeat,
                                       derive_seed(self.seed, task.name, algorithm, repeat),
                                       self.iterations[task.name], given, snapshots,
                                       self.start,
                                       derive_seed(self.seed, task.name, "robot", repeat)))
        return out

    def describe(self) -> dict[str, Any]:
        out = {
            "tasks": [t.name for t in self.tasks], "algorithms": self.algorithms,
            "repeats": self.repeats, "iterations": self.iterations, "seed": self.seed,
            "option_overrides": self.options, "figure_iterations": self.figure_iterations,
        }
        if self.baselines:  # only then: a plan without baselines is described as before
            out["baselines"] = self.baselines
        if self.start is not None:  # likewise
            out["start"] = self.start
        return to_jsonable(out)


def _names(values: Any, what: str, expected: str, empty_ok: bool = False) -> list[str] | None:
    """A list of names from what make_plan was given: None stays None (the default); one str
    (or path) is a list of one. A str was iterated character by character ("unknown task
    's'"), and an empty list silently meant every preset (issue 27)."""
    if values is None:
        return None
    if isinstance(values, (str, os.PathLike)):
        return [os.fspath(values)]
    try:
        out = list(values)
    except TypeError:
        raise ExperimentError(f"{what} must be a list of {expected}, got "
                              f"{type(values).__name__} {values!r}") from None
    for value in out:
        if not isinstance(value, (str, os.PathLike)):
            raise ExperimentError(f"{what} must be a list of {expected}, but it holds "
                                  f"{type(value).__name__} {value!r}")
    if not out and not empty_ok:
        raise ExperimentError(f"{what} is empty: give at least one of the {expected}, or None "
                              f"for the default")
    return [os.fspath(v) for v in out]


def make_plan(tasks: Sequence[str] | None = None, algorithms: Sequence[str] | None = None,
              repeats: int | None = None, iterations: int | None = None, seed: int = 0,
              options: dict[str, Any] | None = None,
              figure_iterations: dict[str, int] | int | None = None,
              baselines: Sequence[str] | None = None,
              start: str | None = None) -> ExperimentPlan:
    """The plan of an experiment. Defaults: every preset, the four algorithms, each task's own
    repeats and iterations (the paper's 20 and 80), the paper's figure iterations, no
    baselines (``baselines``: some of BASELINES, run with the plan's exploration and
    n_rollouts only). A single name (a str, or a path for a task file) means that one; an
    empty list is an error (it does not mean the default)."""
    tasks = _names(tasks, "tasks", "task names or task files")
    algorithms = _names(algorithms, "algorithms", f"algorithm names ({', '.join(ALGORITHMS)})")
    baselines = _names(baselines, "baselines", f"baseline names ({', '.join(BASELINES)})",
                       empty_ok=True)
    sources = [resolve_task(t) for t in (tasks if tasks is not None else default_tasks())]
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
    baselines = list(baselines or [])
    for b in baselines:
        require_baseline(b)
    if len(set(baselines)) != len(baselines):
        raise ExperimentError("a baseline is given more than once")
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
        for b in baselines:
            baseline_settings(b, baseline_options(options), task)
    if start is not None and start not in STARTS:
        raise ExperimentError(f"the start must be one of {', '.join(STARTS)}, got {start!r}")
    return ExperimentPlan(sources, algorithms, reps, its, seed, options, figs, baselines, start)


def budgeted_iterations(iterations: int | None, max_rollouts: int | None, k: int) -> int:
    """The updates of `run`: --iterations (else the task's), or as many as --max-rollouts
    allows at K perturbed roll-outs each (the noise-free evaluations of the mean are not
    counted, as in rollouts_to_success), whichever is fewer."""
    if max_rollouts is None:
        assert iterations is not None
        return iterations
    budget = max_rollouts // k
    if budget < 1:
        raise ExperimentError(f"--max-rollouts {max_rollouts} is less than one iteration's "
                              f"{k} roll-outs (n_rollouts)")
    if iterations is None and budget > MAX_ITERATIONS:
        raise ExperimentError(f"--max-rollouts {max_rollouts} allows {budget:,} iterations of "
                              f"{k} roll-outs, more than the {MAX_ITERATIONS:,} supported; "
                              "give --iterations too")
    return budget if iterations is None else min(iterations, budget)
