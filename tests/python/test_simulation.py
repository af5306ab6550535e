"""The MuJoCo simulation (pi2kcca.simulation): real MuJoCo, no mocks (docs/simulation.md)."""

import json
import os
import subprocess
import sys

import mujoco  # the [simulation] extra: CI installs it
import numpy as np
import pi2kcca
import pytest
from pi2kcca import cli
from pi2kcca.evaluators import MujocoEvaluator
from pi2kcca.runs import learn
from pi2kcca.simulation import Controller, Simulator, simulate

G = 9.81


@pytest.fixture(scope="module")
def scara():
    return pi2kcca.load_task("scara-two-via")


@pytest.fixture(scope="module")
def sawyer():
    return pi2kcca.load_task("sawyer-one-via")


def _hold(task, q):
    """A trajectory that stays at q (N, n)."""
    n_steps, n = task.grid.n_steps, task.n_joints
    return {"positions": np.tile(q, (n_steps, 1)), "velocities": np.zeros((n_steps, n)),
            "accelerations": np.zeros((n_steps, n))}


def tool_frames_agree(sim, task, chain, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """At 5 random joint readings q within the task's limits: MuJoCo's tool frame must be the
    forward kinematics of ``chain`` (to 1e-9). Returns (q, MuJoCo's tool position) of each."""
    solver = pi2kcca.KinematicsSolver(chain)
    data = mujoco.MjData(sim.model)
    site = sim.model.site("tip").id
    rng = np.random.default_rng(seed)
    lower, upper = np.asarray(task.chain.lower_limits), np.asarray(task.chain.upper_limits)
    out = []
    for _ in range(5):
        q = rng.uniform(lower, upper)
        data.qpos[:] = q
        mujoco.mj_kinematics(sim.model, data)
        pose = np.asarray(solver.forward_kinematics(q))
        np.testing.assert_allclose(data.site_xpos[site], pose[:3, 3], atol=1e-9)
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), pose[:3, :3], atol=1e-9)
        out.append((q, data.site_xpos[site].copy()))
    return out


@pytest.mark.parametrize("name", ["scara-two-via", "sawyer-one-via"])
def test_mujoco_model_has_our_kinematics(name):
    # MuJoCo's URDF import with the locked joint welded: its body frames must be our FK's.
    task = pi2kcca.load_task(name)
    tool_frames_agree(Simulator(task), task, task.chain, 0)


@pytest.mark.parametrize("name", ["scara-two-via", "sawyer-one-via"])
def test_demonstration_is_tracked_and_reported_like_task_report(name):
    task = pi2kcca.load_task(name)
    movement = task.dmp.rollout(task.grid)
    report = simulate(task, movement)
    reference = task.evaluate(movement)
    # Tracking within 0.1 mm everywhere, so the via and end errors, measured the same way on
    # the tracked joints, agree with TaskReport's within it.
    assert report.max_tracking_error_mm < 0.1
    assert max(report.via_tracking_errors_mm) <= report.max_tracking_error_mm
    assert report.end_tracking_error_mm <= report.max_tracking_error_mm
    np.testing.assert_allclose(report.via_errors_mm, reference.via_errors_mm, atol=0.1)
    assert abs(report.end_error_mm - reference.end_error_mm) < 0.2
    assert report.within_effort_limits and not report.velocity_limit_violations
    # The cost of the tracked motion is Eq. (17) of nearly the same motion.
    assert report.cost == pytest.approx(reference.cost, rel=0.01)
    d = report.to_dict()
    json.dumps(d)
    assert [j["joint"] for j in d["joints"]] == list(task.joint_names)
    assert "SimulationReport(cost=" in repr(report)
    assert "via point 1:" in report.summary()


def test_scara_holding_a_pose_needs_no_torque(scara):
    # Gravity acts along the SCARA's joint axes (q1, q2, q3): holding still takes no torque.
    report = simulate(scara, _hold(scara, scara.start_q))
    assert max(report.peak_torques) < 1e-9
    assert report.max_tracking_error_mm < 1e-9


def test_sawyer_holding_a_pose_needs_its_gravity_torques(sawyer):
    # The torque that holds the Sawyer still is its gravity torque, sum_i J_com,i^T m_i g,
    # formed here from our FK and Jacobians and the URDF's masses and centres of mass
    # (dynamics.md), independently of MuJoCo.
    q = sawyer.start_q
    solver = pi2kcca.KinematicsSolver(sawyer.chain)
    com = {"right_l0": (5.3213, [0.024366, 0.010969, 0.14363]),
           "right_l1": (4.505, [-0.0030849, -0.026811, 0.092521]),
           "right_l2": (1.745, [-0.00016044, -0.014967, 0.13582]),
           "right_l3": (2.5097, [-0.0048135, -0.0281, -0.084154]),
           "right_l4": (1.1136, [-0.0018844, 0.0069001, 0.1341]),
           "right_l5": (1.5625, [0.0061133, -0.023697, 0.076416]),
           "right_l6": (0.3292, [-8.0726e-06, 0.0085838, -0.0049566])}
    tau = np.zeros(6)
    for link, (mass, c) in com.items():
        pose = np.asarray(solver.forward_kinematics(q, link))
        jac = np.asarray(solver.jacobian(q, link))
        r = pose[:3, :3] @ np.asarray(c)
        # The velocity of the centre of mass: v + w x r.
        j_com = jac[:3] - np.cross(r, jac[3:].T).T
        tau += j_com.T @ np.array([0.0, 0.0, mass * G])
    report = simulate(sawyer, _hold(sawyer, q))
    # Friction (5 N m per joint in the URDF) may carry part of a static load: MuJoCo's
    # frictionloss is a constraint; the tolerance says how much the model leaves to it.
    np.testing.assert_allclose(report.peak_torques, np.abs(tau), atol=0.05)
    assert report.max_tracking_error_mm < 0.01


