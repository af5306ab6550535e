"""The optimiser interface: what every optimiser of the library offers the run loop
(``pi2kcca.runs.run``), and the registry that makes one by name.

An optimiser keeps a search distribution over a DMP's weights (D x M) and improves it from the
costs of roll-outs: ``ask()`` gives the K weight matrices to roll out, ``tell(costs,
noise_free_cost)`` updates from their costs, ``mean`` is the current mean. An optimiser that
learns from where the robot's tool was as well (``needs_measurements``: error-informed
refinement) is told ``measured=``, one ``evaluator.measure(weights)`` per asked weight matrix
(an object with ``.via`` (V, 3) and ``.end`` (3,), m). Where the cost is the
library's own (a C++ ``Cost``), ``step()`` does a whole iteration in one call: that is the fast
path of the four algorithms (sampling, K + 1 roll-outs, costs and update in C++). The interface
follows pycma's ``OOOptimizer`` (ask, tell, result) and dmpbbo's separation of the distribution's
update from the task; it is written for this library.

A new optimiser is one file: a class with these methods, and a ``register(OptimizerInfo(...))``
at the bottom of the file (see ``_pycma.py``), imported by ``pi2kcca/optimizers/__init__.py``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class PolicyOptimizer(Protocol):
    """One optimiser of DMP weights. Shapes: D joints, M basis functions, K roll-outs."""

    name: str  # its name in the registry, e.g. "pi2_cma" or "cma_es"
    # Optional (absent means False, so that an optimiser written before it still joins the
    # loop): ``needs_measurements = True`` asks for tell(..., measured=[evaluator.measure(w) for
    # w in the asked weights]); the run loop then measures them, and refuses an evaluator
    # without measure().

    @property
    def n_rollouts(self) -> int:
        """K, the roll-outs each iteration asks for."""

    @property
    def mean(self) -> np.ndarray:
        """The current mean weights (D, M), a copy."""

    def ask(self) -> np.ndarray:
        """The K weight matrices of the next iteration to roll out (K, D, M)."""

    def tell(self, costs: np.ndarray, noise_free_cost: float) -> None:
        """The update from the roll-outs' costs: (K,) totals, or (K, N) per time step where the
        optimiser uses them; noise_free_cost is J of the mean that was asked around. An
        optimiser with needs_measurements takes measured= too (K measurements, see above)."""

    def step(self) -> float:
        """One whole iteration on the optimiser's own cost (``has_step`` only); returns J of the
        mean it sampled around (before the update)."""

    @property
    def has_step(self) -> bool:
        """Whether step() is available: the cost is the library's own, built in."""

    def evaluate_mean(self) -> float:
        """J of the current mean on the built-in cost (``has_step`` only)."""

    def conclude(self, noise_free_cost: float) -> float:
        """The end of a run: J of the current mean, which no roll-outs were drawn around. An
        optimiser that keeps its best mean may go back to it (``mean`` then changes); returns J
        of the mean kept."""

    def history(self) -> dict[str, list[Any]]:
        """Per iteration (one value per tell() or step()), by name; e.g. best_cost."""

    def last_iteration(self) -> dict[str, Any]:
        """The last iteration's entries of history() (cheap: for progress lines)."""

    def options(self) -> dict[str, Any]:
        """Everything the optimiser's results depend on beyond the seed, JSON-able: the record
        of what a run used, which resume compares."""


@dataclasses.dataclass(frozen=True)
class OptimizerInfo:
    """A registered optimiser: its name, its labels, whether it is one of the paper's four
    algorithms, a baseline beside them or a method of this library's own, and how to make and
    check one."""

    name: str
    label: str  # plain text, e.g. "PI2-CMA" or "CMA-ES (pycma)"
    math_label: str  # for figures (matplotlib mathtext), e.g. r"PI$^2$-CMA"
    # "paper" (the four algorithms), "baseline" (pycma's) or "method" (this library's own, e.g.
    # error-informed refinement): lists of the paper's four (optimizer_names("paper")) hold
    # only the first kind.
    kind: str
    # create(task, seed, options, cost, initial_weights) -> PolicyOptimizer. cost: the C++ Cost
    # the roll-outs are measured with when the library measures them (the fast path), None for
    # an external evaluator; initial_weights (D, M) or None for the task's DMP's weights.
    create: Callable[..., PolicyOptimizer]
    # check(task, options) -> None: ExperimentError (one line) for options it does not take.
    check: Callable[[Any, dict[str, Any]], None]
    # The options a plan passes on to it (None: all of them).
    takes: tuple[str, ...] | None = None
    # K for these options where the optimiser fixes it (error-informed refinement: 1); None:
    # the options' n_rollouts, else the core's default (pi2kcca.plan.rollouts_per_iteration).
    rollouts: Callable[[dict[str, Any]], int] | None = None


_REGISTRY: dict[str, OptimizerInfo] = {}
KINDS = ("paper", "baseline", "method")


def register(info: OptimizerInfo) -> OptimizerInfo:
    if info.kind not in KINDS:
        raise ValueError(f"optimizer kind must be one of {', '.join(KINDS)}, got {info.kind!r}")
    if info.name in _REGISTRY:
        raise ValueError(f"an optimizer named {info.name!r} is registered already")
    _REGISTRY[info.name] = info
    return info


def optimizer_info(name: str) -> OptimizerInfo:
    """The registered optimiser called ``name``; ValueError listing them otherwise."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown optimizer '{name}'; expected one of "
                         + ", ".join(_REGISTRY)) from None


def optimizer_names(kind: str | None = None) -> list[str]:
    """The registered optimisers' names (of one kind: "paper", "baseline" or "method"), in the
    order of registration (the paper's four first, in its order)."""
    return [n for n, info in _REGISTRY.items() if kind is None or info.kind == kind]


def make_optimizer(name: str, task: Any, seed: int, options: dict[str, Any] | None = None,
                   cost: Any = None, initial_weights: np.ndarray | None = None
                   ) -> PolicyOptimizer:
    """The optimiser ``name`` for ``task``, seeded by ``seed``, with ``options`` (the task's
    exploration where they give none). ``cost``: a C++ Cost the optimiser may measure roll-outs
    with itself (its fast path; e.g. ``task.cost``); None when an external evaluator measures
    them. ``initial_weights`` (D, M): where the search starts (default: the task's DMP)."""
    # No separate check: making the optimiser checks its options (plans check them once,
    # without making one per run, through OptimizerInfo.check).
    return optimizer_info(name).create(task, seed, dict(options or {}), cost, initial_weights)
