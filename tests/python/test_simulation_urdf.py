"""Other people's URDFs in MuJoCo (issue 27 items 3 and 4; docs/simulation.md, "The model"):
collision meshes and contacts, mesh paths relative to the URDF, package:// meshes. A tiny
package written here: the SCARA's URDF with box meshes."""

import struct

import mujoco  # the [simulation] extra: CI installs it
import numpy as np
import pi2kcca
import pytest
from pi2kcca import cli
from pi2kcca.simulation import Simulator

# A box mesh on the base and one on link1 that overlap at joint q1, as the base and first link
# meshes of real arms do (the KUKA iiwa's, issue 27): MuJoCo would make contacts of them.
BASE_MESH = '<collision><geometry><mesh filename="{base}"/></geometry></collision>'
LINK1_MESH = ('<collision><origin xyz="0.05 0 0"/><geometry><mesh filename="{link1}"/>'
              '</geometry></collision>')
# A ball on the tool, 0.08 m across: at the start it reaches no other link.
TOOL_BALL = '<collision><geometry><sphere radius="0.04"/></geometry></collision>'


def _box_stl(path, half):
    """A binary STL of an axis-aligned box of half sizes `half` (m) about the origin."""
    hx, hy, hz = half
    v = [(sx * hx, sy * hy, sz * hz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(tris)))
        for t in tris:
            f.write(struct.pack("<3f", 0, 0, 0))
            for i in t:
                f.write(struct.pack("<3f", *v[i]))
            f.write(b"\0\0")


def _package(tmp_path, base="../meshes/base.stl", link1="package://arm_pkg/meshes/link1.stl",
             tool_ball=False, link1_inertial=True, write_meshes=True):
    """arm_pkg/{package.xml, urdf/arm.urdf, meshes/*.stl} and a task file beside the package
    that uses the URDF. Returns the task file's path."""
    pkg = tmp_path / "arm_pkg"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "package.xml").write_text("<package><name>arm_pkg</name></package>")
    if write_meshes:
        _box_stl(pkg / "meshes" / "base.stl", (0.03, 0.03, 0.03))
        _box_stl(pkg / "meshes" / "link1.stl", (0.06, 0.015, 0.015))
    urdf = pi2kcca.builtin_robot_urdf("scara")
    urdf = urdf.replace('<link name="base_link"/>', '<link name="base_link">'
                        + BASE_MESH.format(base=base) + "</link>")
    start = urdf.index('<link name="link1">')
    end = urdf.index("</link>", start)
    link1_body = urdf[start:end] + LINK1_MESH.format(link1=link1)
    if not link1_inertial:
        i, j = link1_body.index("<inertial>"), link1_body.index("</inertial>")
        link1_body = link1_body[:i] + link1_body[j + len("</inertial>"):]
    urdf = urdf[:start] + link1_body + urdf[end:]
    if tool_ball:
        urdf = urdf.replace('<link name="tool">', '<link name="tool">' + TOOL_BALL)
    (pkg / "urdf" / "arm.urdf").write_text(urdf)
    text = pi2kcca.preset_toml("scara-two-via").replace(
        'builtin = "scara"', 'urdf = "arm_pkg/urdf/arm.urdf"').replace(
        'name = "scara-two-via"', 'name = "meshed-scara"')
    task_file = tmp_path / "meshed.toml"
    task_file.write_text(text)
    return task_file


def _hold(task, q):
    n_steps, n = task.grid.n_steps, task.n_joints
    return {"positions": np.tile(q, (n_steps, 1)), "velocities": np.zeros((n_steps, n)),
            "accelerations": np.zeros((n_steps, n))}


def test_by_default_no_contacts_and_no_meshes_are_needed(tmp_path, monkeypatch):
    # The default simulates a free arm: the overlapping meshes make no torque, and since every
    # moving link has an <inertial>, the meshes are not even read (none exists here).
    task = pi2kcca.load_task(str(_package(tmp_path, write_meshes=False)))
    monkeypatch.chdir(tmp_path)
    sim = Simulator(task, threads=1)
    assert sim.model.ngeom == 0 and not sim.contacts
    movement = task.dmp.rollout(task.grid)
    report = sim.simulate(movement)
    plain = pi2kcca.load_task("scara-two-via")
    assert report.peak_torques == pytest.approx(Simulator(plain, threads=1).simulate(
        movement).peak_torques, rel=1e-12)
    assert "no contacts" in report.summary() and report.to_dict()["contacts"] is False


def test_contacts_exclude_neighbouring_links_and_keep_the_others(tmp_path, monkeypatch):
    # The base (fused into MuJoCo's world) and link1 touch at q1: neighbours, no contact. The
    # tool's ball, moved onto the base's box, is a real contact.
    task = pi2kcca.load_task(str(_package(tmp_path, tool_ball=True)))
    monkeypatch.chdir(tmp_path / "arm_pkg")  # not the URDF's folder: paths are the URDF's
    sim = Simulator(task, threads=1, contacts=True)
    assert sim.model.nmesh == 2
    data = mujoco.MjData(sim.model)
    data.qpos[:] = task.start_q
    mujoco.mj_forward(sim.model, data)
    assert data.ncon == 0
    report = sim.simulate(_hold(task, np.asarray(task.start_q)))
    assert report.peak_torques == pytest.approx([0.0] * task.n_joints, abs=1e-6)
    assert "contacts between links except neighbours" in report.summary()
    # q = (0, 2.5, 0): link 2 folded back, the tool's ball (on the tool, fused into link3's
    # body) 0.030 m from the base's box: into it.
    data.qpos[:] = [0.0, 2.5, 0.0]
    mujoco.mj_forward(sim.model, data)
    model = sim.model
    ball = next(g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE)
    name = model.body(model.geom_bodyid[ball]).name
    bodies = {tuple(sorted((model.body(model.geom_bodyid[c.geom1]).name,
                            model.body(model.geom_bodyid[c.geom2]).name)))
              for c in data.contact[:data.ncon]}
    assert bodies == {tuple(sorted((name, "world")))}


