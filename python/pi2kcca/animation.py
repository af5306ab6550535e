"""Animations of a movement: the arm following a trajectory, drawn as a GIF (Pillow) or an
MP4 (ffmpeg, from imageio-ffmpeg or the system's).

``animate(task, trajectory, path)`` draws the task's robot along the trajectory: its links from
the forward kinematics of every frame of the chain, the demonstration as a grey ghost arm with
its tool path dashed, the via points (red crosses, on top of everything), the tool's trail and
the time. A planar task such as the SCARA's is drawn from above, any other in 3-D.
``animate_run(directory)`` does it for the output folder of ``pi2kcca run`` or a
``learned/TASK/ALGORITHM/`` folder of ``pi2kcca reproduce`` (``pi2kcca animate``).

A frame is not a new figure: the still parts (axes, ghost path, labels) are drawn once, and
each frame restores that image and draws the moving artists over it (blitting): 24 ms of CPU
a frame of the Sawyer in 3-D, where matplotlib's FuncAnimation, which draws the whole figure,
takes 189 ms (benchmarks/bench_animation.py, docs/animation.md). The frames are taken every
1/fps seconds of the movement (and at its end), so the file plays in real time: 20 fps of a
3 s movement is 61 frames. Every frame of a GIF uses one palette, computed once (``_Palette``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import mpl_toolkits.mplot3d  # noqa: F401  (the 3-D projection, loaded before workers fork)
import numpy as np
import PIL.Image
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

import pi2kcca
from pi2kcca.files import atomic_file
from pi2kcca.paper import ALGORITHM_LABELS
from pi2kcca.runs import task_of_run_folder

FORMATS = (".gif", ".mp4")
VIEWS = ("auto", "top", "3d")
DEFAULT_FPS = 20.0
MAX_FPS = 50.0  # a GIF's frame delay is in 1/100 s, and browsers slow down delays under 20 ms
# A GIF's frame delay is a 16-bit count of 1/100 s, at most 655.35 s: 1e-3 fps (1,000 s)
# raised OverflowError in Pillow. 0.01 fps (a frame every 100 s) stays well inside, for MP4 too.
MIN_FPS = 0.01
FPS_RANGE = f"[{MIN_FPS:g}, {MAX_FPS:g}]"
DEFAULT_SIZE = (640, 480)  # pixels; even, as H.264 needs
DPI = 100

ARM_COLOUR = "#1f5fbf"
GHOST_COLOUR = "#b4b4b4"
TRAIL_COLOUR = "#e08214"
VIA_COLOUR = "#d62728"  # the via points' crosses; tests look for it where a via point projects
VIA_LABEL_COLOUR = "#a01818"  # their times: darker, so that only the crosses are VIA_COLOUR

MP4_HELP = ("writing MP4 needs ffmpeg: install the optional extra pi2kcca[animation] "
            "(pip install imageio-ffmpeg) or the system's ffmpeg (apt install ffmpeg); "
            "GIF needs neither")


@dataclasses.dataclass(frozen=True)
class Animation:
    """What ``animate`` wrote: the file, its frames (the trajectory step each shows), its
    frame rate and size in pixels, the view ("top" or "3d"), and where each via point's cross
    is drawn, (x, y) pixels from the top left of a frame."""

    path: Path
    steps: tuple[int, ...]
    fps: float
    width: int
    height: int
    view: str
    via_pixels: tuple[tuple[float, float], ...]

    @property
    def frames(self) -> int:
        return len(self.steps)


def check_output_path(path: str | os.PathLike) -> str:
    """The format of an animation file from its suffix (".gif" or ".mp4"); ValueError for
    another. For MP4, also that an ffmpeg is there to write it (RuntimeError)."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"unknown animation format '{Path(path).suffix or '(no suffix)'}' of "
                         f"{path}: expected a file name ending in .gif or .mp4")
    if suffix == ".mp4":
        ffmpeg_executable()
    return suffix


def ffmpeg_executable() -> str:
    """The ffmpeg that writes MP4: imageio-ffmpeg's (its own binary, or the one its
    IMAGEIO_FFMPEG_EXE names), else the system's on PATH; RuntimeError naming what to
    install if there is none."""
    try:
        import imageio_ffmpeg
    except ImportError:
        found = shutil.which("ffmpeg")
        if found is None:
            raise RuntimeError(MP4_HELP) from None
        return found
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as error:  # installed without a binary, and none on PATH
        raise RuntimeError(f"{MP4_HELP} ({error})") from None


