"""Learning on a robot that differs from its model (issue 25): the gap presets
(sawyer-one-via-gap, scara-two-via-gap), every roll-out executed on the task's actual robot
(its calibration errors drawn from the repeat's robot seed: each repeat is another robot, the
same one for every optimiser and start).

Printed per preset, by step 7 of the comparison's protocol (pi2kcca.gap_comparison, whose
docstring states it; ``python -m pi2kcca.comparison --tasks sawyer-one-via-gap
scara-two-via-gap --baselines`` gives the same figures as Markdown):

1. the model's optimum executed on the robot without learning (0 roll-outs): how far it
   misses the via points, and how many of the seeds' robots it succeeds on;
2. each of the four algorithms and pycma's two baselines, from the model's warm start and from
   the demonstration, its exploration tuned by the fewest median roll-outs to the first success
   (ties: the most successes at the end, then the lowest median final cost): success at the end
   (of 20), the median roll-outs on the robot to the first success ("-" when fewer than half
   succeeded), and of the runs that reached success, how many kept it to the end;
3. error-informed refinement (`error_informed`, no exploration to tune), from the warm start.

Run: ``.venv/bin/python benchmarks/bench_gap.py`` (``--quick`` for 5 evaluation seeds and a
smaller grid; ``--workers N``). Figures and the date they were measured are in
benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import pi2kcca
from pi2kcca.gap_comparison import (SCALES, TUNING_SEEDS, compare_gap, model_optimum_on_robots,
                                    robot_seeds)
from pi2kcca.task_files import resolve_task, task_of

PRESETS = ("sawyer-one-via-gap", "scara-two-via-gap")
OPTIMIZERS = ("pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca", "sep_cma_es", "cma_es",
              "error_informed")


def print_row(optimizer, start, exploration, s):
    m = s["median_rollouts"]
    shown = "-" if exploration is None else f"{exploration:.4g}"
    print(f"  {optimizer:<14}{start:<15}{shown:>12}"
          f"{str(s['at_end']) + '/' + str(s['n']):>9}"
          f"{'-' if m is None else f'{m:g}':>11}"
          f"{str(s['reached']) + ', ' + str(s['kept']):>15}"
          f"{s['median_cost']:>12.4g}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--presets", nargs="+", default=list(PRESETS))
    parser.add_argument("--optimizers", nargs="+", default=list(OPTIMIZERS))
    parser.add_argument("--wide", action="store_true",
                        help="the grid up to 10 x the task's lambda_init (3 and 10 added), for "
                        "every optimiser alike")
    args = parser.parse_args()
    repeats = 5 if args.quick else 20
    grid = SCALES[::2] if args.quick else SCALES
    if args.wide:
        grid = (*grid, 3.0, 10.0)
    started = time.perf_counter()
    print(f"pi2kcca {pi2kcca.__version__}; {repeats} evaluation seeds, {TUNING_SEEDS} tuning "
          f"seeds per value, exploration grid {grid} x the task's lambda_init")
    for preset in args.presets:
        source = resolve_task(preset)
        task = task_of(source)
        print(f"\n{preset} ({task.iterations} iterations; tolerances via "
              f"{task.tolerances.via_mm:g} mm, end {task.tolerances.end_mm:g} mm)")
        # The model's optimum first (compare_gap reports it too), then the rows as they finish.
        none = model_optimum_on_robots(task, robot_seeds(preset, repeats))
        misses = none["via_mm"]
        print(f"  the model's optimum on the robots, no learning (0 roll-outs): succeeds "
              f"on {none['at_end']}/{none['n']}; via miss median {statistics.median(misses):.2f}"
              f" mm (range {min(misses):.2f}-{max(misses):.2f})")
        print(f"  {'optimizer':<14}{'start':<15}{'exploration':>12}{'success':>9}"
              f"{'roll-outs':>11}{'reached, kept':>15}{'median J':>12}")
        compare_gap(source, args.optimizers, args.workers, repeats, scales=grid,
                    on_row=print_row, methods=False)
    print(f"\n({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
