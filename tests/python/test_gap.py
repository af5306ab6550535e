"""A robot beside the model: calibration errors, the perturbed chain, [robot.actual] and
[learning] warm_start in task files, and a task's ActualRobot (docs/tasks.md, "A robot beside the
model"). References are independent of the module: the planar two-link formula on the SCARA,
rigid transforms applied by hand, the task-space cost's terms computed from forward kinematics,
and hashes of the paper's presets stored before the feature existed."""

import hashlib
import math

import numpy as np
import pytest

import pi2kcca

L = 0.10  # the SCARA's link lengths, m (kinematics.md)
RNG = np.random.default_rng(3)


def scara():
    return pi2kcca.KinematicChain(pi2kcca.RobotModel.builtin("scara"), "base_link", "tool",
                                  {"q4": 0.0})


def sawyer():
    return pi2kcca.KinematicChain(pi2kcca.RobotModel.builtin("sawyer"), "base", "right_hand",
                                  {"right_j6": 0.0})


def configurations(chain, count):
    lo, hi = chain.lower_limits, chain.upper_limits
    return [lo + RNG.random(chain.n_joints) * (hi - lo) for _ in range(count)]


def errors(chain, joint=None, segments=None, translation=(0, 0, 0), rotation=np.eye(3)):
    n_segments = len(chain.link_names) - 1
    return pi2kcca.CalibrationErrors(
        joint_offsets=np.zeros(chain.n_joints) if joint is None else np.asarray(joint, float),
        segment_offsets=np.zeros((n_segments, 3)) if segments is None else segments,
        base_translation=np.asarray(translation, float),
        base_rotation=rotation)


def gap_text(robot_keys, learning_keys=""):
    """scara-two-via-task with a [robot.actual] of robot_keys and extra [learning] keys."""
    text = pi2kcca.preset_toml("scara-two-via-task")
    fixed = "fixed_joints = { q4 = 0.0 }\n"
    assert text.count(fixed) == 1
    text = text.replace(fixed, fixed + "\n[robot.actual]\n" + robot_keys)
    return text.replace("exploration = 900.0", "exploration = 900.0\n" + learning_keys)


# --- the perturbed chain ------------------------------------------------------------------------


@pytest.mark.parametrize("make", [scara, sawyer])
def test_zero_errors_give_the_nominal_forward_kinematics_exactly(make):
    chain = make()
    zero = pi2kcca.CalibrationErrors.zero(chain)
    assert zero.segment_offsets.shape == (len(chain.link_names) - 1, 3)
    nominal = pi2kcca.KinematicsSolver(chain)
    actual = pi2kcca.KinematicsSolver(pi2kcca.perturbed_chain(chain, zero))
    for q in configurations(chain, 30):
        np.testing.assert_array_equal(actual.forward_kinematics(q), nominal.forward_kinematics(q))


def test_a_joint_zero_offset_is_the_model_at_q_plus_the_offset():
    chain = scara()
    offsets = np.array([0.01, -0.02, 0.03])
    actual = pi2kcca.KinematicsSolver(pi2kcca.perturbed_chain(chain, errors(chain, offsets)))
    nominal = pi2kcca.KinematicsSolver(chain)
    for q in configurations(chain, 20):
        a1 = q[0] + offsets[0]
        a12 = a1 + q[1] + offsets[1]
        by_hand = [L * math.cos(a1) + L * math.cos(a12), L * math.sin(a1) + L * math.sin(a12), 0]
        np.testing.assert_allclose(actual.position(q), by_hand, rtol=0, atol=1e-15)
        np.testing.assert_allclose(actual.forward_kinematics(q),
                                   nominal.forward_kinematics(q + offsets), rtol=0, atol=1e-15)


@pytest.mark.parametrize("make", [scara, sawyer])
def test_a_base_offset_shifts_every_tool_position_by_that_vector(make):
    chain = make()
    shift = np.array([0.004, -0.003, 0.002])
    actual = pi2kcca.KinematicsSolver(pi2kcca.perturbed_chain(chain, errors(chain,
                                                                            translation=shift)))
    nominal = pi2kcca.KinematicsSolver(chain)
    path = np.array(configurations(chain, 40))
    np.testing.assert_allclose(actual.positions(path) - nominal.positions(path),
                               np.tile(shift, (40, 1)), rtol=0, atol=1e-15)
    # A base rotation turns them about the base's origin.
    r = pi2kcca.rotation_from_rpy([0.01, -0.02, 0.03])
    turned = pi2kcca.KinematicsSolver(pi2kcca.perturbed_chain(chain, errors(chain, rotation=r)))
    np.testing.assert_allclose(turned.positions(path), nominal.positions(path) @ r.T, rtol=0,
                               atol=1e-15)


