"""Wall time of `pi2kcca animate` of an 80-iteration Sawyer run, against issue 15's goal of
10 s on the project's 2-core machine, and against what a user would write instead:
matplotlib's FuncAnimation saved by its PillowWriter, which redraws the whole figure for every
frame.

Run: bash benchmarks/run.sh  (or .venv/bin/python benchmarks/bench_animation.py [--times N])
It runs the command line as a user does (a fresh interpreter each time): `pi2kcca run
sawyer-one-via` (80 iterations, figures skipped) into a temporary folder, then `pi2kcca animate`
of it N times (default 3; the median is printed), as GIF and, when an ffmpeg is there, as MP4.
Then, in this process, animate() alone and the FuncAnimation of the same frames (61 frames, 3 s
at 20 fps, 640 x 480 pixels, in 3-D: the arm, the demonstration's ghost, the trail, the via
point, the time).
"""

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

GOAL_S = 10.0  # issue 15: `pi2kcca animate` of an 80-iteration Sawyer run
TASK = "sawyer-one-via"


def wall(*args: str) -> tuple[float, float]:
    """Wall time and CPU time (user + system) of a `pi2kcca` command in a fresh interpreter."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pi2kcca", *args], check=True,
                   stdout=subprocess.DEVNULL)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return elapsed, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def func_animation(task, trajectory, path: Path, fps: float) -> int:
    """The same scene through matplotlib.animation.FuncAnimation and PillowWriter: each frame
    sets the lines' data and the writer draws the whole figure (axes, panes, ticks, labels)."""
    import pi2kcca
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from pi2kcca.animation import frame_steps

    solver = pi2kcca.KinematicsSolver(task.chain)
    links = list(task.chain.link_names)
    q = np.asarray(trajectory.positions)
    demo = np.asarray(task.demonstration.positions)
    steps = frame_steps(np.asarray(trajectory.times), fps)
    arm = np.stack([solver.positions(q[steps], link) for link in links], axis=1) * 1e3
    ghost = np.stack([solver.positions(demo[steps], link) for link in links], axis=1) * 1e3
    tool = solver.positions(q, task.chain.tip_link) * 1e3
    via = np.array([v.target_position for v in task.via_points]) * 1e3
    fig = Figure(figsize=(6.4, 4.8), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    points = np.concatenate([arm.reshape(-1, 3), ghost.reshape(-1, 3), via])
    centre, half = points.mean(axis=0), np.ptp(points, axis=0).max() / 2 * 1.05
    for axis, c in zip("xyz", centre):
        getattr(ax, f"set_{axis}lim")(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ghost_line, = ax.plot(*ghost[0].T, color="#b4b4b4", linewidth=4)
    trail, = ax.plot(*tool[:1].T, color="#e08214")
    arm_line, = ax.plot(*arm[0].T, color="#1f5fbf", linewidth=4.5, marker="o")
    ax.plot(*via.T, marker="X", markersize=12, color="#d62728", linestyle="none")
    clock = fig.text(0.03, 0.93, "")

    def update(k):
        ghost_line.set_data_3d(*ghost[k].T)
        trail.set_data_3d(*tool[:steps[k] + 1].T)
        arm_line.set_data_3d(*arm[k].T)
        clock.set_text(f"t = {trajectory.times[steps[k]]:.2f} s")
        return ghost_line, trail, arm_line, clock

    FuncAnimation(fig, update, frames=len(steps)).save(str(path), writer=PillowWriter(fps=fps))
    return len(steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--times", type=int, default=3, help="repetitions (default 3)")
    args = parser.parse_args()
    import pi2kcca
    from pi2kcca.animation import animate, ffmpeg_executable, read_trajectory_json

    with tempfile.TemporaryDirectory(prefix="pi2kcca-bench-") as tmp:
        run_dir = Path(tmp) / "run"
        run_s, _ = wall("run", TASK, "--output", str(run_dir), "--no-figures", "--quiet")
        gifs = np.array([wall("animate", str(run_dir)) for _ in range(args.times)])
        try:
            ffmpeg_executable()
            mp4s = np.array([wall("animate", str(run_dir), "-o", str(Path(tmp) / "a.mp4"))
                             for _ in range(args.times)])
        except RuntimeError as error:
            mp4s, why = np.zeros((0, 2)), str(error)
        task = pi2kcca.load_task(TASK)
        stored = read_trajectory_json(run_dir / "trajectory.json")
        movement = type("Movement", (), {"times": stored.times, "positions": stored.positions})
        animate(task, movement, Path(tmp) / "warm.gif")  # imports and fonts, as in a command
        start, cpu = time.perf_counter(), time.process_time()
        drawn = animate(task, movement, Path(tmp) / "a.gif")
        inside, inside_cpu = time.perf_counter() - start, time.process_time() - cpu
        start, cpu = time.perf_counter(), time.process_time()
        frames = func_animation(task, movement, Path(tmp) / "funcanimation.gif", drawn.fps)
        instead, instead_cpu = time.perf_counter() - start, time.process_time() - cpu
        size_kb = drawn.path.stat().st_size / 1e3

    gif, gif_cpu = np.median(gifs, axis=0)
    load = os.getloadavg()[0]
    print(f"pi2kcca animate of an 80-iteration {TASK} run: {drawn.frames} frames ({drawn.fps:g} "
          f"fps of the 3 s movement), {drawn.width} x {drawn.height} pixels, in 3-D; "
          f"{os.cpu_count()} cores, load average {load:.1f} at the end")
    print(f"  pi2kcca run {TASK} (80 iterations, --no-figures): {run_s:.1f} s")
    spread = (f" (min {gifs[:, 0].min():.1f} s, max {gifs[:, 0].max():.1f} s)"
              if len(gifs) > 1 else "")
    print(f"  pi2kcca animate RUN_DIR (GIF, {size_kb:.0f} kB), the whole command: {gif:.1f} s"
          f"{spread}, median of {len(gifs)}, {gif_cpu:.1f} s of CPU  (goal <= {GOAL_S:.0f} s: "
          f"{'met' if gif <= GOAL_S else 'NOT met'})")
    if len(mp4s):
        mp4, mp4_cpu = np.median(mp4s, axis=0)
        print(f"  pi2kcca animate RUN_DIR -o a.mp4, the whole command: {mp4:.1f} s, median of "
              f"{len(mp4s)}, {mp4_cpu:.1f} s of CPU (ffmpeg's included)")
    else:
        print(f"  MP4 not measured: {why}")
    print(f"  animate() alone, in a warm process: {inside:.2f} s = "
          f"{inside / drawn.frames * 1e3:.0f} ms per frame ({inside_cpu:.2f} s of CPU)")
    print(f"  instead, matplotlib FuncAnimation + PillowWriter ({frames} frames, the whole "
          f"figure drawn per frame): {instead:.2f} s = {instead / frames * 1e3:.0f} ms per "
          f"frame ({instead_cpu:.2f} s of CPU), {instead / inside:.1f}x animate()")

if __name__ == "__main__":
    main()