def frame_steps(times: np.ndarray, fps: float) -> list[int]:
    """The steps a frame shows: the step nearest to each multiple of 1/fps seconds from the
    start, and the last step (so the last frame is the end of the movement)."""
    times = np.asarray(times, dtype=float)
    span = times[-1] - times[0]
    # (+ 1e-9: 3 s x 20 fps may come out as 59.999...; its 60th frame is at the end)
    wanted = times[0] + np.arange(math.floor(span * fps + 1e-9) + 1) / fps
    steps = [int(s) for s in _nearest(times, wanted)]
    if steps[-1] != len(times) - 1:
        steps.append(len(times) - 1)
    return steps


def _nearest(times: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """The index of the time nearest to each wanted time (of a tie, the earlier), in times
    that increase; the first or the last beyond them."""
    right = np.clip(np.searchsorted(times, wanted), 0, len(times) - 1)
    left = np.clip(right - 1, 0, None)
    return np.where(np.abs(wanted - times[left]) <= np.abs(times[right] - wanted), left, right)


def _checked_fps(fps: Any) -> float:
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise ValueError(f"fps must be a number, got {fps!r}") from None
    if not (MIN_FPS <= value <= MAX_FPS):  # also refuses NaN
        raise ValueError(f"fps must be in {FPS_RANGE} frames per second, got {fps!r}")
    return value


def _checked_size(size: Any, suffix: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in size)
        ok = (width, height) == tuple(size)
    except (TypeError, ValueError):
        ok = False
    if not ok or not (100 <= width <= 4000 and 100 <= height <= 4000):
        raise ValueError(f"size must be (width, height) in whole pixels from 100 to 4000, got "
                         f"{size!r}")
    if suffix == ".mp4" and (width % 2 or height % 2):
        raise ValueError(f"an MP4's size must be even (H.264's 4:2:0 colour), got "
                         f"{width} x {height}")
    return width, height


def _movement(task, trajectory: Any) -> tuple[np.ndarray, np.ndarray]:
    """(times (N,), positions (N, D)) of a Trajectory, or of an (N, D) array of positions on
    the task's grid."""
    if hasattr(trajectory, "positions"):
        positions = np.asarray(trajectory.positions, dtype=float)
        times = getattr(trajectory, "times", None)
    else:
        positions = np.asarray(trajectory, dtype=float)
        times = None
    if positions.ndim != 2 or positions.shape[1] != task.n_joints or len(positions) < 1:
        raise ValueError(f"the trajectory's positions must be (N, {task.n_joints}) for the "
                         f"task's {task.n_joints} joints, got shape {positions.shape}")
    times = np.asarray(task.grid.times if times is None else times, dtype=float)
    if times.shape != (len(positions),):
        raise ValueError(f"the trajectory has {len(positions)} positions but {times.size} "
                         "times")
    if not (np.isfinite(positions).all() and np.isfinite(times).all()):
        raise ValueError("the trajectory holds non-finite positions or times")
    if len(times) > 1 and not (np.diff(times) > 0).all():
        raise ValueError("the trajectory's times must increase")
    return times, positions


def animate(task, trajectory: Any, path: str | os.PathLike, *, fps: float = DEFAULT_FPS,
            title: str | None = None, view: str = "auto",
            size: tuple[int, int] = DEFAULT_SIZE) -> Animation:
    """Draws the task's robot following ``trajectory`` (a Trajectory, or (N, D) joint
    positions on the task's grid) into ``path``, a .gif or an .mp4, written atomically.

    fps: frames per second, in [0.01, 50]; a frame every 1/fps s of the movement, so it plays in
    real time. view: "top" (x-y, from above), "3d", or "auto": top for a movement whose links
    all stay in one horizontal plane (the SCARA's), else 3-D. size: (width, height) pixels.
    """
    suffix = check_output_path(path)
    fps = _checked_fps(fps)
    width, height = _checked_size(size, suffix)
    if view not in VIEWS:
        raise ValueError(f"view must be one of {', '.join(VIEWS)}, got {view!r}")
    times, positions = _movement(task, trajectory)
    steps = frame_steps(times, fps)

    # Every link of the chain, base to tool: the arm is the polyline through their origins.
    solver = pi2kcca.KinematicsSolver(task.chain)
    links = list(task.chain.link_names)
    demo = task.demonstration
    demo_times = np.asarray(demo.grid.times, dtype=float)
    # The demonstration's step at each frame's time (its last after it ends, if it is shorter).
    demo_steps = _nearest(demo_times, times[steps] - times[0] + demo_times[0])
    mm = 1e3
    arm = np.stack([solver.positions(positions[steps], link) for link in links], axis=1) * mm
    ghost = np.stack([solver.positions(np.asarray(demo.positions)[demo_steps], link)
                      for link in links], axis=1) * mm  # (frames, links, 3)
    tool = solver.positions(positions, task.chain.tip_link) * mm  # every step, for the trail
    ghost_path = solver.positions(np.asarray(demo.positions), task.chain.tip_link) * mm
    vias = np.array([v.target_position for v in task.via_points], dtype=float).reshape(-1, 3) * mm
    end = np.asarray(task.end_position, dtype=float) * mm
    everything = np.concatenate([arm.reshape(-1, 3), ghost.reshape(-1, 3), tool, ghost_path,
                                 vias, end[None]])
    if view == "auto":
        view = "top" if np.ptp(everything[:, 2]) < 1e-3 else "3d"  # within a micrometre

    fig = Figure(figsize=(width / DPI, height / DPI), dpi=DPI)
    canvas = FigureCanvasAgg(fig)
    ax: Any  # an Axes, or an Axes3D
    if view == "top":
        ax = fig.add_axes((0.1, 0.1, 0.64, 0.78))
        pick = [0, 1]
    else:
        ax = fig.add_axes((-0.03, 0.05, 0.8, 0.85), projection="3d")
        pick = [0, 1, 2]

    def plot(points, **style):
        points = np.asarray(points).reshape(-1, 3)
        return ax.plot(*(points[:, i] for i in pick), **style)[0]

    plot(ghost_path, color="#808080", linestyle="--", linewidth=1.2)
    plot(tool[:1], marker="o", markersize=8, color="#2ca02c", markeredgecolor="black",
         linestyle="none")
    plot(end, marker="s", markersize=8, color="#444444", markeredgecolor="black",
         linestyle="none")
    # The moving artists (animated: left out of the full draw, drawn onto each frame).
    moving = {
        "ghost": plot(ghost[0], color=GHOST_COLOUR, linewidth=4.0, marker="o", markersize=4,
                      solid_capstyle="round", alpha=0.8),
        "trail": plot(tool[:1], color=TRAIL_COLOUR, linewidth=1.8),
        "arm": plot(arm[0], color=ARM_COLOUR, linewidth=4.5, marker="o", markersize=5,
                    markerfacecolor="white", markeredgecolor=ARM_COLOUR,
                    solid_capstyle="round"),
        "tool": plot(tool[:1], marker="o", markersize=6, color=TRAIL_COLOUR,
                     markeredgecolor="black", linestyle="none"),
        # The via points above the arm, so that the cross stays visible as the tool passes.
        "via": plot(vias, marker="X", markersize=12, color=VIA_COLOUR, markeredgecolor="black",
                    markeredgewidth=0.8, linestyle="none"),
    }
    # Only the seconds change: a text costs about 0.5 ms per glyph to draw (matplotlib
    # renders glyph by glyph), the largest part of a frame with the whole sentence.
    clock = fig.text(0.03, 0.93, "", fontsize=10, family="monospace")
    fig.text(0.03, 0.89, f"of {times[-1] - times[0]:.2f} s", fontsize=8, color="#555555")
    for artist in [*moving.values(), clock]:
        artist.set_animated(True)
    _limits(ax, everything, view)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if view == "3d":
        ax.set_zlabel("z (mm)")
        ax.view_init(elev=25, azim=-60)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(5))
        ax.tick_params(labelsize=8, pad=0)
    else:
        ax.grid(True, alpha=0.35)
    # The via points' times beside them, placed in the 2-D frame the axes draw in.
    for v, (x, y) in zip(task.via_points, _projected(ax, vias, view)):
        ax.annotate(f"{v.time:g} s", (x, y), textcoords="offset points", xytext=(9, -14),
                    fontsize=9, color=VIA_LABEL_COLOUR)
    fig.legend(handles=[
        Line2D([], [], color=ARM_COLOUR, linewidth=4, label="arm"),
        Line2D([], [], color=GHOST_COLOUR, linewidth=4, label="demonstration"),
        Line2D([], [], color=TRAIL_COLOUR, linewidth=1.8, label="tool's trail"),
        Line2D([], [], marker="X", markersize=9, color=VIA_COLOUR, markeredgecolor="black",
               linestyle="none", label="via point"),
        Line2D([], [], marker="o", markersize=7, color="#2ca02c", markeredgecolor="black",
               linestyle="none", label="start point"),
        Line2D([], [], marker="s", markersize=7, color="#444444", markeredgecolor="black",
               linestyle="none", label="end point")],
        loc="center right", fontsize=8, frameon=False)
    fig.suptitle(title if title is not None else task.name, fontsize=10)

    canvas.draw()  # the still image, and the 3-D projection the moving artists use
    background = canvas.copy_from_bbox(fig.bbox)
    still = np.asarray(canvas.buffer_rgba()).copy()  # (height, width, 4) RGBA
    via_pixels = tuple((float(x), float(height - y)) for x, y in
                       ax.transData.transform(_projected(ax, vias, view)))

    def frame(k: int) -> memoryview:
        """Frame k drawn on the canvas: its RGBA pixels, valid until the next frame."""
        step = steps[k]
        canvas.restore_region(background)
        _set(moving["ghost"], ghost[k], view)
        _set(moving["trail"], tool[:step + 1], view)
        _set(moving["arm"], arm[k], view)
        _set(moving["tool"], tool[step:step + 1], view)
        for artist in moving.values():
            ax.draw_artist(artist)
        clock.set_text(f"t = {times[step] - times[0]:.2f} s")
        fig.draw_artist(clock)
        return canvas.buffer_rgba()

    if suffix == ".gif":
        _write_gif(path, frame, len(steps), fps, (width, height), still)
    else:
        _write_mp4(path, frame, len(steps), fps, (width, height))
    return Animation(Path(path), tuple(steps), fps, width, height, view, via_pixels)


