"""Learning on a robot that differs from its model (issue 25): on a task with an actual robot
(the gap presets) the run loop's roll-outs, costs and success are measured on that robot, its
errors drawn from the repeat's robot seed (the same robot for every algorithm of a plan), from
the task's warm start; the model's optimum misses on the robot and learning closes the gap."""

from __future__ import annotations

import numpy as np
import pytest

from pi2kcca.evaluators import ModelEvaluator, RobotEvaluator, default_evaluator
from pi2kcca.plan import RunSpec, make_plan
from pi2kcca.records import RunRecord
from pi2kcca.runs import run
from pi2kcca.starts import warm_start
from pi2kcca.task_files import resolve_task, task_of

GAP = "sawyer-one-via-gap"


@pytest.fixture(scope="module")
def task():
    return task_of(resolve_task(GAP))


def spec(algorithm="pi2_cma", seed=3, iterations=3, robot_seed=None, **options):
    return RunSpec(resolve_task(GAP), algorithm, 0, seed, iterations,
                   tuple(sorted(options.items())), (0,), None, robot_seed)


def test_a_gap_task_runs_on_its_actual_robot_from_the_models_warm_start(task):
    assert task.has_actual_robot and task.warm_start == "model"
    assert isinstance(default_evaluator(task, 3), RobotEvaluator)
    record = run(spec(robot_seed=11))
    assert record.evaluator == "robot" and record.start == "model" and record.robot_seed == 11
    assert record.settings()["robot_seed"] == 11
    assert RunRecord.from_json(record.to_json()) == record
    start = np.asarray(warm_start(task, "model").weights)
    np.testing.assert_array_equal(record.snapshots["0"], start)
    robot = task.actual_robot(11)
    # The curve's first value is J of the start measured on the robot, not on the model.
    on_robot = ModelEvaluator(task, robot.cost)
    assert record.learning_curve[0] == pytest.approx(
        float(on_robot.costs(start[None]).sum()), rel=1e-12)
    assert record.learning_curve[0] > 10 * warm_start(task, "model").cost
    # Success is measured on the robot's true tool positions.
    assert record.success.max_via_error_curve_mm[0] == pytest.approx(
        max(robot.tip_errors(start).via_mm), rel=1e-12)
    assert record.success.max_via_error_curve_mm[0] > 2.0  # the model's optimum misses
    assert task.tip_errors(start).via_mm[0] < 0.01       # ... where the model says it passes
    final = robot.tip_errors(np.asarray(record.final_weights))
    assert record.via_errors_mm == pytest.approx(list(final.via_mm), rel=1e-12)


def test_every_algorithm_of_a_plan_meets_the_same_robot_in_a_repeat():
    plan = make_plan(tasks=[GAP], algorithms=["pi2", "pi2_cma"], repeats=2, iterations=1)
    specs = plan.runs()
    by_repeat = {}
    for s in specs:
        by_repeat.setdefault(s.repeat, set()).add(s.resolved_robot_seed())
    assert all(len(seeds) == 1 for seeds in by_repeat.values())
    assert by_repeat[0] != by_repeat[1]
    assert len({s.seed for s in specs}) == 4  # the optimisers' own seeds still differ


def test_learning_on_the_robot_closes_the_models_gap():
    # 40 iterations of PI^2-CMA from the model's optimum, exploration 30 (a small multiple of
    # the gap the warm start leaves): the via error on the robot falls below the model
    # optimum's.
    record = run(spec(iterations=40, robot_seed=5, exploration=30.0))
    curve = record.success.max_via_error_curve_mm
    assert min(curve[1:]) < 0.5 * curve[0], curve[::10]
