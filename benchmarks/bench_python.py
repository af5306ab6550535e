"""Performance figures of the Python API (the C++ ones are in bench_main.cpp).

Run: bash benchmarks/run.sh  (or .venv/bin/python benchmarks/bench_python.py)
Each figure is the median over 31 repeats of the mean time of a batch of calls, with the
interquartile range over repeats.
"""

import time

import numpy as np

import pi2kcca


def measure(call, calls_per_repeat=200, repeats=31):
    for _ in range(calls_per_repeat):
        call()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls_per_repeat):
            call()
        times.append((time.perf_counter() - start) / calls_per_repeat * 1e6)
    q1, median, q3 = np.percentile(times, [25, 50, 75])
    return median, q1, q3


def report(name, figure):
    median, q1, q3 = figure
    print(f"{name:<52} {median:10.2f} us  (IQR {q1:.2f} .. {q3:.2f})")


def main():
    print(f"pi2kcca {pi2kcca.__version__} Python benchmarks (median of 31 repeats)")
    grid = pi2kcca.TimeGrid(5.0, 0.01)
    rng = np.random.default_rng(0)
    for dofs in (3, 6):
        dmp = pi2kcca.Dmp(np.zeros(dofs), np.linspace(0.5, 1.5, dofs), 5.0)
        roller = pi2kcca.DmpRollout(dmp, grid, 10)
        weights = rng.normal(0, 20, size=(10, dofs, 10))
        report(f"Python DmpRollout.run K=10 D={dofs} M=10 N=501", measure(lambda: roller.run(weights)))

    # The ask/tell round trip of an external evaluator, with the evaluation itself (a batched
    # rollout and the cost of Eq. (17)) done through the bindings as a user would.
    goal = [0.7068, 1.1796, 0.0]
    dmp = pi2kcca.fit_dmp(pi2kcca.minimum_jerk([0, 0, 0], goal, grid))
    cost = pi2kcca.ViaPointCost(grid, goal, [(1.8, [0.3299, 0.1777, 0]), (3.6, [0.4003, 0.8876, 0])])
    roller = pi2kcca.DmpRollout(dmp, grid, 10)
    for algorithm in ("pi2", "pi2_cma"):
        opt = pi2kcca.Optimizer.external(dmp.weights, dmp.basis_matrix(grid), algorithm=algorithm,
                                         exploration=300.0)
        costs = np.ones((10, grid.n_steps))

        def round_trip():
            opt.ask()
            opt.tell(costs)

        def full_iteration():
            roller.run(opt.ask())
            opt.tell(cost.evaluate_batch(roller))

        report(f"Python ask/tell round trip {algorithm} (K=10 D=3 N=501)", measure(round_trip, 50))
        report(f"Python ask, rollout, cost, tell {algorithm}", measure(full_iteration, 50))
        step = pi2kcca.Optimizer(dmp, cost, algorithm=algorithm, exploration=300.0)
        report(f"Python Optimizer.step {algorithm}", measure(step.step, 50))

    # PI^2-CMA against PI^2 as the basis grows (issue 16, item 20: goal <= 3x at M = 100),
    # interleaved per M so that both see the same load.
    scara = pi2kcca.load_task("scara-two-via")
    for m in (10, 50, 100):
        wide = pi2kcca.fit_dmp(pi2kcca.minimum_jerk(scara.start_q, scara.end_q, scara.grid),
                               n_basis=m)
        steps = {a: pi2kcca.Optimizer(wide, scara.cost, algorithm=a, exploration=300.0)
                 for a in ("pi2", "pi2_cma")}
        figures = {a: measure(steps[a].step, 20, 11) for a in steps}
        for a, figure in figures.items():
            report(f"Python Optimizer.step {a} M={m} (scara-two-via)", figure)
        print(f"{'':<52} {figures['pi2_cma'][0] / figures['pi2'][0]:10.2f} x PI^2's step"
              + (" (goal <= 3)" if m == 100 else ""))

    # The cost per roll-out as K grows (issue 16, item 21: goal K = 200 within 1.2x K = 100).
    # Measured 2026-12-17: flat up to K = 100, then a step (not a slope) where the K x D x N
    # buffers outgrow a core's L2 cache (docs/hardening.md).
    per_rollout = {}
    for k in (10, 100, 200, 400):
        for a in ("pi2", "pi2_cma"):
            step = pi2kcca.Optimizer(scara.dmp, scara.cost, algorithm=a, n_rollouts=k,
                                     exploration=scara.exploration)
            median, q1, q3 = measure(step.step, max(2, 1000 // k), 11)
            per_rollout[a, k] = median / k
            report(f"Python Optimizer.step {a} K={k}, per roll-out", (median / k, q1 / k, q3 / k))
    for a in ("pi2", "pi2_cma"):
        print(f"{'':<52} {per_rollout[a, 200] / per_rollout[a, 100]:10.2f} x K=100's per "
              f"roll-out, {a} (goal <= 1.2)")

    # Reading a roll-out's buffers (issue 16, item 22: goal each <= 1.5x a numpy copy of the
    # same (K, N, D) data), interleaved with that copy so that both see the same load.
    roller.run(rng.normal(0, 20, size=(10, 3, 10)))
    reference = np.ascontiguousarray(roller.positions)
    copies = measure(reference.copy, 500)
    report("numpy copy of a (10, 501, 3) array", copies)
    for name in ("positions", "velocities", "accelerations", "forcing"):
        figure = measure(lambda: getattr(roller, name), 500)
        report(f"Python DmpRollout.{name} K=10 D=3 N=501", figure)
        print(f"{'':<52} {figure[0] / copies[0]:10.2f} x the numpy copy (goal <= 1.5)")

    # Success tracking and the mean's cost, once per iteration of every run (runs.py):
    # against the step above, what following a run in millimetres costs.
    task = pi2kcca.load_task("scara-two-via-task")
    optimizer = pi2kcca.Optimizer(task.dmp, task.cost, exploration=task.exploration)
    mean = optimizer.mean
    tracker = pi2kcca.SuccessTracker(task, optimizer.n_rollouts)
    counter = iter(range(10**9))
    report("Python SuccessTracker.observe (scara-two-via-task)",
           measure(lambda: tracker.observe(next(counter), mean), 50))
    report("Python Optimizer.evaluate_mean (scara-two-via-task)",
           measure(optimizer.evaluate_mean, 50))
    # What both cost before they kept their buffers: a roll-out workspace made per call.
    report("Python Task.tip_errors(weights) (a DmpRollout made per call)",
           measure(lambda: task.tip_errors(mean), 50))


if __name__ == "__main__":
    main()
