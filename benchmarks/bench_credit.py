"""Per-joint credit (issue 14, item 2): shared against per-joint credit assignment, measured.

For each joint-space preset, PI^2 and PI^2-CMA with credit "shared" (every joint's update from
the summed costs, the paper's) and "per_joint" (joint d's update from its own costs), each over
``--seeds`` runs of ``--iterations`` updates with the presets' exploration and every other
option at its default (no tuning for either: the same settings for both). The runs use the
library's seeds, pi2kcca.plan.derive_seed(0, task, algorithm, repeat), so that shared and
per-joint credit see the same seed in each repeat (a paired comparison). Prints a Markdown
table: the median and interquartile range of the final noise-free cost (J of the mean after the
last update), the ratio of the medians per_joint / shared, and in how many of the paired seeds
per-joint credit ends lower.

``--long`` adds the long-run variant (pi2kcca.comparison.LONG_RUN_OPTIONS: PI^2-CMA,
cost_to_go "total", step_size_control "success_rule", covariance_learning_rate 0.03; 1000
iterations by default)
with and without per-joint credit, with the median largest rise of the noise-free cost above
its running minimum after iteration 100 (pi2kcca.comparison.largest_rise).

``--timing`` adds the time of one C++ step (optimizer.run, the fastest and the median of
``--rounds`` rounds of 20 steps, shared and per-joint interleaved so that a loaded machine slows
both alike).

    .venv/bin/python benchmarks/bench_credit.py --timing --long
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from pi2kcca.comparison import LONG_RUN_OPTIONS, RISE_AFTER, largest_rise
from pi2kcca.optimizers import core_optimizer, paper_update
from pi2kcca.plan import derive_seed
from pi2kcca.task_files import resolve_task, task_of

PRESETS = ("scara-one-via", "scara-two-via", "sawyer-one-via")
ALGORITHMS = ("pi2", "pi2_cma")
CREDITS = ("shared", "per_joint")


def one_run(job: tuple[str, str, dict, int, int]) -> tuple[float, list[float]]:
    """(final J, learning curve) of one run: the optimiser of pi2kcca.runs.run (same
    task, seed and options), without its success tracking and report."""
    preset, algorithm, options, repeat, iterations = job
    source = resolve_task(preset)
    seed = derive_seed(0, source.name, algorithm, repeat)
    # The paper's update (Eq. (4) for every mean), as docs/algorithms.md's table was measured.
    optimizer = core_optimizer(task_of(source), algorithm, seed,
                               {**paper_update(), **options})
    optimizer.run(iterations)
    final = float(optimizer.evaluate_mean())
    return final, [float(c) for c in optimizer.history["noise_free_cost"]] + [final]


def quartiles(values: list[float]) -> tuple[float, float, float]:
    q1, q2, q3 = np.percentile(values, [25, 50, 75])
    return float(q1), float(q2), float(q3)


def step_time(preset: str, algorithm: str, options: dict,
              rounds: int) -> dict[str, tuple[float, float]]:
    """Seconds per C++ step for each credit, (fastest, median) of `rounds` rounds of 20 steps
    after 5 warm-up steps, the credits interleaved so that a loaded machine slows both alike."""
    task = task_of(resolve_task(preset))
    optimizers = {c: core_optimizer(task, algorithm, 1, {**paper_update(), **options,
                                                          "credit": c})
                  for c in CREDITS}
    for o in optimizers.values():
        o.run(5)
    times: dict[str, list[float]] = {c: [] for c in CREDITS}
    for _ in range(rounds):
        for credit, o in optimizers.items():
            start = time.perf_counter()
            o.run(20)
            times[credit].append((time.perf_counter() - start) / 20)
    return {c: (min(t), statistics.median(t)) for c, t in times.items()}


def table(pool, presets, variants, seeds, iterations, rises: bool) -> list[str]:
    jobs = [(p, a, {**opts, "credit": c}, r, iterations)
            for p in presets for (a, opts) in variants.values() for c in CREDITS
            for r in range(seeds)]
    results = dict(zip(jobs_keys(jobs), pool.map(one_run, jobs, chunksize=2)))
    head = ("| preset | variant | shared: median [IQR] | per_joint: median [IQR] | "
            "per_joint / shared | per_joint lower |")
    lines = [head + (" rise > 100, shared / per_joint |" if rises else ""),
             "|---|---|---|---|---|---|" + ("---|" if rises else "")]
    for p in presets:
        for label, (a, opts) in variants.items():
            finals = {c: [results[(p, label_key(a, opts), c, r)][0] for r in range(seeds)]
                      for c in CREDITS}
            stats = {c: quartiles(finals[c]) for c in CREDITS}
            lower = sum(j < s for s, j in zip(finals["shared"], finals["per_joint"]))
            cells = [p, label] + [f"{stats[c][1]:.4g} [{stats[c][0]:.3g}, {stats[c][2]:.3g}]"
                                  for c in CREDITS]
            cells += [f"{stats['per_joint'][1] / stats['shared'][1]:.2f}", f"{lower}/{seeds}"]
            if rises:
                med = {c: statistics.median(
                    largest_rise(results[(p, label_key(a, opts), c, r)][1], RISE_AFTER)
                    for r in range(seeds)) for c in CREDITS}
                cells.append(f"{100 * med['shared']:.1f}% / {100 * med['per_joint']:.1f}%")
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def label_key(algorithm: str, options: dict) -> str:
    return algorithm + repr(sorted(options.items()))


def jobs_keys(jobs):
    for p, a, opts, r, _ in jobs:
        base = {k: v for k, v in opts.items() if k != "credit"}
        yield (p, label_key(a, base), opts["credit"], r)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--iterations", type=int, default=80)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--presets", nargs="+", default=list(PRESETS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--long", action="store_true", help="add the 1000-iteration variant")
    parser.add_argument("--long-iterations", type=int, default=1000)
    parser.add_argument("--timing", action="store_true", help="add the time per C++ step")
    parser.add_argument("--rounds", type=int, default=30)
    args = parser.parse_args(argv)

    with ProcessPoolExecutor(args.workers) as pool:
        print(f"Final noise-free cost J after {args.iterations} iterations, {args.seeds} seeds "
              f"(derive_seed(0, task, algorithm, repeat), the same for both credits); the "
              f"presets' exploration, every other option at its default.\n")
        variants = {a: (a, {}) for a in ALGORITHMS}
        print("\n".join(table(pool, args.presets, variants, args.seeds, args.iterations,
                              False)), flush=True)
        if args.long:
            print(f"\nPI^2-CMA, cost_to_go 'total', step_size_control 'success_rule', "
                  f"covariance_learning_rate 0.03: {args.long_iterations} iterations, "
                  f"{args.seeds} seeds; rise = the median over the runs of the largest rise "
                  f"of J above its running minimum after iteration {RISE_AFTER}.\n")
            long = {"pi2_cma+total+success,c=0.03": ("pi2_cma", LONG_RUN_OPTIONS)}
            print("\n".join(table(pool, args.presets, long, args.seeds, args.long_iterations,
                                  True)), flush=True)
    if args.timing:
        print(f"\nTime per C++ step (optimizer.run): fastest and median of {args.rounds} rounds "
              f"of 20 steps, shared and per_joint interleaved:\n")
        print("| preset | algorithm | shared (ms) | per_joint (ms) | per_joint / shared "
              "(fastest, median) |")
        print("|---|---|---|---|---|")
        for p in args.presets:
            for a in ALGORITHMS:
                t = step_time(p, a, {}, args.rounds)
                s, j = t["shared"], t["per_joint"]
                print(f"| {p} | {a} | {1e3 * s[0]:.3f}, {1e3 * s[1]:.3f} | "
                      f"{1e3 * j[0]:.3f}, {1e3 * j[1]:.3f} | {j[0] / s[0]:.2f}, "
                      f"{j[1] / s[1]:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
