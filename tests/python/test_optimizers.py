"""The optimiser interface and the run loop's evaluator seam (issue 24, items 1 and 2): every
registered optimiser offers the same protocol; the run loop drives any of them with any
evaluator; the fast path (one C++ step per iteration) and the ask/tell road through an
evaluator give the same run; a run evaluates the mean once per iteration."""

from __future__ import annotations

import numpy as np
import pytest

import pi2kcca
from pi2kcca.errors import ExperimentError
from pi2kcca.evaluators import ExternalEvaluator, ModelEvaluator
from pi2kcca.optimizers import (
    OptimizerInfo,
    PolicyOptimizer,
    make_optimizer,
    optimizer_info,
    optimizer_names,
    register,
)
from pi2kcca.plan import RunSpec, check_options
from pi2kcca.runs import learn, run
from pi2kcca.task_files import resolve_task, task_of

PAPER = ["pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca"]


@pytest.fixture(scope="module")
def task():
    return task_of(resolve_task("scara-one-via"))


def spec(algorithm, iterations=5, seed=4, **options):
    return RunSpec(resolve_task("scara-one-via"), algorithm, 0, seed, iterations,
                   tuple(sorted(options.items())), ())


def test_the_registry_holds_the_four_algorithms_then_the_baselines():
    assert optimizer_names("paper") == PAPER
    assert optimizer_names("baseline") == ["cma_es", "sep_cma_es"]
    assert optimizer_names() == PAPER + ["cma_es", "sep_cma_es", "error_informed"]
    assert optimizer_info("pi2_cma").label == "PI2-CMA"
    with pytest.raises(ValueError, match="unknown optimizer 'pi3'; expected one of pi2, "):
        optimizer_info("pi3")
    with pytest.raises(ValueError, match="registered already"):
        register(optimizer_info("pi2"))


@pytest.mark.parametrize("name", PAPER + ["cma_es", "sep_cma_es"])
def test_every_optimizer_offers_the_protocol(task, name):
    opt = make_optimizer(name, task, 1, {}, cost=None)
    assert isinstance(opt, PolicyOptimizer)
    D, M = np.shape(task.dmp.weights)
    np.testing.assert_array_equal(opt.mean, task.dmp.weights)
    samples = opt.ask()
    assert samples.shape == (opt.n_rollouts, D, M)
    np.testing.assert_array_equal(opt.ask(), samples)  # asked twice: the same samples
    costs = ModelEvaluator(task).costs(samples)
    opt.tell(costs, float(costs.sum(axis=1).mean()))
    assert not np.array_equal(opt.mean, task.dmp.weights)
    assert all(len(v) == 1 for v in opt.history().values())
    assert opt.last_iteration()["best_cost"] == pytest.approx(costs.sum(axis=1).min(),
                                                              rel=1e-12)
    assert opt.options()["algorithm"] == name
    assert not opt.has_step  # without a built-in cost


@pytest.mark.parametrize("algorithm", ["pi2", "pi2_cma"])
def test_the_ask_tell_road_through_the_model_evaluator_gives_the_fast_roads_run(algorithm):
    # The same roll-outs, costs and update, once in one C++ step per iteration and once as
    # ask(), the evaluator's batch of K + 1 and tell(): the same learning curve, to rounding
    # (J of the mean is summed by Eigen in one and by numpy in the other), and the same mean.
    fast = run(spec(algorithm))
    task = task_of(resolve_task("scara-one-via"))

    class Measured(ModelEvaluator):
        cost = None  # so that the optimiser cannot take the fast path

    slow = run(spec(algorithm), Measured(task))
    np.testing.assert_allclose(slow.learning_curve, fast.learning_curve, rtol=1e-13)
    np.testing.assert_allclose(slow.final_weights, fast.final_weights, rtol=1e-12)
    assert slow.history["best_cost"] == fast.history["best_cost"]
    assert slow.evaluator == fast.evaluator == "model"


def test_a_run_evaluates_the_mean_once_per_iteration():
    # The external evaluator counts what it is asked: K + 1 per iteration (the samples and the
    # mean they were drawn around), and the final mean once.
    task = task_of(resolve_task("scara-one-via"))
    model = ModelEvaluator(task)
    batches = []

    def costs(weights):
        batches.append(len(weights))
        return model.costs(weights)

    record = run(spec("pi2", iterations=6), ExternalEvaluator(task, costs))
    assert batches == [11] * 6 + [1]
    assert record.evaluator == "external" and record.updates == 6
    # The curve is J of the mean after p updates: the mean's row of each batch.
    again = run(spec("pi2", iterations=6))
    np.testing.assert_allclose(record.learning_curve, again.learning_curve, rtol=1e-13)


