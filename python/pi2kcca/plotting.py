"""Figures of learning sessions, as PNG files.

Only matplotlib's object-oriented API is used (``matplotlib.figure.Figure`` drawn by the Agg
renderer), never pyplot: nothing here needs a display or changes the backend of a session
that imports it (a notebook keeps its own).

- ``learning_curves``: the noise-free cost per iteration, median and interquartile band over
  the repeats, log scale, one line per algorithm (the paper's Figures 2, 4 and 6);
- ``joint_trajectories``: the demonstration and each algorithm's policy at one iteration, one
  panel per joint, via points marked (Figures 3, 5 and 7);
- ``end_effector_paths``: the tip's path in Cartesian space (planar for a planar task such as
  the SCARA's, 3-D otherwise) with the start, via and end points;
- ``outer_loop_diagnostics``: the KCCA outer loop per iteration (correlation against the gate's
  null level, gates open, size and direction of the predicted shifts);
- ``animate`` (from ``pi2kcca.animation``): the arm following a movement, as GIF or MP4.
"""

from __future__ import annotations

import os
from typing import Any, Mapping, Sequence

import matplotlib
import numpy as np
import PIL.Image
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import LogFormatterSciNotation
from PIL.PngImagePlugin import PngInfo

from pi2kcca.animation import animate  # noqa: F401  (plotting.animate: the arm, as GIF/MP4)
from pi2kcca.files import atomic_file
from pi2kcca.optimizers import optimizer_info
from pi2kcca.paper import ALGORITHM_LABELS, ALGORITHMS

# The paper draws PI^2-CMA-KCCA in blue; the others get clearly different hues.
COLOURS = {"pi2": "#7a7a7a", "pi2_cma": "#e08214", "pi2_kcca": "#2ca02c",
           "pi2_cma_kcca": "#1f5fbf"}
# The optimisers' own figure labels (pi2kcca.optimizers' registry).
MATH_LABELS = {name: optimizer_info(name).math_label for name in ALGORITHMS}
DPI = 110


def _label(key: str) -> str:
    return MATH_LABELS.get(key, ALGORITHM_LABELS.get(key, key))


def _colour(key: str, index: int) -> str:
    return COLOURS.get(key, f"C{index % 10}")


def _sci(x: float) -> str:
    mantissa, exponent = f"{x:.3e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _log_axis(ax) -> None:
    # Costs often span one or two decades only: label the 2x and 5x ticks too, so the values
    # can be read off.
    ax.set_yscale("log")
    ax.yaxis.set_minor_formatter(LogFormatterSciNotation(labelOnlyBase=False,
                                                         minor_thresholds=(2.5, 0.5)))
    ax.tick_params(axis="y", which="minor", labelsize=8)


def _save(fig: Figure, path: str | os.PathLike) -> None:
    # Not fig.savefig: with a layout engine it draws the figure twice (once to lay it out, once
    # to save it), and it encodes an RGBA image at zlib level 6. One draw on an Agg canvas
    # (which lays the figure out first) and, for an opaque figure (every one here), an RGB
    # image at level 3 give the same pixels with 17% fewer instructions (three of the report's
    # figures, counted by valgrind: 5.9 G against 4.9 G, of which the encoding 1.3 G against
    # 0.8 G) and 8% smaller files.
    fig.set_dpi(DPI)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    rgba = canvas.buffer_rgba()
    image = PIL.Image.frombuffer("RGBA", canvas.get_width_height(), rgba, "raw", "RGBA", 0, 1)
    if np.asarray(rgba)[..., 3].min() == 255:
        image = image.convert("RGB")
    info = PngInfo()
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, "
                              "https://matplotlib.org/")  # what savefig writes
    with atomic_file(path, binary=True) as stream:
        image.save(stream, format="png", dpi=(DPI, DPI), compress_level=3, pnginfo=info)


def cost_name(cost_space: str) -> str:
    """What the y axis of a learning curve measures: Eq. (17) is the joint-space via-point cost;
    a task-space task's cost has the tool's via and end terms instead (docs/tasks.md)."""
    return "Eq. (17)" if cost_space == "joint" else "task-space cost"


