"""Error-informed refinement (issue 26, item 3), a method of this library beside the paper's four:
where the robot reports where its tool was at the via times and the end (a tracker on a real
arm; the gap presets' actual robot here), each iteration executes one trial (K = 1, the current
mean) and learns from the measured error vectors, not from costs alone. The C++
``pi2kcca.ErrorInformedRefinement`` does the maths (docs/algorithms.md, "Error-informed
refinement (issue 26)"): the model's targets move by -B^-1 (measured error), B a
Broyden-corrected estimate of d(measured)/d(target) starting at I, within a trust radius, and
the model's optimum is re-solved for them (Levenberg-Marquardt from the best weights so far).

It needs an evaluator with ``measure(weights) -> object with .via (V, 3) and .end (3,) in m``
(``pi2kcca.evaluators.RobotEvaluator``; the run loop refuses one without), and a task-space
task. It draws no random numbers: the seed changes nothing, and the same inputs give the same
run. Roll-outs: one robot trial per iteration, which the success tracker counts (K = 1).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import pi2kcca
from pi2kcca.errors import ExperimentError
from pi2kcca.optimizers._interface import OptimizerInfo, register

NAME = "error_informed"
# Its options, with their defaults (the C++ RefinementOptions').
REFINE_DEFAULTS = {"broyden": True, "correct_end": True, "trust_radius_mm": 50.0}
REFINE_OPTIONS = tuple(REFINE_DEFAULTS)


def refine_settings(options: dict[str, Any], task) -> dict[str, Any]:
    """Its options with their defaults; ExperimentError (one line) for an option it does not
    take, a bad value or a task it cannot refine (one without a task-space cost)."""
    unknown = sorted(set(options) - set(REFINE_OPTIONS))
    if unknown:
        raise ExperimentError(f"{NAME} takes the options {', '.join(REFINE_OPTIONS)}; got "
                              f"{', '.join(unknown)}")
    out = {**REFINE_DEFAULTS, **options}
    for key in ("broyden", "correct_end"):
        if not isinstance(out[key], bool):
            raise ExperimentError(f"{key} must be true or false, got {out[key]!r}")
    radius = out["trust_radius_mm"]
    if (isinstance(radius, bool) or not isinstance(radius, (int, float))
            or not (math.isfinite(radius) and radius > 0)):
        raise ExperimentError(f"trust_radius_mm must be a finite length > 0 (mm), got {radius!r}")
    out["trust_radius_mm"] = float(radius)
    if task.cost_space != "task":
        raise ExperimentError(f"{NAME} needs a task-space task ([cost] space = \"task\"): the "
                              f"measured tool positions are its targets; {task.name} is "
                              "joint-space")
    return out


class RefineOptimizer:
    """Error-informed refinement behind the optimiser interface (ask/tell with measurements)."""

    name = NAME
    has_step = False
    needs_measurements = True  # tell() takes measured=[...] (pi2kcca.runs.run gives them)

    def __init__(self, task, seed: int, options: dict[str, Any],
                 initial_weights: np.ndarray | None = None):
        del seed  # deterministic: it draws no random numbers
        self._settings = refine_settings(options, task)
        start = np.asarray(task.dmp.weights if initial_weights is None else initial_weights,
                           dtype=float)
        self.core = pi2kcca.ErrorInformedRefinement(
            task, start, broyden=self._settings["broyden"],
            correct_end=self._settings["correct_end"],
            trust_radius=self._settings["trust_radius_mm"] / 1000.0)
        self._asked: np.ndarray | None = None
        self._history: dict[str, list[Any]] = {
            "best_cost": [], "via_error_mm": [], "end_error_mm": [], "accepted": [],
            "step_mm": [], "trust_radius_mm": [], "solver_iterations": []}

    @property
    def n_rollouts(self) -> int:
        return 1

    @property
    def mean(self) -> np.ndarray:
        return np.array(self.core.mean)

    def ask(self) -> np.ndarray:
        """The one trial of the iteration: the current mean (1, D, M)."""
        self._asked = self.mean[None]
        return self._asked.copy()

    def tell(self, costs: np.ndarray, noise_free_cost: float, measured=None) -> None:
        """costs: (1,) or (1, N) of the asked trial (recorded, not learned from); measured: one
        object with .via (V, 3) and .end (3,) in m, where the robot's tool was in that trial."""
        if self._asked is None:
            raise ValueError(f"{NAME}: tell() before ask()")
        costs = np.asarray(costs, dtype=float)
        if costs.shape[:1] != (1,) or costs.ndim > 2:
            raise ValueError(f"{NAME} tells the cost of its 1 trial, got shape {costs.shape}")
        if measured is None or len(measured) != 1:
            raise ExperimentError(
                f"{NAME} learns from the tool's measured positions: tell() needs measured=[one "
                "object with .via (V, 3) and .end (3,) in m] for its trial (the run loop gives "
                "them from evaluator.measure)")
        m = measured[0]
        self.core.tell(np.asarray(m.via, dtype=float), np.asarray(m.end, dtype=float))
        self._asked = None
        last = self.core.history[-1]
        h = self._history
        h["best_cost"].append(float(costs.sum()))
        h["via_error_mm"].append(max(last.via_errors_mm) if last.via_errors_mm else 0.0)
        h["end_error_mm"].append(float(last.end_error_mm))
        h["accepted"].append(bool(last.accepted))
        h["step_mm"].append(1000.0 * last.step)
        h["trust_radius_mm"].append(1000.0 * last.trust_radius)
        h["solver_iterations"].append(int(last.solver_iterations))

    def conclude(self, noise_free_cost: float) -> float:
        # The last re-solve stands: its cost is known but not its measurement, which the trust
        # region would need to judge it (a worse trial is undone only once it is measured).
        return noise_free_cost

    def step(self) -> float:
        raise RuntimeError(f"{NAME} has no built-in step: use ask() and tell()")

    def evaluate_mean(self) -> float:
        raise RuntimeError(f"{NAME} has no built-in cost: evaluate its mean yourself")

    def history(self) -> dict[str, list[Any]]:
        return {k: list(v) for k, v in self._history.items()}

    def last_iteration(self) -> dict[str, Any]:
        return {k: v[-1] for k, v in self._history.items() if v}

    def options(self) -> dict[str, Any]:
        return {"algorithm": NAME, "n_rollouts": 1, **self._settings}


register(OptimizerInfo(
    name=NAME, label="Error-informed refinement", math_label="error-informed refinement",
    kind="method",
    create=lambda task, seed, options, cost, initial: RefineOptimizer(task, seed, options,
                                                                      initial),
    check=lambda task, options: refine_settings(options, task) and None,
    takes=REFINE_OPTIONS, rollouts=lambda options: 1))
