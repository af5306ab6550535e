"""pycma's CMA-ES and separable CMA-ES, the optimisers a user would pick instead of the
library's four (issue 14), as optimisers of the interface: the same tasks, roll-outs per
iteration, seeds and tuning protocol (pi2kcca.comparison).

pycma treats the DMP's weights (D x M, flattened joint by joint) as one black-box vector; it
starts at the initial weights with step size sigma0 = sqrt(exploration), so that the tuned value
is the same exploration variance per weight as the four algorithms' lambda_init (their noise is
N(0, lambda_init I) per joint), and it is told the roll-outs' total costs J. Its randomness comes
from a numpy Generator seeded by the run's seed (pycma's ``randn`` option): no global random
state, and the same seed gives the same run.

pycma is an optional extra (``pip install 'pi2kcca[baselines]'``), imported when a baseline is
made. pycma decomposes its D M x D M covariance every iteration or so (numpy's eigh); OpenBLAS's
threads made that 8x slower at this size on a quiet 2-core machine (30 x 30: 6.3 ms against
0.76 ms), so the run loop keeps BLAS to one thread while one runs (``single_threaded_blas``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pi2kcca.errors import ExperimentError
from pi2kcca.optimizers._interface import OptimizerInfo, register

# The options a baseline takes: the exploration variance (sigma0 = sqrt of it) and the
# population K. The four algorithms' other options (e.g. the KCCA outer loop's) are not its.
BASELINE_OPTIONS = ("exploration", "n_rollouts")
BASELINE_POPULATION = 10  # the four algorithms' default K


def import_cma():
    """pycma, or an error that says how to install it (threadpoolctl comes with the extra)."""
    try:
        import cma
        import threadpoolctl  # noqa: F401
    except ImportError:
        raise ExperimentError("the baselines need pycma and threadpoolctl: pip install "
                              "'pi2kcca[baselines]' (or pip install cma threadpoolctl)") from None
    return cma


def baseline_settings(name: str, options: dict[str, Any], task) -> tuple[float, int]:
    """(exploration, population) of a baseline with these options on this task: the options' or
    the task's lambda_init, and their n_rollouts or K = 10. ExperimentError (one line) for an
    option it does not take or a bad value."""
    unknown = sorted(set(options) - set(BASELINE_OPTIONS))
    if unknown:
        raise ExperimentError(f"baseline {name} takes the options "
                              f"{', '.join(BASELINE_OPTIONS)}; got {', '.join(unknown)}")
    exploration = float(options.get("exploration", task.exploration))
    population = options.get("n_rollouts", BASELINE_POPULATION)
    if not (math.isfinite(exploration) and exploration > 0):
        raise ExperimentError(f"exploration must be a finite number > 0, got {exploration}")
    if not (isinstance(population, int) and not isinstance(population, bool)
            and 2 <= population <= 10_000):
        raise ExperimentError(f"n_rollouts must be an integer in [2, 10000], got {population!r}")
    return exploration, population


def single_threaded_blas():
    """A context in which numpy's BLAS uses one thread (see the module's docstring)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


class PycmaOptimizer:
    """pycma's CMA-ES (``diagonal`` False) or separable CMA-ES (True) behind the interface."""

    has_step = False
    needs_measurements = False  # it learns from costs alone

    def __init__(self, task, name: str, diagonal: bool, seed: int, options: dict[str, Any],
                 initial_weights: np.ndarray | None = None):
        cma = import_cma()
        self.name = name
        self._exploration, population = baseline_settings(name, options, task)
        start = np.asarray(task.dmp.weights if initial_weights is None else initial_weights,
                           dtype=float)
        self._shape = start.shape  # (D, M)
        rng = np.random.default_rng(seed)
        self._es = cma.CMAEvolutionStrategy(
            start.ravel(), math.sqrt(self._exploration),
            {"popsize": population, "CMA_diagonal": diagonal,
             # Our Generator instead of numpy's global state; with a NaN seed pycma seeds none.
             "randn": lambda *size: rng.standard_normal(size), "seed": math.nan,
             # A fixed budget of iterations, as the four algorithms get: no early stop, no files.
             "maxiter": math.inf, "tolfun": 0, "tolfunhist": 0, "tolx": 0,
             "tolstagnation": math.inf, "tolflatfitness": math.inf,
             "tolconditioncov": math.inf, "verbose": -9, "verb_disp": 0, "verb_log": 0})
        self._options = {"algorithm": name, "exploration": self._exploration,
                         "sigma0": math.sqrt(self._exploration), "n_rollouts": population,
                         "pycma": cma.__version__, "CMA_diagonal": diagonal}
        self._candidates: list[np.ndarray] | None = None
        self._history: dict[str, list[Any]] = {"best_cost": [], "sigma": []}

    @property
    def n_rollouts(self) -> int:
        return self._options["n_rollouts"]

    @property
    def mean(self) -> np.ndarray:
        return self._es.mean.reshape(self._shape).copy()

    def ask(self) -> np.ndarray:
        if self._candidates is None:
            with single_threaded_blas():
                self._candidates = self._es.ask()
        return np.asarray(self._candidates).reshape(len(self._candidates), *self._shape)

    def tell(self, costs: np.ndarray, noise_free_cost: float) -> None:
        costs = np.asarray(costs, dtype=float)
        if costs.ndim == 2:
            costs = costs.sum(axis=1)
        if self._candidates is None or costs.shape != (len(self._candidates),):
            raise ValueError(f"tell() needs the costs of the {self.n_rollouts} roll-outs of the "
                             f"last ask(), got shape {costs.shape}")
        if not np.all(np.isfinite(costs)):
            raise ExperimentError("a roll-out's cost is not finite")
        with single_threaded_blas():
            self._es.tell(self._candidates, costs.tolist())
        self._candidates = None
        self._history["best_cost"].append(float(costs.min()))
        self._history["sigma"].append(float(self._es.sigma))  # pycma's step size after it

    def step(self) -> float:
        raise RuntimeError(f"{self.name} has no built-in step: use ask() and tell()")

    def evaluate_mean(self) -> float:
        raise RuntimeError(f"{self.name} has no built-in cost: evaluate its mean yourself")

    def conclude(self, noise_free_cost: float) -> float:
        return noise_free_cost  # pycma's mean stands as it is

    def history(self) -> dict[str, list[Any]]:
        return {k: list(v) for k, v in self._history.items()}

    def last_iteration(self) -> dict[str, Any]:
        return {k: v[-1] for k, v in self._history.items() if v}

    def options(self) -> dict[str, Any]:
        return dict(self._options)


# name -> (label, pycma's CMA_diagonal: True keeps the covariance diagonal throughout).
BASELINES = {"cma_es": ("CMA-ES (pycma)", False),
             "sep_cma_es": ("separable CMA-ES (pycma)", True)}

for _name, (_label, _diagonal) in BASELINES.items():
    register(OptimizerInfo(
        name=_name, label=_label, math_label=_label, kind="baseline",
        create=lambda task, seed, options, cost, initial, _n=_name, _d=_diagonal:
        PycmaOptimizer(task, _n, _d, seed, options, initial),
        check=lambda task, options, _n=_name: baseline_settings(_n, options, task) and None,
        takes=BASELINE_OPTIONS))
