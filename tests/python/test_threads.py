"""Python threads: the long C++ calls release the GIL, and objects used from several threads at
once give the same results as used one after another.

- Each thread its own optimiser (and the whole task runner, runs.execute_run): the
  results are those of sequential runs, bit for bit.
- Shared objects that Python cannot change (a Task, its RobotModel and KinematicChain, a
  fitted Kcca for predictions) and shared workspaces (one KinematicsSolver, one Optimizer):
  each call is atomic (workspaces have a lock per object, bindings/locking.hpp), so threads
  sharing one optimiser take turns step by step: N steps from several threads are N steps.
- The GIL is released: a pure-Python thread keeps counting while a long C++ call runs
  (counted in the middle half of the call, so no timing threshold is involved).
"""

from __future__ import annotations

import concurrent.futures
import math
import threading
import time

import numpy as np
import pi2kcca
import pytest
from pi2kcca.plan import make_plan
from pi2kcca.runs import execute_run

THREADS = 4


def in_threads(function, arguments):
    with concurrent.futures.ThreadPoolExecutor(THREADS) as pool:
        return list(pool.map(function, arguments))


def same(a, b):
    """Exact equality of nested results (arrays, dicts, lists, floats)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b, equal_nan=True)
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


@pytest.fixture(scope="module")
def tasks():
    return {name: pi2kcca.load_task(name) for name in ("scara-two-via", "sawyer-one-via")}


def optimise(task, algorithm, seed, iterations=12):
    optimizer = pi2kcca.Optimizer(task.dmp, task.cost, algorithm=algorithm, seed=seed,
                                  exploration=task.exploration)
    optimizer.run(iterations)
    return {"history": optimizer.history, "mean": optimizer.mean,
            "covariances": optimizer.covariances, "final": optimizer.evaluate_mean()}


def test_own_optimisers_in_threads_match_sequential_runs(tasks):
    jobs = [(tasks[name], algorithm, seed) for name in tasks
            for algorithm in ("pi2_cma", "pi2_cma_kcca") for seed in (1, 2)]
    sequential = [optimise(*job) for job in jobs]
    assert same(in_threads(lambda job: optimise(*job), jobs), sequential)
    assert not same(sequential[0], sequential[1])  # different seeds: different runs


def test_the_task_runner_in_threads_matches_sequential_runs():
    plan = make_plan(tasks=["scara-one-via", "sawyer-one-via"],
                     algorithms=["pi2", "pi2_kcca"], repeats=2, iterations=6)
    specs = plan.runs()
    sequential = [execute_run(spec) for spec in specs]
    assert in_threads(execute_run, specs) == sequential


def test_tasks_are_built_in_threads_as_one_after_another():
    names = ["sawyer-one-via", "scara-one-via", "scara-two-via", "sawyer-one-via"]

    def build(name):
        task = pi2kcca.Task.from_toml(pi2kcca.preset_toml(name), ".", name)
        return [task.dmp.weights, task.start_q, task.end_q, [v.q for v in task.via_points]]

    assert same(in_threads(build, names), [build(name) for name in names])


def test_one_optimiser_shared_by_threads_takes_turns(tasks):
    task = tasks["scara-two-via"]
    shared = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2_cma_kcca", seed=5)
    alone = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2_cma_kcca", seed=5)
    steps, stop, seen = 6, threading.Event(), []

    def stepper(_):
        for _ in range(steps):
            shared.step()

    def reader():  # reads while the others step: always a whole iteration's state
        while not stop.is_set():
            history = shared.history
            lengths = {len(v) for v in history.values()}
            seen.append(len(lengths) == 1 and shared.mean.shape == (3, 10))

    watcher = threading.Thread(target=reader)
    watcher.start()
    try:
        in_threads(stepper, range(THREADS))
    finally:
        stop.set()
        watcher.join()
    alone.run(THREADS * steps)
    # Every step is the same operation, so their interleaving does not matter: the shared
    # optimiser made THREADS x steps steps, exactly as one thread would have.
    assert same(shared.history, alone.history)
    assert same(shared.mean, alone.mean) and same(shared.covariances, alone.covariances)
    assert seen and all(seen)


def test_a_shared_robot_model_and_solver_give_sequential_answers(tasks):
    task = tasks["sawyer-one-via"]
    robot, chain = task.robot, task.chain
    targets = [task.end_position + offset for offset in
               np.linspace([-0.05, 0.0, 0.0], [0.05, 0.05, 0.05], 6)]
    trajectory = task.dmp.rollout(task.grid).positions
    shared = pi2kcca.KinematicsSolver(chain)

    def own(target):  # a solver of its own, on the shared model and chain
        solver = pi2kcca.KinematicsSolver(pi2kcca.KinematicChain(
            robot, chain.base_link, chain.tip_link, chain.fixed_joints))
        return work(solver, target)

    def work(solver, target):
        result = solver.solve_ik(target, task.start_q, n_seeds=4)
        return [result.q, result.position_error, solver.positions(trajectory),
                solver.jacobian(task.start_q), task.end_effector_path(trajectory),
                task.evaluate(task.dmp.rollout(task.grid)).cost]

    sequential = [work(pi2kcca.KinematicsSolver(chain), t) for t in targets]
    assert same(in_threads(own, targets), sequential)
    assert same(in_threads(lambda t: work(shared, t), targets), sequential)


def test_solvers_on_one_chain_need_no_lock_between_them(tasks):
    """Solvers of their own on ONE KinematicChain (and the Task's own FK on it) run at once,
    without the GIL and without any lock between them: each computes on a KDL chain of its own.
    KDL's FK writes a cache into the joints of the chain it runs on; when every solver on a
    chain shared one KDL chain, these answers differed from the sequential ones."""
    task = tasks["sawyer-one-via"]
    chain = task.chain
    rng = np.random.default_rng(3)
    low, high = chain.lower_limits, chain.upper_limits
    paths = [rng.uniform(low, high, size=(4000, chain.n_joints)) for _ in range(THREADS)]

    def work(index):
        solver = pi2kcca.KinematicsSolver(chain)
        return [solver.positions(paths[index]), task.end_effector_path(paths[index]),
                solver.solve_ik(task.end_position, paths[index][0], n_seeds=2).q]

    sequential = [work(index) for index in range(THREADS)]
    for _ in range(3):
        assert same(in_threads(work, range(THREADS)), sequential)


def test_kcca_and_rollouts_in_threads(tasks):
    rng = np.random.default_rng(0)
    data = [(rng.normal(size=(60, 4)), rng.normal(size=(60, 3))) for _ in range(THREADS)]

    def fit(pair):
        model = pi2kcca.Kcca().fit(*pair)
        return model, [model.correlations, model.predict(pair[0])]

    sequential = [fit(pair)[1] for pair in data]
    assert same([r for _, r in in_threads(fit, data)], sequential)
    # One fitted model shared for predictions, while another thread refits another model.
    model = pi2kcca.Kcca().fit(*data[0])
    queries = [rng.normal(size=(20, 4)) for _ in range(THREADS * 2)]
    expected = [model.predict(q) for q in queries]
    assert same(in_threads(model.predict, queries), expected)

    task = tasks["scara-two-via"]
    weights = [rng.normal(0, 50, size=(10, 3, 10)) for _ in range(THREADS)]

    def roll(w):
        roller = pi2kcca.DmpRollout(task.dmp, task.grid, 10)
        roller.run(w)
        return [roller.positions, roller.accelerations, task.cost.evaluate_batch(roller)]

    assert same(in_threads(roll, weights), [roll(w) for w in weights])


# --- The GIL is released during long calls ---------------------------------------------------


def python_progress_during(call) -> int:
    """How often a pure-Python thread counted in the middle half of `call` (0 if the call held
    the GIL throughout). Each tick is timestamped; the first and last quarters are left out,
    where the counter may run before the call takes the GIL or after it gives it back."""
    ticks, stop = [], threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())

    counter = threading.Thread(target=count)
    counter.start()
    try:
        while not ticks:
            time.sleep(0.001)
        start = time.perf_counter()
        call()
        end = time.perf_counter()
    finally:
        stop.set()
        counter.join()
    quarter = (end - start) / 4
    return sum(start + quarter < t < end - quarter for t in ticks)


def long_call(tasks, name):
    """One call of ~0.1-0.4 s of each kind that releases the GIL."""
    scara, sawyer = tasks["scara-two-via"], tasks["sawyer-one-via"]
    rng = np.random.default_rng(1)
    if name == "Optimizer.run":
        optimizer = pi2kcca.Optimizer(scara.dmp, scara.cost, algorithm="pi2_cma_kcca")
        return lambda: optimizer.run(150)
    if name.startswith("Kcca"):
        x, y = rng.normal(size=(250, 10)), rng.normal(size=(250, 10))
        if name == "Kcca.fit":
            return lambda: pi2kcca.Kcca().fit(x, y)
        fitted, many = pi2kcca.Kcca().fit(x, y), np.tile(x, (20, 1))
        return {"Kcca.predict": lambda: fitted.predict(many),
                "Kcca.transform": lambda: fitted.transform(many)}[name]
    if name.startswith("KinematicsSolver") or name == "Task.end_effector_path":
        solver = pi2kcca.KinematicsSolver(sawyer.chain)
        path = np.tile(sawyer.demonstration.positions, (300, 1))
        return {"KinematicsSolver.solve_ik": lambda: solver.solve_ik(
                    sawyer.end_position, sawyer.start_q, n_seeds=64),
                "KinematicsSolver.positions": lambda: solver.positions(path),
                "Task.end_effector_path": lambda: sawyer.end_effector_path(path)}[name]
    if name == "Task.from_toml":
        return lambda: pi2kcca.Task.from_toml(pi2kcca.preset_toml("sawyer-one-via"))
    if name == "DmpRollout.run":
        roller = pi2kcca.DmpRollout(scara.dmp, pi2kcca.TimeGrid(300.0, 0.01), 100)
        weights = rng.normal(0, 50, size=(100, 3, 10))
        return lambda: roller.run(weights)
    if name == "fit_dmp":
        demo = pi2kcca.minimum_jerk([0.0] * 7, [1.0] * 7, pi2kcca.TimeGrid(40.0, 0.001))
        return lambda: pi2kcca.fit_dmp(demo, n_basis=30)
    raise KeyError(name)


@pytest.mark.parametrize("name", ["Optimizer.run", "Kcca.fit", "Kcca.predict", "Kcca.transform",
                                  "KinematicsSolver.solve_ik", "KinematicsSolver.positions",
                                  "Task.from_toml", "Task.end_effector_path", "DmpRollout.run",
                                  "fit_dmp"])
def test_long_calls_release_the_gil(tasks, name):
    call = long_call(tasks, name)
    # Twice at most: a counter thread the OS did not schedule at all during one call is
    # possible on a loaded machine; a call holding the GIL shows no progress both times.
    assert python_progress_during(call) > 0 or python_progress_during(call) > 0, name


def test_a_call_that_holds_the_gil_shows_no_progress():
    """The probe itself: a long pure-C call that keeps the GIL (a big integer product) lets no
    Python thread run."""
    big = 7 ** 200_000
    assert python_progress_during(lambda: big * big * big) == 0