def test_mesh_paths_are_the_urdfs_and_packages_are_found_as_ros_does(tmp_path, monkeypatch):
    task_file = _package(tmp_path)
    monkeypatch.chdir(tmp_path.parent)
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    # Relative to the URDF's folder, and package:// found above the URDF (arm_pkg/package.xml).
    assert Simulator(pi2kcca.load_task(str(task_file)), threads=1, contacts=True).model.nmesh == 2
    # A URDF outside its package, which is in no folder above it: package:// needs the
    # package's folder, given or from ROS_PACKAGE_PATH (the relative mesh goes beside the URDF).
    store = tmp_path / "store"
    store.mkdir()
    text = (tmp_path / "arm_pkg" / "urdf" / "arm.urdf").read_text()
    (tmp_path / "arm_pkg").rename(store / "arm_pkg")
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "arm.urdf").write_text(text.replace("../meshes/base.stl", "base.stl"))
    _box_stl(outside / "base.stl", (0.03, 0.03, 0.03))
    (tmp_path / "outside.toml").write_text(task_file.read_text().replace(
        "arm_pkg/urdf/arm.urdf", "elsewhere/arm.urdf"))
    task = pi2kcca.load_task(str(tmp_path / "outside.toml"))
    with pytest.raises(ValueError) as error:
        Simulator(task, threads=1, contacts=True)
    message = str(error.value)
    assert str(outside / "arm.urdf") in message and "package://arm_pkg/meshes/link1.stl" in message
    assert "--package-path" in message and "link1" in message
    for folder in (store, store / "arm_pkg"):  # a folder holding the package, or the package
        assert Simulator(task, threads=1, contacts=True,
                         package_paths=[folder]).model.nmesh == 2
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(store))
    assert Simulator(task, threads=1, contacts=True).model.nmesh == 2


def test_a_missing_mesh_that_the_dynamics_need_is_named_with_a_fix(tmp_path):
    # link1 without an <inertial>: MuJoCo takes its mass from its mesh, which must be found.
    task = pi2kcca.load_task(str(_package(tmp_path, link1="meshes/nowhere.stl",
                                          link1_inertial=False)))
    with pytest.raises(ValueError, match=r"arm\.urdf: mesh 'meshes/nowhere\.stl' of link "
                                         r"'link1' not found.*give link 'link1' an <inertial>"):
        Simulator(task, threads=1)
    # With the mesh there, its mass comes from it (density 1000 kg/m^3, a 0.12 x 0.03 x 0.03 m
    # box: 0.108 kg).
    task = pi2kcca.load_task(str(_package(tmp_path / "b", link1="../meshes/link1.stl",
                                          link1_inertial=False)))
    assert Simulator(task, threads=1).model.body("link1").mass[0] == pytest.approx(0.108,
                                                                                rel=1e-4)


def test_cli_simulate_says_what_it_simulated_and_takes_package_paths(tmp_path, capsys):
    task_file = _package(tmp_path)
    out = tmp_path / "run"
    assert cli.main(["run", str(task_file), "--iterations", "1", "--no-figures", "--quiet",
                     "--output", str(out)]) == 0
    capsys.readouterr()
    assert cli.main(["simulate", str(out), "--task", str(task_file)]) == 0
    assert "the planning model, no contacts" in capsys.readouterr().out
    assert cli.main(["simulate", str(out), "--task", str(task_file), "--contacts",
                     "--package-path", str(tmp_path)]) == 0
    assert "contacts between links except neighbours" in capsys.readouterr().out


# Two fingers on the tool, the second mimicking the first (as the Franka Panda's of
# pybullet_data do): both outside the chain, massless, so the arm's dynamics are the SCARA's.
FINGERS = """
  <link name="finger_a"/>
  <link name="finger_b"/>
  <joint name="finger_a_joint" type="prismatic">
    <parent link="tool"/><child link="finger_a"/><axis xyz="0 1 0"/>
    <limit effort="20" lower="0" upper="0.04" velocity="0.2"/>
  </joint>
  <joint name="finger_b_joint" type="prismatic">
    <parent link="tool"/><child link="finger_b"/><axis xyz="0 -1 0"/>
    <limit effort="20" lower="0" upper="0.04" velocity="0.2"/>
    <mimic joint="finger_a_joint"/>
  </joint>
</robot>"""


def test_a_mimic_joint_outside_the_chain_does_not_stop_the_model(tmp_path):
    # MuJoCo turns <mimic> into an equality constraint; welding the joints outside the chain
    # left it naming a deleted joint, and the Panda's model did not compile (issue 27).
    urdf = pi2kcca.builtin_robot_urdf("scara").replace("</robot>", FINGERS)
    (tmp_path / "fingers.urdf").write_text(urdf)
    text = pi2kcca.preset_toml("scara-two-via").replace(
        'builtin = "scara"', 'urdf = "fingers.urdf"').replace(
        'name = "scara-two-via"', 'name = "scara-fingers"')
    (tmp_path / "fingers.toml").write_text(text)
    task = pi2kcca.load_task(str(tmp_path / "fingers.toml"))
    sim = Simulator(task, threads=1)
    assert sim.model.neq == 0 and sim.model.njnt == task.n_joints
    movement = task.dmp.rollout(task.grid)
    plain = pi2kcca.load_task("scara-two-via")
    assert sim.simulate(movement).peak_torques == pytest.approx(
        Simulator(plain, threads=1).simulate(movement).peak_torques, rel=1e-12)
