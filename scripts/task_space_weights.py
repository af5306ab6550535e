"""The measurement behind the task-space presets' weights and exploration (docs/tasks.md,
"Choosing the task-space weights").

For each task-space preset, every pair of a via/end weight (per m^2, the same for both) from
WEIGHTS and an exploration lambda_init from the joint-space twin's default times SCALES is run
with all four algorithms on the 5 tuning seeds of the comparison (base seed 1000, disjoint
from the evaluation seeds), for the task's 80 iterations. A pair scores the number of (algorithm, seed)
runs whose final movement meets the task's tolerances; ties go to the lower median of the
largest error relative to its tolerance. All four algorithms count equally, so that the
defaults favour none of them. The library's default weight (TaskSpaceWeights) is the one with
the most successes over all the tasks, each at its best exploration for that weight; each
preset then takes its best exploration at that weight.

Run: .venv/bin/python scripts/task_space_weights.py [--tasks ...] [--workers N]
(about a minute per task on 2 cores). Prints one table per task and the chosen pair.

`--checks` prints instead the other figures docs/tasks.md gives (a few seconds): the
demonstration's cost parts on each task-space preset; on the Sawyer's, the limit violations of
PI^2 and PI^2-CMA runs (tuning seeds, 80 iterations) at limit-penalty weights 0 to 1e14 and at
two explorations; and PI^2-CMA's via error after 300 iterations at the preset's settings.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import re

import numpy as np

import pi2kcca
from pi2kcca import paper, plan, runs, task_files

WEIGHTS = (1e13, 1e14, 1e15, 1e16)
SCALES = (0.1, 0.3, 1.0, 3.0, 10.0, 30.0)
SEEDS, BASE_SEED = 5, 1000


def variant(name: str, keys: tuple[str, ...], weight: float,
            exploration: float) -> task_files.TaskSource:
    """The preset with the cost weights ``keys`` set to ``weight`` and its exploration
    replaced."""
    text = pi2kcca.preset_toml(name)
    for key, value in [(k, weight) for k in keys] + [("exploration", exploration)]:
        text, n = re.subn(rf"(?m)^{key} = \S+", f"{key} = {value:g}", text)
        assert n == 1, key
    return task_files.TaskSource(name, text, ".", name)


def one(job):
    source, algorithm, seed = job
    record = runs.execute_run(plan.RunSpec(source, algorithm, 0, seed, 80, (), ()))
    task = task_files.task_of(source)
    t = task.tolerances
    relative = max(max(record["via_errors_mm"]) / t.via_mm, record["end_error_mm"] / t.end_mm)
    return record["success"]["at_end"], relative


def checks() -> None:
    for name in [n for n in pi2kcca.task_names() if n.endswith("-task")]:
        task = pi2kcca.load_task(name)
        parts = task.cost.breakdown(task.dmp.rollout(task.grid))
        print(f"{name}: the demonstration's cost parts: " +
              ", ".join(f"{k} {v:.3g}" for k, v in parts.items()))
    name = "sawyer-one-via-task"
    seeds = [plan.derive_seed(BASE_SEED, name, "pi2_cma", r) for r in range(SEEDS)]
    print(f"\n{name}: limit violations (position + velocity stretches) per run, and the via "
          f"error (mm), of {SEEDS} tuning seeds after 80 iterations")
    for exploration in (30000.0, pi2kcca.load_task(name).exploration):
        for weight in (0.0, 1e10, 1e12, 1e14):
            task = task_files.task_of(variant(name, ("joint_limits", "velocity_limits"), weight,
                                                  exploration))
            for algorithm in ("pi2", "pi2_cma"):
                violations, via = [], []
                for seed in seeds:
                    o = pi2kcca.Optimizer(task.dmp, task.cost, algorithm=algorithm, seed=seed,
                                          exploration=exploration)
                    o.run(80)
                    report = task.evaluate(task.dmp.rollout(task.grid, o.mean))
                    violations.append(len(report.joint_limit_violations)
                                      + len(report.velocity_limit_violations))
                    via.append(round(max(report.via_errors_mm), 1))
                print(f"  exploration {exploration:g}, limit weight {weight:g}, {algorithm}: "
                      f"violations {violations}, via error {via}")
    task = pi2kcca.load_task(name)
    via = []
    for seed in seeds:
        o = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2_cma", seed=seed,
                              exploration=task.exploration)
        o.run(300)
        via.append(max(task.tip_errors(o.mean).via_mm))
    print(f"\n{name}: PI^2-CMA via error after 300 iterations at the preset's settings: "
          f"{', '.join(f'{v:.1f}' for v in via)} mm (median {np.median(via):.1f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+",
                        default=[n for n in pi2kcca.task_names() if n.endswith("-task")])
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    parser.add_argument("--checks", action="store_true",
                        help="print the other figures of docs/tasks.md instead (see above)")
    args = parser.parse_args()
    if args.checks:
        checks()
        return
    by_weight = {w: [0, 0.0] for w in WEIGHTS}
    best_exploration = {}
    for name in args.tasks:
        # The grid is centred on the joint-space twin's exploration (the task's own if it has
        # no twin), so that the measurement does not move when a preset takes its result.
        twin = name.removesuffix("-task")
        default = pi2kcca.load_task(twin if twin in pi2kcca.task_names() else name).exploration
        pairs = [(w, default * s) for w in WEIGHTS for s in SCALES]
        jobs = [(variant(name, ("via", "end"), w, e), a,
                 plan.derive_seed(BASE_SEED, name, a, r))
                for w, e in pairs for a in paper.ALGORITHMS for r in range(SEEDS)]
        with concurrent.futures.ProcessPoolExecutor(args.workers) as pool:
            results = list(pool.map(one, jobs, chunksize=4))
        per = len(paper.ALGORITHMS) * SEEDS
        scores = {}
        print(f"\n{name}: successes of {per} runs (4 algorithms x {SEEDS} seeds), median "
              "largest error / tolerance")
        print("| via = end weight, per m^2 | " + " | ".join(f"lambda {default * s:g}"
                                                           for s in SCALES) + " |")
        print("|---|" + "---|" * len(SCALES))
        for i, w in enumerate(WEIGHTS):
            cells = []
            for j, s in enumerate(SCALES):
                chunk = results[(i * len(SCALES) + j) * per:(i * len(SCALES) + j + 1) * per]
                wins = sum(ok for ok, _ in chunk)
                median = float(np.median([r for _, r in chunk]))
                scores[(w, default * s)] = (wins, -median)
                cells.append(f"{wins}/{per}, {median:.2g}")
            print(f"| {w:g} | " + " | ".join(cells) + " |")
        best = max(scores, key=lambda p: scores[p])
        print(f"best pair: via = end = {best[0]:g} per m^2, exploration {best[1]:g}")
        for w in WEIGHTS:
            e = max((p for p in scores if p[0] == w), key=lambda p: scores[p])[1]
            best_exploration[(name, w)] = e
            by_weight[w][0] += scores[(w, e)][0]
            by_weight[w][1] += scores[(w, e)][1]
    default = max(WEIGHTS, key=lambda w: tuple(by_weight[w]))
    print(f"\nlibrary default: via = end = {default:g} per m^2 "
          f"({by_weight[default][0]} successes over the tasks); exploration at that weight: "
          + ", ".join(f"{n} {best_exploration[(n, default)]:g}" for n in args.tasks))


if __name__ == "__main__":
    main()
