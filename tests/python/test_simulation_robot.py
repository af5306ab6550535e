"""MuJoCo executing a task's actual robot (docs/simulation.md, "The actual robot"): the
calibration errors in the MuJoCo model, the cost, success and measurements of what the
simulated robot did. Real MuJoCo, no mocks."""

import json
import re

import mujoco  # the [simulation] extra: CI installs it
import numpy as np
import pi2kcca
import pytest
from pi2kcca import cli
from pi2kcca.evaluators import MujocoEvaluator, RobotEvaluator
from pi2kcca.runs import learn
from pi2kcca.simulation import Simulator


def _with_errors(tmp_path, preset: str, actual: str):
    """The preset with its [robot.actual] table replaced by ``actual`` (TOML lines)."""
    text = pi2kcca.preset_toml(preset)
    text, n = re.subn(r"^\[robot\.actual\].*?(?=\n\[movement\])", "[robot.actual]\n" + actual,
                      text, flags=re.S | re.M)
    assert n == 1
    path = tmp_path / f"{preset}-fixed.toml"
    path.write_text(text)
    return pi2kcca.load_task(str(path))


def _zeros(task, base_mm=(0.0, 0.0, 0.0), joints_deg=None) -> str:
    n, links = task.n_joints, len(task.chain.link_names) - 1
    joints = [0.0] * n if joints_deg is None else list(joints_deg)
    return (f"joint_offsets_deg = {joints}\nlink_offsets_mm = {[[0.0] * 3] * links}\n"
            f"base_offset_mm = {[float(x) for x in base_mm]}\nbase_rpy_deg = [0.0, 0.0, 0.0]\n")


@pytest.fixture(scope="module")
def gap():
    return pi2kcca.load_task("sawyer-one-via-gap")


@pytest.mark.parametrize("name,seed", [("sawyer-one-via-gap", 3), ("scara-two-via-gap", 5)])
def test_mujoco_body_frames_are_the_actual_robots_kinematics(name, seed):
    # The calibration errors in the MuJoCo model: its tool frame at joint readings q must be
    # the perturbed KDL chain's (perturbed_chain, C++), not the model's.
    from test_simulation import tool_frames_agree

    task = pi2kcca.load_task(name)
    robot = task.actual_robot(seed)
    model = pi2kcca.KinematicsSolver(task.chain)
    for q, tool in tool_frames_agree(Simulator(task, threads=1, robot=robot), task,
                                     robot.chain, 1):
        # ... and the errors are big enough that this is not the model's frame.
        assert np.linalg.norm(tool - model.position(q)) > 1e-3


def test_with_zero_errors_the_robot_is_the_planning_model(tmp_path):
    task = _with_errors(tmp_path, "sawyer-one-via-gap", _zeros(
        pi2kcca.load_task("sawyer-one-via-gap")))
    robot = task.actual_robot(0)
    planning, actual = Simulator(task, threads=1), Simulator(task, threads=1, robot=robot)
    weights = np.stack([task.dmp.weights, task.dmp.weights + 50.0])
    np.testing.assert_allclose(actual.costs(weights), planning.costs(weights), rtol=1e-12)
    movement = task.dmp.rollout(task.grid)
    a, p = actual.simulate(movement), planning.simulate(movement)
    np.testing.assert_allclose(a.positions, p.positions, atol=1e-12)
    assert a.via_errors_mm == pytest.approx(p.via_errors_mm, abs=1e-9)
    assert a.peak_torques == pytest.approx(p.peak_torques, rel=1e-12)
    assert "actual robot" in a.simulated and "planning model" in p.simulated


