"""The task-space cost and success in millimetres, through Python: the cost against its formula
with forward kinematics computed independently (KinematicsSolver.position), the twins of the
paper's presets, success records of runs, and the command line on the new presets."""

import json
import types
import subprocess
import sys

import numpy as np
import pytest

import pi2kcca
from pi2kcca.paper import ALGORITHMS
from pi2kcca.plan import RunSpec
from pi2kcca.results import summarise
from pi2kcca.records import Success
from pi2kcca.runs import execute_run
from pi2kcca.task_files import TaskSource, task_of

TWINS = ["scara-one-via-task", "scara-two-via-task", "sawyer-one-via-task"]


@pytest.fixture(scope="module")
def sawyer():
    return pi2kcca.load_task("sawyer-one-via-task")


def perturbed(task, seed, scale=20.0):
    rng = np.random.default_rng(seed)
    return task.dmp.weights + scale * rng.standard_normal(task.dmp.weights.shape)


def test_the_task_space_cost_is_its_formula(sawyer):
    task = sawyer
    cost = task.cost
    assert isinstance(cost, pi2kcca.TaskSpaceCost) and isinstance(cost, pi2kcca.Cost)
    assert task.cost_space == "task"
    w = cost.weights
    out = task.dmp.rollout(task.grid, perturbed(task, 1, scale=400.0))  # too fast in places
    solver = pi2kcca.KinematicsSolver(task.chain)
    (via,) = task.via_points
    m, last = via.step, task.grid.n_steps - 1
    via_term = w.via * np.sum((solver.position(out.positions[m]) - via.position) ** 2)
    end_term = (w.end * np.sum((solver.position(out.positions[last]) - task.end_position) ** 2)
                + w.end_velocity * np.sum(out.velocities[last] ** 2))
    immediate = 0.5 * (w.acceleration * np.sum(out.accelerations[:-1] ** 2, axis=1)
                       + w.forcing * np.sum(out.forcing[:-1] ** 2, axis=1))
    chain = task.chain
    beyond = np.maximum(0.0, np.maximum(out.positions - chain.upper_limits,
                                        chain.lower_limits - out.positions))
    too_fast = np.maximum(0.0, np.abs(out.velocities) - chain.velocity_limits)
    limits = w.joint_limits * np.sum(beyond**2, axis=1) + w.velocity_limits * np.sum(
        too_fast**2, axis=1)
    assert limits.sum() > 0  # this perturbation is too fast somewhere: the term is tested
    per_step = cost.evaluate(out)
    np.testing.assert_allclose(per_step[:-1] - immediate - limits[:-1],
                               np.where(np.arange(last) == m, via_term, 0.0),
                               rtol=1e-10, atol=1e-6 * via_term)
    assert per_step[-1] == pytest.approx(end_term + limits[-1], rel=1e-10)
    parts = cost.breakdown(out)
    assert parts["via"] == pytest.approx(via_term, rel=1e-10)
    assert parts["limits"] == pytest.approx(limits.sum(), rel=1e-10)
    assert parts["total"] == pytest.approx(per_step.sum(), rel=1e-12)


def test_batch_equals_single_roll_outs(sawyer):
    task = sawyer
    K = 3
    weights = [perturbed(task, s) for s in range(K)]
    roller = pi2kcca.DmpRollout(task.dmp, task.grid, batch_size=K)
    roller.run(np.stack(weights))
    batch = task.cost.evaluate_batch(roller)
    for k in range(K):
        np.testing.assert_allclose(batch[k], task.cost.evaluate(task.dmp.rollout(task.grid,
                                                                                  weights[k])),
                                   rtol=1e-12)


def test_a_task_space_cost_built_by_hand_matches_the_preset(sawyer):
    task = sawyer
    (via,) = task.via_points
    cost = pi2kcca.TaskSpaceCost(task.chain, task.grid, task.end_position,
                                 [(via.time, via.position)], task.cost.weights)
    out = task.dmp.rollout(task.grid, perturbed(task, 4))
    np.testing.assert_array_equal(cost.evaluate(out), task.cost.evaluate(out))
    with pytest.raises(ValueError, match="cost weight 'end' must be >= 0"):
        pi2kcca.TaskSpaceCost(task.chain, task.grid, task.end_position, [],
                              pi2kcca.TaskSpaceWeights(end=-1.0))
    with pytest.raises(ValueError, match="via point 1 position"):
        pi2kcca.TaskSpaceCost(task.chain, task.grid, task.end_position, [(1.2, [1.0, 2.0])])
    with pytest.raises(ValueError, match="rotation must be a rotation matrix"):
        pi2kcca.TaskSpaceCost(task.chain, task.grid, task.end_position,
                              [(1.2, via.position, np.zeros((3, 3)))])


@pytest.mark.parametrize("name", TWINS)
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_every_algorithm_learns_on_the_task_space_presets(name, algorithm):
    task = pi2kcca.load_task(name)
    optimizer = pi2kcca.Optimizer(task.dmp, task.cost, algorithm=algorithm, seed=2,
                                  exploration=task.exploration)
    before = optimizer.evaluate_mean()
    optimizer.run(15)
    assert optimizer.evaluate_mean() < 0.8 * before
    before_mm = max(task.tip_errors(task.dmp.weights).via_mm)
    assert max(task.tip_errors(optimizer.mean).via_mm) < before_mm


