"""Warm starts from the model (issue 25, item 2; docs/tasks.md, "Warm start"): for each preset
and both methods, J before (the demonstration's weights) and after, the via and end errors (mm),
whether the movement is within the task's tolerances, the solver's iterations and the wall time
(best of 3, one thread). Goal: the model warm start on sawyer-one-via-task in <= 1 s on one core.
Then the Sawyer optimum's peak joint speeds against the URDF's velocity limits.

    .venv/bin/python benchmarks/bench_warm_start.py   (or benchmarks/run.sh)
"""

import numpy as np

import pi2kcca

GOAL_S = 1.0


def best_of_3(method, task):
    runs = [method(task) for _ in range(3)]
    return min(runs, key=lambda r: r.seconds)


def row(name, task, result):
    errors = task.tip_errors(result.weights)
    via = ", ".join(f"{e:.3f}" for e in errors.via_mm)
    before = ", ".join(f"{e:.1f}" for e in task.tip_errors(task.dmp.weights).via_mm)
    print(f"  {name:<20} {result.method:<9} {result.initial_cost:9.3e} {result.cost:9.3e} "
          f"{before:>12} {via:>14} {errors.end_mm:8.3f} {str(errors.within_tolerances):>6} "
          f"{result.iterations:5d} {result.seconds:7.3f}")


def main() -> None:
    print("warm starts from the model, best of 3 (J: the task's cost; errors in mm)")
    print(f"  {'task':<20} {'method':<9} {'J before':>9} {'J after':>9} {'via before':>12} "
          f"{'via after':>14} {'end':>8} {'within':>6} {'iters':>5} {'seconds':>7}")
    results = {}
    for name in pi2kcca.task_names():
        task = pi2kcca.load_task(name)
        for method in (pi2kcca.model_warm_start, pi2kcca.kinematic_warm_start):
            result = best_of_3(method, task)
            results[name, result.method] = result
            row(name, task, result)

    sawyer = pi2kcca.load_task("sawyer-one-via-task")
    optimum = results["sawyer-one-via-task", "model"]
    print(f"\nsawyer-one-via-task, model warm start: {optimum.seconds:.3f} s "
          f"(goal <= {GOAL_S:g} s: {'met' if optimum.seconds <= GOAL_S else 'NOT met'}), "
          f"{optimum.iterations} iterations, {optimum.evaluations} cost evaluations, "
          f"status: {optimum.status}")
    movement = sawyer.dmp.rollout(sawyer.grid, optimum.weights)
    report = sawyer.evaluate(movement)
    parts = report.cost_breakdown
    print("  cost parts: " + ", ".join(f"{k} {v:.4g}" for k, v in parts.items()))
    peak = np.abs(movement.velocities).max(axis=0)
    limits = sawyer.chain.velocity_limits
    share = ", ".join(f"{n} {p:.2f}/{v:.2f} ({p / v:.0%})"
                      for n, p, v in zip(sawyer.joint_names, peak, limits))
    print(f"  peak |velocity| / limit (rad/s): {share}")
    print(f"  largest share of a velocity limit: {np.max(peak / limits):.0%}; limit violations: "
          f"{len(report.joint_limit_violations)} position, "
          f"{len(report.velocity_limit_violations)} velocity")


if __name__ == "__main__":
    main()