def test_bad_errors_name_the_value():
    chain = scara()
    with pytest.raises(ValueError, match=r"joint offsets must have 3 entries.*q1, q2, q3.*got 2"):
        pi2kcca.perturbed_chain(chain, errors(chain, joint=[0.0, 0.0]))
    with pytest.raises(ValueError,
                       match=r"segment_offsets must have shape \(any, 3\), got \(4, 2\)"):
        errors(chain, segments=np.zeros((4, 2)))
    with pytest.raises(ValueError, match="base rotation"):
        pi2kcca.perturbed_chain(chain, errors(chain, rotation=2 * np.eye(3)))


# --- the task file ----------------------------------------------------------------------------


def test_the_file_draws_from_the_run_seed_unless_it_fixes_one():
    task = pi2kcca.Task.from_toml(gap_text("joint_offset_sd_deg = 0.1\n"
                                           "link_offset_sd_mm = [0.3, 0.3, 0.0]\n"
                                           "base_offset_sd_mm = [5.0, 5.0, 0.0]\n"))
    assert task.has_actual_robot and task.warm_start == "demonstration"
    a, b, c = task.actual_robot(4), task.actual_robot(4), task.actual_robot(5)
    np.testing.assert_array_equal(a.errors.joint_offsets, b.errors.joint_offsets)
    np.testing.assert_array_equal(a.errors.segment_offsets, b.errors.segment_offsets)
    np.testing.assert_array_equal(a.errors.base_translation, b.errors.base_translation)
    assert not np.array_equal(a.errors.base_translation, c.errors.base_translation)
    # The z entries had sd 0: exactly 0.
    assert a.errors.base_translation[2] == 0.0 and (a.errors.segment_offsets[:, 2] == 0).all()
    fixed = pi2kcca.Task.from_toml(gap_text("base_offset_sd_mm = 5.0\nseed = 11\n",
                                            'warm_start = "kinematic"\n'))
    assert fixed.warm_start == "kinematic"
    assert fixed.actual_robot(1).seed == fixed.actual_robot(2).seed == 11
    np.testing.assert_array_equal(fixed.actual_robot(1).errors.base_translation,
                                  fixed.actual_robot(2).errors.base_translation)


