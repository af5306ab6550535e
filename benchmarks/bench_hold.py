"""Converging and holding (issue 26, items 1 and 2): the paper's update against the elitist
mean acceptance (``mean_acceptance``) and a success-rule step size that may grow above 1
(``step_size_max``), on the issue's four measurements. Every variant runs with the same
options for all four algorithms, through pi2kcca.runs.run (the library's seeds:
pi2kcca.plan.derive_seed of base seed 0, the task, the algorithm and the repeat, so the
variants see the same seeds; the gap presets' robots are derive_seed(0, preset, "robot", r),
as in bench_gap.py).

(a) hold: sawyer-one-via-task from the model's optimum (start "model"), the preset's
    exploration, PI^2-CMA, 80 iterations: runs within the tolerances at the end.
(b) keep: scara-two-via-task from the demonstration, 80 iterations, the four algorithms: of
    the runs that reached success, the share that kept it to the end.
(c) converge: sawyer-one-via-task from the demonstration, PI^2-CMA-KCCA (`pi2kcca run`'s
    default algorithm), up to 1,000 iterations, stopped at the first success: the median
    roll-outs to success (a run that never succeeded counts as infinite) and the successes.
(d) gap: sawyer-one-via-gap and scara-two-via-gap from their warm start, every roll-out on the
    repeat's robot, the task's exploration, 80 iterations: per algorithm the successes at the
    end and the median robot roll-outs to the first success; the best of the four.

Run from the repository: ``.venv/bin/python benchmarks/bench_hold.py`` (20 seeds; ``--quick``
for 5, ``--parts a b`` for some parts, ``--variants`` for some variants). One process.
"""

from __future__ import annotations

import argparse
import statistics
import time

import pi2kcca
from pi2kcca.plan import RunSpec, derive_seed
from pi2kcca.runs import median_rollouts_to_success, run
from pi2kcca.task_files import resolve_task

ALGORITHMS = ("pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca")
ELITIST = {"mean_acceptance": "elitist"}
SUCCESS = {"step_size_control": "success_rule"}
# label -> optimiser options beyond the defaults (the same for every algorithm)
VARIANTS = {
    "paper": pi2kcca.paper_update(),  # the default until 2026-12-21
    "elitist": ELITIST,
    "elitist+success": {**ELITIST, **SUCCESS},
    "elitist+success,max=4": {**ELITIST, **SUCCESS, "step_size_max": 4.0},
    "elitist_update+success": {"mean_acceptance": "elitist_update", **SUCCESS},
    "elitist_update+success,max=4": {"mean_acceptance": "elitist_update", **SUCCESS,
                                     "step_size_max": 4.0},
    "elitist_update+success,max=10": {"mean_acceptance": "elitist_update", **SUCCESS,
                                      "step_size_max": 10.0},
    "elitist_update+success,rate=2": {"mean_acceptance": "elitist_update", **SUCCESS,
                                      "step_size_rate": 2.0},
    "elitist_update+success,rate=2,max=4": {"mean_acceptance": "elitist_update", **SUCCESS,
                                            "step_size_rate": 2.0, "step_size_max": 4.0},
    "elitist+success,rate=2,max=4": {**ELITIST, **SUCCESS, "step_size_rate": 2.0,
                                     "step_size_max": 4.0},
    "elitist_update": {"mean_acceptance": "elitist_update"},
    "success,max=4": {**SUCCESS, "step_size_max": 4.0},
}


def one(preset, algorithm, repeat, iterations, options, start=None, robot=False,
        until_success=False):
    spec = RunSpec(resolve_task(preset), algorithm, repeat,
                   derive_seed(0, preset, algorithm, repeat), iterations,
                   tuple(sorted(options.items())), (), start,
                   derive_seed(0, preset, "robot", repeat) if robot else None)
    return run(spec, until_success=until_success)


def show(label, text):
    print(f"  {label:<30}{text}", flush=True)


def part_a(variants, seeds):
    print("\n(a) sawyer-one-via-task from the model's optimum, PI^2-CMA, 80 iterations: "
          "within tolerances at the end; median final max via error")
    for label in variants:
        records = [one("sawyer-one-via-task", "pi2_cma", r, 80, VARIANTS[label], "model")
                   for r in range(seeds)]
        held = sum(rec.success.at_end for rec in records)
        via = statistics.median(max(rec.via_errors_mm) for rec in records)
        show(label, f"{held}/{seeds}   {via:.3f} mm")


def part_b(variants, seeds):
    print("\n(b) scara-two-via-task, 80 iterations: per algorithm reached / kept (at the end); "
          "over the four, the share of the runs that reached success that kept it")
    for label in variants:
        reached = kept = 0
        cells = []
        for algorithm in ALGORITHMS:
            records = [one("scara-two-via-task", algorithm, r, 80, VARIANTS[label])
                       for r in range(seeds)]
            n = sum(rec.success.reached for rec in records)
            k = sum(rec.success.reached and rec.success.at_end for rec in records)
            reached, kept = reached + n, kept + k
            cells.append(f"{algorithm} {n}/{k}")
        share = f"{100 * kept / reached:.0f}%" if reached else "-"
        show(label, f"{share:>5} of {reached}   " + ", ".join(cells))


def part_c(variants, seeds):
    print("\n(c) sawyer-one-via-task from the demonstration, PI^2-CMA-KCCA, <= 1,000 "
          "iterations: median roll-outs to success, successes")
    for label in variants:
        records = [one("sawyer-one-via-task", "pi2_cma_kcca", r, 1000, VARIANTS[label],
                       until_success=True) for r in range(seeds)]
        rollouts = [rec.success.rollouts_to_success for rec in records]
        m = median_rollouts_to_success(rollouts)
        got = sum(n is not None for n in rollouts)
        show(label, f"{'-' if m is None else f'{m:g}':>6} roll-outs   {got}/{seeds}   "
             f"(per seed {[n for n in rollouts]})")


def part_d(variants, seeds):
    print("\n(d) the gap presets from their warm start, on the robots, 80 iterations: per "
          "algorithm successes at the end and median robot roll-outs to the first success")
    for preset in ("sawyer-one-via-gap", "scara-two-via-gap"):
        print(f" {preset}")
        for label in variants:
            cells, best = [], None
            for algorithm in ALGORITHMS:
                records = [one(preset, algorithm, r, 80, VARIANTS[label], robot=True)
                           for r in range(seeds)]
                at_end = sum(rec.success.at_end for rec in records)
                m = median_rollouts_to_success([rec.success.rollouts_to_success
                                                for rec in records])
                cells.append(f"{algorithm} {at_end}/{seeds} ({'-' if m is None else f'{m:g}'})")
                key = (at_end, -(m if m is not None else float("inf")))
                if best is None or key > best[0]:
                    best = (key, algorithm)
            show(label, f"best {best[1]}: " + ", ".join(cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="5 seeds instead of 20")
    parser.add_argument("--seeds", type=int, default=None)
    parser.add_argument("--parts", nargs="+", default=list("abcd"), choices=list("abcd"))
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = parser.parse_args()
    seeds = args.seeds if args.seeds is not None else 5 if args.quick else 20
    started = time.perf_counter()
    print(f"pi2kcca {pi2kcca.__version__}; {seeds} seeds per cell")
    parts = {"a": part_a, "b": part_b, "c": part_c, "d": part_d}
    for part in args.parts:
        parts[part](args.variants, seeds)
    print(f"\n({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