def test_tip_errors_of_weights_and_of_trajectories_agree(sawyer):
    task = sawyer
    weights = perturbed(task, 7)
    by_weights = task.tip_errors(weights)
    by_trajectory = task.tip_errors(task.dmp.rollout(task.grid, weights))
    report = task.evaluate(task.dmp.rollout(task.grid, weights))
    assert by_weights.via_mm == by_trajectory.via_mm == report.via_errors_mm
    assert by_weights.end_mm == by_trajectory.end_mm == report.end_error_mm
    assert np.isnan(by_weights.via_orientation_deg[0])  # the preset gives no orientation
    assert report.within_tolerances == by_weights.within_tolerances
    with pytest.raises(ValueError, match="weights"):
        task.tip_errors(np.zeros((2, 2)))


def test_a_run_records_when_it_first_succeeded():
    # Loose tolerances, so that success comes early; the record must agree with the errors of
    # the snapshots of the mean, computed here independently of the tracker.
    text = pi2kcca.preset_toml("scara-two-via-task").replace(
        "via_mm = 1.0\nend_mm = 5.0", "via_mm = 40.0\nend_mm = 5.0")
    source = TaskSource("loose", text, ".", "loose")
    iterations = 12
    spec = RunSpec(source, "pi2_cma", 0, 5, iterations, (),
                   tuple(range(iterations + 1)))
    record = execute_run(spec)
    success = record.success
    task = task_of(source)
    met = [task.tip_errors(np.asarray(record.snapshots[str(p)])).within_tolerances
           for p in range(iterations + 1)]
    assert any(met), "the loose tolerances should be met within 12 iterations"
    first = met.index(True)
    assert success.first_iteration == first
    assert success.rollouts_to_success == first * 10
    assert success.at_end == met[-1] == record.within_tolerances
    assert success.tolerances == {"via_mm": 40.0, "end_mm": 5.0, "orientation_deg": 2.0}
    assert len(success.max_via_error_curve_mm) == iterations + 1
    assert success.max_via_error_curve_mm[-1] == pytest.approx(max(record.via_errors_mm))


def test_summary_counts_successes_and_the_median_roll_outs():
    def run(first, at_end):
        # What summarise reads of a RunRecord.
        return types.SimpleNamespace(
            final_cost=1.0, decline_rate=0.5, repeat=0, via_errors_mm=[1.0], end_error_mm=1.0,
            success=Success({"via_mm": 1.0, "end_mm": 5.0, "orientation_deg": 2.0},
                            None if first is None else first // 10, first, at_end, [], []))

    s = summarise([run(100, True), run(300, True), run(None, False)])
    assert s["successes_at_end"] == 2 and s["success_rate"] == pytest.approx(2 / 3)
    assert s["successes_reached"] == 2 and s["median_rollouts_to_success"] == 300
    assert s["successes_kept"] == 2
    s = summarise([run(100, True), run(None, False), run(None, False)])
    assert s["median_rollouts_to_success"] is None  # fewer than half succeeded


def cli(*args):
    return subprocess.run([sys.executable, "-m", "pi2kcca", *args], capture_output=True,
                          text=True, timeout=300)


def test_tasks_lists_the_twins_with_their_cost_space():
    out = cli("tasks")
    assert out.returncode == 0, out.stderr
    for name in TWINS:
        line = next(line for line in out.stdout.splitlines() if line.startswith(name + " "))
        assert line.split()[1] == "task"
        paper = next(line for line in out.stdout.splitlines()
                     if line.startswith(name.removesuffix("-task") + " "))
        assert paper.split()[1] == "joint"


def test_run_on_a_task_space_preset_prints_success(tmp_path):
    out = cli("run", "sawyer-one-via-task", "--iterations", "3", "--no-figures", "--output",
              str(tmp_path))
    assert out.returncode == 0, out.stderr
    record = json.loads((tmp_path / "run.json").read_text())
    assert "success (via <= 2 mm, end <= 10 mm):" in out.stdout
    assert record["success"]["tolerances"]["via_mm"] == 2.0
    assert record["evaluation"]["within_tolerances"] == record["within_tolerances"]


def test_task_files_choose_the_space_with_clear_errors(tmp_path):
    text = pi2kcca.preset_toml("scara-one-via-task")
    with pytest.raises(ValueError, match=r'\[cost\] space must be "joint".*got "tool"'):
        pi2kcca.Task.from_toml(text.replace('space = "task"', 'space = "tool"'))
    joint = pi2kcca.preset_toml("scara-one-via")
    with pytest.raises(ValueError, match=r"\[cost\] joint_limits is a weight of the task-space"):
        pi2kcca.Task.from_toml(joint.replace("end = 1e3", "end = 1e3\njoint_limits = 1.0"))
    limited = pi2kcca.Task.from_toml(text.replace("velocity_limits = 1e14",
                                                  "velocity_limits = 1e9"))
    assert limited.cost.weights.velocity_limits == 1e9
    assert limited.cost.weights.joint_limits == 1e14