def learning_curves(curves: Mapping[str, np.ndarray], path: str | os.PathLike, title: str,
                    subtitle: str = "", cost_space: str = "joint") -> None:
    """curves: per algorithm an (R, P + 1) array, the noise-free cost of R repeats after
    p = 0..P updates. Draws the median and the interquartile band, log scale. cost_space:
    the task's ("joint" or "task"), for the y axis's name."""
    fig = Figure(figsize=(8.0, 5.0), layout="constrained")
    ax = fig.add_subplot()
    order = [a for a in ALGORITHMS if a in curves] + [a for a in curves if a not in ALGORITHMS]
    for i, algorithm in enumerate(order):
        c = np.asarray(curves[algorithm], dtype=float)
        x = np.arange(c.shape[1])
        q1, median, q3 = np.percentile(c, [25, 50, 75], axis=0)
        colour = _colour(algorithm, i)
        ax.fill_between(x, q1, q3, color=colour, alpha=0.2, linewidth=0)
        ax.plot(x, median, color=colour, linewidth=2.0,
                label=f"{_label(algorithm)}: final median {_sci(median[-1])}")
    _log_axis(ax)
    ax.set_xlabel("iteration (updates)")
    ax.set_ylabel(f"noise-free cost J, {cost_name(cost_space)}")
    ax.set_xlim(0, max(np.asarray(c).shape[1] - 1 for c in curves.values()))
    ax.grid(True, which="major", alpha=0.4)
    ax.grid(True, which="minor", alpha=0.12)
    ax.set_title(title + (f"\n{subtitle}" if subtitle else ""), fontsize=11)
    ax.legend(loc="upper right", fontsize=9, title="line: median; band: interquartile range",
              title_fontsize=8)
    _save(fig, path)


def _unit(joint_type: str) -> str:
    return "m" if joint_type == "prismatic" else "rad"


