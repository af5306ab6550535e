"""The task's robot as a MuJoCo model (docs/simulation.md, "The model"): what pi2kcca.simulation
simulates, built from the task's URDF.

``robot_spec(mujoco, task, ...)`` returns an MjSpec of the task's chain (not compiled):

- **Meshes.** A URDF's mesh paths are resolved as ROS resolves them, before MuJoCo reads the
  file: a relative path against the URDF's own folder, ``file://`` as a plain path, and
  ``package://NAME/rest`` in the folder of package NAME, looked for in ``package_paths``, then
  in ``ROS_PACKAGE_PATH``, then in the folders above the URDF (a folder is package NAME if it is
  named NAME or its package.xml says ``<name>NAME</name>``; a folder holding NAME/ also
  counts). Visual geometry is dropped (MuJoCo's URDF import drops it anyway). Collision
  geometry is loaded only where it is simulated: with contacts, or on a link without an
  ``<inertial>``, whose mass and inertia MuJoCo then computes from it. So a URDF whose links
  all have inertials needs no mesh at all for the default simulation (no contacts).
- **Contacts** are off by default: the tasks have no obstacles, and a URDF's collision meshes
  of neighbouring links often overlap at the joints (a false contact that shows as torques no
  movement needs, issue 27). With ``contacts=True`` the links collide with each other, except
  neighbours (each moving body and the next moving body towards the base, or the world).
- **Locked joints** of the chain are welded at their values (the joint goes, its motion at that
  value moves into the body's pose); joints outside the chain at 0. A ``<mimic>`` of a joint
  outside the chain is dropped before MuJoCo reads the file: MuJoCo makes it an equality
  constraint, which would name a joint the welding deletes (the Franka Panda's second finger
  joint mimics the first: the model did not compile, issue 27). No chain joint mimics another
  (KinematicChain refuses them), so no constraint the chain's motion needs is lost.
- **An actual robot** (``robot``, a pi2kcca.ActualRobot: the task's [robot.actual]) moves the
  bodies as its calibration errors move the KDL chain (pi2kcca/robots/calibration.hpp): the
  body of segment i moved by its origin offset in its parent's frame, the first one also by
  the base transform, and each joint's child body turned by the joint's zero offset about its
  axis, so that the joint reads q where the arm is at q + offset. Masses and inertias stay with
  their bodies; gravity stays along -z of the task's frame.
- A site ``tip`` at the tool's frame.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

import pi2kcca


def quat_axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * a])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return quat_mul(quat_mul(q, np.concatenate([[0.0], v])), q * [1, -1, -1, -1])[1:]


def quat_of_matrix(r: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation matrix (3, 3), w >= 0."""
    r = np.asarray(r, dtype=float)
    # Shepperd's method: divide by the largest of the four candidate terms.
    t = np.array([1 + r[0, 0] + r[1, 1] + r[2, 2], 1 + r[0, 0] - r[1, 1] - r[2, 2],
                  1 - r[0, 0] + r[1, 1] - r[2, 2], 1 - r[0, 0] - r[1, 1] + r[2, 2]])
    k = int(np.argmax(t))
    s = 2 * math.sqrt(t[k])
    if k == 0:
        v = [s / 4, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif k == 1:
        v = [(r[2, 1] - r[1, 2]) / s, s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif k == 2:
        v = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s]
    else:
        v = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4]
    q = np.array(v)
    return q if q[0] >= 0 else -q


# --- the URDF and its meshes ------------------------------------------------------------------


def urdf_of(task) -> tuple[str, Path | None]:
    """The task's URDF text and its file (None for a built-in robot)."""
    import tomllib

    robot = tomllib.loads(task.toml).get("robot", {}) if task.toml else {}
    if "urdf" in robot:
        path = Path(robot["urdf"])
        if not path.is_absolute():
            path = Path(task.source).parent / path
        return path.read_text(), path.resolve()
    return pi2kcca.builtin_robot_urdf(task.robot.name), None