def test_saturation_clamps_to_the_effort_limits_and_reports_violations(sawyer):
    # Six times faster than the demonstration: the torques it needs break the wrist's 9 N m.
    movement = sawyer.dmp.rollout(sawyer.grid)
    n_steps = sawyer.grid.n_steps
    index = np.minimum(6 * np.arange(n_steps), n_steps - 1)
    moving = (6 * np.arange(n_steps) < n_steps)[:, None]
    fast = {"positions": np.asarray(movement.positions)[index],
            "velocities": 6 * np.asarray(movement.velocities)[index] * moving,
            "accelerations": 36 * np.asarray(movement.accelerations)[index] * moving}
    free = simulate(sawyer, fast)
    assert free.torque_violations
    v = free.torque_violations[0]
    assert v.excess == pytest.approx(abs(v.value) - v.limit) and v.excess > 0
    assert "beyond its effort limit" in v.describe()
    clamped = simulate(sawyer, fast, Controller(saturate=True))
    assert all(p <= e + 1e-9 for p, e in zip(clamped.peak_torques, clamped.effort_limits))
    assert not clamped.torque_violations


def test_bad_input_is_refused_naming_it(scara):
    with pytest.raises(ValueError, match=r"positions must be \(501, 3\)"):
        simulate(scara, {"positions": np.zeros((5, 3)), "velocities": np.zeros((5, 3)),
                         "accelerations": np.zeros((5, 3))})
    bad = _hold(scara, scara.start_q)
    bad["velocities"][3, 1] = np.nan
    with pytest.raises(ValueError, match="velocities must be finite"):
        simulate(scara, bad)
    with pytest.raises(ValueError, match="frequency_hz must be a finite number > 0"):
        Controller(frequency_hz=-1.0)
    with pytest.raises(ValueError, match="too high for the timestep"):
        Controller(frequency_hz=100.0)
    with pytest.raises(ValueError, match="whole multiple"):
        Simulator(scara, Controller(timestep=0.003))


def test_learning_in_the_loop_is_deterministic_and_lowers_the_cost(scara):
    a = learn(scara, "pi2", iterations=4, seed=3, evaluator=MujocoEvaluator(scara, threads=2))
    b = learn(scara, "pi2", iterations=4, seed=3, evaluator=MujocoEvaluator(scara, threads=1))
    np.testing.assert_array_equal(a.final_weights, b.final_weights)
    assert a.learning_curve == b.learning_curve
    assert len(a.learning_curve) == 5 and a.evaluator == "mujoco"
    assert a.learning_curve[-1] < a.learning_curve[0]
    # The run's record holds the simulation of its final movement.
    assert a.measured["via_errors_mm"] == pytest.approx(
        simulate(scara, scara.dmp.rollout(scara.grid, a.final_weights)).via_errors_mm)
    # The batch's costs are those of one simulation each, and the curve's first value is the
    # demonstration's simulated cost.
    sim = Simulator(scara)
    w = np.stack([scara.dmp.weights, a.final_weights])
    costs = sim.costs(w)
    one = sim.simulate(scara.dmp.rollout(scara.grid, a.final_weights))
    assert costs[1] == pytest.approx(one.cost, rel=1e-12)
    assert a.learning_curve[0] == costs[0] and a.learning_curve[-1] == costs[1]


def test_cli_run_with_mujoco_then_simulate(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", "scara-two-via", "--evaluator", "mujoco", "--iterations", "2",
                     "--algorithm", "pi2", "--output", str(out)]) == 0
    record = json.loads((out / "run.json").read_text())
    assert record["evaluator"] == "mujoco" and len(record["learning_curve"]) == 3
    assert (out / "dmp.json").is_file() and (out / "trajectory.json").is_file()
    capsys.readouterr()
    assert cli.main(["simulate", str(out)]) == 0
    text = capsys.readouterr().out
    assert "via point 2:" in text and "peak torques:" in text
    saved = json.loads((out / "simulation.json").read_text())
    assert saved["via_errors_mm"] == pytest.approx(record["measured"]["via_errors_mm"])