def joint_trajectories(task: Any, policies: Mapping[str, Any], path: str | os.PathLike,
                       title: str) -> None:
    """The demonstration and each policy (a Trajectory, per label) of a task, one panel per
    joint, with the task's via points marked where they are joint-space targets (Eq. (17)). A
    task-space task's via points are the tool's: the joint configurations its IK found for them
    are not targets of the movement, so none are marked (end_effector_paths shows them)."""
    names = list(task.joint_names)
    types = list(getattr(task.chain, "joint_types", ["revolute"] * len(names)))
    n = len(names)
    cols = 3 if n > 4 else n
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(4.0 * cols, 3.0 * rows + 0.9), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    demo = task.demonstration
    times = np.asarray(task.grid.times)
    via = list(task.via_points) if task.cost_space == "joint" else []
    for d in range(rows * cols):
        ax = axes[d // cols][d % cols]
        if d >= n:
            ax.set_visible(False)
            continue
        ax.plot(times, demo.positions[:, d], color="black", linestyle="--", linewidth=1.4)
        for i, (key, trajectory) in enumerate(policies.items()):
            ax.plot(times, trajectory.positions[:, d], color=_colour(key, i), linewidth=1.6)
        for v in via:
            ax.plot([v.time], [v.q[d]], marker="o", markersize=8, markerfacecolor="none",
                    markeredgecolor="red", markeredgewidth=2.0, linestyle="none")
        ax.set_ylabel(f"{names[d]} ({_unit(types[d])})")
        ax.grid(True, alpha=0.35)
        if d // cols == rows - 1 or d + cols >= n:
            ax.set_xlabel("time (s)")
    handles = [Line2D([], [], color="black", linestyle="--", label="demonstration")]
    handles += [Line2D([], [], color=_colour(k, i), linewidth=1.6, label=_label(k))
                for i, k in enumerate(policies)]
    if via:
        handles.append(Line2D([], [], marker="o", markerfacecolor="none",
                              markeredgecolor="red", markeredgewidth=2.0, linestyle="none",
                              label="via point"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=9,
               frameon=False)
    fig.suptitle(title, fontsize=11)
    _save(fig, path)


def end_effector_paths(task: Any, paths: Mapping[str, np.ndarray], path: str | os.PathLike,
                       title: str, demonstration_path: np.ndarray | None = None) -> None:
    """Tip paths ((N, 3) m, per label) of a task in mm, with the start, via and end points.
    Planar (x-y) when every path and point lies in one horizontal plane, else 3-D."""
    via = list(task.via_points)
    start = np.asarray(task.start_position if hasattr(task, "start_position")
                       else task.end_effector_path(task.demonstration.positions)[0]) * 1e3
    end = np.asarray(task.end_position) * 1e3
    targets = [np.asarray(v.target_position if hasattr(v, "target_position") else v.position)
               * 1e3 for v in via]
    if demonstration_path is None:
        demonstration_path = task.end_effector_path(task.demonstration.positions)
    all_z = np.concatenate([np.asarray(p)[:, 2] * 1e3 for p in paths.values()]
                           + [np.asarray(demonstration_path)[:, 2] * 1e3,
                              [start[2], end[2]], [t[2] for t in targets]])
    planar = np.ptp(all_z) < 1e-3  # within a micrometre: the SCARA at its working height
    fig = Figure(figsize=(7.5, 6.5) if planar else (8.5, 7.0), layout="constrained")
    ax = fig.add_subplot() if planar else fig.add_subplot(projection="3d")

    def draw(points, **style):
        points = np.asarray(points) * 1e3
        if planar:
            ax.plot(points[:, 0], points[:, 1], **style)
        else:
            ax.plot(points[:, 0], points[:, 1], points[:, 2], **style)

    def mark(p, **style):
        if planar:
            ax.plot([p[0]], [p[1]], linestyle="none", **style)
        else:
            ax.plot([p[0]], [p[1]], [p[2]], linestyle="none", **style)

    draw(demonstration_path, color="black", linestyle="--", linewidth=1.4, label="demonstration")
    steps = [int(getattr(v, "step", round(v.time / task.grid.dt))) for v in via]
    for i, (key, p) in enumerate(paths.items()):
        draw(p, color=_colour(key, i), linewidth=1.8, label=_label(key))
        # Where the tip is at each via time: its distance from the cross is the via error.
        for step in steps:
            mark(np.asarray(p)[step] * 1e3, marker="o", markersize=5, color=_colour(key, i),
                 markeredgecolor="white", markeredgewidth=0.6)
    mark(start, marker="o", markersize=10, color="#2ca02c", markeredgecolor="black",
         label="start")
    for j, (v, t) in enumerate(zip(via, targets)):
        mark(t, marker="X", markersize=12, color="red", markeredgecolor="black",
             label="via point" if j == 0 else None)
        if planar:
            ax.annotate(f"{v.time:g} s", (t[0], t[1]), textcoords="offset points",
                        xytext=(9, -14), fontsize=9, color="red",
                        bbox={"boxstyle": "round,pad=0.15", "facecolor": "white",
                              "edgecolor": "none", "alpha": 0.8})
    mark(end, marker="s", markersize=10, color="#444444", markeredgecolor="black", label="end")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if planar:
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.35)
    else:
        ax.set_zlabel("z (mm)")
        _equal_3d(ax, np.concatenate([np.asarray(p) * 1e3 for p in paths.values()]
                                     + [np.asarray(demonstration_path) * 1e3,
                                        np.array([start, end] + targets)]))
        ax.view_init(elev=25, azim=-60)
    handles, labels = ax.get_legend_handles_labels()
    handles.append(Line2D([], [], marker="o", markersize=5, color="#555555", linestyle="none"))
    labels.append("tip at the via time")
    # The errors in numbers, under the title: a 3-D view from one side can hide a miss of
    # 190 mm (issue 27).
    errors = "\n".join(path_errors_text(ALGORITHM_LABELS.get(k, k), p, steps, targets, end)
                       for k, p in paths.items())
    ax.legend(handles, labels, loc="best" if planar else "upper left", fontsize=9)
    ax.set_title(f"{title}\n{errors}", fontsize=10)
    _save(fig, path)


def path_errors_text(label: str, path: np.ndarray, steps: Sequence[int],
                     targets_mm: Sequence[np.ndarray], end_mm: np.ndarray) -> str:
    """One line of a path's errors: the tip's distance (mm) from each via point at its time and
    from the end point at the last step."""
    p = np.asarray(path) * 1e3
    via = ", ".join(f"{np.linalg.norm(p[s] - t):.1f}" for s, t in zip(steps, targets_mm))
    return (f"{label}: " + (f"via {via} mm, " if via else "")
            + f"end {np.linalg.norm(p[-1] - end_mm):.1f} mm")


def _equal_3d(ax, points: np.ndarray) -> None:
    # Equal scale on the three axes, so that the path's shape is not distorted.
    low, high = points.min(axis=0), points.max(axis=0)
    centre, half = (low + high) / 2, max(np.max(high - low) / 2, 1.0) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))


