"""pycma's CMA-ES and separable CMA-ES as baselines (pi2kcca.optimizers, issue 14): they see the
task as the four algorithms do (the same roll-outs, the same cost), start at the demonstration's
weights with sigma0 = sqrt(exploration), use no global random state, and go through the
comparison's protocol. pycma is the real library (the `baselines` extra), not a stand-in."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import pi2kcca
from pi2kcca import comparison
from pi2kcca.optimizers import BASELINES, import_cma
from pi2kcca.runs import run as execute_baseline_run
from pi2kcca.errors import ExperimentError
from pi2kcca.plan import RunSpec
from pi2kcca.task_files import resolve_task, task_of

import_cma()


def spec(algorithm="sep_cma_es", task="scara-two-via", seed=7, iterations=6, **options):
    return RunSpec(resolve_task(task), algorithm, 0, seed, iterations,
                   tuple(sorted(options.items())), ())


def test_the_first_iteration_samples_around_the_demonstration_with_sigma0_sqrt_exploration():
    # Independent of pycma's internals: the first population is mean + sigma0 z with z the
    # run's Generator's first standard normals (the covariance starts at I), and its best cost
    # is J of those weights computed one by one through Dmp.rollout and Cost.total. pycma's
    # first candidates differ from mean + sigma0 z by a relative 2-3e-5 (measured with pycma
    # 4.6: each deviation is that much longer), hence rel=1e-4; sigma0 = exploration instead
    # of its square root, or another Generator, misses by orders of magnitude more.
    task = task_of(resolve_task("scara-two-via"))
    exploration, seed = 300.0, 11
    for algorithm in BASELINES:
        record = execute_baseline_run(spec(algorithm, seed=seed, iterations=1,
                                           exploration=exploration))
        w0 = np.asarray(task.dmp.weights)
        z = np.random.default_rng(seed).standard_normal((10, w0.size))
        costs = [task.cost.total(task.dmp.rollout(task.grid, (w0.ravel() + math.sqrt(exploration)
                                                              * zk).reshape(w0.shape)))
                 for zk in z]
        assert record.history["best_cost"][0] == pytest.approx(min(costs), rel=1e-4)
        assert record.learning_curve[0] == pytest.approx(
            task.cost.total(task.dmp.rollout(task.grid, w0)), rel=1e-12)
        assert record.options["sigma0"] == math.sqrt(exploration)


def test_same_seed_same_run_whatever_numpys_global_state():
    first = execute_baseline_run(spec(seed=3))
    np.random.seed(12345)
    np.random.standard_normal(100)
    again = execute_baseline_run(spec(seed=3))
    assert again.learning_curve == first.learning_curve
    assert again.final_weights == first.final_weights
    other = execute_baseline_run(spec(seed=4))
    assert other.learning_curve != first.learning_curve


def test_separable_and_full_cma_share_the_first_population_and_then_differ():
    sep = execute_baseline_run(spec("sep_cma_es", iterations=8))
    full = execute_baseline_run(spec("cma_es", iterations=8))
    # (to pycma's relative 3e-5, see above)
    assert sep.history["best_cost"][0] == pytest.approx(full.history["best_cost"][0],
                                                           rel=1e-4)
    assert sep.learning_curve[-1] != full.learning_curve[-1]
    assert sep.options["CMA_diagonal"] is True and full.options["CMA_diagonal"] is False


def test_a_baseline_learns_the_task():
    # 80 iterations of separable CMA-ES on the two-via SCARA task: the noise-free cost falls
    # by more than 5x (measured: 1.0e10 to about 5e8), the record is a run record's shape.
    record = execute_baseline_run(spec("sep_cma_es", iterations=80, exploration=300.0))
    curve = record.learning_curve
    assert len(curve) == 81 and all(math.isfinite(c) for c in curve)
    assert curve[-1] < curve[0] / 5
    assert record.final_cost == curve[-1]
    success = record.success
    assert len(success.end_error_curve_mm) == 81
    task = task_of(resolve_task("scara-two-via"))
    report = task.evaluate(task.dmp.rollout(task.grid, np.asarray(record.final_weights)))
    assert record.via_errors_mm == list(report.via_errors_mm)


def test_bad_options_are_refused_with_their_values():
    with pytest.raises(ValueError, match="unknown optimizer 'pycma'; expected one of pi2, "):
        execute_baseline_run(spec("pycma"))
    with pytest.raises(ExperimentError, match="takes the options exploration, n_rollouts; got "
                                              "kcca_t_max"):
        execute_baseline_run(spec(kcca_t_max=0.1))
    with pytest.raises(ExperimentError, match="exploration must be a finite number > 0, got -1"):
        execute_baseline_run(spec(exploration=-1.0))
    with pytest.raises(ExperimentError, match=r"n_rollouts must be an integer in \[2, 10000\], "
                                              "got 1"):
        execute_baseline_run(spec(n_rollouts=1))


def test_without_pycma_the_error_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "cma", None)  # what `import cma` meets when it is absent
    with pytest.raises(ExperimentError, match=r"pip install 'pi2kcca\[baselines\]'"):
        import_cma()
    with pytest.raises(ExperimentError, match="pycma"):
        execute_baseline_run(spec())


def test_the_comparison_runs_the_baselines_under_the_same_protocol():
    sources, out = comparison.compare(["scara-one-via"], ["pi2", "sep_cma_es"], workers=1,
                                      repeats=2, iterations=3, log=lambda m: None,
                                      ablations=False)
    tuned = out["tuning"][("scara-one-via", "sep_cma_es")]
    assert [e for e, _ in tuned] == [e for e, _ in out["tuning"][("scara-one-via", "pi2")]]
    text = comparison.render(sources, ["pi2", "sep_cma_es"], out, 1.0, "test")
    assert "| separable CMA-ES (pycma) |" in text
    assert "against separable CMA-ES:" in text
    assert pi2kcca.__version__ in text
