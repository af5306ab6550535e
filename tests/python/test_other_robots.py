"""Other people's robots (issue 27 item 21; docs/robots.md, "Other people's robots"): the KUKA
LBR iiwa and the Franka Panda of pybullet_data, URDFs nobody here wrote, taken through what a
user does with their own robot: a task file, the chain, FK and IK, learning to success, an
animation and the MuJoCo simulation. pybullet is the independent reference (its own URDF parser,
forward kinematics and inverse dynamics). And every URDF of pybullet_data through our loader.

pybullet is in the [test] extra; without it these tests fail (they are not skipped), saying so.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pi2kcca
import PIL.Image
import pytest
from pi2kcca.animation import animate
from pi2kcca.runs import learn, policy_trajectory
from pi2kcca.simulation import simulate

try:
    import pybullet
    import pybullet_data
except ImportError:
    pybullet = pybullet_data = None

MISSING = ("pybullet is not installed: these tests take the robots of its pybullet_data "
           "through pi2kcca; install the test extra: pip install -e '.[test]'")

# Each robot: its URDF in pybullet_data, the chain (the last joint turns about the axis the
# tip's origin lies on, so it moves no position and is locked, as the Sawyer's right_j6), and a
# via point about 90 mm from the minimum-jerk demonstration at 1.5 s (our choice: within reach,
# off the demonstration's path, so that learning has something to do).
ROBOTS = {
    "iiwa": dict(urdf="kuka_iiwa/model.urdf", base="lbr_iiwa_link_0", tip="lbr_iiwa_link_7",
                 locked="lbr_iiwa_joint_7", via_mm=[600.0, 300.0, 650.0]),
    "panda": dict(urdf="franka_panda/panda.urdf", base="panda_link0", tip="panda_hand",
                  locked="panda_joint7", via_mm=[600.0, 300.0, 520.0]),
}
START_Q = [0.0, 0.5, 0.0, -1.2, 0.0, 1.0]  # inside both arms' limits (the Panda's q4 < 0)
END_Q = [0.8, 0.7, 0.0, -1.0, 0.0, 1.2]
ITERATIONS = 200  # the budget; both learn in 60-80 (seed 0), well under a second or two


@pytest.fixture(scope="module")
def data_path() -> Path:
    if pybullet_data is None:
        pytest.fail(MISSING)
    return Path(pybullet_data.getDataPath())


def task_toml(name: str, data: Path) -> str:
    r = ROBOTS[name]
    return f'''format = "pi2kcca.task"
format_version = 1
name = "{name}-one-via"
[robot]
urdf = "{(data / r['urdf']).as_posix()}"
base_link = "{r['base']}"
tip_link = "{r['tip']}"
fixed_joints = {{ {r['locked']} = 0.0 }}
[movement]
duration = 3.0
dt = 0.01
[start]
q = {START_Q}
[end]
q = {END_Q}
[[via]]
time = 1.5
position_mm = {r['via_mm']}
[cost]
space = "task"
[demonstration]
type = "minimum_jerk"
[learning]
iterations = {ITERATIONS}
exploration = 1000.0
'''


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request, data_path, tmp_path_factory):
    """(name, task loaded from a task file in a temporary folder)."""
    folder = tmp_path_factory.mktemp(request.param)
    path = folder / f"{request.param}.toml"
    path.write_text(task_toml(request.param, data_path))
    return request.param, pi2kcca.load_task(str(path))


@pytest.fixture(scope="module")
def learned(robot):
    name, task = robot
    record = learn(task, "pi2_cma_kcca", seed=0, until_success=True)
    return record, policy_trajectory(task, np.asarray(record.final_weights))


@pytest.fixture(scope="module")
def bullet(robot, data_path):
    """pybullet (DIRECT, no window) with the same URDF, fixed base at the origin, gravity -z."""
    name, _ = robot
    client = pybullet.connect(pybullet.DIRECT)
    pybullet.setGravity(0, 0, -9.81, physicsClientId=client)
    body = pybullet.loadURDF(str(data_path / ROBOTS[name]["urdf"]), useFixedBase=True,
                             physicsClientId=client)
    yield client, body
    pybullet.disconnect(client)


def _indices(client, body):
    """pybullet's joint index by joint name, link index by link name, and its moving joints."""
    joints, links, moving = {}, {}, []
    for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
        info = pybullet.getJointInfo(body, j, physicsClientId=client)
        joints[info[1].decode()], links[info[12].decode()] = j, j
        if info[2] != pybullet.JOINT_FIXED:
            moving.append(j)
    return joints, links, moving


