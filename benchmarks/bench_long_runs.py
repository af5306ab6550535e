"""Long runs (issue 14, item 1): does exploration shrink as the policy converges, and does the
noise-free cost stay down?

For each joint-space preset and each variant (an algorithm and its step-size options), runs
``--seeds`` runs of ``--iterations`` updates through pi2kcca.runs.run (the library's
seeds: pi2kcca.plan.derive_seed of base seed 0, the task, the algorithm and the repeat, so the
variants of one algorithm see the same seeds) and prints:

- the median final cost (J of the mean after the last update) and its ratio to the reference
  minimum;
- the largest rise of the noise-free cost above its running minimum after iteration 100, in the
  median run (the median over the runs of each run's largest rise);
- the time per iteration over a whole run in C++ (step_times), and its ratio to the same
  algorithm without the variant's options.

The reference minimum of each preset is the lowest noise-free cost that ``--reference-seeds``
separable-CMA-ES runs (pycma through pi2kcca.optimizers, popsize 10, sigma0 = sqrt of the
preset's exploration) of ``--reference-iterations`` iterations reach; it needs pycma
(pip install 'pi2kcca[baselines]'). ``--reference-cache FILE`` keeps those minima between
invocations (they take minutes).

    .venv/bin/python benchmarks/bench_long_runs.py --seeds 10
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from pi2kcca.comparison import RISE_AFTER, largest_rise, reference_minimum
from pi2kcca.files import write_json_atomic
from pi2kcca.optimizers import core_optimizer, paper_update
from pi2kcca.plan import RunSpec, derive_seed
from pi2kcca.runs import execute_run
from pi2kcca.task_files import resolve_task, task_of

PRESETS = ("scara-one-via", "scara-two-via", "sawyer-one-via")
# label -> (algorithm, options beyond the defaults)
SUCCESS = {"step_size_control": "success_rule"}
TOTAL = {"cost_to_go": "total"}
VARIANTS = {
    "pi2": ("pi2", {}),
    "pi2_cma": ("pi2_cma", {}),
    "pi2+success": ("pi2", SUCCESS),
    "pi2_cma+success": ("pi2_cma", SUCCESS),
    "pi2+total": ("pi2", TOTAL),
    "pi2_cma+total": ("pi2_cma", TOTAL),
    "pi2+total+success": ("pi2", {**TOTAL, **SUCCESS}),
    "pi2_cma+total+success": ("pi2_cma", {**TOTAL, **SUCCESS}),
    "pi2_cma+total,c=0.3": ("pi2_cma", {**TOTAL, "covariance_learning_rate": 0.3}),
    "pi2_cma+total,c=0.03": ("pi2_cma", {**TOTAL, "covariance_learning_rate": 0.03}),
    "pi2_cma+total+success,c=0.03": ("pi2_cma", {**TOTAL, **SUCCESS,
                                                  "covariance_learning_rate": 0.03}),
    "pi2+anneal": ("pi2", {"step_size_control": "anneal"}),
    "pi2_cma+anneal": ("pi2_cma", {"step_size_control": "anneal"}),
}


def spec_of(preset: str, algorithm: str, options: dict, repeat: int, iterations: int) -> RunSpec:
    # Every variant with the paper's update (Eq. (4) for every mean), as docs/algorithms.md's
    # "Long runs" table was measured; benchmarks/bench_defaults.py measures the elitist default.
    options = {**paper_update(), **options}
    source = resolve_task(preset)
    return RunSpec(task=source, algorithm=algorithm, repeat=repeat,
                   seed=derive_seed(0, source.name, algorithm, repeat), iterations=iterations,
                   options=tuple(sorted(options.items())), snapshot_iterations=())


def step_times(preset: str, labels: list[str], iterations: int,
               rounds: int = 5) -> dict[str, float]:
    """Seconds per iteration of each variant over a whole run in C++ (optimizer.run), the
    fastest of `rounds` rounds with the variants interleaved, so that a loaded machine slows
    them alike (the bounds of PI^2-CMA bind more often late in a run: hence whole runs)."""
    task = task_of(resolve_task(preset))
    best = dict.fromkeys(labels, float("inf"))
    for _ in range(rounds):
        for label in labels:
            algorithm, options = VARIANTS[label]
            optimizer = core_optimizer(task, algorithm, 1, {**paper_update(), **options})
            start = time.perf_counter()
            optimizer.run(iterations)
            best[label] = min(best[label], (time.perf_counter() - start) / iterations)
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--presets", nargs="+", default=list(PRESETS))
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS),
                        choices=list(VARIANTS))
    parser.add_argument("--reference-iterations", type=int, default=3000)
    parser.add_argument("--reference-seeds", type=int, default=3)
    parser.add_argument("--reference-cache", type=Path, default=None,
                        help="JSON file of the reference minima (read if present, else written)")
    parser.add_argument("--json", type=Path, default=None, help="write the table as JSON too")
    args = parser.parse_args(argv)

    references: dict[str, float] = {}
    if args.reference_cache is not None and args.reference_cache.exists():
        references = json.loads(args.reference_cache.read_text())
    for preset in args.presets:
        if preset not in references:
            # Base seed 0, the seeds of the runs docs/algorithms.md reports.
            references[preset] = reference_minimum(resolve_task(preset),
                                                   args.reference_iterations,
                                                   args.reference_seeds, base_seed=0)
            if args.reference_cache is not None:
                write_json_atomic(args.reference_cache, references, indent=1)

    rows = []
    print(f"{args.iterations} iterations, {args.seeds} seeds; reference = lowest J of "
          f"{args.reference_seeds} separable-CMA-ES runs of {args.reference_iterations} "
          f"iterations")
    print(f"{'preset':<15} {'variant':<22} {'median final':>12} {'x ref':>6} "
          f"{'rise>100':>9} {'ms/step':>8} {'x base':>6}")
    for preset in args.presets:
        ref = references[preset]
        print(f"{preset:<15} {'reference':<22} {ref:>12.4g}")
        # Each variant's time relative to its algorithm without options (timed too: the labels
        # "pi2" and "pi2_cma" are the algorithms alone).
        bases = {VARIANTS[label][0] for label in args.variants}
        times = step_times(preset, sorted(set(args.variants) | set(bases)), args.iterations)
        for label in args.variants:
            algorithm, options = VARIANTS[label]
            finals, rises = [], []
            for r in range(args.seeds):
                record = execute_run(spec_of(preset, algorithm, options, r, args.iterations))
                finals.append(record["final_cost"])
                rises.append(largest_rise(record["learning_curve"], RISE_AFTER))
            seconds = times[label]
            base = times[algorithm]
            median = statistics.median(finals)
            row = {"preset": preset, "variant": label, "median_final_cost": median,
                   "ratio_to_reference": median / ref,
                   "median_largest_rise": statistics.median(rises),
                   "step_ms": seconds * 1e3, "time_ratio": seconds / base,
                   "reference": ref, "final_costs": finals}
            rows.append(row)
            ratio = f"{row['time_ratio']:.2f}"
            print(f"{preset:<15} {label:<22} {median:>12.4g} {median / ref:>6.2f} "
                  f"{100 * row['median_largest_rise']:>8.1f}% {seconds * 1e3:>8.3f} {ratio:>6}",
                  flush=True)
    if args.json is not None:
        write_json_atomic(args.json, {"iterations": args.iterations, "seeds": args.seeds,
                                      "references": references, "rows": rows}, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
