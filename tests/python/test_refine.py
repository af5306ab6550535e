"""Error-informed refinement (issue 26, item 3; docs/algorithms.md): the fifth method, which
learns from the robot's measured tool positions, one trial per iteration. References: a robot
whose only error is a known base translation (the tool is where the model puts it plus b, so one
correction must remove b to within the solver's tolerance), the gap presets' robots (the via
error after the correction must be a fraction of the first trial's), and the registry's lists
of the paper's four, which must not change."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pi2kcca
from pi2kcca import cli
from pi2kcca.errors import ExperimentError
from pi2kcca.evaluators import ExternalEvaluator, RobotEvaluator
from pi2kcca.optimizers import make_optimizer, optimizer_info, optimizer_names
from pi2kcca.plan import check_options
from pi2kcca.runs import learn

PAPER = ["pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca"]
B_MM = np.array([3.0, -2.0, 1.0])  # the base translation of the hand-checkable robot


def translated_sawyer():
    """sawyer-one-via-task on a robot that is its model moved by B_MM (nothing else)."""
    text = pi2kcca.preset_toml("sawyer-one-via-task")
    return pi2kcca.Task.from_toml(text + "\n[robot.actual]\nbase_offset_mm = "
                                  f"[{', '.join(str(b) for b in B_MM)}]\n")


def test_the_registry_lists_it_as_a_method_and_leaves_the_papers_four_alone():
    assert optimizer_names("paper") == PAPER
    assert optimizer_names("baseline") == ["cma_es", "sep_cma_es"]
    assert optimizer_names("method") == ["error_informed"]
    assert optimizer_names()[:4] == PAPER
    info = optimizer_info("error_informed")
    assert (info.kind, info.label) == ("method", "Error-informed refinement")


def test_one_correction_removes_a_pure_base_translation():
    task = translated_sawyer()
    record = learn(task, "error_informed", iterations=3, start="model")
    curve = record.success.max_via_error_curve_mm
    # The model's optimum passes the via point on the model (to ~0.001 mm), so the robot misses
    # it by |b| = 3.742 mm; after one correction by the solver's tolerance only.
    assert curve[0] == pytest.approx(np.linalg.norm(B_MM), abs=0.01)
    assert curve[1] < 0.01 and curve[2] < 0.01
    # One robot trial (the warm start, measured) before the corrected mean meets the tolerances.
    assert record.success.rollouts_to_success == 1 and record.success.first_iteration == 1
    assert record.success.at_end
    assert record.history["via_error_mm"][0] == pytest.approx(curve[0], rel=1e-12)
    assert record.options == {"algorithm": "error_informed", "n_rollouts": 1, "broyden": True,
                              "correct_end": True, "trust_radius_mm": 50.0}


# Robots whose via points they can reach (the SCARA's first via point lies 1 mm inside its
# model's reach: a base error of some robots puts it outside theirs, robot seed 3 for one).
@pytest.mark.parametrize("name, robot_seed", [("sawyer-one-via-gap", 3),
                                              ("scara-two-via-gap", 1)])
def test_on_a_gap_preset_the_correction_shrinks_the_measured_via_error(name, robot_seed):
    task = pi2kcca.load_task(name)
    robot = RobotEvaluator(task, robot_seed)
    start = np.asarray(pi2kcca.model_warm_start(task).weights)
    opt = make_optimizer("error_informed", task, 0, {}, initial_weights=start)
    errors = [max(robot.robot.tip_errors(opt.mean).via_mm)]
    for _ in range(2):
        samples = opt.ask()
        opt.tell(robot.costs(samples), 0.0, measured=[robot.measure(samples[0])])
        errors.append(max(robot.robot.tip_errors(opt.mean).via_mm))
    assert errors[0] > 5.0  # the gap on this robot: far beyond the tolerances (2 and 1 mm)
    # The first correction leaves what B = I misses of the robot's rotation and joint errors
    # (measured: 0.1% of the error on the Sawyer, 10% with the SCARA's 2 degrees of yaw); the
    # second, with Broyden's B, is within the tolerance.
    assert errors[1] < 0.2 * errors[0]
    assert errors[2] < 0.1 * errors[1] and errors[2] < task.tolerances.via_mm


def test_an_evaluator_without_measure_is_refused_by_name():
    task = pi2kcca.load_task("sawyer-one-via-task")  # no actual robot: the model evaluator
    with pytest.raises(ExperimentError, match="needs an evaluator with measure.*the model "
                       "evaluator has none"):
        learn(task, "error_informed", iterations=1)
    external = ExternalEvaluator(task, lambda w: np.zeros(len(w)))
    with pytest.raises(ExperimentError, match="the external evaluator has none"):
        learn(task, "error_informed", iterations=1, evaluator=external)
    opt = make_optimizer("error_informed", task, 0, {})
    opt.ask()
    with pytest.raises(ExperimentError, match="needs measured="):
        opt.tell(np.zeros(1), 0.0)


def test_any_evaluator_with_measure_serves():
    # A user's evaluator that measures (here the robot's, wrapped): duck-typed, not a class.
    task = translated_sawyer()
    robot = RobotEvaluator(task, 0)

    class Tracker:
        name, cost = "external", None
        costs, measure, report = robot.costs, robot.measure, robot.report
        success_tracker = robot.success_tracker

    record = learn(task, "error_informed", iterations=2, start="model", evaluator=Tracker())
    assert record.success.max_via_error_curve_mm[1] < 0.01


def test_bad_options_and_tasks_are_refused():
    gap = pi2kcca.load_task("scara-two-via-gap")
    check_options(gap, "error_informed", {"broyden": False, "trust_radius_mm": 5})
    for options, message in [({"exploration": 10.0}, "takes the options broyden, correct_end, "
                               "trust_radius_mm; got exploration"),
                              ({"broyden": 1}, "broyden must be true or false, got 1"),
                              ({"trust_radius_mm": 0}, "trust_radius_mm must be a finite length"),
                              ({"trust_radius_mm": float("nan")}, "got nan")]:
        with pytest.raises(ExperimentError, match=message):
            check_options(gap, "error_informed", options)
    with pytest.raises(ExperimentError, match="needs a task-space task.*scara-one-via is "
                       "joint-space"):
        check_options(pi2kcca.load_task("scara-one-via"), "error_informed", {})


def test_same_seed_same_run_and_the_seed_changes_nothing():
    task = pi2kcca.load_task("scara-two-via-gap")
    a = learn(task, "error_informed", iterations=3, seed=5)
    b = learn(task, "error_informed", iterations=3, seed=5)
    assert a.to_json() == b.to_json()
    # It draws no random numbers, and the robot is the robot seed's (the run's seed here): a
    # run with another seed meets another robot, but the same robot gives the same weights.
    c = pi2kcca.runs.run(a_spec(task, seed=6, robot_seed=5))
    assert np.array_equal(np.asarray(c.final_weights), np.asarray(a.final_weights))


def a_spec(task, seed, robot_seed):
    from pi2kcca.plan import RunSpec
    from pi2kcca.task_files import TaskSource

    return RunSpec(TaskSource(task.name, task.toml, ".", task.name), "error_informed", 0, seed,
                   3, (), (), None, robot_seed)


def test_the_command_line_runs_it_on_a_gap_preset(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", "sawyer-one-via-gap", "--algorithm", "error_informed",
                     "--iterations", "3", "--output", str(out), "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert "Error-informed refinement" in text
    record = json.loads((out / "run.json").read_text())
    assert record["algorithm"] == "error_informed" and record["evaluator"] == "robot"
    assert record["success"]["at_end"]


def test_a_worse_trial_is_undone_and_the_trust_radius_halved():
    # Told a measurement 10 times worse than the first, the method keeps the first trial: its
    # next targets are a step from the first trial's, at most half as long as the step tried
    # (Broyden's B has learnt from the worse pair too, so the step may be shorter still).
    task = pi2kcca.load_task("scara-two-via-gap")
    robot = task.actual_robot(1)
    refinement = pi2kcca.ErrorInformedRefinement(task, pi2kcca.model_warm_start(task).weights)
    goal = np.array([v.target_position for v in task.via_points])
    m0 = robot.measure(refinement.mean)
    t0 = np.asarray(refinement.via_targets)
    refinement.tell(m0.via, m0.end)
    t1 = np.asarray(refinement.via_targets)
    tried = np.linalg.norm(np.r_[(t1 - t0).ravel(), refinement.end_target - task.end_position])
    worse_via = goal + 10 * (np.asarray(m0.via) - goal)
    worse_end = task.end_position + 10 * (np.asarray(m0.end) - task.end_position)
    refinement.tell(worse_via, worse_end)
    last = refinement.history[-1]
    assert not last.accepted
    assert last.trust_radius == pytest.approx(0.5 * tried, rel=1e-12)
    # The best trial is still the first (executed at the task's own targets t0): the next
    # targets are a step from t0, not from the worse trial's t1, at most the radius long.
    step = np.r_[(np.asarray(refinement.via_targets) - t0).ravel(),
                 refinement.end_target - task.end_position]
    assert 0 < np.linalg.norm(step) <= 0.5 * tried * (1 + 1e-12)
    assert np.linalg.norm(step) == pytest.approx(last.step, rel=1e-9)


def test_a_roll_out_budget_counts_one_trial_per_iteration(tmp_path):
    from pi2kcca.plan import rollouts_per_iteration

    assert rollouts_per_iteration({}, "error_informed") == 1
    assert rollouts_per_iteration({}, "pi2_cma") == rollouts_per_iteration({}) == 10
    out = tmp_path / "run"
    assert cli.main(["run", "scara-two-via-gap", "--algorithm", "error_informed",
                     "--max-rollouts", "4", "--output", str(out), "--no-figures"]) == 0
    assert json.loads((out / "run.json").read_text())["iterations"] == 4