def _limits(ax, points: np.ndarray, view: str) -> None:
    # Equal scale on every axis with a margin, fixed for the whole animation. From above, the
    # spans are in the proportion of the axes' box, so that equal scale needs no other limits.
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2
    if view == "top":
        box = ax.get_position().transformed(ax.figure.transFigure)  # pixels
        ratio = box.width / box.height
        half_x = max((high[0] - low[0]) / 2, ratio * (high[1] - low[1]) / 2, 1.0) * 1.12
        ax.set_xlim(centre[0] - half_x, centre[0] + half_x)
        ax.set_ylim(centre[1] - half_x / ratio, centre[1] + half_x / ratio)
    else:
        half = max(np.max(high - low) / 2, 1.0) * 1.05
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1, 1, 1))


def _set(line, points: np.ndarray, view: str) -> None:
    points = np.asarray(points).reshape(-1, 3)
    if view == "top":
        line.set_data(points[:, 0], points[:, 1])
    else:
        line.set_data_3d(points[:, 0], points[:, 1], points[:, 2])


def _projected(ax, points: np.ndarray, view: str) -> np.ndarray:
    """(P, 2) coordinates of points (P, 3) in the frame the axes draw 2-D artists in (their
    transData): x-y from above, or the 3-D projection of the axes' current view."""
    if view == "top" or len(points) == 0:
        return points[:, :2]
    from mpl_toolkits.mplot3d import proj3d

    x, y, _ = proj3d.proj_transform(points[:, 0], points[:, 1], points[:, 2], ax.get_proj())
    return np.column_stack([x, y])


