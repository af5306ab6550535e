"""Wall time of the main job: the full default `pi2kcca reproduce` (6 tasks, the paper's three
and their task-space twins, x 4 algorithms x 20 repeats x 80 iterations = 480 runs, 38,400
iterations), figures and report included, on all
cores (not pinned: the runs are spread over worker processes). Targets, on the project's
2-core development machine: under 30 s (the README's), and issue 16's goal of 5 s on a quiet
machine, which the six-task default does not meet (docs/hardening.md says why).

Run: bash benchmarks/run.sh  (or .venv/bin/python benchmarks/bench_reproduce.py [--times N])
It runs the command line exactly as a user does (a fresh interpreter, the default settings)
into a temporary folder, N times (default 1: one run is the figure a user waits for), and
prints the wall time, the share spent in the runs, the share spent after them (the figures,
report.md, the CSV files and the learned policies, as results.json's `execution` records it),
and the time per iteration it implies.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_S = 30.0
GOAL_S = 5.0  # issue 16, item 23


def once(folder: Path) -> tuple[float, dict]:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pi2kcca", "reproduce", "--output", str(folder),
                    "--quiet"], check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    return wall, json.loads((folder / "results.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--times", type=int, default=1, help="repetitions (default 1)")
    args = parser.parse_args()
    walls, runs_times, after_times = [], [], []
    with tempfile.TemporaryDirectory(prefix="pi2kcca-bench-") as tmp:
        for k in range(args.times):
            wall, results = once(Path(tmp) / f"results-{k}")
            walls.append(wall)
            execution = results["execution"]
            runs_times.append(execution["runs_wall_time_s"])
            after_times.append(execution["wall_time_s"] - execution["runs_wall_time_s"])
    plan = results["plan"]
    runs = len(results["runs"])
    iterations = sum(r["iterations"] for r in results["runs"])
    workers = results["execution"]["workers"]
    wall, runs_wall = float(np.median(walls)), float(np.median(runs_times))
    after_runs = float(np.median(after_times))
    spread = f" (min {min(walls):.1f} s, max {max(walls):.1f} s)" if len(walls) > 1 else ""
    repeats = runs // (len(plan["tasks"]) * len(plan["algorithms"]))
    print(f"pi2kcca reproduce, full default: {len(plan['tasks'])} tasks x "
          f"{len(plan['algorithms'])} algorithms x {repeats} repeats = {runs} runs, "
          f"{iterations} iterations, {workers} workers on {os.cpu_count()} cores")
    print(f"  wall time, figures and report included: {wall:.1f} s{spread}  (target < "
          f"{TARGET_S:.0f} s: {'met' if wall < TARGET_S else 'NOT met'}; issue 16's goal <= "
          f"{GOAL_S:.0f} s: {'met' if wall <= GOAL_S else 'NOT met'})")
    print(f"  of which the runs: {runs_wall:.1f} s; interpreter start, figures, report and "
          f"files: {wall - runs_wall:.1f} s")
    print(f"  after the runs (figures, report.md, CSV files, learned policies; results.json "
          f"aside): {after_runs:.1f} s")
    print(f"  per iteration: {wall / iterations * 1e3:.2f} ms wall in all, "
          f"{runs_wall / iterations * 1e3:.2f} ms wall in the runs = "
          f"{runs_wall * workers / iterations * 1e3:.2f} ms of one core "
          f"(K = 10 roll-outs, the update, the noise-free cost)")


if __name__ == "__main__":
    main()
