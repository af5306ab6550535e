"""The KCCA outer loop of PI^2-KCCA and PI^2-CMA-KCCA (Sections 4.2-4.3)."""

import numpy as np
import pytest

import pi2kcca

N, M, D, K = 51, 4, 3, 6


def basis():
    grid = pi2kcca.TimeGrid(1.0, 0.02)
    return pi2kcca.Dmp(np.zeros(D), np.ones(D), 1.0, n_basis=M).basis_matrix(grid)


def optimizer(**options):
    settings = dict(algorithm="pi2_kcca", n_rollouts=K, n_elites=K, exploration=1.0, seed=3,
                    kcca_t_max=0.05, kcca_t_min=0.01)
    settings.update(options)
    return pi2kcca.Optimizer.external(np.zeros((D, M)), basis(), **settings)


def costs_for(opt, rng):
    """Costs that depend on the samples, so that every iteration has distinct elites."""
    samples = opt.ask()
    totals = np.sum((samples - 0.5) ** 2, axis=(1, 2)) + rng.uniform(0, 0.1, K)
    return totals


def test_modes_follow_the_thresholds_on_a_scripted_cost_sequence():
    opt = optimizer()
    rng = np.random.default_rng(0)
    script = [100.0, 90.0, 89.0, 88.95, 80.0, 79.9, 120.0, 119.0, 100.0]
    for J in script:
        opt.tell(costs_for(opt, rng), noise_free_cost=J)
    h = opt.history
    decline = h["decline_rate"]
    assert np.isnan(decline[0])
    np.testing.assert_allclose(decline[1:], [(a - b) / a for a, b in zip(script, script[1:])])
    # T_r: -, 0.1 (record), 0.011 (kept), 0.00056 (predict), 0.1 (record), 0.00125 (predict),
    # -0.50 (predict), 0.0083 (predict), 0.16 (record)
    assert h["mode"] == ["independent", "record", "record", "predict", "record", "predict",
                         "predict", "predict", "record"]
    assert not any(h["kcca_fallback"])
    assert np.all(np.isnan(h["correlations"][0])) and np.all(h["correlations"][1] > 0)


def test_prediction_waits_for_patterns():
    opt = optimizer()
    rng = np.random.default_rng(1)
    for J in [100.0, 99.99, 99.98]:  # never above T_max: nothing recorded
        opt.tell(costs_for(opt, rng), noise_free_cost=J)
    assert opt.history["mode"] == ["independent"] * 3
    assert "no patterns recorded yet" in opt.history["note"][1]


def test_predicted_means_match_an_independent_kcca_fit():
    # Raw deviations of every elite, no gate, the whole shift, every roll-out predicted.
    opt = optimizer(kcca_samples="elites", kcca_deviations=True, kcca_regularisation=0.1,
                    kcca_whiten=False, kcca_best=0, kcca_gate=False, kcca_shrink=False,
                    kcca_predicted_fraction=1.0)
    rng = np.random.default_rng(2)
    opt.tell(costs_for(opt, rng), noise_free_cost=100.0)
    mean_before = opt.mean
    samples = opt.ask()
    opt.tell(costs_for(opt, rng), noise_free_cost=50.0)  # record on these samples
    elites = list(opt.elites)
    deviations = samples[elites] - mean_before  # (K_e, D, M)
    opt.tell(costs_for(opt, rng), noise_free_cost=49.99)  # predict from now on
    assert opt.history["mode"][-1] == "predict"
    mean = opt.mean
    samples = opt.ask()
    noise, exploration = opt.noise, opt.exploration
    # Joint 1 explores by vanilla PI^2; joints d >= 2 around the prediction.
    np.testing.assert_allclose(noise[:, 0], exploration[:, 0], rtol=0, atol=1e-14)
    for d in (1, 2):
        reference = pi2kcca.Kcca(kernel="rbf", regularisation=0.1)
        reference.fit(deviations[:, 0], deviations[:, d])
        predicted = reference.predict(samples[:, 0] - mean[0])
        np.testing.assert_allclose(noise[:, d] - exploration[:, d], predicted, atol=1e-10)