class _Palette:
    """One palette for every frame of a GIF, and an exact nearest-colour map onto it.

    The palette is median cut's of the first and the last frame side by side (the last has
    the whole trail), with the pure colours drawn made exact (median cut gives a box its
    mean, so white would come out (252, 252, 252)). Pillow's own mapping onto a palette goes
    through a cache of 4-level cells and does not always pick the nearest entry (it sent white
    to (248, 249, 251)); this one remembers the nearest entry of each 24-bit colour met, in a
    table of 2^24 entries, so that a pixel costs one look-up: frames have a few thousand
    colours (the antialiasing of a handful) and share most of them."""

    UNKNOWN = 0xFFFF

    def __init__(self, frames: list[np.ndarray]):
        both = PIL.Image.fromarray(np.concatenate(frames, axis=1))
        entries = np.array(both.quantize(colors=256, method=PIL.Image.Quantize.MEDIANCUT,
                                         dither=PIL.Image.Dither.NONE).getpalette(),
                           dtype=int).reshape(-1, 3)
        for colour in ("#ffffff", "#000000", ARM_COLOUR, TRAIL_COLOUR, VIA_COLOUR):
            rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
            entries[np.argmin(np.abs(entries - rgb).max(axis=1))] = rgb
        self.entries = entries
        self.flat = entries.ravel().tolist()
        self.table = np.full(1 << 24, self.UNKNOWN, dtype=np.uint16)

    def indices(self, key: np.ndarray) -> np.ndarray:
        """The palette index of each 24-bit colour of ``key`` (R | G << 8 | B << 16)."""
        index = self.table[key]
        unknown = index == self.UNKNOWN
        if unknown.any():
            new = np.unique(key[unknown])
            rgb = np.stack([new & 255, (new >> 8) & 255, new >> 16], axis=1).astype(int)
            self.table[new] = ((rgb[:, None, :] - self.entries[None]) ** 2).sum(axis=2).argmin(
                axis=1)
            index = self.table[key]
        return index.astype(np.uint8)