def test_on_iteration_reports_each_mean_as_soon_as_its_cost_is_known():
    seen = []
    record = run(spec("pi2_cma_kcca", iterations=4),
                 on_iteration=lambda p, j, details: seen.append((p, j, sorted(details))))
    assert [p for p, _, _ in seen] == [0, 1, 2, 3, 4]
    assert [j for _, j, _ in seen] == record.learning_curve
    assert "best_cost" in seen[0][2] and "mode" in seen[0][2]
    assert seen[-1][2] == []  # nothing is rolled out around the final mean


def test_an_external_cost_function_is_checked():
    task = task_of(resolve_task("scara-one-via"))
    with pytest.raises(ValueError, match=r"returned shape \(3,\) for 11 weight matrices; "
                                         r"expected \(11,\) totals or \(11, 501\)"):
        run(spec("pi2"), ExternalEvaluator(task, lambda w: np.zeros(3)))
    with pytest.raises(ValueError, match="not finite"):
        run(spec("pi2"), ExternalEvaluator(task, lambda w: np.full(len(w), np.nan)))
    with pytest.raises(TypeError, match="cost_fn must be callable"):
        ExternalEvaluator(task, 3.0)


def test_an_external_evaluator_learns_a_cost_the_library_does_not_have(task):
    # A user's cost: the squared distance of the weights from a target (a closed form the
    # optimiser must approach). PI^2-CMA from totals is reward-weighted averaging.
    target = np.asarray(task.dmp.weights) + 50.0

    def cost(weights):
        return ((weights - target) ** 2).sum(axis=(1, 2))

    record = learn(task, "pi2_cma", iterations=60, seed=2,
                   evaluator=ExternalEvaluator(task, cost), exploration=100.0)
    assert record.learning_curve[-1] < 0.05 * record.learning_curve[0]
    assert record.final_cost == pytest.approx(float(cost(np.asarray(record.final_weights)[None])[0]),
                                              rel=1e-12)


def test_a_baseline_runs_through_the_same_loop_and_checks_its_options(task):
    record = run(spec("sep_cma_es", iterations=3))
    assert record.options["CMA_diagonal"] is True and record.updates == 3
    check_options(task, "cma_es", {"exploration": 10.0})
    with pytest.raises(ExperimentError, match="takes the options exploration, n_rollouts"):
        check_options(task, "cma_es", {"kcca_t_max": 0.2})
    with pytest.raises(ExperimentError, match="unknown optimizer 'nope'"):
        check_options(task, "nope", {})


def test_a_new_optimizer_is_one_registration(task, monkeypatch):
    # A trivial optimiser (random search around a fixed mean) joins the loop by registering.
    class Still:
        name = "still"
        has_step = False

        def __init__(self, task, seed):
            self._mean = np.array(task.dmp.weights, dtype=float)
            self._rng = np.random.default_rng(seed)
            self._best = []

        n_rollouts = 3

        @property
        def mean(self):
            return self._mean.copy()

        def ask(self):
            return self._mean + self._rng.standard_normal((3, *self._mean.shape))

        def tell(self, costs, noise_free_cost):
            self._best.append(float(np.min(np.asarray(costs).sum(axis=-1)
                                           if np.ndim(costs) == 2 else costs)))

        def conclude(self, noise_free_cost):
            return noise_free_cost  # the end of a run: the mean stands

        def history(self):
            return {"best_cost": list(self._best)}

        def last_iteration(self):
            return {"best_cost": self._best[-1]}

        def options(self):
            return {"algorithm": "still"}

    name = "still-test-optimizer"
    # Registered for this test only: the registry is the package's, which other tests list.
    from pi2kcca.optimizers import _interface

    monkeypatch.setattr(_interface, "_REGISTRY", dict(_interface._REGISTRY))
    register(OptimizerInfo(name, "still", "still", "baseline",
                           create=lambda task, seed, options, cost, initial: Still(task, seed),
                           check=lambda task, options: None))
    record = run(spec(name, iterations=2))
    assert record.learning_curve[0] == record.learning_curve[-1]  # the mean never moves
    assert len(record.history["best_cost"]) == 2
    assert pi2kcca.__version__ == record.pi2kcca_version
