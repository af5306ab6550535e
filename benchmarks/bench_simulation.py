"""The simulation's goals (issue 15, docs/simulation.md), measured and printed:

1. the learned scara-two-via and sawyer-one-via movements (80 iterations of PI^2, seed 0, the
   built-in cost) executed in MuJoCo with the default controller: via error (<= 1 mm), end
   error, peak torque per joint against its effort limit;
2. learning with the simulator in the loop, 80 iterations of scara-two-via (<= 60 s on 2
   cores), and its learned movement's simulated via error, beside the same learning with the
   built-in cost (what a user would use instead), timed in the same run;
3. roll-outs of sawyer-one-via-gap in MuJoCo: the time per roll-out on the task's actual robot
   (issue 25: its calibration errors in the model) against the planning model and against the
   kinematic robot (RobotEvaluator, no dynamics), and the model's warm start executed on each.

    .venv/bin/python benchmarks/bench_simulation.py [--iterations 80] [--gap-only]
"""

import argparse
import os
import time

import numpy as np
import pi2kcca
from pi2kcca.evaluators import MujocoEvaluator, RobotEvaluator
from pi2kcca.runs import learn
from pi2kcca.simulation import Simulator
from pi2kcca.starts import start_weights


def learned_builtin(task, iterations: int, seed: int = 0):
    optimizer = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2", seed=seed,
                                  exploration=task.exploration)
    started = time.perf_counter()
    optimizer.run(iterations)
    return np.asarray(optimizer.mean), time.perf_counter() - started


def _per_rollout(costs, weights, repeats: int = 3) -> float:
    """The best of `repeats` timings of costs(weights), per roll-out (s)."""
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        costs(weights)
        best = min(best, time.perf_counter() - started)
    return best / len(weights)


def gap_rollouts(robot_seed: int = 0, batch: int = 11) -> None:
    task = pi2kcca.load_task("sawyer-one-via-gap")
    start = np.asarray(start_weights(task, None)[1])
    rng = np.random.default_rng(0)
    weights = start + rng.normal(0.0, 1.0, (batch,) + start.shape)
    model = MujocoEvaluator(task, threads=1)
    robot = MujocoEvaluator(task, threads=1, robot_seed=robot_seed)
    kinematic = RobotEvaluator(task, robot_seed)
    times = {name: _per_rollout(e.costs, weights) for name, e in
             (("planning model", model), ("actual robot", robot), ("kinematic", kinematic))}
    print(f"\nsawyer-one-via-gap roll-outs (a batch of {batch}, 1 thread, best of 3), per "
          f"roll-out: MuJoCo on the actual robot (seed {robot_seed}) "
          f"{1000 * times['actual robot']:.1f} ms, on the planning model "
          f"{1000 * times['planning model']:.1f} ms; the kinematic robot (RobotEvaluator, "
          f"no dynamics) {1000 * times['kinematic']:.3f} ms")
    on_model = task.tip_errors(start)
    on_robot = kinematic.robot.tip_errors(start)
    simulated = robot.simulator.tip_errors(start)
    print(f"  the model's warm start, via error: {on_model.via_mm[0]:.3f} mm on the model, "
          f"{on_robot.via_mm[0]:.3f} mm on the kinematic robot, {simulated.via_mm[0]:.3f} mm "
          "simulated on the actual robot")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--iterations", type=int, default=80)
    parser.add_argument("--gap-only", action="store_true", help="only item 3")
    args = parser.parse_args()
    print(f"cores: {os.cpu_count()}")
    if args.gap_only:
        gap_rollouts()
        return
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
    gap_rollouts()


if __name__ == "__main__":
    main()
