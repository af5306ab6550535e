"""The paper's four algorithms, PI^2, PI^2-CMA, PI^2-KCCA and PI^2-CMA-KCCA, as optimisers of
the interface: the C++ ``pi2kcca.Optimizer`` (one implementation of the maths), with its options
(``pi2kcca.OptimizerConfig``): their defaults, their check, and the form the core takes them in.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import pi2kcca
from pi2kcca.errors import ExperimentError
from pi2kcca.files import to_jsonable
from pi2kcca.optimizers._interface import OptimizerInfo, optimizer_info, register
from pi2kcca.paper import ALGORITHM_LABELS, ALGORITHMS

# Options of pi2kcca.OptimizerConfig that the run sets itself.
_SET_BY_RUNNER = ("algorithm", "seed")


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
    return " ".join(doc.split())


def config_to_dict(config: pi2kcca.OptimizerConfig) -> dict[str, Any]:
    """Every option of a config, JSON-able (the record of what a run used)."""
    out = {}
    for name in sorted(dir(type(config))):
        if not name.startswith("_") and isinstance(getattr(type(config), name), property):
            out[name] = to_jsonable(getattr(config, name))
    return out


def paper_update() -> dict[str, Any]:
    """The option of the paper's update, Eq. (4) applied to every mean (``mean_acceptance
    "always"``): the default before it became elitist, bit for bit (docs/algorithms.md,
    "Converging and holding"); ``pi2kcca run --paper-update``. With the KCCA outer loop's paper
    reading it is in ``pi2kcca.kcca_paper_reading()``."""
    return {"mean_acceptance": "always"}


def update_reading(options: dict[str, Any]) -> str:
    """Which reading of the mean's update options give: "paper" (``paper_update()``: Eq. (4)
    for every mean), "default" (``"elitist_update"``, given or not) or the other
    ``mean_acceptance`` given ("elitist")."""
    acceptance = options.get("mean_acceptance", "elitist_update")
    if acceptance == "elitist_update":
        return "default"
    return "paper" if acceptance == paper_update()["mean_acceptance"] else str(acceptance)


def outer_loop_reading(options: dict[str, Any]) -> str:
    """Which reading of the KCCA outer loop options give: "paper" (every option of
    pi2kcca.kcca_paper_reading() at its paper value: the first release, bit for bit), "gated"
    (none of them given: today's default) or "custom" (docs/algorithms.md, "The outer loop").
    The update's option in that reading (mean_acceptance) is ``update_reading``'s."""
    paper = {k: v for k, v in pi2kcca.kcca_paper_reading().items() if k.startswith("kcca_")}
    if all(options.get(k) == v for k, v in paper.items()):
        return "paper"
    if not any(k in options for k in paper):
        return "gated"
    return "custom"


def core_options(options: dict[str, Any], task) -> dict[str, Any]:
    """Options as the core's Optimizer takes them: the task's exploration unless given, and a
    scalar control_cost r as R = r I_M (the command line's form of Eq. (3)'s R)."""
    out = dict(options)
    out.setdefault("exploration", task.exploration)
    r = out.get("control_cost")
    if isinstance(r, (int, float)) and not isinstance(r, bool):
        if not math.isfinite(r):  # inf * I would put inf * 0 = NaN off the diagonal
            raise ValueError(f"control cost R (control_cost) must be a finite number, got {r}")
        out["control_cost"] = float(r) * np.eye(task.dmp.n_basis)
    return out


def rollouts_per_iteration(options: dict[str, Any], algorithm: str | None = None) -> int:
    """K, the roll-outs per iteration that these options give: the optimiser's own K where it
    fixes one (OptimizerInfo.rollouts, e.g. error-informed refinement's 1), else their
    n_rollouts, else the core's default."""
    if algorithm is not None:
        fixed = optimizer_info(algorithm).rollouts
        if fixed is not None:
            return fixed(options)
    return options.get("n_rollouts", pi2kcca.OptimizerConfig().n_rollouts)


class Pi2Optimizer:
    """One of the paper's four algorithms (``algorithm``), the C++ Optimizer behind the
    interface. With a built-in ``cost`` it has the fast path step(); ask()/tell() always."""

    needs_measurements = False  # it learns from costs alone

    def __init__(self, task, algorithm: str, seed: int, options: dict[str, Any], cost=None,
                 initial_weights: np.ndarray | None = None):
        self.name = algorithm
        opts = core_options(options, task)
        if cost is not None:
            dmp = task.dmp  # a copy: setting its weights leaves the task's DMP alone
            if initial_weights is not None:
                dmp.weights = initial_weights
            self.core = pi2kcca.Optimizer(dmp, cost, algorithm=algorithm, seed=seed, **opts)
        else:
            weights = task.dmp.weights if initial_weights is None else initial_weights
            self.core = pi2kcca.Optimizer.external(weights, task.dmp.basis_matrix(task.grid),
                                                   algorithm=algorithm, seed=seed, **opts)

    @property
    def n_rollouts(self) -> int:
        return self.core.n_rollouts

    @property
    def mean(self) -> np.ndarray:
        return np.array(self.core.mean)

    @property
    def has_step(self) -> bool:
        return bool(self.core.has_task)

    def ask(self) -> np.ndarray:
        samples = np.asarray(self.core.ask())
        if samples.ndim != 3:
            raise ValueError("an external evaluator needs exploration noise that is constant in "
                             "time (samples (K, D, M)); time_varying_noise is for the built-in "
                             "cost")
        return samples

    def tell(self, costs: np.ndarray, noise_free_cost: float) -> None:
        self.core.tell(costs, noise_free_cost=noise_free_cost)

    def step(self) -> float:
        self.core.step()
        # The last record's J only: the whole history is copied once, at the end of a run.
        return float(self.core.last_noise_free_cost)

    def evaluate_mean(self) -> float:
        return float(self.core.evaluate_mean())

    def conclude(self, noise_free_cost: float) -> float:
        return float(self.core.conclude(noise_free_cost))

    def history(self) -> dict[str, list[Any]]:
        return {k: to_jsonable(v) for k, v in self.core.history.items()}

    def last_iteration(self) -> dict[str, Any]:
        return {k: to_jsonable(v[-1]) for k, v in self.core.history.items() if len(v)}

    def options(self) -> dict[str, Any]:
        return config_to_dict(self.core.config)


def check_options(task, options: dict[str, Any], algorithm: str = "pi2_cma") -> None:
    """ExperimentError (one line) unless the core accepts these options on this task."""
    unknown = sorted(set(options) - set(optimizer_option_defaults()) - {"exploration"})
    if unknown:
        raise ExperimentError(f"unknown optimiser option '{unknown[0]}'")
    try:
        # The core's checks live in its Optimizer's constructor (the buffers it would allocate
        # are sized first, so a huge K is refused before any allocation).
        pi2kcca.Optimizer(task.dmp, task.cost, algorithm=algorithm, seed=0,
                          **core_options(options, task))
    except (TypeError, ValueError, RuntimeError) as error:
        raise ExperimentError(f"bad optimiser option: {error}") from None


# Figures' labels (matplotlib mathtext); the plain ones are the paper's (paper.ALGORITHM_LABELS).
_MATH = {"pi2": r"PI$^2$", "pi2_cma": r"PI$^2$-CMA", "pi2_kcca": r"PI$^2$-KCCA",
         "pi2_cma_kcca": r"PI$^2$-CMA-KCCA"}

# In the paper's order (its tables).
for _name in ALGORITHMS:
    register(OptimizerInfo(
        name=_name, label=ALGORITHM_LABELS[_name], math_label=_MATH[_name], kind="paper",
        create=lambda task, seed, options, cost, initial, _a=_name: Pi2Optimizer(
            task, _a, seed, options, cost, initial),
        check=lambda task, options, _a=_name: check_options(task, options, _a)))


def core_optimizer(task, algorithm: str, seed: int, options: dict[str, Any] | None = None):
    """The C++ pi2kcca.Optimizer of one of the four algorithms on the task's own cost, as the
    run loop makes it (for scripts and benchmarks that drive step() themselves)."""
    return Pi2Optimizer(task, algorithm, seed, dict(options or {}), cost=task.cost).core
