"""Tests of the tasks module (task files, presets, IK of their points, reports) through Python.

References are independent of the module: the paper's and the kinematics notes' published
numbers, the planar two-link formula of the SCARA, and trajectories built here by hand.
"""

import json
import math
import pickle
import types
from importlib import resources

import numpy as np
import pytest

import pi2kcca

MM = 1e-3
PUBLISHED_MM = 0.1  # the paper's points are given to 0.1 mm
PRESETS = ["sawyer-one-via", "sawyer-one-via-gap", "sawyer-one-via-task", "scara-one-via",
           "scara-one-via-task", "scara-two-via", "scara-two-via-gap", "scara-two-via-task"]


def planar(q1, q2):
    """The SCARA's tool in the plane: a 0.10 m + 0.10 m two-link arm."""
    return np.array(
        [
            0.1 * math.cos(q1) + 0.1 * math.cos(q1 + q2),
            0.1 * math.sin(q1) + 0.1 * math.sin(q1 + q2),
            0.0,
        ]
    )


def edit(text, old, new):
    """text with the one occurrence of old replaced (fails if there is none, or several)."""
    assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
    return text.replace(old, new)


def still(task, q):
    """A hand-built trajectory holding q at every step, with no motion."""
    n_steps, n = task.grid.n_steps, task.n_joints
    zeros = np.zeros((n_steps, n))
    return types.SimpleNamespace(
        positions=np.tile(np.asarray(q, float), (n_steps, 1)),
        velocities=zeros.copy(),
        accelerations=zeros.copy(),
        forcing=zeros.copy(),
    )


@pytest.fixture(scope="module")
def tasks():
    return {name: pi2kcca.load_task(name) for name in PRESETS}


# --- Presets -----------------------------------------------------------------------------------


def test_presets_are_the_package_data_files():
    assert pi2kcca.task_names() == PRESETS
    data = resources.files("pi2kcca") / "data" / "tasks"
    for name in PRESETS:
        assert (data / f"{name}.toml").read_text() == pi2kcca.preset_toml(name)
    with pytest.raises(ValueError, match="unknown preset task 'scara-three-via'; the presets are"):
        pi2kcca.preset_toml("scara-three-via")


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_loads_and_its_ik_reproduces_the_cartesian_points(tasks, name):
    task = tasks[name]
    assert task.name == name and task.description and "\n" not in task.description
    assert task.toml == pi2kcca.preset_toml(name)
    assert (task.iterations, task.repeats) == (80, 20)  # the paper's protocol
    assert task.exploration > 0
    solver = pi2kcca.KinematicsSolver(task.chain)
    assert task.chain.within_limits(task.start_q) and task.chain.within_limits(task.end_q)
    assert np.linalg.norm(solver.position(task.start_q) - task.start_position) / MM < PUBLISHED_MM
    assert np.linalg.norm(solver.position(task.end_q) - task.end_position) / MM < PUBLISHED_MM
    assert task.via_points
    assert len(task.cost.via_points) == len(task.via_points)
    for via, cost_via in zip(task.via_points, task.cost.via_points):
        assert via.position is not None
        assert np.linalg.norm(solver.position(via.q) - via.position) / MM < PUBLISHED_MM
        assert task.chain.within_limits(via.q)
        assert via.step == task.grid.index_of(via.time)
        if task.cost_space == "joint":
            np.testing.assert_array_equal(cost_via.position, via.q)  # the cost's y_v
        else:
            np.testing.assert_array_equal(cost_via.position, via.position)  # the tool's target
    if task.cost_space == "joint":
        assert isinstance(task.cost, pi2kcca.ViaPointCost)
        np.testing.assert_array_equal(task.cost.goal, task.end_q)
    else:
        assert isinstance(task.cost, pi2kcca.TaskSpaceCost)
        np.testing.assert_array_equal(task.cost.end_position, task.end_position)


