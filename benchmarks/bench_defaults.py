"""The mean's update by measurement (issue 26, item 4): which ``mean_acceptance`` (and step-size
options) the default should be, on final cost and success at 80 and at 1,000 iterations.

For each preset, algorithm and variant it runs ``--seeds`` runs (the library's seeds:
pi2kcca.plan.derive_seed of base seed 0, the task, the algorithm and the repeat, so every
variant of one algorithm sees the same seeds; the presets' exploration, no tuning for any
variant) through pi2kcca.runs.run and prints the median final cost (J of the final mean), its
ratio to the paper's update's, the runs within the tolerances at the end, the runs that kept
success of those that reached it, and the median roll-outs to the first success.

    .venv/bin/python benchmarks/bench_defaults.py                  # 80 iterations, 20 seeds
    .venv/bin/python benchmarks/bench_defaults.py --iterations 1000 --seeds 10 \\
        --presets scara-one-via scara-two-via sawyer-one-via sawyer-one-via-task

(about 2 and 10 minutes on 2 cores; ``--workers``). docs/algorithms.md, "Converging and
holding", has the tables and the rule that chose the default.
"""

from __future__ import annotations

import argparse
import statistics
from concurrent.futures import ProcessPoolExecutor

from pi2kcca.optimizers import paper_update
from pi2kcca.plan import RunSpec, derive_seed
from pi2kcca.runs import run
from pi2kcca.task_files import resolve_task

PRESETS = ("scara-one-via", "scara-two-via", "sawyer-one-via",
           "scara-one-via-task", "scara-two-via-task", "sawyer-one-via-task")
SUCCESS = {"step_size_control": "success_rule"}
# label -> options beyond the defaults; every variant names its mean_acceptance, so that the
# table does not depend on which one is the default.
VARIANTS = {
    "paper": paper_update(),
    "elitist": {"mean_acceptance": "elitist"},
    "elitist_update": {"mean_acceptance": "elitist_update"},
    "elitist+success": {"mean_acceptance": "elitist", **SUCCESS},
    "elitist_update+success": {"mean_acceptance": "elitist_update", **SUCCESS},
    "elitist_update+total": {"mean_acceptance": "elitist_update", "cost_to_go": "total"},
}


def _one(job: tuple[str, str, str, int, int]) -> tuple:
    preset, algorithm, variant, repeat, iterations = job
    source = resolve_task(preset)
    spec = RunSpec(task=source, algorithm=algorithm, repeat=repeat,
                   seed=derive_seed(0, source.name, algorithm, repeat), iterations=iterations,
                   options=tuple(sorted(VARIANTS[variant].items())), snapshot_iterations=())
    record = run(spec)
    s = record.success
    return (preset, algorithm, variant, record.final_cost, s.reached, s.at_end,
            s.rollouts_to_success)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--iterations", type=int, default=80)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--presets", nargs="+", default=list(PRESETS))
    parser.add_argument("--algorithms", nargs="+", default=["pi2_cma", "pi2_cma_kcca"])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if "paper" not in args.variants:
        args.variants.insert(0, "paper")  # the ratios' reference
    jobs = [(p, a, v, r, args.iterations) for p in args.presets for a in args.algorithms
            for v in args.variants for r in range(args.seeds)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_one, jobs, chunksize=4))
    print(f"{args.iterations} iterations, {args.seeds} seeds, the presets' exploration")
    print(f"{'preset':<20} {'algorithm':<13} {'variant':<23} {'median J':>10} {'x paper':>7} "
          f"{'at end':>6} {'kept':>7} {'roll-outs':>9}")
    for preset in args.presets:
        for algorithm in args.algorithms:
            paper = None
            for variant in args.variants:
                rows = [x for x in results if x[:3] == (preset, algorithm, variant)]
                median = statistics.median(x[3] for x in rows)
                paper = median if variant == "paper" else paper
                reached = sum(x[4] for x in rows)
                kept = sum(x[4] and x[5] for x in rows)
                firsts = [x[6] for x in rows if x[6] is not None]
                first = f"{statistics.median(firsts):.0f}" if firsts else "-"
                print(f"{preset:<20} {algorithm:<13} {variant:<23} {median:>10.4g} "
                      f"{median / paper:>7.2f} {sum(x[5] for x in rows):>3}/{len(rows):<2} "
                      f"{kept:>3}/{reached:<3} {first:>9}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