def single_learning_curve(noise_free: Sequence[float], best: Sequence[float] | None,
                          path: str | os.PathLike, title: str, algorithm: str = "",
                          cost_space: str = "joint") -> None:
    """One run's learning curve: the noise-free cost after p = 0..P updates, and the best
    roll-out of each iteration, log scale (cost_space as for learning_curves)."""
    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    colour = _colour(algorithm, 0)
    ax.plot(np.arange(len(noise_free)), noise_free, color=colour, linewidth=2.0,
            label=f"noise-free cost J (final {_sci(noise_free[-1])})")
    if best is not None and len(best):
        ax.plot(np.arange(len(best)), best, color=colour, linewidth=1.0, alpha=0.5,
                linestyle=":", label="best roll-out of the iteration")
    _log_axis(ax)
    ax.set_xlabel("iteration (updates)")
    ax.set_ylabel(f"cost, {cost_name(cost_space)}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=9)
    ax.set_title(title, fontsize=11)
    _save(fig, path)


def outer_loop_diagnostics(statistics: Mapping[str, Mapping[str, np.ndarray]],
                           path: str | os.PathLike, title: str) -> None:
    """The KCCA outer loop of one task over the iterations, per algorithm (the
    ``report.outer_loop_statistics`` of its runs, by algorithm), in four panels: the median
    first canonical correlation rho_1 of the latest fit beside the gate's null level (both
    averaged over the joints d >= 2), the share of gates open, and, at the iterations that
    predicted, the median shift size and shift cosine."""
    # Fixed margins rather than the constrained layout of the other figures: laying out four
    # panels took half of the 1.4 s this figure took to draw (0.6 s without).
    fig = Figure(figsize=(11.0, 7.0))
    fig.subplots_adjust(left=0.075, right=0.985, bottom=0.14, top=0.9, wspace=0.22,
                        hspace=0.28)
    axes = fig.subplots(2, 2, sharex=True)
    (rho_ax, gate_ax), (size_ax, cosine_ax) = axes
    order = [a for a in ALGORITHMS if a in statistics] + [
        a for a in statistics if a not in ALGORITHMS]
    handles = []
    for i, algorithm in enumerate(order):
        s = statistics[algorithm]
        colour = _colour(algorithm, i)
        x = np.arange(len(s["correlation"]))
        rho_ax.plot(x, s["correlation"], color=colour, linewidth=1.8)
        rho_ax.plot(x, s["null_level"], color=colour, linewidth=1.2, linestyle="--")
        gate_ax.plot(x, 100 * s["gate_open"], color=colour, linewidth=1.8)
        # Predictions can be sparse (a few iterations of a few runs): markers show single ones.
        size_ax.plot(x, s["shift_size"], color=colour, linewidth=1.2, marker="o", markersize=3)
        cosine_ax.plot(x, s["shift_cosine"], color=colour, linewidth=1.2, marker="o",
                       markersize=3)
        handles.append(Line2D([], [], color=colour, linewidth=1.8, label=_label(algorithm)))
    handles += [Line2D([], [], color="black", linewidth=1.8, label="rho_1 of the latest fit"),
                Line2D([], [], color="black", linewidth=1.2, linestyle="--",
                       label="gate's null level (none without a gate)")]
    rho_ax.set_ylabel("rho_1 (median of runs, mean of joints)")
    rho_ax.set_title("first canonical correlation and its null level", fontsize=10)
    gate_ax.set_ylabel("gates open (% of runs x joints)")
    gate_ax.set_ylim(-3, 103)
    gate_ax.set_title("joints whose predictions are used", fontsize=10)
    size_ax.set_ylabel("shift / exploration length (median)")
    size_ax.set_title("size of the predicted shift of the exploration mean", fontsize=10)
    cosine_ax.set_ylabel("cosine (median)")
    cosine_ax.set_ylim(-1.05, 1.05)
    cosine_ax.axhline(0.0, color="black", linewidth=0.6)
    cosine_ax.set_title("shift against the way back to the fit's mean (1: pulls it back)",
                        fontsize=10)
    for ax in axes.flat:
        ax.grid(True, alpha=0.35)
    for ax in axes[1]:
        ax.set_xlabel("iteration")
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9,
               frameon=False)
    fig.suptitle(title, fontsize=11)
    _save(fig, path)
