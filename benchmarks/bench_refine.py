"""Error-informed refinement on the gap presets (issue 26, item 3): robot trials to success from
the model's warm start, on the same robots as benchmarks/bench_gap.py (the evaluation repeats'
robot seeds, plan.derive_seed(0, preset, "robot", r)).

Each iteration is one trial on the robot (K = 1: the current mean, executed and measured); the
success tracker counts it, as it counts K roll-outs per iteration of the other optimisers, and
like theirs it does not count the noise-free execution that checks the mean after an update
(counting it, add 1). Printed per preset and variant: the first trial's via error (the model's
optimum on the robot, before any correction: median and range over the robots), the median
trials to the first success, successes at the end of the run, how many runs reached success
and how many of those kept it, and the largest via / end error at the end. The run is short
(ITERATIONS, "success and a few more to show it holds"): the method has converged by then.

Variants (the choice by measurement, docs/algorithms.md): the default (Broyden-corrected B,
the end target corrected too), B = I throughout (plain iterative learning control), and the via
targets only (the end target left where the task puts it).

With ``--mujoco`` the robot is executed on MuJoCo (``MujocoEvaluator(task, robot_seed=...)``:
the actual robot's geometry and dynamics, tracked by a controller that knows only the planning
model), the default variant only: the trials are then simulated executions with tracking errors.

Run: ``.venv/bin/python benchmarks/bench_refine.py`` (``--quick``: 5 robots,
the default variant only; ``--mujoco``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import pi2kcca
from pi2kcca.plan import RunSpec, derive_seed
from pi2kcca.runs import median_rollouts_to_success, run
from pi2kcca.starts import warm_start
from pi2kcca.task_files import resolve_task, task_of

PRESETS = ("sawyer-one-via-gap", "scara-two-via-gap")
ITERATIONS = 8
VARIANTS = {"default": (), "B = I": (("broyden", False),),
            "via only": (("correct_end", False),)}


def one(preset, options, robot_seed, iterations, mujoco=False):
    source = resolve_task(preset)
    spec = RunSpec(source, "error_informed", 0, 0, iterations, options, (), "model", robot_seed)
    evaluator = None
    if mujoco:
        from pi2kcca.evaluators import MujocoEvaluator

        evaluator = MujocoEvaluator(task_of(source), robot_seed=robot_seed)
    record = run(spec, evaluator)
    s = record.success
    return {"first_via": s.max_via_error_curve_mm[0], "first_end": s.end_error_curve_mm[0],
            "rollouts": s.rollouts_to_success, "at_end": s.at_end, "reached": s.reached,
            "final_via": s.max_via_error_curve_mm[-1], "final_end": s.end_error_curve_mm[-1],
            "final_cost": record.final_cost, "curve": s.max_via_error_curve_mm}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--iterations", type=int, default=ITERATIONS)
    parser.add_argument("--presets", nargs="+", default=list(PRESETS))
    parser.add_argument("--mujoco", action="store_true",
                        help="execute the robot on MuJoCo (the default variant only)")
    args = parser.parse_args()
    repeats = 5 if args.quick else 20
    variants = {"default": ()} if args.quick or args.mujoco else VARIANTS
    started = time.perf_counter()
    print(f"pi2kcca {pi2kcca.__version__}; error-informed refinement from the model's warm "
          f"start, {repeats} robots per preset, {args.iterations} iterations (1 robot trial "
          "each)" + (", the robot executed on MuJoCo" if args.mujoco else ""))
    for preset in args.presets:
        robots = [derive_seed(0, preset, "robot", r) for r in range(repeats)]
        model_j = warm_start(task_of(resolve_task(preset)), "model").cost
        print(f"\n{preset} (J of the warm start on the model: {model_j:.4g}; J ratio: the final "
              "movement's J on the robot over it, median)")
        print(f"  {'variant':<10}{'first-trial via mm':>22}{'trials':>8}{'success':>9}"
              f"{'reached, kept':>15}{'final via mm':>14}{'final end mm':>14}{'J ratio':>9}")
        for label, options in variants.items():
            t0 = time.perf_counter()
            out = [one(preset, options, seed, args.iterations, args.mujoco) for seed in robots]
            first = [o["first_via"] for o in out]
            m = median_rollouts_to_success([o["rollouts"] for o in out])
            reached = sum(o["reached"] for o in out)
            kept = sum(o["reached"] and o["at_end"] for o in out)
            print(f"  {label:<10}{statistics.median(first):>8.2f} ({min(first):.2f}-"
                  f"{max(first):.2f}){'-' if m is None else f'{m:g}':>8}"
                  f"{sum(o['at_end'] for o in out):>6}/{len(out):<2}{reached:>8}, {kept:<5}"
                  f"{max(o['final_via'] for o in out):>14.4f}"
                  f"{max(o['final_end'] for o in out):>14.3f}"
                  f"{statistics.median(o['final_cost'] for o in out) / model_j:>9.3f}"
                  f"   ({time.perf_counter() - t0:.0f} s)", flush=True)
            after = [statistics.median(o["curve"][k] for o in out) for k in (1, 2, 3)]
            print(f"    median largest via error after 1, 2, 3 corrections: "
                  f"{', '.join(f'{a:.4f}' for a in after)} mm")
            if label == "default":
                trials = [o["rollouts"] for o in out]
                print(f"    trials to success per robot: {trials}")
                print(f"    first-trial via errors, mm: {[round(v, 2) for v in first]}")
                print(f"    first-trial end errors, mm: "
                      f"{[round(o['first_end'], 2) for o in out]}")
    print(f"\n({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
