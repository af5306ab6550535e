"""Scheduling overhead per run of the Ray executor against the local one (pi2kcca.executors).

The plan is the default reproduce: 480 runs (6 tasks x 4 algorithms x 20 repeats x 80
iterations), without the figures and report (they do not depend on the executor). The
difference in wall time per run between the executors is the scheduling: submitting, shipping
the RunSpec and the record back, storing it. `--iterations 1` makes the runs' own work
negligible, so that the overhead is nearly all that is measured.

Both executors use every core; the local Ray instance is started once, before the clock runs
(its start-up time is printed apart), and warmed up with one pass. Each executor runs the plan
--times times (default 3) into a fresh folder; the medians are printed in ms per run.

Run: bash benchmarks/run.sh  (or .venv/bin/python benchmarks/bench_executors.py [--iterations N])
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pi2kcca import executors, experiment


def wall(plan, executor, folder: Path) -> float:
    start = time.perf_counter()
    experiment.run_experiment(plan, folder, executor=executor)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, help="per run (default: the task's, 80)")
    parser.add_argument("--times", type=int, default=3, help="repetitions (default 3)")
    args = parser.parse_args()
    try:
        import ray
    except ImportError:
        print("bench_executors: Ray is not installed (pip install \"pi2kcca[ray]\"); skipped")
        return
    cores = os.cpu_count() or 1
    plan = experiment.make_plan(iterations=args.iterations)
    n = len(plan.runs())
    walls: dict[str, list[float]] = {"local": [], "ray": []}
    with tempfile.TemporaryDirectory(prefix="pi2kcca-bench-") as tmp:
        start = time.perf_counter()
        ray.init(num_cpus=cores, include_dashboard=False, log_to_driver=False)
        startup = time.perf_counter() - start
        try:
            # Passes alternate, after one warm-up pass each (Ray starts its worker processes on
            # first use), so that a change in the machine's load hits both executors alike.
            for k in range(args.times + 1):
                for name in walls:
                    executor = (executors.LocalExecutor(cores) if name == "local" else
                                executors.RayExecutor())
                    seconds = wall(plan, executor, Path(tmp) / f"{name}-{k}")
                    if k:
                        walls[name].append(seconds / n)
        finally:
            ray.shutdown()
    local, on_ray = (float(np.median(walls[name])) for name in ("local", "ray"))
    iterations = args.iterations or "80 (the tasks')"
    print(f"executors: default reproduce's {n} runs x {iterations} iterations on {cores} cores, "
          f"median of {args.times} "
          f"(Python {sys.version.split()[0]}, Ray {ray.__version__})")
    print(f"  local processes: {local * 1e3:.2f} ms wall per run")
    print(f"  Ray (local instance): {on_ray * 1e3:.2f} ms wall per run, i.e. "
          f"{(on_ray - local) * 1e3:+.2f} ms per run of scheduling overhead against local "
          f"(Ray start-up {startup:.1f} s once, not included)")


if __name__ == "__main__":
    main()
