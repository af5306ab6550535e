"""Learning on a robot that differs from its model (issue 25): the gap presets
(sawyer-one-via-gap, scara-two-via-gap), every roll-out executed on the task's actual robot
(its calibration errors drawn from the repeat's robot seed: each repeat is another robot, the
same one for every optimiser and start).

Printed per preset:

1. the model's optimum executed on the robot without learning (0 roll-outs): how far it
   misses the via points, and how many of the seeds' robots it succeeds on;
2. each of the four algorithms and pycma's two baselines, from the model's warm start and from
   the demonstration, under one protocol (the same for every optimiser, written here):
   - tuning: the exploration (lambda_init; pycma's sigma0 = its square root) over the same
     grid for every optimiser and start, EXPLORATIONS, on TUNING_SEEDS seeds disjoint from the
     evaluation seeds (base seed 1000), the task's 80 iterations; kept: the value with the
     fewest median roll-outs to the first success, ties (or no success) broken by the most
     successes at the end, then by the lowest median final cost;
   - evaluation: the 20 evaluation seeds of `pi2kcca reproduce` (base seed 0), 80 iterations:
     success at the end (of 20), the median roll-outs on the robot to the first success (a run
     that never succeeded counts as infinite; "-" when fewer than half succeeded), and of the
     runs that reached success, how many kept it to the end.

Run: ``.venv/bin/python benchmarks/bench_gap.py`` (``--quick`` for 5 evaluation seeds and a
smaller grid; ``--workers N``). Figures and the date they were measured are in
benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import math
import os
import statistics
import time

import numpy as np

import pi2kcca
from pi2kcca.evaluators import RobotEvaluator
from pi2kcca.executors import pool_context
from pi2kcca.plan import RunSpec, derive_seed
from pi2kcca.runs import median_rollouts_to_success, run
from pi2kcca.starts import warm_start
from pi2kcca.task_files import resolve_task, task_of

PRESETS = ("sawyer-one-via-gap", "scara-two-via-gap")
OPTIMIZERS = ("pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca", "sep_cma_es", "cma_es")
STARTS = ("model", "demonstration")
# Multiples of the task's own exploration (its lambda_init, tuned for the demonstration's start).
EXPLORATIONS = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0)
TUNING_SEEDS = 5


def one(job):
    preset, optimizer, start, exploration, seed, robot_seed, iterations = job
    source = resolve_task(preset)
    spec = RunSpec(source, optimizer, 0, seed, iterations, (("exploration", exploration),), (),
                   start, robot_seed)
    record = run(spec)
    s = record.success
    return (s.rollouts_to_success, s.at_end, s.reached, record.final_cost)


def summary(outcomes):
    rollouts = [o[0] for o in outcomes]
    return {"median_rollouts": median_rollouts_to_success(rollouts),
            "at_end": sum(o[1] for o in outcomes), "reached": sum(o[2] for o in outcomes),
            "kept": sum(o[1] and o[2] for o in outcomes), "n": len(outcomes),
            "median_cost": statistics.median(o[3] for o in outcomes)}


def tuning_key(s):
    m = s["median_rollouts"]
    return (math.inf if m is None else m, -s["at_end"], s["median_cost"])


def model_optimum_on_robots(preset, seeds):
    task = task_of(resolve_task(preset))
    weights = np.asarray(warm_start(task, "model").weights)
    misses, successes = [], 0
    for seed in seeds:
        errors = RobotEvaluator(task, seed).robot.tip_errors(weights)
        misses.append(max(errors.via_mm))
        successes += bool(errors.within_tolerances)
    return misses, successes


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
    grid = EXPLORATIONS[::2] if args.quick else EXPLORATIONS
    if args.wide:
        grid = (*grid, 3.0, 10.0)
    started = time.perf_counter()
    print(f"pi2kcca {pi2kcca.__version__}; {repeats} evaluation seeds, {TUNING_SEEDS} tuning "
          f"seeds per value, exploration grid {grid} x the task's lambda_init")
    with concurrent.futures.ProcessPoolExecutor(args.workers, mp_context=pool_context()) as pool:
        for preset in args.presets:
            task = task_of(resolve_task(preset))
            iterations = task.iterations
            evaluation = [derive_seed(0, preset, "robot", r) for r in range(repeats)]
            misses, ok = model_optimum_on_robots(preset, evaluation)
            print(f"\n{preset} ({iterations} iterations; tolerances via "
                  f"{task.tolerances.via_mm:g} mm, end {task.tolerances.end_mm:g} mm)")
            print(f"  the model's optimum on the robots, no learning (0 roll-outs): succeeds "
                  f"on {ok}/{len(evaluation)}; via miss median {statistics.median(misses):.2f}"
                  f" mm (range {min(misses):.2f}-{max(misses):.2f})")
            print(f"  {'optimizer':<14}{'start':<15}{'exploration':>12}{'success':>9}"
                  f"{'roll-outs':>11}{'reached, kept':>15}{'median J':>12}")
            for optimizer in args.optimizers:
                for start in STARTS:
                    tuning = {}
                    for factor in grid:
                        value = factor * task.exploration
                        jobs = [(preset, optimizer, start, value,
                                 derive_seed(1000, preset, optimizer, r),
                                 derive_seed(1000, preset, "robot", r), iterations)
                                for r in range(TUNING_SEEDS)]
                        tuning[value] = summary(list(pool.map(one, jobs)))
                    best = min(tuning, key=lambda v: tuning_key(tuning[v]))
                    jobs = [(preset, optimizer, start, best,
                             derive_seed(0, preset, optimizer, r), evaluation[r], iterations)
                            for r in range(repeats)]
                    s = summary(list(pool.map(one, jobs)))
                    m = s["median_rollouts"]
                    print(f"  {optimizer:<14}{start:<15}{best:>12.4g}"
                          f"{str(s['at_end']) + '/' + str(s['n']):>9}"
                          f"{'-' if m is None else f'{m:g}':>11}"
                          f"{str(s['reached']) + ', ' + str(s['kept']):>15}"
                          f"{s['median_cost']:>12.4g}", flush=True)
    print(f"\n({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