def _package_name(folder: Path) -> str | None:
    try:
        text = (folder / "package.xml").read_text(errors="replace")
    except OSError:
        return None
    found = re.search(r"<name>\s*([^<\s]+)\s*</name>", text)
    return found.group(1) if found else None


def package_search_path(urdf_path: Path | None, package_paths=()) -> list[Path]:
    """Where package:// meshes are looked for, in order: the given folders, ROS_PACKAGE_PATH,
    then the URDF's folder and those above it."""
    roots = [Path(p) for p in package_paths]
    roots += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    if urdf_path is not None:
        roots += [urdf_path.parent, *urdf_path.parent.parents]
    return roots


def _find_package(name: str, roots: list[Path]) -> Path | None:
    for root in roots:
        if root.name == name or _package_name(root) == name:
            return root
        if (root / name).is_dir():
            return root / name
    return None


def resolve_mesh(filename: str, urdf_path: Path | None, package_paths=()) -> tuple[Path | None,
                                                                                  str]:
    """The file a URDF mesh filename names, or None, and where it was looked for."""
    if filename.startswith("package://"):
        name, _, rest = filename[len("package://"):].partition("/")
        roots = package_search_path(urdf_path, package_paths)
        folder = _find_package(name, roots)
        if folder is None:
            return None, (f"package '{name}' was not found in "
                          + (", ".join(str(r) for r in roots) or "no folder"))
        return (folder / rest if (folder / rest).is_file() else None), str(folder / rest)
    path = Path(filename[len("file://"):] if filename.startswith("file://") else filename)
    if not path.is_absolute():
        if urdf_path is None:
            return None, f"{path} (a relative path in a URDF that is no file)"
        path = urdf_path.parent / path
    return (path if path.is_file() else None), str(path)


def _moving_links(root: ET.Element, moving_joints) -> set[str]:
    """The URDF's links that one of the moving joints moves (the joint's child and below)."""
    children: dict[str, list[str]] = {}
    todo = []  # the moving joints' children
    for joint in root.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            children.setdefault(parent.get("link", ""), []).append(child.get("link", ""))
            if joint.get("name") in moving_joints:
                todo.append(child.get("link", ""))
    out: set[str] = set()
    while todo:
        link = todo.pop()
        if link not in out:
            out.add(link)
            todo += children.get(link, [])
    return out


def urdf_for_mujoco(text: str, urdf_path: Path | None, contacts: bool, package_paths=(),
                    moving_joints=()) -> str:
    """The URDF as MuJoCo should read it (see the top of this file): visual geometry dropped,
    collision geometry kept only where it is simulated (with contacts, or on a link that one of
    moving_joints moves and that has no <inertial>), mesh paths made absolute. A mesh that is
    needed and not found is a ValueError naming the URDF, the link, the mesh and a fix."""
    where = str(urdf_path) if urdf_path is not None else "the robot's URDF"
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        raise ValueError(f"{where} is not valid XML: {error}") from None
    moving = _moving_links(root, set(moving_joints))
    for joint in root.iter("joint"):
        if joint.get("name") not in set(moving_joints):
            for mimic in joint.findall("mimic"):
                joint.remove(mimic)  # welded at 0 (see the top of this file)
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        if not contacts and (link.find("inertial") is not None or link.get("name") not in moving):
            for collision in link.findall("collision"):
                link.remove(collision)
        for mesh in link.iter("mesh"):
            filename = mesh.get("filename", "")
            found, looked = resolve_mesh(filename, urdf_path, package_paths)
            if found is None:
                why = ("contacts are simulated" if contacts else
                       f"link '{link.get('name')}' has no <inertial>, so MuJoCo takes its mass "
                       "and inertia from its collision geometry")
                fix = ("give the folder that holds the package with --package-path DIR "
                       "(Python: package_paths=[DIR]) or ROS_PACKAGE_PATH"
                       if filename.startswith("package://") else
                       "a relative mesh path is read from the URDF's folder")
                fix += (", or simulate without contacts (the default), which needs no meshes"
                        if contacts else f", or give link '{link.get('name')}' an <inertial>")
                raise ValueError(f"{where}: mesh '{filename}' of link '{link.get('name')}' "
                                 f"not found ({looked}); it is needed because {why}: {fix}")
            mesh.set("filename", str(found.resolve()))
    # The paths are absolute now: MuJoCo must not strip their folders.
    extension = root.find("mujoco")
    if extension is None:
        extension = ET.SubElement(root, "mujoco")
    compiler = extension.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(extension, "compiler")
    compiler.set("strippath", "false")
    return ET.tostring(root, encoding="unicode")