@pytest.mark.parametrize("name", PRESETS)
def test_demonstration_dmp_reproduces_start_and_end(tasks, name):
    # The DMP starts exactly at start_q; at t = tau its phase is down to 1% (alpha_x = ln 100)
    # and the fit reproduces the minimum-jerk demonstration there to within 1e-3 rad (or m).
    task = tasks[name]
    dmp = task.dmp
    np.testing.assert_array_equal(dmp.y0, task.start_q)
    np.testing.assert_array_equal(dmp.goal, task.end_q)
    demo = task.demonstration
    assert demo.positions.shape == (task.grid.n_steps, task.n_joints)
    assert demo.joint_names == task.joint_names
    out = dmp.rollout(task.grid)
    np.testing.assert_allclose(out.positions[0], task.start_q, atol=1e-12)
    np.testing.assert_allclose(out.positions[-1], task.end_q, atol=1e-3)
    report = task.evaluate(out)
    assert report.cost == pytest.approx(task.cost.total(out), rel=1e-12)
    assert all(e > 10.0 for e in report.via_errors_mm)  # the demonstration misses the via points
    assert report.end_error_mm < 1.0
    assert report.joint_limit_violations == [] and report.velocity_limit_violations == []


def test_paper_numbers(tasks):
    for name in ("scara-one-via", "scara-two-via"):
        task = tasks[name]
        np.testing.assert_array_equal(task.start_q, [0.0, 0.0, 0.0])  # Section 5.1
        np.testing.assert_array_equal(task.end_q, [0.7068, 1.1796, 0.0])
        np.testing.assert_allclose(task.start_position, [0.20, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(task.end_position, [0.045, 0.16, 0.0], atol=0.51 * MM)
        assert task.joint_names == ["q1", "q2", "q3"] and task.grid.n_steps == 501
    assert [v.time for v in tasks["scara-one-via"].via_points] == [1.8]
    two = tasks["scara-two-via"]
    assert [v.time for v in two.via_points] == [1.8, 3.6]  # Section 5.2
    np.testing.assert_allclose(two.via_points[0].position, [0.182, 0.081, 0.0], atol=1e-15)
    np.testing.assert_allclose(two.via_points[1].position, [0.120, 0.135, 0.0], atol=1e-15)
    # Their joint-space images on the q2 > 0 branch, from the kinematics notes (4 decimals).
    np.testing.assert_allclose(two.via_points[0].q, [0.3299, 0.1777, 0.0], atol=1e-4)
    np.testing.assert_allclose(two.via_points[1].q, [0.4003, 0.8876, 0.0], atol=1e-4)


def test_sawyer_task_has_six_joints(tasks):
    task = tasks["sawyer-one-via"]
    assert task.n_joints == 6 and task.start_q.shape == (6,)
    assert task.joint_names == [f"right_j{j}" for j in range(6)]
    assert "right_j6" in task.chain.fixed_joints
    assert task.robot.name == "sawyer"
    np.testing.assert_allclose(task.start_position, [0.697, 0.159, 0.514], atol=1e-15)
    np.testing.assert_allclose(task.end_position, [0.300, -0.569, -0.065], atol=1e-15)
    (via,) = task.via_points
    assert via.time == 1.2
    np.testing.assert_allclose(via.position, [0.840, -0.248, 0.595], atol=1e-15)


def test_tasks_pickle_for_worker_processes(tmp_path):
    (tmp_path / "t.toml").write_text(
        edit(pi2kcca.preset_toml("scara-one-via"), 'name = "scara-one-via"\n', "")
    )
    for task in (pi2kcca.load_task("sawyer-one-via"), pi2kcca.load_task(tmp_path / "t.toml")):
        copy = pickle.loads(pickle.dumps(task))
        assert (copy.name, copy.source, copy.toml) == (task.name, task.source, task.toml)
        np.testing.assert_array_equal(copy.via_points[0].q, task.via_points[0].q)
        np.testing.assert_array_equal(copy.dmp.weights, task.dmp.weights)


def test_dmp_is_a_copy(tasks):
    task = tasks["scara-one-via"]
    dmp = task.dmp
    dmp.weights = np.zeros_like(dmp.weights)
    assert np.any(task.dmp.weights != 0.0)


# --- Task files --------------------------------------------------------------------------------


def test_an_edited_copy_of_a_preset_loads(tmp_path):
    text = pi2kcca.preset_toml("scara-one-via")
    text = edit(text, 'name = "scara-one-via"\n', "")
    text = edit(text, "time = 1.8", "time = 2.5")
    text = edit(text, "exploration = 300.0", "exploration = 50")  # an integer is a number too
    path = tmp_path / "my-task.toml"
    path.write_text(text)
    for task in (
        pi2kcca.load_task(path),
        pi2kcca.load_task(str(path)),
        pi2kcca.Task.from_file(path),
    ):
        assert task.name == "my-task"  # the file's stem, since the name was removed
        assert task.source == str(path)
        assert [(v.time, v.step) for v in task.via_points] == [(2.5, 250)]
        assert task.cost.via_steps == [250]
        assert task.exploration == 50.0
        assert task.toml == text


def test_joint_space_via_points_and_units():
    text = pi2kcca.preset_toml("scara-two-via")
    text = edit(text, "position_cm = [18.2, 8.1, 0.0]", "q = [0.3, 0.2, 0.1]")
    text = edit(text, "position_cm = [12.0, 13.5, 0.0]", "position_mm = [120, 135, 0]")
    task = pi2kcca.Task.from_toml(text)
    first, second = task.via_points
    assert first.position is None
    np.testing.assert_array_equal(first.q, [0.3, 0.2, 0.1])
    np.testing.assert_allclose(first.target_position, planar(0.3, 0.2), atol=1e-12)
    np.testing.assert_allclose(second.position, [0.12, 0.135, 0.0], atol=1e-15)
    np.testing.assert_allclose(second.q, [0.4003, 0.8876, 0.0], atol=1e-4)


def test_relative_paths_are_resolved_against_the_files_folder(tmp_path):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "arm.urdf").write_text(pi2kcca.builtin_robot_urdf("scara"))
    text = edit(
        pi2kcca.preset_toml("scara-one-via"), 'builtin = "scara"', 'urdf = "robots/arm.urdf"'
    )
    (tmp_path / "task.toml").write_text(text)
    assert pi2kcca.load_task(tmp_path / "task.toml").robot.name == "scara"
    assert pi2kcca.Task.from_toml(text, base_dir=str(tmp_path)).robot.name == "scara"
    with pytest.raises(ValueError, match="/nowhere/robots/arm.urdf"):
        pi2kcca.Task.from_toml(text, base_dir="/nowhere")


def test_a_recorded_demonstration(tmp_path):
    # A recording at 50 Hz with a header, resampled to the task's dt; the DMP fitted to it is
    # anchored at the task's start and end.
    t = np.linspace(0.0, 5.0, 251)
    s = t / 5.0
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rows = np.column_stack([t, 0.6 * shape, 1.0 * shape, 0 * t])
    np.savetxt(tmp_path / "demo.csv", rows, delimiter=",", header="time,q1,q2,q3", comments="")
    text = edit(
        pi2kcca.preset_toml("scara-one-via"),
        'type = "minimum_jerk"',
        'type = "csv"\npath = "demo.csv"',
    )
    (tmp_path / "task.toml").write_text(text)
    task = pi2kcca.load_task(tmp_path / "task.toml")
    assert task.demonstration.positions[-1, 0] == pytest.approx(0.6, abs=1e-9)
    np.testing.assert_array_equal(task.dmp.goal, [0.7068, 1.1796, 0.0])
    # Too short a recording for the movement's duration.
    np.savetxt(
        tmp_path / "demo.csv", rows[:101], delimiter=",", header="time,q1,q2,q3", comments=""
    )
    with pytest.raises(ValueError, match=r"lasts 2 s .* but \[movement\] duration is 5 s"):
        pi2kcca.load_task(tmp_path / "task.toml")


# --- Reports -----------------------------------------------------------------------------------


def test_a_trajectory_through_the_joint_via_point_has_no_error_there(tasks):
    task = tasks["scara-two-via"]
    first, second = task.via_points
    trajectory = still(task, task.end_q)
    trajectory.positions[first.step] = first.q
    report = task.evaluate(trajectory)
    assert report.via_errors_mm[0] < 1e-3  # IK reached the point to 1e-6 m
    assert report.end_error_mm < 1e-9
    # Missed by the whole distance from the end point, by the planar formula.
    expected = np.linalg.norm(planar(0.7068, 1.1796) - second.position) / MM
    assert report.via_errors_mm[1] == pytest.approx(expected, abs=1e-6)
    # Eq. (17) by hand: nothing but the squared joint error at the second via point.
    assert report.cost == pytest.approx(1e11 * np.sum((task.end_q - second.q) ** 2), rel=1e-12)
    assert report.cost_breakdown["via"] == pytest.approx(report.cost, rel=1e-12)
    assert report.cost_breakdown["acceleration"] == 0.0
    assert report.joint_limit_violations == [] and report.velocity_limit_violations == []


def test_joint_space_via_errors_come_from_the_fk_of_the_target():
    text = edit(
        pi2kcca.preset_toml("scara-one-via"),
        "position_cm = [18.2, 8.1, 0.0]",
        "q = [0.3, 0.5, 0.0]",
    )
    task = pi2kcca.Task.from_toml(text)
    delta = 0.01
    trajectory = still(task, task.end_q)
    trajectory.positions[task.via_points[0].step] = [0.3 + delta, 0.5, 0.0]
    trajectory.positions[-1] = [0.7068, 1.1796 - delta, 0.0]
    report = task.evaluate(vars(trajectory))  # a dict works too
    # Turning q1 by delta moves the tip along a chord of its circle about the base; turning q2
    # moves it along a chord of link 2's circle about the elbow.
    radius = np.linalg.norm(planar(0.3, 0.5))
    assert report.via_errors_mm[0] == pytest.approx(2 * radius * math.sin(delta / 2) / MM, abs=1e-9)
    assert report.end_error_mm == pytest.approx(2 * 0.1 * math.sin(delta / 2) / MM, abs=1e-9)


def test_limit_violations_are_reported(tasks):
    task = tasks["scara-one-via"]  # q1, q2 in [-2.5, 2.5] rad, 3 rad/s; q3 6 rad/s
    trajectory = still(task, task.end_q)
    trajectory.positions[100:151, 1] = 2.5 + 0.001 * np.arange(51)  # 1.00 s .. 1.50 s
    trajectory.positions[300, 0] = -2.7
    trajectory.velocities[400, 2] = -7.0
    report = task.evaluate(trajectory)
    upper, lower = report.joint_limit_violations
    assert (upper.joint, upper.kind, upper.unit) == ("q2", "upper", "rad")
    assert upper.start_time == pytest.approx(1.01)  # exactly at the limit is allowed
    assert upper.end_time == pytest.approx(1.5) and upper.time == pytest.approx(1.5)
    assert upper.value == pytest.approx(2.55) and upper.limit == 2.5
    assert upper.excess == pytest.approx(0.05)
    assert (lower.joint, lower.kind, lower.time) == ("q1", "lower", pytest.approx(3.0))
    assert str(lower) == "q1 below its lower limit -2.5 rad by 0.2 rad at 3 s"
    (fast,) = report.velocity_limit_violations
    assert (fast.joint, fast.kind, fast.value, fast.limit, fast.excess) == (
        "q3",
        "velocity",
        -7.0,
        -6.0,
        1.0,
    )
    assert fast.time == pytest.approx(4.0)
    # The same records in the JSON report, which json.dumps takes as it is.
    data = json.loads(json.dumps(report.to_dict()))
    assert [v["joint"] for v in data["joint_limit_violations"]] == ["q2", "q1"]
    assert data["velocity_limit_violations"][0]["excess"] == 1.0
    assert data["cost"] == report.cost and len(data["via_errors_mm"]) == 1
    assert set(data["cost_breakdown"]) == {"acceleration", "forcing", "via", "end", "limits",
                                           "total"}
    assert "q3 faster than its velocity limit 6 rad/s by 1 rad/s at 4 s" in str(report)


def test_end_effector_path(tasks):
    task = tasks["sawyer-one-via"]
    out = task.dmp.rollout(task.grid)
    path = task.end_effector_path(out)
    assert path.shape == (task.grid.n_steps, 3)
    np.testing.assert_allclose(path[0], task.start_position, atol=1e-6)  # the IK tolerance
    np.testing.assert_array_equal(task.end_effector_path(out.positions), path)
    with pytest.raises(ValueError, match=r"joint positions must have shape \(any, 6\)"):
        task.end_effector_path(np.zeros((5, 3)))


def test_bad_trajectories_are_refused(tasks):
    task = tasks["scara-one-via"]
    trajectory = still(task, task.end_q)
    trajectory.accelerations = np.zeros((10, 3))
    with pytest.raises(ValueError, match=r"trajectory accelerations must have shape \(501, 3\)"):
        task.evaluate(trajectory)
    with pytest.raises(ValueError, match="must be a pi2kcca.Trajectory or have 'positions'"):
        task.evaluate(42)


# --- Bad input ---------------------------------------------------------------------------------

BAD_INPUT = [
    # (preset, old, new, message pattern)
    (
        "scara-one-via",
        "time = 1.8",
        "time = 6.0",
        r"edited.toml:\d+: \[\[via\]\] 1 time 6 s is outside the movement \[0, 5\] s",
    ),
    (
        "scara-one-via",
        "dt = 0.01",
        "",
        r"edited.toml:16: \[movement\] is missing the key 'dt' \(the time step, s\)",
    ),
    (
        "scara-one-via",
        "duration = 5.0",
        "duraton = 5.0",
        r"edited.toml:17: unknown key 'duraton' in \[movement\]; did you mean 'duration'\?",
    ),
    (
        "scara-two-via",
        "[learning]",
        "[learnings]",
        r"unknown key 'learnings' at the top level; did you mean 'learning'\?",
    ),
    (
        "scara-one-via",
        "duration = 5.0",
        'duration = "5"',
        r"\[movement\] duration must be a number, got a string",
    ),
    (
        "scara-one-via",
        "[dmp]\nn_basis = 10",
        "[dmp]\nn_basis = [10]",
        r"\[dmp\] n_basis must be a whole number \(an integer\), got an array",
    ),
    (
        "scara-one-via",
        'builtin = "scara"',
        'builtin = "puma"',
        r"unknown built-in robot 'puma'; the built-in robots are: sawyer, scara",
    ),
    (
        "scara-one-via",
        "position_cm = [18.2, 8.1, 0.0]",
        "position_cm = [30.0, 0.0, 0.0]",
        r"\[\[via\]\] 1 position \(0.3, 0, 0\) m is out of reach: .* stayed 100.000 mm from",
    ),
    (
        "scara-one-via",
        "format_version = 1",
        "format_version = 2",
        r"edited.toml:\d+: format_version 2 is not supported",
    ),
    (
        "scara-one-via",
        "format_version = 1",
        'format_version = "1"',
        r"format_version must be an integer \(format_version = 1\), got a string",
    ),
    (
        "scara-one-via",
        "q = [0.7068, 1.1796, 0.0]",
        "q = [0.7068, 1.1796]",
        r"\[end\] q must have 3 entries, one per joint \(q1, q2, q3\), got 2",
    ),
    (
        "scara-one-via",
        "[movement]\nduration = 5.0  # s, our choice\ndt = 0.01",
        "",
        r"the file has no \[movement\] section",
    ),
    (
        "scara-one-via",
        "dt = 0.01",
        "dt = 0.01\n[movement.extra]",
        r"unknown key 'extra' in \[movement\]",
    ),
    ("scara-one-via", "dt = 0.01", "dt = = 0.01", r"edited.toml:18:\d+: TOML syntax error"),
]


@pytest.mark.parametrize("preset, old, new, message", BAD_INPUT)
def test_bad_task_files_give_clear_errors(preset, old, new, message):
    text = edit(pi2kcca.preset_toml(preset), old, new)
    with pytest.raises(ValueError, match=message) as error:
        pi2kcca.Task.from_toml(text, source="edited.toml")
    assert str(error.value).startswith("edited.toml")


def test_load_task_of_neither_a_preset_nor_a_file():
    with pytest.raises(
        ValueError,
        match=r"unknown task 'scara-three-via': it is neither a preset "
        r"\(sawyer-one-via, sawyer-one-via-gap, sawyer-one-via-task, scara-one-via, "
        r"scara-one-via-task, scara-two-via, scara-two-via-gap, scara-two-via-task\)",
    ):
        pi2kcca.load_task("scara-three-via")


def test_errors_name_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text(edit(pi2kcca.preset_toml("sawyer-one-via"), "tip_link", "tip_lnk"))
    with pytest.raises(
        ValueError,
        match=rf"^{path}:\d+: unknown key 'tip_lnk' in \[robot\]; "
        r"did you mean 'tip_link'\?",
    ):
        pi2kcca.load_task(path)


# --- The learning defaults ---------------------------------------------------------------------


@pytest.mark.parametrize("name", PRESETS)
def test_pi2_learns_each_preset_with_its_exploration(tasks, name):
    # The [learning] exploration of each preset is a working default: plain PI^2 with it cuts
    # the noise-free cost by more than half within the task's 80 iterations.
    task = tasks[name]
    optimizer = pi2kcca.Optimizer(
        task.dmp, task.cost, algorithm="pi2", exploration=task.exploration, seed=1
    )
    first = optimizer.evaluate_mean()
    optimizer.run(task.iterations)
    assert optimizer.evaluate_mean() < 0.5 * first