def test_a_base_translation_shifts_the_simulated_tool_by_it(tmp_path):
    # A pure base translation changes neither the joints' motion (the same dynamics, gravity
    # along -z) nor the arm's shape: the simulated tool path is the planning model's, shifted.
    shift_mm = np.array([5.0, -3.0, 2.0])
    task = _with_errors(tmp_path, "sawyer-one-via-gap", _zeros(
        pi2kcca.load_task("sawyer-one-via-gap"), base_mm=shift_mm))
    robot = task.actual_robot(0)
    movement = task.dmp.rollout(task.grid)
    p = Simulator(task, threads=1).simulate(movement)
    a = Simulator(task, threads=1, robot=robot).simulate(movement)
    np.testing.assert_allclose(a.positions, p.positions, atol=1e-9)  # rad
    moved = robot.end_effector_path(a.positions) - task.end_effector_path(p.positions)
    np.testing.assert_allclose(moved, np.tile(shift_mm / 1000, (task.grid.n_steps, 1)),
                               atol=1e-9)  # m
    # The end error moves by about the shift (the end point is far from the tool's start).
    assert abs(a.end_error_mm - p.end_error_mm) <= np.linalg.norm(shift_mm) + 1e-6


def test_a_joint_zero_offset_is_in_the_dynamics_too(tmp_path):
    # Holding a pose q, the arm with a zero offset dq on right_j1 is at q + dq geometrically:
    # its gravity torques are the model's at q + dq, not at q (the controller, which knows only
    # the model, makes up the difference through its PD part).
    base = pi2kcca.load_task("sawyer-one-via-gap")
    offsets = [0.0, 3.0, 0.0, 0.0, 0.0, 0.0]  # deg
    task = _with_errors(tmp_path, "sawyer-one-via-gap", _zeros(base, joints_deg=offsets))
    robot = task.actual_robot(0)
    q = np.asarray(task.start_q)
    n_steps, n = task.grid.n_steps, task.n_joints
    hold = {"positions": np.tile(q, (n_steps, 1)), "velocities": np.zeros((n_steps, n)),
            "accelerations": np.zeros((n_steps, n))}
    sim = Simulator(task, threads=1, robot=robot)
    sensors = sim._run([(hold["positions"], hold["velocities"], hold["accelerations"])])[0]
    held = sensors[-2, 2 * n:]  # the joints' actuator torques at the end of the hold
    model = Simulator(task, threads=1).model
    data = mujoco.MjData(model)
    for shift, close in ((np.radians(offsets), True), (np.zeros(n), False)):
        data.qpos[:] = sensors[-2, :n] + shift
        data.qvel[:] = 0
        data.qacc[:] = 0
        mujoco.mj_inverse(model, data)
        error = np.abs(held - data.qfrc_inverse).max()
        assert (error < 0.01) if close else (error > 0.5), (shift, error)  # N m


def test_measure_is_the_actual_fk_of_the_simulated_joints(gap):
    robot = gap.actual_robot(4)
    sim = Simulator(gap, threads=1, robot=robot)
    weights = gap.dmp.weights
    measured = sim.measure(weights)
    tracked = sim.simulate(gap.dmp.rollout(gap.grid, weights))
    fk = pi2kcca.KinematicsSolver(robot.chain)
    steps = [v.step for v in gap.via_points]
    np.testing.assert_allclose(measured.via, [fk.position(tracked.positions[s]) for s in steps],
                               atol=1e-12)
    np.testing.assert_allclose(measured.end, fk.position(tracked.positions[-1]), atol=1e-12)
    # The C++ ActualRobot.measure of the same tracked motion agrees (the shapes included).
    same = robot.measure({"positions": tracked.positions, "velocities": tracked.velocities,
                          "accelerations": tracked.accelerations,
                          "forcing": np.zeros_like(tracked.positions)})
    assert measured.via.shape == same.via.shape == (1, 3) and measured.end.shape == (3,)
    np.testing.assert_allclose(measured.via, same.via, atol=1e-12)
    # It is the simulated robot, not the commanded movement on the robot: close (tracking),
    # not equal.
    commanded = RobotEvaluator(gap, 4).measure(weights)
    gap_mm = 1000 * np.linalg.norm(measured.end - commanded.end)
    assert 1e-6 < gap_mm < 1.0


