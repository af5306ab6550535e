"""The optimisers a user would pick instead of the library's four (issue 14): pycma's CMA-ES
and separable CMA-ES, driven on the same tasks, with the same roll-outs per iteration, the same
seeds and the same tuning protocol (pi2kcca.comparison).

A baseline run treats the DMP's weights (D x M, flattened joint by joint) as one black-box
vector: each iteration it asks pycma for K candidate weight matrices, rolls them out with the
task's DMP (the same C++ DmpRollout the four algorithms use) and tells pycma their costs
J = sum over the steps of the task's cost (Eq. (17) or the task-space cost: ``Cost.
evaluate_batch``). It starts at the demonstration's weights with step size sigma0 =
sqrt(exploration), so that the tuned value is the same exploration variance per weight as the
four algorithms' lambda_init (their noise is N(0, lambda_init I) per joint). Its record has the
keys of a run record (``runs.execute_run``) that the comparison reads: the learning curve of the
noise-free cost (J of pycma's mean after p = 0..P updates), the final errors and the success.
It is also a complete run record (``runs.validate_run``; format ``runs.BASELINE_RUN_FORMAT``), so
that ``pi2kcca reproduce --baselines`` stores, resumes and reports baseline runs as it does the
four algorithms' (``executors.execute_spec`` dispatches on ``spec.algorithm in BASELINES``).

pycma is an optional extra (``pip install 'pi2kcca[baselines]'``); it is imported only when a
baseline runs. Its randomness comes from a numpy Generator seeded by the run's seed (pycma's
``randn`` option), so that no global random state is used and the same seed gives the same run.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import pi2kcca
from pi2kcca.errors import ExperimentError
from pi2kcca.files import to_jsonable
from pi2kcca.plan import (
    BASELINE_LABELS,
    BASELINES,
    RunSpec,
    baseline_settings,
)
from pi2kcca.runs import (
    BASELINE_RUN_FORMAT,
    FORMAT_VERSION,
    policy_trajectory,
    success_record,
)
from pi2kcca.task_files import task_of



def import_cma():
    """pycma, or an error that says how to install it (threadpoolctl comes with the extra)."""
    try:
        import cma
        import threadpoolctl  # noqa: F401
    except ImportError:
        raise ExperimentError("the baselines need pycma and threadpoolctl: pip install "
                              "'pi2kcca[baselines]' (or pip install cma threadpoolctl)") from None
    return cma


def _checked(spec: RunSpec) -> tuple[Any, float, int]:
    """The task, exploration and population of a baseline run; ExperimentError for a bad one."""
    task = task_of(spec.task)
    return (task, *baseline_settings(spec.algorithm, dict(spec.options), task))


def recorded_options(spec: RunSpec) -> dict[str, Any]:
    """The ``options`` a baseline run's record holds (what resume compares: a stored run made
    by another pycma, or with another sigma0 or population, is not this run)."""
    _, exploration, population = _checked(spec)
    return _options(spec, exploration, population, import_cma())


def _options(spec: RunSpec, exploration: float, population: int, cma) -> dict[str, Any]:
    return {"algorithm": spec.algorithm, "exploration": exploration,
            "sigma0": math.sqrt(exploration), "n_rollouts": population,
            "pycma": cma.__version__, "CMA_diagonal": BASELINES[spec.algorithm][1]}


def execute_baseline_run(spec: RunSpec) -> dict[str, Any]:
    """Performs one baseline run (spec.algorithm in BASELINES) and returns its record."""
    task, exploration, population = _checked(spec)
    cma = import_cma()
    from threadpoolctl import threadpool_limits

    # pycma decomposes its D M x D M covariance every iteration or so (numpy's eigh).
    # OpenBLAS's threads make that 8x slower at this size on a quiet 2-core machine (30 x 30:
    # 6.3 ms against 0.76 ms), and far slower beside the comparison's other worker processes.
    with threadpool_limits(limits=1, user_api="blas"):
        return _baseline_run(spec, task, exploration, population, cma)


def _baseline_run(spec: RunSpec, task, exploration: float, population: int, cma) -> dict:
    rng = np.random.default_rng(spec.seed)
    shape = np.shape(task.dmp.weights)  # (D, M)
    es = cma.CMAEvolutionStrategy(
        np.asarray(task.dmp.weights, dtype=float).ravel(), math.sqrt(exploration),
        {"popsize": population, "CMA_diagonal": BASELINES[spec.algorithm][1],
         # Our Generator instead of numpy's global state; with a NaN seed pycma seeds nothing.
         "randn": lambda *size: rng.standard_normal(size), "seed": math.nan,
         # A fixed budget of iterations, as the four algorithms get: no early stop, no files.
         "maxiter": math.inf, "tolfun": 0, "tolfunhist": 0, "tolx": 0, "tolstagnation": math.inf,
         "tolflatfitness": math.inf, "tolconditioncov": math.inf,
         "verbose": -9, "verb_disp": 0, "verb_log": 0})
    rollouts = pi2kcca.DmpRollout(task.dmp, task.grid, batch_size=population)

    def noise_free(mean: np.ndarray) -> float:
        return float(task.cost.total(policy_trajectory(task, mean)))

    mean = es.mean.reshape(shape).copy()
    curve = [noise_free(mean)]
    best_costs, sigmas = [], []
    tracker = pi2kcca.SuccessTracker(task, population)
    tracker.observe(0, mean)
    # The mean after p updates for the figures' iterations, as a run record keeps them.
    wanted = set(spec.snapshot_iterations)
    snapshots = {"0": mean} if 0 in wanted else {}
    for p in range(1, spec.iterations + 1):
        candidates = es.ask()
        rollouts.run(np.asarray(candidates).reshape(population, *shape))
        costs = task.cost.evaluate_batch(rollouts).sum(axis=1)
        if not np.all(np.isfinite(costs)):
            raise ExperimentError(f"{spec.key}: a roll-out's cost is not finite at iteration {p}")
        es.tell(candidates, costs.tolist())
        best_costs.append(float(costs.min()))
        sigmas.append(float(es.sigma))
        mean = es.mean.reshape(shape).copy()
        curve.append(noise_free(mean))
        tracker.observe(p, mean)
        if p in wanted:
            snapshots[str(p)] = mean
    report = task.evaluate(policy_trajectory(task, mean))
    j0, final_cost = curve[0], curve[-1]
    return to_jsonable({
        "format": BASELINE_RUN_FORMAT, "format_version": FORMAT_VERSION,
        "pi2kcca_version": pi2kcca.__version__, **spec.settings(),
        "options": _options(spec, exploration, population, cma),
        "initial_cost": j0, "final_cost": final_cost,
        "decline_rate": (j0 - final_cost) / j0 if j0 > 0 else None,
        "learning_curve": curve,
        "history": {"best_cost": best_costs, "sigma": sigmas},  # pycma's step size after p
        "via_errors_mm": list(report.via_errors_mm),
        "end_error_mm": float(report.end_error_mm),
        "within_tolerances": bool(report.within_tolerances),
        "success": success_record(tracker, task),
        "joint_limit_violations": len(report.joint_limit_violations),
        "velocity_limit_violations": len(report.velocity_limit_violations),
        "evaluation": report.to_dict(),
        "final_weights": mean,
        "snapshots": snapshots,
    })


__all__ = ["BASELINES", "BASELINE_LABELS", "execute_baseline_run", "import_cma",
           "recorded_options"]