def _colours(rgba: Any) -> np.ndarray:
    # A frame's pixels as 24-bit colours, R | G << 8 | B << 16 (the bytes are R, G, B, A).
    return np.asarray(rgba).view("<u4")[..., 0] & 0xFFFFFF


def _write_gif(path, frame, n: int, fps: float, size: tuple[int, int],
               background: np.ndarray) -> None:
    last = np.asarray(frame(n - 1))[..., :3].copy()
    first = np.asarray(frame(0))[..., :3].copy()
    palette = _Palette([first, last])
    # A frame differs from the still background only where the moving artists are (a tenth
    # of it or less): only those pixels are looked up.
    still = _colours(background)
    still_index = palette.indices(still)
    images = []
    for k in range(n):
        key = _colours(frame(k))
        moved = key != still
        index = still_index.copy()
        index[moved] = palette.indices(key[moved])
        image = PIL.Image.frombuffer("P", size, index.tobytes(), "raw", "P", 0, 1)
        image.putpalette(palette.flat)
        images.append(image)
    with atomic_file(path, binary=True) as stream:
        images[0].save(stream, format="GIF", save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0, optimize=False)


def _write_mp4(path, frame, n: int, fps: float, size: tuple[int, int]) -> None:
    # The canvas's RGBA pixels piped into ffmpeg, encoded as H.264 in yuv420p (what every
    # player reads) into a temporary folder (MP4 needs a file it can seek in), then copied
    # to path atomically.
    with tempfile.TemporaryDirectory(prefix="pi2kcca-mp4-") as folder:
        encoded = Path(folder) / "animation.mp4"
        command = [ffmpeg_executable(), "-nostdin", "-hide_banner", "-loglevel", "error",
                   "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{size[0]}x{size[1]}",
                   "-r", f"{fps:g}", "-i", "-", "-an", "-c:v", "libx264", "-pix_fmt",
                   "yuv420p", "-crf", "20", "-movflags", "+faststart", str(encoded)]
        with subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE) as ffmpeg:
            assert ffmpeg.stdin is not None and ffmpeg.stderr is not None
            try:
                for k in range(n):
                    ffmpeg.stdin.write(frame(k))
                ffmpeg.stdin.close()
            except BrokenPipeError:
                pass  # ffmpeg has stopped: its message follows
            message = ffmpeg.stderr.read().decode(errors="replace").strip()
        if ffmpeg.returncode != 0:
            raise RuntimeError(f"ffmpeg could not write {path} (exit status "
                               f"{ffmpeg.returncode}): {message or 'no message'}")
        with atomic_file(path, binary=True) as stream, open(encoded, "rb") as source:
            shutil.copyfileobj(source, stream)


# --- The output folder of a run ------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class StoredMovement:
    """A trajectory.json (``report.export_policy``): joint names, times (N,) s, positions
    (N, D), and what it says of its run (task, algorithm, iterations, ...)."""

    joint_names: list[str]
    times: np.ndarray
    positions: np.ndarray
    meta: dict[str, Any]


