"""The elitist mean acceptance and a step size above 1 (docs/algorithms.md, "Converging and
holding (issue 26)") through the Python API and the run loop: the options' defaults and
checks, the accepted J as the running minimum, a run ending at its best mean, and a start at
the model's optimum that the paper's update loses and the elitist one holds."""

from __future__ import annotations

import numpy as np
import pytest

import pi2kcca
from pi2kcca.errors import ExperimentError
from pi2kcca.optimizers import check_options
from pi2kcca.plan import RunSpec, derive_seed
from pi2kcca.runs import run
from pi2kcca.task_files import resolve_task, task_of

BASIS = np.array([[0.8, 0.2], [0.5, 0.3], [0.2, 0.3], [0.05, 0.15]])  # N = 4, M = 2


def spec(task, algorithm, seed, iterations, options, start=None):
    return RunSpec(resolve_task(task), algorithm, 0, seed, iterations,
                   tuple(sorted(options.items())), (), start)


def test_the_default_is_elitist_and_the_papers_update_is_named():
    # Chosen by measurement (docs/algorithms.md, "Converging and holding"); the paper's Eq. (4)
    # for every mean stays a named option, and the paper's literal reading includes it.
    config = pi2kcca.OptimizerConfig()
    assert (config.mean_acceptance, config.step_size_max) == ("elitist_update", 1.0)
    assert pi2kcca.paper_update() == {"mean_acceptance": "always"}
    assert pi2kcca.kcca_paper_reading()["mean_acceptance"] == "always"
    from pi2kcca.plan import update_reading
    assert update_reading({}) == update_reading({"mean_acceptance": "elitist_update"}) == "default"
    assert update_reading(pi2kcca.paper_update()) == "paper"
    assert update_reading({"mean_acceptance": "elitist"}) == "elitist"


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(mean_acceptance="elite"), "mean_acceptance must be one of 'always'.*got 'elite'"),
        (dict(step_size_max=0.5), r"step_size_max must be in \[1, 10000\].*got 0.5"),
        (dict(step_size_max=float("nan")), r"step_size_max must be in \[1, 10000\]"),
    ],
)
def test_bad_options_name_the_value_and_the_range(options, message):
    with pytest.raises(ValueError, match=message):
        pi2kcca.Optimizer.external([[0.0, 0.0]], BASIS, **options)
    # The run's options are checked by the same core.
    with pytest.raises(ExperimentError, match=message):
        check_options(task_of(resolve_task("scara-one-via-task")), options)


def test_elitist_needs_the_noise_free_cost():
    opt = pi2kcca.Optimizer.external([[0.0, 0.0]], BASIS, n_rollouts=3,
                                     mean_acceptance="elitist")
    opt.ask()
    with pytest.raises(ValueError, match="mean_acceptance 'elitist' needs the noise-free cost"):
        opt.tell(np.ones((3, 4)))
    assert len(opt.history["noise_free_cost"]) == 0
    # The default says it is the default, and how to do without J.
    opt = pi2kcca.Optimizer.external([[0.0, 0.0]], BASIS, n_rollouts=3)
    opt.ask()
    with pytest.raises(ValueError, match=r"'elitist_update' \(the default\) needs the noise-free "
                       r"cost.*or use mean_acceptance 'always'"):
        opt.tell(np.ones((3, 4)))
    opt = pi2kcca.Optimizer.external([[0.0, 0.0]], BASIS, n_rollouts=3, **pi2kcca.paper_update())
    opt.ask()
    opt.tell(np.ones((3, 4)))
    assert np.isnan(opt.history["noise_free_cost"][0])


@pytest.mark.parametrize("acceptance", ["elitist", "elitist_update"])
@pytest.mark.parametrize("algorithm", ["pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca"])
def test_a_run_ends_at_its_best_mean(acceptance, algorithm):
    # scara-two-via-task's roll-outs, 40 updates: the accepted J is the running minimum of the
    # J of the means sampled around, and the run's final mean is the best mean evaluated (the
    # last update's candidate included), its J the record's final cost.
    options = {"mean_acceptance": acceptance, "step_size_control": "success_rule",
               "step_size_max": 4.0}
    record = run(spec("scara-two-via-task", algorithm, 5, 40, options))
    sampled = np.array(record.history["noise_free_cost"])
    np.testing.assert_array_equal(record.history["accepted_cost"],
                                  np.minimum.accumulate(sampled))
    assert np.all(np.diff(record.history["accepted_cost"]) <= 0)
    assert (sampled[1:] > np.minimum.accumulate(sampled)[:-1]).any()  # some were rejected
    assert record.final_cost <= sampled.min()
    task = task_of(resolve_task("scara-two-via-task"))
    trajectory = task.dmp.rollout(task.grid, np.array(record.final_weights))
    assert task.cost.evaluate(trajectory).sum() == pytest.approx(record.final_cost, rel=1e-12)
    assert record.options["mean_acceptance"] == acceptance
    assert max(record.history["exploration_scale"]) <= 4.0


def test_the_paper_acceptance_keeps_the_previous_run_loop():
    # 'always' through the run loop is the update without acceptance: conclude() changes
    # nothing, the final mean is the last update's (not the best), no accepted cost is kept.
    a = run(spec("scara-two-via-task", "pi2_cma", 3, 6, pi2kcca.paper_update()))
    b = run(spec("scara-two-via-task", "pi2_cma", 3, 6, {"mean_acceptance": "always",
                                                           "step_size_max": 1.0}))
    assert a.learning_curve == b.learning_curve and a.final_weights == b.final_weights
    assert a.success == b.success
    assert "accepted_cost" not in a.history
    assert a.final_cost == a.learning_curve[-1]
    default = run(spec("scara-two-via-task", "pi2_cma", 3, 6, {}))
    assert default.options["mean_acceptance"] == "elitist_update"
    assert "accepted_cost" in default.history


def test_a_start_at_the_models_optimum_is_held():
    # sawyer-one-via-task from the model's optimum at the preset's exploration: the paper's
    # PI^2-CMA loses the tolerances in the first updates (issue 26: 0/20 after 30), the elitist
    # acceptance keeps them to the end.
    task = "sawyer-one-via-task"
    seed = derive_seed(0, task, "pi2_cma", 0)
    paper = run(spec(task, "pi2_cma", seed, 15, pi2kcca.paper_update(), start="model"))
    held = run(spec(task, "pi2_cma", seed, 15, {"mean_acceptance": "elitist",
                                                "step_size_control": "success_rule"},
                    start="model"))
    assert paper.success.first_iteration == 0 and not paper.success.at_end
    assert held.success.first_iteration == 0 and held.success.at_end
    assert held.final_cost <= held.initial_cost
    assert max(held.via_errors_mm) <= paper.success.tolerances["via_mm"]
