"""The plan of an experiment, tasks x algorithms x repeats (``make_plan``, ``ExperimentPlan``),
each of its runs a ``RunSpec``; and the optimiser's options: their defaults, their check, and
the form the Optimizer takes them in.

Runs are independent, so they are spread over worker processes or a Ray cluster
(``pi2kcca.executors``); each run's seed is derived from the base seed and the run's names
alone (``derive_seed``; not from its position in the list or the worker that runs it), so the
results do not depend on the number of workers, on the order of the runs, or on which subset
is run in one go.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import pi2kcca
from pi2kcca.errors import ExperimentError
from pi2kcca.files import to_jsonable
from pi2kcca.paper import ALGORITHMS, PAPER_FIGURE_ITERATION
from pi2kcca.task_files import TaskSource, default_tasks, resolve_task, task_of

# The most iterations (and repeats, seeds) a run or experiment takes: what task files allow.
MAX_ITERATIONS = 1_000_000

# Optimiser options that are not plain scalars, or that the runner sets itself.
_SET_BY_RUNNER = ("algorithm", "seed")

# The baselines (pi2kcca.baselines, issue 14): name -> (label, pycma's CMA_diagonal: True keeps
# the covariance diagonal throughout). Named here, not in baselines.py, so that a plan can hold
# their runs without importing pycma's driver (which imports this module).
BASELINES = {"cma_es": ("CMA-ES (pycma)", False),
             "sep_cma_es": ("separable CMA-ES (pycma)", True)}
BASELINE_LABELS = {name: label for name, (label, _) in BASELINES.items()}
# The options a baseline run takes: the exploration variance (sigma0 = sqrt of it) and the
# population K. Every other optimiser option is the four algorithms' own (e.g. the KCCA outer
# loop's), so a plan's baseline runs get only these of its options.
BASELINE_OPTIONS = ("exploration", "n_rollouts")
BASELINE_POPULATION = 10  # the four algorithms' default K


def require_baseline(name: str) -> None:
    """ExperimentError (one line) unless `name` is one of BASELINES."""
    if name not in BASELINES:
        raise ExperimentError(f"unknown baseline '{name}'; expected one of "
                              + ", ".join(BASELINES))


def baseline_options(options: dict[str, Any]) -> dict[str, Any]:
    """The options of a plan that its baseline runs take (BASELINE_OPTIONS)."""
    return {k: v for k, v in options.items() if k in BASELINE_OPTIONS}


def baseline_settings(algorithm: str, options: dict[str, Any], task) -> tuple[float, int]:
    """(exploration, population) of a baseline run with these options on this task: the
    options' or the task's lambda_init, and their n_rollouts or K = 10. ExperimentError (one
    line) for an unknown baseline, an option it does not take or a bad value (checked by
    make_plan once, before any run, and by the run itself)."""
    require_baseline(algorithm)
    unknown = sorted(set(options) - set(BASELINE_OPTIONS))
    if unknown:
        raise ExperimentError(f"baseline {algorithm} takes the options "
                              f"{', '.join(BASELINE_OPTIONS)}; got {', '.join(unknown)}")
    exploration = float(options.get("exploration", task.exploration))
    population = options.get("n_rollouts", BASELINE_POPULATION)
    if not (math.isfinite(exploration) and exploration > 0):
        raise ExperimentError(f"exploration must be a finite number > 0, got {exploration}")
    if not (isinstance(population, int) and not isinstance(population, bool)
            and 2 <= population <= 10_000):
        raise ExperimentError(f"n_rollouts must be an integer in [2, 10000], got {population!r}")
    return exploration, population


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


def outer_loop_reading(options: dict[str, Any]) -> str:
    """Which reading of the KCCA outer loop options give: "paper" (every option of
    pi2kcca.kcca_paper_reading() at its paper value: the first release, bit for bit), "gated"
    (none of them given: today's default) or "custom" (docs/algorithms.md, "The outer loop")."""
    paper = pi2kcca.kcca_paper_reading()
    if all(options.get(k) == v for k, v in paper.items()):
        return "paper"
    if not any(k in options for k in paper):
        return "gated"
    return "custom"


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
        if not math.isfinite(r):  # inf * I would put inf * 0 = NaN off the diagonal
            raise ValueError(f"control cost R (control_cost) must be a finite number, got {r}")
        out["control_cost"] = float(r) * np.eye(dmp.n_basis)
    return out


# The optimiser of a run (runs.py), also made here once per task and algorithm to check the
# options (check_options).
def _new_optimizer(task, algorithm: str, seed: int, options: dict[str, Any]):
    opts = _prepare_options(options, task.dmp)
    opts.setdefault("exploration", task.exploration)
    return pi2kcca.Optimizer(task.dmp, task.cost, algorithm=algorithm, seed=seed, **opts)


def rollouts_per_iteration(options: dict[str, Any]) -> int:
    """K, the perturbed roll-outs per iteration that these optimiser options give: their
    n_rollouts, else the core's default."""
    return options.get("n_rollouts", pi2kcca.OptimizerConfig().n_rollouts)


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
        # The task-file parser allows only names that are plain folder names (docs/tasks.md).
        return runs_dir / self.task.name / self.algorithm / f"repeat-{self.repeat:03d}.json"

    def settings(self) -> dict[str, Any]:
        """What a stored run must match to be reused by resume."""
        return to_jsonable({
            "task": self.task.name, "task_sha256": self.task.sha256,
            "algorithm": self.algorithm, "repeat": self.repeat, "seed": self.seed,
            "iterations": self.iterations, "option_overrides": dict(self.options),
            "snapshot_iterations": list(self.snapshot_iterations),
        })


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
                    out.append(RunSpec(task, algorithm, repeat,
                                       derive_seed(self.seed, task.name, algorithm, repeat),
                                       self.iterations[task.name], given, snapshots))
        return out

    def describe(self) -> dict[str, Any]:
        out = {
            "tasks": [t.name for t in self.tasks], "algorithms": self.algorithms,
            "repeats": self.repeats, "iterations": self.iterations, "seed": self.seed,
            "option_overrides": self.options, "figure_iterations": self.figure_iterations,
        }
        if self.baselines:  # only then: a plan without baselines is described as before
            out["baselines"] = self.baselines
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
              baselines: Sequence[str] | None = None) -> ExperimentPlan:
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
    return ExperimentPlan(sources, algorithms, reps, its, seed, options, figs, baselines)


def check_options(task, algorithm: str, options: dict[str, Any]) -> None:
    """ExperimentError (one line) unless the optimiser accepts these options on this task."""
    unknown = sorted(set(options) - set(optimizer_option_defaults()) - {"exploration"})
    if unknown:
        raise ExperimentError(f"unknown optimiser option '{unknown[0]}'")
    try:
        _new_optimizer(task, algorithm, 0, options)
    except (TypeError, ValueError, RuntimeError) as error:
        raise ExperimentError(f"bad optimiser option: {error}") from None