def read_trajectory_json(path: str | os.PathLike) -> StoredMovement:
    """A trajectory.json read and checked; ValueError naming the file and what is wrong."""
    path = Path(path)
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"cannot read {path}: {error}") from None
    if not isinstance(document, dict) or document.get("format") != "pi2kcca.trajectory":
        raise ValueError(f"{path} is not a pi2kcca trajectory (expected \"format\": "
                         "\"pi2kcca.trajectory\")")
    names, points = document.get("joint_names"), document.get("points")
    if not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)):
        raise ValueError(f"{path}: joint_names must be a list of names")
    if not isinstance(points, list) or not points:
        raise ValueError(f"{path}: points must be a non-empty list")
    times = np.empty(len(points))
    positions = np.empty((len(points), len(names)))
    for i, point in enumerate(points):
        try:
            times[i] = point["time_from_start"]
            if len(point["positions"]) != len(names):
                raise ValueError
            positions[i] = point["positions"]
        except (TypeError, KeyError, ValueError):
            raise ValueError(f"{path}: point {i} needs a time_from_start and {len(names)} "
                             "positions, one per joint, all numbers") from None
    meta = {k: v for k, v in document.items() if k not in ("points", "joint_names")}
    return StoredMovement(names, times, positions, meta)


def animate_run(directory: str | os.PathLike, path: str | os.PathLike | None = None, *,
                task: str | None = None, fps: float = DEFAULT_FPS, view: str = "auto",
                size: tuple[int, int] = DEFAULT_SIZE) -> Animation:
    """``animate`` of the movement a run folder holds (its trajectory.json), written to
    ``path`` (default: DIRECTORY/animation.gif). ``task``: a preset name or task file, for a
    run whose task the folder does not identify (see ``pi2kcca animate --help``)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ValueError(f"{directory} is not a folder (expected the output folder of "
                         "`pi2kcca run`)")
    if not (directory / "trajectory.json").exists():
        raise ValueError(f"{directory} holds no run: no trajectory.json (expected the output "
                         "folder of `pi2kcca run` or a learned/TASK/ALGORITHM/ folder of "
                         "`pi2kcca reproduce`)")
    path = Path(path) if path is not None else directory / "animation.gif"
    suffix = check_output_path(path)  # before the work
    _checked_fps(fps)
    _checked_size(size, suffix)
    movement = read_trajectory_json(directory / "trajectory.json")
    the_task = task_of_run_folder(directory, movement.meta.get("task"), task)
    if movement.joint_names != list(the_task.joint_names):
        raise ValueError(f"the trajectory's joints {', '.join(movement.joint_names)} are not "
                         f"the task {the_task.name}'s {', '.join(the_task.joint_names)}")
    check_on_grid(movement.times, the_task, directory / "trajectory.json")
    meta = movement.meta
    what = [ALGORITHM_LABELS.get(meta["algorithm"], str(meta["algorithm"]))
            ] if "algorithm" in meta else []
    if "iterations" in meta:
        what.append(f"{meta['iterations']} iterations")
    title = the_task.name + (f": {', '.join(what)}" if what else "")
    return animate(the_task, _Stored(movement.times, movement.positions), path, fps=fps,
                   title=title, view=view, size=size)


def check_on_grid(times: np.ndarray, task, where: Path) -> None:
    """A stored movement of a run of ``task`` is on the task's time grid: as many points as
    steps, at the grid's times (to a millionth of a step). ValueError naming the file and the
    first difference otherwise: a trajectory.json cut short, or with other times, was drawn
    without a word (issue 27), and its frames were not the run's movement."""
    grid = np.asarray(task.grid.times, dtype=float)
    if len(times) != len(grid):
        raise ValueError(f"{where} has {len(times)} points, but the task {task.name} has "
                         f"{len(grid)} time steps ({task.grid.duration:g} s every "
                         f"{task.grid.dt:g} s): not a whole movement of this task")
    off = np.flatnonzero(np.abs(times - grid) > 1e-6 * task.grid.dt)
    if off.size:
        i = int(off[0])
        raise ValueError(f"{where}: point {i} is at time_from_start {times[i]:g} s, but step "
                         f"{i} of the task {task.name} is at {grid[i]:g} s (every "
                         f"{task.grid.dt:g} s): not this task's time grid")


@dataclasses.dataclass(frozen=True)
class _Stored:
    times: np.ndarray
    positions: np.ndarray


__all__ = ["Animation", "StoredMovement", "animate", "animate_run", "check_output_path",
           "ffmpeg_executable", "frame_steps", "read_trajectory_json"]