def test_the_chain_is_the_urdfs(robot, data_path):
    # Joint names and limits, against the URDF read with the standard library's XML parser.
    import xml.etree.ElementTree as ET

    name, task = robot
    root = ET.parse(data_path / ROBOTS[name]["urdf"]).getroot()
    revolute = [j for j in root.iter("joint") if j.get("type") == "revolute"][:7]
    expected = [j.get("name") for j in revolute if j.get("name") != ROBOTS[name]["locked"]]
    chain = task.chain
    assert list(chain.joint_names) == expected
    limits = {j.get("name"): j.find("limit") for j in revolute}
    for k, joint in enumerate(chain.joint_names):
        assert chain.lower_limits[k] == float(limits[joint].get("lower"))
        assert chain.upper_limits[k] == float(limits[joint].get("upper"))
        assert chain.velocity_limits[k] == float(limits[joint].get("velocity"))
    assert chain.link_names[0] == ROBOTS[name]["base"]
    assert chain.link_names[-1] == ROBOTS[name]["tip"]


def test_forward_kinematics_is_pybullets(robot, bullet):
    # Tolerance 1e-6 m and 1e-6 (rotation matrix entries): pybullet passes its link frames
    # through the inertial frames, with rounding near 2e-9 m seen; a wrong axis or origin is
    # off by centimetres.
    _, task = robot
    client, body = bullet
    joints, links, _ = _indices(client, body)
    solver = pi2kcca.KinematicsSolver(task.chain)
    rng = np.random.default_rng(7)
    lower, upper = np.asarray(task.chain.lower_limits), np.asarray(task.chain.upper_limits)
    for _ in range(10):
        q = rng.uniform(lower, upper)
        for joint, value in zip(task.chain.joint_names, q):
            pybullet.resetJointState(body, joints[joint], value, physicsClientId=client)
        for link in task.chain.link_names[1:]:
            state = pybullet.getLinkState(body, links[link], computeForwardKinematics=True,
                                          physicsClientId=client)
            pose = np.asarray(solver.forward_kinematics(q, link))
            rotation = np.asarray(pybullet.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            np.testing.assert_allclose(pose[:3, 3], state[4], atol=1e-6)
            np.testing.assert_allclose(pose[:3, :3], rotation, atol=1e-6)


def test_inverse_kinematics_round_trip(robot):
    # Targets from FK of random configurations inside the limits; IK from a reference 0.3 rad
    # away must reach them (1e-6 m, the default tolerance) inside the limits.
    _, task = robot
    solver = pi2kcca.KinematicsSolver(task.chain)
    rng = np.random.default_rng(3)
    lower, upper = np.asarray(task.chain.lower_limits), np.asarray(task.chain.upper_limits)
    for _ in range(5):
        q = rng.uniform(lower + 0.3, upper - 0.3)
        target = np.asarray(solver.position(q))
        found = np.asarray(solver.inverse_kinematics(target, reference=q + 0.3))
        assert task.chain.within_limits(found)
        np.testing.assert_allclose(solver.position(found), target, atol=1e-6)


def test_learning_reaches_success(robot, learned):
    name, task = robot
    record, trajectory = learned
    success = record.success
    assert success.first_iteration is not None, (
        f"{name}: not within the tolerances after {ITERATIONS} iterations "
        f"(via {success.max_via_error_curve_mm[-1]:.1f} mm, end "
        f"{success.end_error_curve_mm[-1]:.1f} mm)")
    assert record.stopped_at_success == success.first_iteration < ITERATIONS
    # The demonstration misses the via point by far more than the tolerance: learning did it.
    assert success.max_via_error_curve_mm[0] > 50.0
    errors = task.tip_errors(trajectory)
    assert errors.within_tolerances


def test_the_learned_movement_animates(robot, learned, tmp_path):
    name, task = robot
    _, trajectory = learned
    drawn = animate(task, trajectory, tmp_path / f"{name}.gif", fps=2, size=(200, 150))
    assert drawn.view == "3d"  # these arms move out of a horizontal plane
    with PIL.Image.open(drawn.path) as image:
        assert image.size == (200, 150)
        assert image.n_frames == len(drawn.steps) == 7  # 3 s at 2 frames/s, both ends
    (x, y), = drawn.via_pixels
    assert 0 <= x < 200 and 0 <= y < 150


def test_mujoco_simulates_the_learned_movement_without_false_torques(robot, learned, bullet):
    name, task = robot
    _, trajectory = learned
    report = simulate(task, trajectory)
    assert not report.contacts and "no contacts" in report.simulated
    assert report.within_effort_limits, report.summary()
    assert report.within_tolerances, report.summary()
    assert report.max_tracking_error_mm < 1.0, report.summary()
    # Holding the start: MuJoCo's torques are the gravity torques pybullet's inverse dynamics
    # computes from the same URDF's masses (1e-2 N m: two independent dynamics; a false contact
    # would add tens of N m, issue 27).
    client, body = bullet
    joints, _, moving = _indices(client, body)
    n_steps = task.grid.n_steps
    q0 = np.asarray(task.start_q)
    hold = simulate(task, {"positions": np.tile(q0, (n_steps, 1)),
                           "velocities": np.zeros((n_steps, 6)),
                           "accelerations": np.zeros((n_steps, 6))})
    full = np.zeros(len(moving))
    for joint, value in zip(task.chain.joint_names, q0):
        full[moving.index(joints[joint])] = value
    tau = pybullet.calculateInverseDynamics(body, list(full), [0.0] * len(full),
                                            [0.0] * len(full), physicsClientId=client)
    gravity = [abs(tau[moving.index(joints[joint])]) for joint in task.chain.joint_names]
    np.testing.assert_allclose(hold.peak_torques, gravity, atol=1e-2)
    assert max(gravity) > 10.0  # the check has something to check


def test_the_command_line_learns_animates_and_simulates_the_iiwa(data_path, tmp_path, cli,
                                                                 monkeypatch):
    # What a user types with their own robot (README): run --until-success --animate, simulate.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "iiwa.toml").write_text(task_toml("iiwa", data_path))
    status, _, err = cli(["run", "iiwa.toml", "--until-success", "--animate", "--no-figures",
                          "--quiet", "--output", "out"])
    assert status == 0, err
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert record["stopped_at_success"] == record["success"]["first_iteration"] < ITERATIONS
    with PIL.Image.open(tmp_path / "out" / "animation.gif") as image:
        assert image.n_frames > 1
    status, out, err = cli(["simulate", "out", "--task", "iiwa.toml", "--json"])
    assert status == 0, err
    simulated = json.loads(out)
    assert simulated["within_effort_limits"] and simulated["within_tolerances"]
    assert simulated["contacts"] is False


# --- every URDF of pybullet_data ---------------------------------------------------------------

# Each URDF: loaded or the error; and of a loaded one, the chain from the root to each leaf
# link, with FK at the middle of the limits (0 where a limit is infinite), or why it is refused.
CENSUS = r"""
import json, sys, time, pathlib, numpy as np, pi2kcca
out = []
for f in sorted(pathlib.Path(sys.argv[1]).rglob("*.urdf")):
    t = time.monotonic()
    chains, fk_ok = [], True
    try:
        robot = pi2kcca.RobotModel.from_urdf_file(str(f))
        error = None
    except (ValueError, RuntimeError) as e:
        error = f"{type(e).__name__}: {e}"
    if error is None:
        parents = {robot.parent_link(l) for l in robot.link_names if l != robot.root_link}
        for leaf in [l for l in robot.link_names if l not in parents and l != robot.root_link]:
            try:
                chain = pi2kcca.KinematicChain(robot, "", leaf)
            except (ValueError, RuntimeError) as e:
                chains.append(f"{type(e).__name__}: {e}")
                continue
            lo, hi = np.asarray(chain.lower_limits), np.asarray(chain.upper_limits)
            finite = np.isfinite(lo) & np.isfinite(hi)
            q = (np.where(finite, lo, 0) + np.where(finite, hi, 0)) / 2
            pose = np.asarray(pi2kcca.KinematicsSolver(chain).forward_kinematics(q))
            fk_ok = fk_ok and bool(np.all(np.isfinite(pose)))
            chains.append(None)
    out.append([str(f), error, time.monotonic() - t, chains, fk_ok])
print(json.dumps(out))
"""

# Why a URDF of pybullet_data may be refused: features of pybullet's own dialect that the URDF
# format (urdfdom) does not have, and files that are not valid URDF (docs/robots.md).
REASONS = {
    "pybullet's capsule geometry": r"Unknown geometry type 'capsule'",
    "pybullet's spherical joint": r"has no known type \[spherical\]",
    "a xacro file, not URDF": r"\$\(optenv",
    "a malformed number": r"Unable to parse component|is not a valid float|elements but 3 "
                          r"expected",
    "lower limit above upper": r"has invalid limits",
    "no links (a deformable body)": r"No link elements found",
}


def test_every_urdf_of_pybullet_data_loads_or_is_refused_cleanly(data_path):
    # In a child process, so that a crash is a failure here, not the end of the test run; with
    # a time bound, so that a hang is one too.
    done = subprocess.run([sys.executable, "-c", CENSUS, str(data_path)], capture_output=True,
                          text=True, timeout=300, env=os.environ.copy())
    assert done.returncode == 0, f"the loader crashed: {done.stderr[-2000:]}"
    results = json.loads(done.stdout)
    assert len(results) >= 1000  # pybullet 3.2.7 has 1,095
    counts: dict[str, int] = {}
    chains = {"built, FK finite": 0, "refused": 0}
    for path, error, seconds, leaves, fk_ok in results:
        assert seconds < 10.0, f"{path} took {seconds:.1f} s"
        assert fk_ok, f"{path}: FK gave a non-finite pose"
        for why in leaves:
            # A chain is refused only for what docs/robots.md lists ("Chains and locked joints").
            assert why is None or re.search(r"mimics another joint|no joint left to move|"
                                            r"floating|planar", why), f"{path}: {why}"
            chains["built, FK finite" if why is None else "refused"] += 1
        if error is None:
            counts["loaded"] = counts.get("loaded", 0) + 1
            continue
        assert path in error, f"the message does not name the file: {error}"
        reason = [why for why, pattern in REASONS.items() if re.search(pattern, error)]
        assert reason, f"refused for a reason not known: {error}"
        counts[reason[0]] = counts.get(reason[0], 0) + 1
    print(f"pybullet_data: {len(results)} URDFs: " + ", ".join(f"{v} {k}" for k, v in
                                                               counts.items())
          + "; chains to the leaf links: " + ", ".join(f"{v} {k}" for k, v in chains.items()))
    assert counts["loaded"] >= len(results) - 10
    loaded = {Path(p).relative_to(data_path).as_posix() for p, e, *_ in results if e is None}
    assert {"kuka_iiwa/model.urdf", "franka_panda/panda.urdf", "r2d2.urdf"} <= loaded
