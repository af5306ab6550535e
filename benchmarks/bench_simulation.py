"""The simulation's goals (issue 15, docs/simulation.md), measured and printed:

1. the learned scara-two-via and sawyer-one-via movements (80 iterations of PI^2, seed 0, the
   built-in cost) executed in MuJoCo with the default controller: via error (<= 1 mm), end
   error, peak torque per joint against its effort limit;
2. learning with the simulator in the loop, 80 iterations of scara-two-via (<= 60 s on 2
   cores), and its learned movement's simulated via error, beside the same learning with the
   built-in cost (what a user would use instead), timed in the same run.

    .venv/bin/python benchmarks/bench_simulation.py [--iterations 80]
"""

import argparse
import os
import time

import numpy as np
import pi2kcca
from pi2kcca.evaluators import MujocoEvaluator
from pi2kcca.runs import learn
from pi2kcca.simulation import Simulator


def learned_builtin(task, iterations: int, seed: int = 0):
    optimizer = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2", seed=seed,
                                  exploration=task.exploration)
    started = time.perf_counter()
    optimizer.run(iterations)
    return np.asarray(optimizer.mean), time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--iterations", type=int, default=80)
    args = parser.parse_args()
    print(f"cores: {os.cpu_count()}")
    for name in ("scara-two-via", "sawyer-one-via"):
        task = pi2kcca.load_task(name)
        weights, _ = learned_builtin(task, args.iterations)
        movement = task.dmp.rollout(task.grid, weights)
        planned = task.evaluate(movement)
        started = time.perf_counter()
        report = Simulator(task, threads=1).simulate(movement)
        wall = time.perf_counter() - started
        print(f"\n{name}: learned with the built-in cost ({args.iterations} iterations of PI^2, "
              f"seed 0), executed in MuJoCo ({wall:.2f} s, model build included)")
        print("  planned via errors (mm): " + ", ".join(f"{e:.3f}" for e in
                                                       planned.via_errors_mm) +
              f"; end {planned.end_error_mm:.3f}")
        print("  " + report.summary().replace("\n", "\n  "))
    task = pi2kcca.load_task("scara-two-via")
    _, builtin_wall = learned_builtin(task, args.iterations)
    started = time.perf_counter()
    result = learn(task, "pi2", args.iterations, seed=0,
                   evaluator=MujocoEvaluator(task, threads=2))
    wall = time.perf_counter() - started
    report = Simulator(task).simulate(task.dmp.rollout(task.grid, result.final_weights))
    print(f"\nsimulator in the loop: scara-two-via, {args.iterations} iterations of PI^2 "
          f"(K = 10 + the mean per iteration, 2 threads): {wall:.1f} s (goal <= 60 s); the "
          f"built-in cost: {builtin_wall:.3f} s")
    print(f"  simulated cost {result.learning_curve[0]:.4e} -> "
          f"{result.learning_curve[-1]:.4e}")
    print("  learned movement, simulated: via errors " +
          ", ".join(f"{e:.3f}" for e in report.via_errors_mm) +
          f" mm, end {report.end_error_mm:.3f} mm")


if __name__ == "__main__":
    main()
