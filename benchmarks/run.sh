#!/usr/bin/env bash
# Prints every performance figure of pi2kcca: the C++ core (pinned to one core) and the Python
# API. Run after scripts/setup.sh --with-tests (Ray, MuJoCo, rosbags, imageio-ffmpeg):
#   bash benchmarks/run.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/cpp --target pi2kcca_bench >/dev/null
pin=()
command -v taskset >/dev/null && pin=(taskset -c 0)
"${pin[@]}" build/cpp/benchmarks/pi2kcca_bench
"${pin[@]}" .venv/bin/python benchmarks/bench_python.py
# The main job's wall time uses every core (its worker processes), so it is not pinned.
.venv/bin/python benchmarks/bench_reproduce.py
# The Ray executor's scheduling overhead per run against local processes (all cores).
.venv/bin/python benchmarks/bench_executors.py
# Issue 15: `pi2kcca animate` of an 80-iteration Sawyer run (goal <= 10 s), and the simulated
# execution and simulator-in-the-loop learning (goals: via error <= 1 mm, 80 iterations <= 60 s).
.venv/bin/python benchmarks/bench_animation.py
.venv/bin/python benchmarks/bench_simulation.py
# Issue 15: reading a demonstration from ROS 1 and ROS 2 bags against the same CSV.
.venv/bin/python benchmarks/bench_bags.py
# Issue 25: the warm starts from the model on every preset (goal: the Sawyer task-space preset
# solved in <= 1 s on one core).
"${pin[@]}" .venv/bin/python benchmarks/bench_warm_start.py
# Issue 26, item 3: error-informed refinement on the gap presets (goal: a median <= 3 robot
# trials to success, 20/20; about 3 minutes).
"${pin[@]}" .venv/bin/python benchmarks/bench_refine.py
# Not here, because it takes about an hour: the 1,000-iteration protocol of issue 14
# (docs/algorithms.md, "Long runs"):  .venv/bin/python benchmarks/bench_long_runs.py --seeds 20