def test_learning_on_the_simulated_robot_records_it(gap):
    evaluator = MujocoEvaluator(gap, threads=1, robot_seed=7)
    record = learn(gap, "pi2", iterations=2, seed=1, evaluator=evaluator,
                   n_rollouts=4, n_elites=4)
    assert record.evaluator == "mujoco" and record.robot_seed == 7
    final = np.asarray(record.final_weights)
    simulated = evaluator.simulator.tip_errors(final)
    # The record's errors and success are of the simulated robot's movement...
    assert record.via_errors_mm == pytest.approx(list(simulated.via_mm), rel=1e-12)
    assert record.success.max_via_error_curve_mm[-1] == pytest.approx(max(simulated.via_mm))
    # ... not of the commanded movement on the robot, nor on the model.
    on_robot = gap.actual_robot(7).tip_errors(final)
    assert record.via_errors_mm != pytest.approx(list(on_robot.via_mm), abs=1e-6)
    assert record.measured["model_via_errors_mm"] == pytest.approx(
        list(gap.tip_errors(final).via_mm))
    assert record.learning_curve[-1] == pytest.approx(
        evaluator.simulator.costs(final[None])[0], rel=1e-12)
    assert "seed 7" in record.measured["simulated"]


def test_mujoco_evaluator_refuses_a_robot_seed_on_a_task_without_one():
    task = pi2kcca.load_task("sawyer-one-via-task")
    with pytest.raises(ValueError, match=r"robot\.actual"):
        MujocoEvaluator(task, robot_seed=1)


def test_cli_run_with_mujoco_executes_the_actual_robot(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", "sawyer-one-via-gap", "--evaluator", "mujoco", "--iterations", "1",
                     "--algorithm", "pi2", "--seed", "2", "--no-figures",
                     "--n-rollouts", "3", "--n-elites", "3", "--output", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "actual robot" in printed and "seed 2" in printed
    record = json.loads((out / "run.json").read_text())
    assert record["evaluator"] == "mujoco" and record["robot_seed"] == 2
    # `simulate` of that folder executes the same robot.
    assert cli.main(["simulate", str(out)]) == 0
    assert "the task's actual robot (errors drawn from seed 2)" in capsys.readouterr().out
    saved = json.loads((out / "simulation.json").read_text())
    assert saved["via_errors_mm"] == pytest.approx(record["measured"]["via_errors_mm"],
                                                   rel=1e-12)


def test_the_base_rotation_becomes_the_same_quaternion_for_mujoco():
    # quat_of_matrix against MuJoCo's own quaternion -> matrix, on rotations that take each of
    # its four branches (near 0, and half turns about x, y and z).
    from pi2kcca.mujoco_model import quat_of_matrix

    rng = np.random.default_rng(2)
    for rpy in [rng.normal(0, 0.1, 3), [np.pi - 0.1, 0.1, 0.0], [0.1, np.pi - 0.1, 0.0],
                [0.0, 0.1, np.pi - 0.1], *rng.uniform(-np.pi, np.pi, (6, 3))]:
        r = np.asarray(pi2kcca.rotation_from_rpy(rpy))
        q = quat_of_matrix(r)
        back = np.zeros(9)
        mujoco.mju_quat2Mat(back, q)
        np.testing.assert_allclose(back.reshape(3, 3), r, atol=1e-12)
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)


def test_reproduce_simulate_executes_each_runs_actual_robot(tmp_path):
    out = tmp_path / "results"
    assert cli.main(["reproduce", "--tasks", "sawyer-one-via-gap", "--algorithms", "pi2",
                     "--repeats", "1", "--iterations", "1", "--workers", "1", "--simulate",
                     "--output", str(out), "--quiet"]) == 0
    results = json.loads((out / "results.json").read_text())
    simulated = results["simulation"]["sawyer-one-via-gap"]["pi2"]
    run = next(r for r in results["runs"] if r["task"] == "sawyer-one-via-gap")
    assert f"seed {run['robot_seed']})" in simulated["simulated"]
    task = pi2kcca.load_task("sawyer-one-via-gap")
    on_robot = Simulator(task, threads=1, robot=task.actual_robot(run["robot_seed"])).simulate(
        task.dmp.rollout(task.grid, np.asarray(run["final_weights"])))
    assert simulated["via_errors_mm"] == pytest.approx(on_robot.via_errors_mm, rel=1e-12)