def test_given_errors_are_read_in_their_units():
    task = pi2kcca.Task.from_toml(gap_text("joint_offsets_deg = [1.0, 0.0, -2.0]\n"
                                           "base_offset_mm = [3.0, -4.0, 0.0]\n"
                                           "base_rpy_deg = [0.0, 0.0, 90.0]\n"
                                           "link_offsets_mm = [[0, 0, 0], [1, 0, 0], [0, 0, 0],"
                                           " [0, 0, 0]]\n"))
    e = task.actual_robot(0).errors
    np.testing.assert_allclose(e.joint_offsets, np.radians([1.0, 0.0, -2.0]), rtol=1e-15)
    np.testing.assert_allclose(e.base_translation, [0.003, -0.004, 0.0], rtol=1e-15)
    np.testing.assert_allclose(e.base_rotation, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(e.segment_offsets[1], [0.001, 0, 0], rtol=1e-15)


@pytest.mark.parametrize("keys, message", [
    ("joint_offsets_deg = [0.1, 0.1, 0.1]\njoint_offset_sd_deg = 0.1\n",
     r"\[robot.actual\] gives both joint_offsets_deg \(given values\) and joint_offset_sd_deg"),
    ("link_offsets_mm = [[0, 0, 0]]\nlink_offset_sd_mm = 0.1\n",
     "gives both link_offsets_mm"),
    ("base_rpy_deg = [0, 0, 1]\nbase_rotation_sd_deg = 0.1\n", "gives both base_rpy_deg"),
    ("base_offset_sd_m = 1.0\n",
     r"unknown key 'base_offset_sd_m' in \[robot.actual\]; did you mean 'base_offset_sd_mm'"),
    ("joint_offset_sd_deg = -0.1\n", r"joint_offset_sd_deg must be >= 0.*got -0.1"),
    ("link_offset_sd_mm = [0.1, nan, 0.1]\n", r"link_offset_sd_mm entry 2 must be finite"),
    ("base_offset_sd_mm = 'big'\n", "base_offset_sd_mm must be a number"),
    ("joint_offsets_deg = [0.1]\n", r"joint_offsets_deg must have 3 entries.*got 1"),
    ("link_offsets_mm = [[0, 0, 0], [0, 0, 0]]\n",
     r"link_offsets_mm must have 4 entries, one per link after the base \(link1, link2, link3, "
     r"tool\), got 2"),
    ("base_offset_mm = [1, 2]\n", r"base_offset_mm must have 3 entries, got 2"),
    ("seed = -1\n", r"seed must be >= 0, got -1"),
])
def test_bad_actual_robot_tables_name_the_key_and_the_value(keys, message):
    with pytest.raises(ValueError, match=message) as error:
        pi2kcca.Task.from_toml(gap_text(keys), source="edited.toml")
    assert str(error.value).startswith("edited.toml")


def test_bad_warm_start_and_a_joint_space_gap_are_refused():
    with pytest.raises(ValueError, match=r'\[learning\] warm_start must be "demonstration".*'
                                         r'got "optimum"'):
        pi2kcca.Task.from_toml(gap_text("", 'warm_start = "optimum"\n'))
    text = pi2kcca.preset_toml("scara-two-via").replace(
        "fixed_joints = { q4 = 0.0 }\n", "fixed_joints = { q4 = 0.0 }\n[robot.actual]\n")
    with pytest.raises(ValueError, match=r"needs the task-space cost, \[cost\] space = \"task\""):
        pi2kcca.Task.from_toml(text)
    with pytest.raises(ValueError, match="has no actual robot"):
        pi2kcca.load_task("scara-two-via-task").actual_robot(0)


# --- the actual robot of a task -----------------------------------------------------------------


def test_the_actual_robots_cost_is_the_task_space_cost_of_its_forward_kinematics():
    task = pi2kcca.load_task("scara-two-via-gap")
    robot = task.actual_robot(2)
    trajectory = task.dmp.rollout(task.grid)
    w = task.cost.weights
    fk = pi2kcca.KinematicsSolver(robot.chain)
    tool = fk.positions(trajectory.positions)  # (N, 3)
    via = sum(w.via * np.sum((tool[v.step] - v.target_position) ** 2) for v in task.via_points)
    end = (w.end * np.sum((tool[-1] - task.end_position) ** 2)
           + w.end_velocity * np.sum(trajectory.velocities[-1] ** 2))
    actual, model = robot.cost.breakdown(trajectory), task.cost.breakdown(trajectory)
    assert actual["via"] == pytest.approx(via, rel=1e-9)
    assert actual["end"] == pytest.approx(end, rel=1e-9)
    for part in ("acceleration", "forcing"):
        assert actual[part] == model[part]
    assert actual["via"] != model["via"]
    # Reports, tip errors and measurements are the actual tool's.
    report = robot.evaluate(trajectory)
    assert report.cost == pytest.approx(actual["total"], rel=1e-12)
    mm = [1000 * np.linalg.norm(tool[v.step] - v.target_position) for v in task.via_points]
    np.testing.assert_allclose(report.via_errors_mm, mm, rtol=1e-12)
    np.testing.assert_allclose(robot.tip_errors(task.dmp.weights).via_mm, mm, rtol=1e-12)
    measured = robot.measure(trajectory)
    assert measured.via.shape == (2, 3) and measured.end.shape == (3,)
    np.testing.assert_array_equal(measured.via, tool[[v.step for v in task.via_points]])
    np.testing.assert_array_equal(measured.end, tool[-1])
    np.testing.assert_array_equal(robot.end_effector_path(trajectory), tool)


def test_an_optimizer_with_the_robots_cost_rolls_out_on_the_robot():
    task = pi2kcca.load_task("sawyer-one-via-gap")
    robot = task.actual_robot(0)
    trajectory = task.dmp.rollout(task.grid)
    on_robot = pi2kcca.Optimizer(task.dmp, robot.cost, exploration=task.exploration)
    on_model = pi2kcca.Optimizer(task.dmp, task.cost, exploration=task.exploration)
    # (numpy sums in another order than the optimiser: equal to the rounding of the sum.)
    robot_j, model_j = on_robot.evaluate_mean(), on_model.evaluate_mean()
    assert robot_j == pytest.approx(robot.cost.evaluate(trajectory).sum(), rel=1e-13)
    assert model_j == pytest.approx(task.cost.evaluate(trajectory).sum(), rel=1e-13)
    assert abs(robot_j - model_j) > 1e-6 * model_j


def via_misses_mm(task, seeds=range(20)):
    """The proxy for the model's optimum (it passes its via points exactly on the model): the
    joint-space via configurations on each seed's actual robot; the largest miss per seed."""
    out = []
    for seed in seeds:
        fk = pi2kcca.KinematicsSolver(task.actual_robot(seed).chain)
        out.append(max(1000 * np.linalg.norm(fk.position(v.q) - v.target_position)
                       for v in task.via_points))
    return np.array(out)


@pytest.mark.parametrize("name", ["sawyer-one-via-gap", "scara-two-via-gap"])
def test_the_gap_presets_put_the_models_optimum_centimetre_order_off(name):
    task = pi2kcca.load_task(name)
    assert task.has_actual_robot and task.warm_start == "model"
    misses = via_misses_mm(task)
    # docs/tasks.md reports the range; the median must lie in 5-20 mm, every seed in 1-40 mm.
    assert 5 <= np.median(misses) <= 20, misses
    assert (misses > 1).all() and (misses < 40).all(), misses


# --- the paper's presets are unchanged ------------------------------------------------------------

# sha256 (first 32 hex digits) of each preset's demonstration roll-out cost per step, DMP
# weights, start and end configurations, via configurations and via targets, as float64 bytes:
# computed with the package built from commit f7fd40c (before [robot.actual] existed), on this
# project's build machine (x86-64, GCC 12, -O3).
PAPER_PRESET_HASHES = {
    "sawyer-one-via": "517f85b91260a4813b6ed8a7018a6491",
    "sawyer-one-via-task": "f0821c269ffebf4d4839919091dbd502",
    "scara-one-via": "53fef86c7a8d34e6029faa912b35fb8f",
    "scara-one-via-task": "b9e92fe82884ad88815b6f47a3dbba42",
    "scara-two-via": "9d8ac3951b277021424e5275a53bcf83",
    "scara-two-via-task": "ffbf10e0105b16507e931e9fbd347e5c",
}


def _preset_digest(task) -> str:
    trajectory = task.dmp.rollout(task.grid)
    digest = hashlib.sha256()
    for array in ([task.cost.evaluate(trajectory), task.dmp.weights, task.start_q, task.end_q]
                  + [v.q for v in task.via_points] + [v.target_position for v in task.via_points]):
        digest.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
    return digest.hexdigest()[:32]


@pytest.mark.parametrize("name", sorted(PAPER_PRESET_HASHES))
def test_the_paper_presets_and_their_costs_are_bit_identical(name):
    from test_pi2 import _sanitized

    task = pi2kcca.load_task(name)
    assert not task.has_actual_robot and task.warm_start == "demonstration"
    if _sanitized():
        # The pins hold for the Release build (the first stage of .ci/run checks them); the
        # sanitizers' Debug build at -O1 differs in the last bits. Here: the preset built again
        # from its TOML text, through the other entry point, gives the same bits.
        again = pi2kcca.Task.from_toml(pi2kcca.preset_toml(name))
        assert _preset_digest(again) == _preset_digest(task)
    else:
        assert _preset_digest(task) == PAPER_PRESET_HASHES[name]


def test_the_default_experiment_keeps_the_paper_presets_and_their_twins():
    from pi2kcca.task_files import default_tasks

    assert default_tasks() == ["scara-one-via", "scara-two-via", "sawyer-one-via",
                               "scara-one-via-task", "scara-two-via-task", "sawyer-one-via-task"]
