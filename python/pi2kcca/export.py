"""The learned policy as files other software reads: the DMP (dmp.json, ``Dmp.save``) and its
movement on the task's grid as trajectory.csv and trajectory.json (``export_policy``), written
into a run's folder by ``pi2kcca run`` (``run_folder.write_run_folder``) and into
learned/TASK/ALGORITHM/ by ``reproduce`` (``report.write_learned``)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from pi2kcca.files import to_jsonable, write_json_atomic, write_text_atomic


def export_policy(task, weights, directory: str | os.PathLike, meta: dict[str, Any]) -> None:
    """The learned DMP (dmp.json, Dmp.save) and its movement on the task's grid as
    trajectory.csv and trajectory.json: joint names, times (s), positions, velocities and
    accelerations, laid out like a ROS trajectory_msgs/JointTrajectory (joint_names, points
    with positions, velocities, accelerations and time_from_start)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    dmp = task.dmp
    dmp.weights = np.asarray(weights, dtype=float)
    dmp.save(str(directory / "dmp.json"), list(task.joint_names))
    trajectory = dmp.rollout(task.grid)
    names = list(task.joint_names)
    times = np.asarray(trajectory.times)
    pos, vel, acc = (np.asarray(a) for a in (trajectory.positions, trajectory.velocities,
                                             trajectory.accelerations))
    # One list of Python floats per row, joined by hand: the shortest repr that reads back
    # exactly, as csv.writer would write it, in about half the time (a 1,000,000-step
    # movement took over a minute).
    rows = np.column_stack([times, pos, vel, acc]).tolist()
    header = ",".join(["time"] + [f"{n}_position" for n in names] +
                      [f"{n}_velocity" for n in names] + [f"{n}_acceleration" for n in names])
    write_text_atomic(directory / "trajectory.csv", "\n".join(
        [header] + [",".join(map(repr, row)) for row in rows]) + "\n")
    types = list(getattr(task.chain, "joint_types", ["revolute"] * len(names)))
    D = len(names)
    document = {
        "format": "pi2kcca.trajectory", "format_version": 1, **to_jsonable(meta),
        "joint_names": names,
        "units": {n: ("m" if t == "prismatic" else "rad") for n, t in zip(names, types)},
        "time_unit": "s",
        "points": [{"time_from_start": row[0], "positions": row[1:1 + D],
                    "velocities": row[1 + D:1 + 2 * D], "accelerations": row[1 + 2 * D:]}
                   for row in rows],
    }
    # The points are plain floats already; only a non-finite value (JSON has none) needs
    # to_jsonable's walk over the whole document.
    finite = all(np.isfinite(a).all() for a in (times, pos, vel, acc))
    write_json_atomic(directory / "trajectory.json",
                      document if finite else to_jsonable(document))