def test_cli_simulate_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    assert cli.main(["simulate", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is not a run folder: it has no run.json" in err


def test_reproduce_simulate_adds_the_simulated_figures_to_the_report(tmp_path):
    out = tmp_path / "results"
    assert cli.main(["reproduce", "--tasks", "scara-two-via", "--algorithms", "pi2",
                     "--repeats", "1", "--iterations", "2", "--workers", "1", "--simulate",
                     "--output", str(out), "--quiet"]) == 0
    results = json.loads((out / "results.json").read_text())
    simulated = results["simulation"]["scara-two-via"]["pi2"]
    assert len(simulated["via_errors_mm"]) == 2
    report = (out / "report.md").read_text()
    assert "## Simulated execution (MuJoCo)" in report
    assert f"{simulated['end_error_mm']:.3f}" in report


def test_without_mujoco_simulate_says_what_to_install(tmp_path):
    # A Python in which `import mujoco` fails, as where the extra is not installed.
    code = ("import sys; sys.modules['mujoco'] = None\n"
            "from pi2kcca import cli\n"
            f"sys.exit(cli.main(['simulate', {str(tmp_path)!r}]))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ}, timeout=120, check=False)
    assert done.returncode == 2
    assert "pip install 'pi2kcca[simulation]'" in done.stderr
    assert "Traceback" not in done.stderr


def test_cli_simulate_refuses_a_bad_frequency(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "run.json").write_text(json.dumps({"task": "scara-two-via"}))
    pi2kcca.load_task("scara-two-via").dmp.save(str(out / "dmp.json"))
    assert cli.main(["simulate", str(out), "--frequency", "nan"]) == 2
    assert "frequency_hz must be a finite number > 0, got nan" in capsys.readouterr().err


def test_a_task_file_with_its_own_urdf_is_simulated_from_that_file(tmp_path):
    # The robot of a task file may be a URDF beside it: the simulation reads that file.
    (tmp_path / "robots").mkdir()
    heavy = pi2kcca.builtin_robot_urdf("scara").replace('<mass value="0.5"/>',
                                                        '<mass value="5.0"/>')
    (tmp_path / "robots" / "arm.urdf").write_text(heavy)
    text = pi2kcca.preset_toml("scara-two-via").replace('builtin = "scara"',
                                                       'urdf = "robots/arm.urdf"')
    (tmp_path / "arm.toml").write_text(text)
    task = pi2kcca.load_task(str(tmp_path / "arm.toml"))
    sim = Simulator(task)
    assert sim.model.body("link1").mass[0] == pytest.approx(5.0)
    movement = task.dmp.rollout(task.grid)
    heavier = sim.simulate(movement).peak_torques[0]
    assert heavier > 1.2 * simulate(pi2kcca.load_task("scara-two-via"), movement).peak_torques[0]


def test_cli_simulate_finds_the_task_as_animate_does(tmp_path, capsys):
    # An edited copy of a preset that kept its name: simulate must not take the preset for it
    # (it did, by the name in run.json); --task names the file.
    source = pi2kcca.preset_toml("scara-one-via")
    assert source.count("exploration = 300.0") == 1
    toml = tmp_path / "t.toml"
    toml.write_text(source.replace("exploration = 300.0", "exploration = 301.0"))
    out = tmp_path / "run"
    assert cli.main(["run", str(toml), "--algorithm", "pi2", "--iterations", "1",
                     "--no-figures", "--quiet", "--output", str(out)]) == 0
    capsys.readouterr()
    assert cli.main(["simulate", str(out)]) == 2
    assert "is not that preset" in capsys.readouterr().err
    assert cli.main(["simulate", str(out), "--task", str(toml)]) == 0


@pytest.mark.parametrize("other, refused", [
    ("scara-two-via", True),  # the same joints and basis: was scored against it silently
    ("sawyer-one-via", True),  # other joints: the error named the run's task, not this one
    ("scara-one-via", False),  # the run's own task
])
def test_cli_simulate_and_animate_refuse_a_task_of_another_name(tmp_path, capsys, other,
                                                                refused):
    # issue 27: `simulate RUN --task OTHER` named the wrong task in its error, or scored a run
    # of scara-one-via against scara-two-via, whose joints and basis are the same.
    out = tmp_path / "run"
    assert cli.main(["run", "scara-one-via", "--algorithm", "pi2", "--iterations", "1",
                     "--no-figures", "--quiet", "--output", str(out)]) == 0
    capsys.readouterr()
    message = (f"pi2kcca: error: --task {other} is the task '{other}', but this run is of the "
               "task 'scara-one-via' (its run.json): give 'scara-one-via' or its task file (a "
               "task of another name is accepted only with the same content)\n")
    for command in (["simulate", str(out)], ["animate", str(out), "--fps", "1"]):
        status = cli.main([*command, "--task", other])
        err = capsys.readouterr().err
        assert (status, err) == ((2, message) if refused else (0, "")), (command, err)
    assert (out / "simulation.json").exists() != refused
