"""Evaluators: what measures the cost of a roll-out for the run loop (``pi2kcca.runs.run``).

- ``ModelEvaluator``: the task's own cost on the planning model (Eq. (17) or the task-space
  cost), computed in C++. The optimisers that can (the paper's four) measure it themselves in
  one C++ call per iteration (``PolicyOptimizer.step``): the fast path.
- ``MujocoEvaluator``: each roll-out executed on the robot's rigid-body dynamics in MuJoCo,
  tracked by a controller, and the task's cost of the tracked motion (pi2kcca.simulation): of
  the planning model, or (``robot_seed``) of the task's actual robot.
- ``ExternalEvaluator``: a user's function from weight matrices to costs: a robot, another
  simulator, a cost the library does not have. The optimiser asks for K weight matrices and is
  told their costs (ask/tell).
- ``RobotEvaluator``: the task's actual robot (its file's ``[robot.actual]``: the planning
  model with calibration errors, drawn from the run's seed; docs/tasks.md, "A robot beside the
  model"): the task's cost and success measured on what that robot's tool did. Its cost is a
  C++ Cost, so the four algorithms keep their fast path; it is the default evaluator of a task
  that has an actual robot (the gap presets).

An evaluator gives the costs of a batch of weight matrices (B, D, M), the C++ Cost that the
optimiser may use itself (``cost``, None where the evaluator measures), a success tracker (the
tool's errors of the noise-free mean after every update, by default on the planning model) and
the report of the final movement.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

import pi2kcca


class Evaluator(Protocol):
    name: str  # "model", "robot", "mujoco" or "external" (RunRecord.evaluator)
    cost: Any  # a C++ Cost the optimiser may measure roll-outs with itself, or None

    # Optional: ``robot_seed``, the seed of the actual robot that executes the roll-outs
    # (RunRecord.robot_seed); an evaluator without it records None (a user's own evaluator need
    # not know of robots).

    def costs(self, weights: np.ndarray) -> np.ndarray:
        """The costs of B weight matrices (B, D, M): (B,) totals, or (B, N) per time step."""

    def success_tracker(self, n_rollouts: int) -> Any:
        """A tracker with observe(p, weights), first_iteration, rollouts_to_success, at_end,
        max_via_error_curve_mm, end_error_curve_mm (pi2kcca.SuccessTracker's interface)."""

    def report(self, weights: np.ndarray) -> tuple[Any, dict[str, Any] | None]:
        """The final movement's TaskReport, and what else the evaluator measured (or None)."""


def totals(costs: np.ndarray) -> np.ndarray:
    """(B,) total costs from (B,) totals or (B, N) per-step costs."""
    costs = np.asarray(costs, dtype=float)
    return costs if costs.ndim == 1 else costs.sum(axis=1)


class ModelEvaluator:
    """The task's cost on the planning model (C++), or another C++ ``cost`` of the task's grid
    and joints (the robot evaluator's)."""

    name = "model"
    robot_seed = None

    def __init__(self, task, cost=None):
        self.task = task
        self.cost = task.cost if cost is None else cost
        self._rollouts: dict[int, Any] = {}

    def costs(self, weights: np.ndarray) -> np.ndarray:
        w = np.asarray(weights, dtype=float)
        rollout = self._rollouts.get(w.shape[0])
        if rollout is None:  # one per batch size, made once
            rollout = self._rollouts[w.shape[0]] = pi2kcca.DmpRollout(
                self.task.dmp, self.task.grid, batch_size=w.shape[0])
        rollout.run(w)
        return np.asarray(self.cost.evaluate_batch(rollout))

    def success_tracker(self, n_rollouts: int):
        return pi2kcca.SuccessTracker(self.task, n_rollouts)

    def report(self, weights: np.ndarray):
        return self.task.evaluate(self.task.dmp.rollout(self.task.grid, weights)), None


class MujocoEvaluator:
    """Each roll-out executed in MuJoCo (pi2kcca.simulation.Simulator): the task's cost of the
    simulated, tracked motion.

    With ``robot_seed`` (a task with an actual robot, [robot.actual]), MuJoCo executes the
    task's actual robot of that seed (``task.actual_robot(robot_seed)``, as RobotEvaluator):
    its calibration errors in the model, its dynamics, the tracking controller (which knows
    only the planning model) and the effort limits; the cost, the success and ``measure`` are
    of what the simulated robot did (the forward kinematics of the simulated joints on the
    actual robot). Without it, MuJoCo simulates the planning model, success is measured on the
    commanded movement (the model's kinematics), and the final movement's simulation is
    reported beside it."""

    name = "mujoco"
    cost = None

    def __init__(self, task, controller=None, threads: int | None = None, *,
                 robot_seed: int | None = None, contacts: bool = False, package_paths=()):
        from pi2kcca.simulation import Simulator

        self.task = task
        self.robot = None if robot_seed is None else task.actual_robot(robot_seed)
        self.simulator = Simulator(task, controller, threads, robot=self.robot,
                                   contacts=contacts, package_paths=package_paths)
        self.last_simulation: Any = None  # the SimulationReport of the last report()

    @property
    def robot_seed(self) -> int | None:
        return None if self.robot is None else int(self.robot.seed)

    def costs(self, weights: np.ndarray) -> np.ndarray:
        return self.simulator.costs(weights)

    def measure(self, weights: np.ndarray):
        """The simulated robot's tool at the via times (.via, (V, 3)) and the end (.end, (3,)),
        m, for the DMP's movement with weights (D, M)."""
        return self.simulator.measure(weights)

    def success_tracker(self, n_rollouts: int):
        if self.robot is None:
            return pi2kcca.SuccessTracker(self.task, n_rollouts)
        return TipErrorTracker(self.simulator.tip_errors, n_rollouts)

    def report(self, weights: np.ndarray):
        movement = self.task.dmp.rollout(self.task.grid, weights)
        self.last_simulation = self.simulator.simulate(movement)
        measured = self.last_simulation.to_dict()
        if self.robot is None:
            return self.task.evaluate(movement), measured
        planned = self.task.tip_errors(np.asarray(weights, dtype=float))
        measured.update(model_via_errors_mm=[float(e) for e in planned.via_mm],
                        model_end_error_mm=float(planned.end_mm))
        return self.last_simulation.report, measured


class ExternalEvaluator:
    """A user's cost function: ``cost_fn(weights)`` takes B weight matrices (B, D, M) and returns
    their costs, (B,) totals or (B, N) per time step of the task's grid. Success is measured on
    the planning model unless ``success_tracker`` (a function of K giving a tracker with the
    interface of pi2kcca.SuccessTracker) is given."""

    name = "external"
    cost = None
    robot_seed = None

    def __init__(self, task, cost_fn: Callable[[np.ndarray], Any],
                 success_tracker: Callable[[int], Any] | None = None):
        if not callable(cost_fn):
            raise TypeError(f"cost_fn must be callable as cost_fn(weights (B, D, M)), got "
                            f"{type(cost_fn).__name__}")
        self.task = task
        self._fn = cost_fn
        self._tracker = success_tracker

    def costs(self, weights: np.ndarray) -> np.ndarray:
        w = np.asarray(weights, dtype=float)
        out = np.asarray(self._fn(w), dtype=float)
        n = self.task.grid.n_steps
        if out.shape not in ((w.shape[0],), (w.shape[0], n)):
            raise ValueError(f"the cost function returned shape {out.shape} for {w.shape[0]} "
                             f"weight matrices; expected ({w.shape[0]},) totals or "
                             f"({w.shape[0]}, {n}) per time step")
        if not np.isfinite(out).all():
            raise ValueError("the cost function returned a cost that is not finite")
        return out

    def success_tracker(self, n_rollouts: int):
        if self._tracker is not None:
            return self._tracker(n_rollouts)
        return pi2kcca.SuccessTracker(self.task, n_rollouts)

    def report(self, weights: np.ndarray):
        return self.task.evaluate(self.task.dmp.rollout(self.task.grid, weights)), None


class TipErrorTracker:
    """pi2kcca.SuccessTracker's bookkeeping over another measurement of the tool's errors:
    ``tip_errors(weights)`` gives a TipErrors (via_mm, end_mm, within_tolerances) of the mean
    weights (D, M) after each update."""

    def __init__(self, tip_errors: Callable[[np.ndarray], Any], n_rollouts: int):
        self._measure = tip_errors
        self._k = n_rollouts
        self.first_iteration: int | None = None
        self.at_end = False
        self.max_via_error_curve_mm: list[float] = []
        self.end_error_curve_mm: list[float] = []
        self.last_errors = None

    @property
    def rollouts_to_success(self) -> int | None:
        return None if self.first_iteration is None else self.first_iteration * self._k

    def observe(self, iteration: int, weights: np.ndarray):
        errors = self._measure(np.asarray(weights, dtype=float))
        via = list(errors.via_mm)
        self.max_via_error_curve_mm.append(max(via) if via else 0.0)
        self.end_error_curve_mm.append(float(errors.end_mm))
        self.at_end = bool(errors.within_tolerances)
        if self.at_end and self.first_iteration is None:
            self.first_iteration = iteration
        self.last_errors = errors
        return errors


class RobotEvaluator:
    """The task's actual robot (``task.actual_robot(seed)``) executes the roll-outs: the task's
    cost with that robot's forward kinematics (the true tool positions), and success measured
    on them. The learner sees only the costs; ``measure(weights)`` gives the tool's positions at
    the via times and the end, as a tracker on a real arm would."""

    name = "robot"

    def __init__(self, task, seed: int):
        self.task = task
        self.robot = task.actual_robot(seed)
        self.cost = self.robot.cost
        self._on_robot = ModelEvaluator(task, self.cost)

    @property
    def robot_seed(self) -> int:
        return int(self.robot.seed)

    def costs(self, weights: np.ndarray) -> np.ndarray:
        return self._on_robot.costs(weights)

    def measure(self, weights: np.ndarray):
        return self.robot.measure(np.asarray(weights, dtype=float))

    def success_tracker(self, n_rollouts: int):
        return TipErrorTracker(self.robot.tip_errors, n_rollouts)

    def report(self, weights: np.ndarray):
        report = self.robot.evaluate(self.task.dmp.rollout(self.task.grid, weights))
        planned = self.task.tip_errors(np.asarray(weights, dtype=float))
        return report, {"model_via_errors_mm": [float(e) for e in planned.via_mm],
                        "model_end_error_mm": float(planned.end_mm)}


def default_evaluator(task, seed: int) -> Evaluator:
    """What measures a run's roll-outs by default: the task's actual robot where its file
    describes one (drawn from the run's seed), else the task's cost on its model."""
    if task.has_actual_robot:
        return RobotEvaluator(task, seed)
    return ModelEvaluator(task)