# --- the model ---------------------------------------------------------------------------------


def _weld_locked_joints(mujoco, spec, task) -> None:
    names = set(task.joint_names)
    locked = dict(task.chain.fixed_joints)
    for joint in list(spec.joints):
        if joint.name in names:
            continue
        value = float(locked.get(joint.name, 0.0))
        body = joint.parent
        axis = np.array(joint.axis, dtype=float)
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            body.quat = quat_mul(np.array(body.quat), quat_axis_angle(axis, value))
        elif joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
            body.pos = np.array(body.pos) + quat_rotate(np.array(body.quat), axis * value)
        spec.delete(joint)


def _apply_calibration(mujoco, spec, chain, errors) -> None:
    """Moves the bodies as perturbed_chain moves the chain's segments (see the top)."""
    links = list(chain.link_names)
    index = {name: j for j, name in enumerate(chain.joint_names)}
    joint_of = {joint.parent.name: joint for joint in spec.joints if joint.name in index}
    rotation = np.asarray(errors.base_rotation)
    translation = np.asarray(errors.base_translation)
    for i, shift in enumerate(np.asarray(errors.segment_offsets)):
        body = spec.body(links[i + 1])
        if body is None or body.parent.name != links[i]:
            raise ValueError(f"the MuJoCo model's body '{links[i + 1]}' is not a child of "
                             f"'{links[i]}', as the chain's segment {i + 1} is")
        pos = np.array(body.pos, dtype=float) + shift
        quat = np.array(body.quat, dtype=float)
        joint = joint_of.get(links[i + 1])
        if joint is not None and joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            # The zero offset on the right: the body at joint value q is the model's at
            # q + offset.
            quat = quat_mul(quat, quat_axis_angle(np.array(joint.axis, dtype=float),
                                                  float(errors.joint_offsets[index[joint.name]])))
        if i == 0:  # the first segment is seen from the moved base
            pos = rotation @ pos + translation
            quat = quat_mul(quat_of_matrix(rotation), quat)
        body.pos = pos
        body.quat = quat / np.linalg.norm(quat)


def _exclude_neighbours(mujoco, spec) -> None:
    """No contact between a moving body and the next moving body towards the base (or the
    world): MuJoCo fuses the bodies without joints into their parents, and filters parent and
    child, but not a child of the world."""
    moving = {joint.parent.name for joint in spec.joints}
    for name in sorted(moving):
        body = spec.body(name)
        parent = body.parent
        while parent.name not in moving and parent.name != spec.worldbody.name:
            parent = parent.parent
        spec.add_exclude(bodyname1=parent.name, bodyname2=name)


def robot_spec(mujoco, task, robot=None, contacts: bool = False, package_paths=()):
    """The task's chain as an MjSpec (see the top of this file); robot: an ActualRobot."""
    text, path = urdf_of(task)
    where = str(path) if path is not None else f"the built-in robot '{task.robot.name}'"
    try:
        spec = mujoco.MjSpec.from_string(urdf_for_mujoco(text, path, contacts, package_paths,
                                                         task.joint_names))
    except ValueError as error:
        if "MuJoCo" in str(error) or str(where) in str(error):
            raise
        raise ValueError(f"MuJoCo could not read {where}: {error}") from None
    _weld_locked_joints(mujoco, spec, task)
    if robot is not None:
        _apply_calibration(mujoco, spec, task.chain, robot.errors)
    tip = spec.body(task.chain.tip_link)
    if tip is None:
        raise ValueError(f"the MuJoCo model of {where} has no body '{task.chain.tip_link}'")
    tip.add_site(name="tip")
    if contacts:
        _exclude_neighbours(mujoco, spec)
    else:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return spec, where