def test_the_defaults_predict_a_shrunk_standardised_shift_for_part_of_the_rollouts():
    # The default reading: the best 3 roll-outs' deviations standardised by the exploration
    # they were drawn from (here 4 I: L = 2 I), rho_1 of the predicted shift, the first half
    # of the roll-outs predicted (the gate is opened by hand: it is tested in C++).
    opt = optimizer(kcca_samples="elites", exploration=4.0, kcca_gate=False)
    rng = np.random.default_rng(2)
    opt.tell(costs_for(opt, rng), noise_free_cost=100.0)
    mean_before = opt.mean
    samples = opt.ask()
    opt.tell(costs_for(opt, rng), noise_free_cost=50.0)  # record on these samples
    best = list(opt.elites)[:3]
    standardised = (samples[best] - mean_before) / 2.0  # (3, D, M)
    opt.tell(costs_for(opt, rng), noise_free_cost=49.99)
    assert opt.history["mode"][-1] == "predict"
    mean = opt.mean
    samples = opt.ask()
    shift = opt.noise - opt.exploration
    np.testing.assert_allclose(shift[:, 0], 0.0, atol=1e-14)
    np.testing.assert_allclose(shift[K // 2:], 0.0, atol=1e-14)  # explore independently
    z1 = opt.exploration[:K // 2, 0] / 2.0
    for d in (1, 2):
        reference = pi2kcca.Kcca(kernel="rbf", regularisation=0.1)
        reference.fit(standardised[:, 0], standardised[:, d])
        rho = reference.correlations[0]
        np.testing.assert_allclose(shift[:K // 2, d], 2.0 * rho * reference.predict(z1),
                                   atol=1e-10)
    assert np.all(opt.history["gate_open"][-1])
    del mean


def test_a_failed_fit_falls_back_to_independent_exploration():
    # Joint 1 barely explores: its samples are identical to the last bit, which KCCA refuses
    # (standardised deviations, the default, would not be: kcca_whiten off).
    tiny = [1e-300 * np.eye(M), np.eye(M), np.eye(M)]
    rng = np.random.default_rng(3)
    opt = pi2kcca.Optimizer.external(np.full((D, M), 3.0), basis(), algorithm="pi2_kcca",
                                     n_rollouts=K, exploration=1.0, initial_covariances=tiny,
                                     kcca_samples="elites", kcca_whiten=False)
    for J in [100.0, 50.0, 49.99]:
        opt.tell(costs_for(opt, rng), noise_free_cost=J)
    h = opt.history
    assert h["kcca_fallback"][1] and "KCCA fit failed" in h["note"][1]
    assert h["mode"][1] == "independent" and h["mode"][2] == "independent"


def test_kcca_needs_the_noise_free_cost():
    opt = optimizer()
    opt.ask()
    with pytest.raises(ValueError, match="noise-free cost"):
        opt.tell(np.ones(K))
    assert len(opt.history["noise_free_cost"]) == 0


def test_cma_kcca_keeps_joint_one_on_vanilla_pi2_in_the_papers_reading():
    for joint1_cma in (False, True):
        opt = optimizer(algorithm="pi2_cma_kcca", kcca_joint1_cma=joint1_cma)
        rng = np.random.default_rng(4)
        for J in [100.0, 90.0, 80.0, 79.99, 79.98]:
            opt.tell(costs_for(opt, rng), noise_free_cost=J)
        assert np.array_equal(opt.covariances[0], np.eye(M)) == (not joint1_cma)
        assert not np.allclose(opt.covariances[1], np.eye(M))


def test_the_papers_reading_names_the_first_releases_defaults():
    paper = pi2kcca.kcca_paper_reading()
    assert paper == {"kcca_samples": "time_indexed", "kcca_deviations": False,
                     "kcca_gate": False, "kcca_shrink": False,
                     "kcca_predicted_fraction": 1.0, "kcca_joint1_cma": False,
                     "kcca_whiten": False, "kcca_best": 0, "kcca_buffer_iterations": 5,
                     "mean_acceptance": "always"}  # and Eq. (4) for every mean
    config = pi2kcca.OptimizerConfig()
    assert {k: getattr(config, k) for k in paper} != paper  # today's defaults differ
    from pi2kcca.plan import outer_loop_reading
    assert outer_loop_reading(paper) == "paper"
    assert outer_loop_reading({}) == "gated"
    assert outer_loop_reading({"kcca_gate": False}) == "custom"


def test_the_history_records_the_gate_and_the_shifts():
    opt = optimizer(algorithm="pi2_cma_kcca", kcca_samples="elites", kcca_best=4)
    rng = np.random.default_rng(5)
    for J in [100.0, 50.0, 49.99, 49.98]:
        opt.tell(costs_for(opt, rng), noise_free_cost=J)
    h = opt.history
    assert h["null_levels"].shape == h["gate_open"].shape == h["shift_size"].shape == (4, D - 1)
    assert h["gate_open"].dtype == bool
    # The gate's level is the memoised null of 4 standard normal samples in M dimensions.
    np.testing.assert_array_equal(h["null_levels"][1], pi2kcca.null_correlation_level(4, M, M))
    np.testing.assert_array_equal(h["gate_open"][1], h["correlations"][1] > h["null_levels"][1])
    # Nothing was predicted before the prediction mode: no shift recorded.
    assert np.all(np.isnan(h["shift_size"][:3]))


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(kcca_t_min=0.1, kcca_t_max=0.05), "must not exceed"),
        (dict(kcca_samples="all"), "kcca_samples must be"),
        (dict(kcca_regularisation=0.0), "regularisation"),
        (dict(kcca_width=-1.0), "width"),
        (dict(time_varying_noise=True), "time_varying_noise is not supported"),
        (dict(kcca_predicted_fraction=0.0), "kcca_predicted_fraction must be in"),
        (dict(kcca_predicted_fraction=1.5), "kcca_predicted_fraction must be in"),
        (dict(kcca_gate_quantile=1.0), "kcca_gate_quantile must be in"),
        (dict(kcca_best=-1), "kcca_best must be >= 0"),
        (dict(kcca_control="random"), "kcca_control must be"),
    ],
)
def test_bad_outer_loop_options(options, message):
    with pytest.raises(ValueError, match=message):
        optimizer(**options)


def test_one_joint_has_nothing_to_correlate():
    with pytest.raises(ValueError, match="at least two joints"):
        pi2kcca.Optimizer.external(np.zeros((1, M)), basis(), algorithm="pi2_kcca")


@pytest.mark.parametrize("samples", ["time_indexed", "elites", "buffer"])
@pytest.mark.parametrize("deviations", [True, False])
def test_every_sample_choice_learns_the_scara_task(samples, deviations):
    grid = pi2kcca.TimeGrid(5.0, 0.01)
    goal = [0.7068, 1.1796, 0.0]
    dmp = pi2kcca.fit_dmp(pi2kcca.minimum_jerk([0, 0, 0], goal, grid))
    cost = pi2kcca.ViaPointCost(grid, goal, [(1.8, [0.3299, 0.1777, 0]),
                                             (3.6, [0.4003, 0.8876, 0])])
    opt = pi2kcca.Optimizer(dmp, cost, algorithm="pi2_cma_kcca", exploration=300.0, seed=1,
                            kcca_samples=samples, kcca_deviations=deviations)
    opt.run(40)
    h = opt.history
    assert "predict" in h["mode"] and "record" in h["mode"]
    assert opt.evaluate_mean() < 0.5 * h["noise_free_cost"][0]


def test_the_comparison_runs_the_controls_on_the_evaluation_seeds(monkeypatch):
    from pi2kcca import comparison

    monkeypatch.setattr(comparison, "ABLATION_REPEATS", 1)
    algorithms = ["pi2_cma", "pi2_cma_kcca"]
    sources, out = comparison.compare(["scara-one-via-task"], algorithms, workers=1, repeats=2,
                                      iterations=4, log=lambda m: None)
    for control in comparison.CONTROLS:
        e = out["control"][("scara-one-via-task", "pi2_cma_kcca", control)]
        assert e["repeats"] == 2 and len(e["final"]) == 3
    # The paper's reading is one of the ablations, run with its own options.
    assert ("scara-one-via-task", "pi2_cma_kcca", "the paper's reading") in out["ablation"]
    text = comparison.render(sources, algorithms, out, 1.0, "test")
    assert "Controls of the outer loop" in text
    assert "| PI2-CMA-KCCA, KCCA on shuffled pairs |" in text
    assert "| PI2-CMA-KCCA, constant offset |" in text
    # The gate's figures come from the runs' histories, through report.outer_loop_statistics:
    # the share of open gates and the median margin over the record iterations x joints with
    # a fit (the fallback row has no correlations), and nothing for the offset control.
    history = {"mode": ["independent", "record", "record", "record", "predict"],
               "correlations": [[None, None], [0.7, 0.5], [None, None], [0.9, 0.8],
                                [0.7, 0.5]],
               "null_levels": [[None, None], [0.6, 0.6], [None, None], [0.6, 0.6],
                               [0.6, 0.6]],
               "gate_open": [[True, True], [True, False], [False, False], [True, True],
                             [True, False]],
               "shift_size": [[None, None]] * 5, "shift_cosine": [[None, None]] * 5}
    gates = comparison._gates([history, history], {})
    assert gates["fits"] == 6  # record iterations of both runs
    assert gates["gate_share"] == pytest.approx(0.75)  # 6 of the 8 fits x joints
    assert gates["margin"] == pytest.approx(0.15)  # median of 0.1, -0.1, 0.3, 0.2, twice
    assert comparison._gates([history], {"kcca_control": "offset"}) is None
    assert comparison._gates([None], {}) is None  # a run without the diagnostics
    e = out["evaluation"][("scara-one-via-task", "pi2_cma_kcca")]
    assert e["gates"]["fits"] >= 1 and 0.0 <= e["gates"]["gate_share"] <= 1.0
    assert out["control"][("scara-one-via-task", "pi2_cma_kcca", "constant offset")][
        "gates"] is None
    assert "gates opened (share of the fits x joints)" in text
    assert "no KCCA fit" in text  # the offset control's row
