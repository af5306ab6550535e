"""The figures say what they show (issue 27 item 10): the cost's name on the y axis, joint-space
via points only where they are targets, the tool's errors in numbers beside a 3-D view.

The figures are drawn with plotting's own code; ``_save`` is replaced so that the test reads
the matplotlib Figure instead of a PNG."""

from __future__ import annotations

import numpy as np
import pytest

import pi2kcca
from pi2kcca import plotting


@pytest.fixture
def drawn(monkeypatch):
    figures = []
    monkeypatch.setattr(plotting, "_save", lambda fig, path: figures.append(fig))
    return figures


def test_the_cost_axis_names_the_tasks_cost(drawn):
    for space, name in (("joint", "Eq. (17)"), ("task", "task-space cost")):
        plotting.single_learning_curve([3.0, 2.0, 1.0], [2.0, 1.0], "unused.png", "t", "pi2",
                                       space)
        plotting.learning_curves({"pi2": np.array([[3.0, 2.0, 1.0]])}, "unused.png", "t",
                                 cost_space=space)
    labels = [fig.axes[0].get_ylabel() for fig in drawn]
    assert labels[:2] == ["cost, Eq. (17)", "noise-free cost J, Eq. (17)"]
    assert all("Eq. (17)" not in label and "task-space cost" in label for label in labels[2:])


def _via_marks(fig) -> int:
    return sum(1 for ax in fig.axes for line in ax.get_lines()
               if line.get_marker() == "o" and line.get_markeredgecolor() == "red")


def test_joint_space_via_points_are_marked_only_where_they_are_targets(drawn):
    joint = pi2kcca.load_task("scara-two-via")
    task = pi2kcca.load_task("scara-two-via-task")
    for t in (joint, task):
        movement = t.dmp.rollout(t.grid, t.dmp.weights)
        plotting.joint_trajectories(t, {"pi2": movement}, "unused.png", "t")
    # Eq. (17)'s via points are joint configurations: one mark per via point and joint.
    assert _via_marks(drawn[0]) == len(joint.via_points) * joint.n_joints
    # The task-space twin's via points are the tool's; the IK configurations are not targets.
    assert _via_marks(drawn[1]) == 0


def test_the_path_figure_gives_the_errors_in_mm(drawn):
    task = pi2kcca.load_task("sawyer-one-via-task")
    path = task.end_effector_path(task.dmp.rollout(task.grid, task.dmp.weights))
    plotting.end_effector_paths(task, {"pi2_cma": path}, "unused.png", "title")
    via = task.via_points[0]
    step = int(round(via.time / task.grid.dt))
    via_mm = np.linalg.norm(path[step] - np.asarray(via.target_position)) * 1e3
    end_mm = np.linalg.norm(path[-1] - np.asarray(task.end_position)) * 1e3
    title = drawn[0].axes[0].get_title()
    assert title.splitlines() == ["title", f"PI2-CMA: via {via_mm:.1f} mm, end {end_mm:.1f} mm"]
    assert 290 < via_mm < 310  # the demonstration passes ~300 mm from the via point


def test_path_errors_text_by_hand():
    path = np.array([[0.0, 0.0, 0.0], [0.003, 0.004, 0.0], [1.0, 0.0, 0.0]])  # m
    text = plotting.path_errors_text("A", path, [1], [np.array([0.0, 0.0, 0.0])],
                                     np.array([1000.0, 0.0, 12.0]))
    assert text == "A: via 5.0 mm, end 12.0 mm"
    assert plotting.path_errors_text("B", path, [], [], np.array([1000.0, 0.0, 0.0])) == \
        "B: end 0.0 mm"
