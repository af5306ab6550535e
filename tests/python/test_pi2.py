"""PI^2 (Eqs. (3)-(5)), PI^2-CMA (Eqs. (6)-(7)) and the cost of Eq. (17) through the Python API.

The tiny case is checked against an independent numpy evaluation of the equations, written
here from the paper.
"""

import ctypes

import numpy as np
import pytest

import pi2kcca

BASIS = np.array([[0.8, 0.2], [0.5, 0.3], [0.2, 0.3], [0.05, 0.15]])  # N = 4, M = 2
COSTS = np.array([[1.0, 2.0, 0.5, 3.0], [0.2, 1.0, 2.5, 1.0], [3.0, 0.1, 0.2, 0.4]])  # K = 3


def numpy_update(basis, costs, eps, h=10.0, elites=None, R=None, mean=None):
    """Eqs. (3)-(7) in numpy: returns probabilities (K_e, N), correction (M,), covariance."""
    K, N = costs.shape
    step = costs.copy()
    if R is not None:
        for k in range(K):
            for j in range(N):
                b = basis[j]
                Mj = np.linalg.inv(R) @ np.outer(b, b) / (b @ np.linalg.inv(R) @ b)
                v = mean + Mj @ eps[k]
                step[k, j] += 0.5 * v @ R @ v
    S = np.cumsum(step[:, ::-1], axis=1)[:, ::-1]  # Eq. (3)
    order = np.argsort(S[:, 0], kind="stable")
    elites = order[: (elites or K)]
    Se = S[elites]
    span = Se.max(axis=0) - Se.min(axis=0)
    P = np.exp(-h * (Se - Se.min(axis=0)) / span)  # Eq. (5), normalised costs
    P /= P.sum(axis=0)
    per_step = np.zeros((N, basis.shape[1]))
    for i in range(N):
        b = basis[i]
        Mi = np.outer(b, b) / (b @ b) if R is None else (
            np.linalg.inv(R) @ np.outer(b, b) / (b @ np.linalg.inv(R) @ b))
        per_step[i] = sum(P[e, i] * Mi @ eps[k] for e, k in enumerate(elites))  # Eq. (4)
    activation = basis / basis.sum(axis=1, keepdims=True)
    weights = (N - np.arange(N))[:, None] * activation
    correction = (weights * per_step).sum(axis=0) / weights.sum(axis=0)
    time_weights = (N - np.arange(N)) / (N - np.arange(N)).sum()
    covariance = sum(time_weights[i] * sum(P[e, i] * np.outer(eps[k], eps[k])
                                           for e, k in enumerate(elites))
                     for i in range(N))  # Eqs. (6)-(7)
    return elites, P, correction, covariance


def tiny(algorithm="pi2_cma", **options):
    # Eq. (4) as written (every update applied to the mean), as the numpy reference does.
    defaults = dict(n_rollouts=3, n_elites=3, exploration=0.5, covariance_learning_rate=1.0,
                    covariance_floor=1e-6, seed=42, mean_acceptance="always")
    defaults.update(options)
    return pi2kcca.Optimizer.external([[0.3, -0.7]], BASIS, algorithm=algorithm, **defaults)


def test_tiny_case_matches_numpy():
    opt = tiny()
    samples = opt.ask()
    assert samples.shape == (3, 1, 2)
    eps = samples[:, 0, :] - np.array([0.3, -0.7])
    np.testing.assert_allclose(opt.noise[:, 0, :], eps, atol=1e-15)
    opt.tell(COSTS)
    elites, P, correction, covariance = numpy_update(BASIS, COSTS, eps)
    assert list(opt.elites) == list(elites)
    np.testing.assert_allclose(opt.probabilities, P, rtol=0, atol=1e-12)
    np.testing.assert_allclose(opt.mean[0], [0.3, -0.7] + correction, rtol=0, atol=1e-12)
    np.testing.assert_allclose(opt.covariances[0], covariance, rtol=0, atol=1e-12)
    np.testing.assert_allclose(opt.cost_to_go, np.cumsum(COSTS[:, ::-1], 1)[:, ::-1], atol=1e-12)


def test_tiny_case_with_elites_and_control_cost():
    R = np.array([[2.0, 0.3], [0.3, 1.0]])
    opt = tiny(n_rollouts=3, n_elites=2, control_cost=R)
    eps = opt.ask()[:, 0, :] - np.array([0.3, -0.7])
    opt.tell(COSTS)
    elites, P, correction, covariance = numpy_update(BASIS, COSTS, eps, elites=2, R=R,
                                                     mean=np.array([0.3, -0.7]))
    assert list(opt.elites) == list(elites)
    np.testing.assert_allclose(opt.probabilities, P, atol=1e-12)
    np.testing.assert_allclose(opt.mean[0], [0.3, -0.7] + correction, atol=1e-12)
    np.testing.assert_allclose(opt.covariances[0], covariance, atol=1e-12)


def test_pi2_keeps_its_covariance_and_takes_the_same_step():
    cma, plain = tiny("pi2_cma"), tiny("pi2")
    cma.ask(), plain.ask()
    cma.tell(COSTS), plain.tell(COSTS)
    np.testing.assert_array_equal(cma.mean, plain.mean)
    np.testing.assert_array_equal(plain.covariances[0], 0.5 * np.eye(2))


def scara_problem():
    grid = pi2kcca.TimeGrid(5.0, 0.01)
    goal = [0.7068, 1.1796, 0.0]
    dmp = pi2kcca.fit_dmp(pi2kcca.minimum_jerk([0, 0, 0], goal, grid))
    cost = pi2kcca.ViaPointCost(grid, goal, [(1.8, [0.3299, 0.1777, 0]),
                                             (3.6, [0.4003, 0.8876, 0])])
    return grid, dmp, cost


@pytest.mark.parametrize("algorithm", ["pi2", "pi2_cma"])
def test_learning_reduces_the_cost_by_90_percent(algorithm):
    grid, dmp, cost = scara_problem()
    for seed in (11, 12, 13):
        opt = pi2kcca.Optimizer(dmp, cost, algorithm=algorithm, exploration=300.0, seed=seed)
        seen = []
        opt.run(80, callback=lambda p, o: seen.append(p))
        assert seen == list(range(80))
        history = opt.history["noise_free_cost"]
        assert history.shape == (80,)
        assert opt.evaluate_mean() < 0.1 * history[0], (algorithm, seed)


def test_ask_tell_from_python_equals_step_in_cpp():
    """The same seed gives bit-identical histories whether C++ or Python drives the loop."""
    grid, dmp, cost = scara_problem()
    inside = pi2kcca.Optimizer(dmp, cost, exploration=300.0, seed=3)
    inside.run(5)
    outside = pi2kcca.Optimizer.external(dmp.weights, dmp.basis_matrix(grid), exploration=300.0,
                                         seed=3)
    roller = pi2kcca.DmpRollout(dmp, grid, 10)
    for _ in range(5):
        samples = outside.ask()
        roller.run(samples)
        costs = cost.evaluate_batch(roller)
        outside.tell(costs, noise_free_cost=cost.total(dmp.rollout(grid, outside.mean)))
    np.testing.assert_array_equal(inside.mean, outside.mean)
    np.testing.assert_array_equal(inside.covariances, outside.covariances)
    np.testing.assert_array_equal(inside.history["best_cost"], outside.history["best_cost"])
    np.testing.assert_allclose(inside.history["noise_free_cost"],
                               outside.history["noise_free_cost"], rtol=1e-12)


def test_determinism():
    grid, dmp, cost = scara_problem()

    def history(seed):
        opt = pi2kcca.Optimizer(dmp, cost, exploration=300.0, seed=seed)
        opt.run(8)
        return opt.history["noise_free_cost"]

    np.testing.assert_array_equal(history(1), history(1))
    assert not np.array_equal(history(1), history(2))


def test_stopping_early_from_the_callback():
    grid, dmp, cost = scara_problem()
    opt = pi2kcca.Optimizer(dmp, cost, exploration=300.0)
    opt.run(50, callback=lambda p, o: p < 4)
    assert len(opt.history["noise_free_cost"]) == 5


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(n_rollouts=1), "n_rollouts"),
        (dict(n_elites=11), "n_elites"),
        (dict(normalise_costs=False, lambda_=0.0), "lambda must be > 0"),
        (dict(exploration=0.0), "exploration"),
        (dict(control_cost=[[1.0, 0.0], [0.0, -1.0]]), "positive semi-definite"),
        (dict(initial_covariances=[[[1.0, 2.0], [2.0, 1.0]]]), "positive definite"),
        (dict(algorithm="pi3"), "algorithm must be one of"),
        (dict(covariance_samples="x"), "covariance_samples"),
        (dict(no_such_option=1), "unknown optimiser option 'no_such_option'"),
    ],
)
def test_bad_options(options, message):
    with pytest.raises(ValueError, match=message):
        pi2kcca.Optimizer.external([[0.0, 0.0]], BASIS, **options)


def test_bad_tell_leaves_the_state_untouched():
    opt = tiny()
    with pytest.raises(ValueError, match="ask"):
        opt.tell(COSTS)
    opt.ask()
    mean, cov = opt.mean, opt.covariances
    for bad, message in [(np.full((3, 4), np.nan), "finite"), (np.ones((3, 5)), "costs must be"),
                         (np.ones((2, 4)), "costs must be"), ("abc", "array of numbers"),
                         (np.ones((3, 4, 1)), "costs must have shape")]:
        with pytest.raises(ValueError, match=message):
            opt.tell(bad)
    with pytest.raises(ValueError, match="noise_free_cost"):
        opt.tell(COSTS, noise_free_cost=np.inf)
    np.testing.assert_array_equal(opt.mean, mean)
    np.testing.assert_array_equal(opt.covariances, cov)
    assert len(opt.history["noise_free_cost"]) == 0
    opt.tell(COSTS.sum(axis=1))  # totals work
    assert len(opt.history["noise_free_cost"]) == 1


def test_cost_rejects_bad_via_points():
    grid = pi2kcca.TimeGrid(5.0, 0.01)
    with pytest.raises(ValueError, match="not on the time grid"):
        pi2kcca.ViaPointCost(grid, [1.0, 1.0], [(1.805, [0.5, 0.5])])
    with pytest.raises(ValueError, match="outside the movement"):
        pi2kcca.ViaPointCost(grid, [1.0, 1.0], [(6.0, [0.5, 0.5])])
    with pytest.raises(ValueError, match=r"via point 1 position must have shape \(2,\)"):
        pi2kcca.ViaPointCost(grid, [1.0, 1.0], [(1.8, [0.5, 0.5, 0.5])])


def test_cost_breakdown_adds_up():
    grid, dmp, cost = scara_problem()
    trajectory = dmp.rollout(grid)
    parts = cost.breakdown(trajectory)
    assert parts["total"] == pytest.approx(cost.total(trajectory), rel=1e-12)
    # By hand from the trajectory: the via term of Eq. (17).
    y = trajectory.positions
    via = 1e11 * (np.sum((y[180] - [0.3299, 0.1777, 0]) ** 2) +
                  np.sum((y[360] - [0.4003, 0.8876, 0]) ** 2))
    assert parts["via"] == pytest.approx(via, rel=1e-12)
    acc = 0.5 * 1e7 * np.sum(trajectory.accelerations[:-1] ** 2)
    assert parts["acceleration"] == pytest.approx(acc, rel=1e-12)


def test_costs_whose_cost_to_go_overflows_are_refused():
    opt = tiny()
    opt.ask()
    mean = opt.mean
    with pytest.raises(ValueError, match="overflow"):
        opt.tell(np.full((3, 4), 1e308))  # finite, but 4e308 per roll-out
    np.testing.assert_array_equal(opt.mean, mean)
    opt.tell(COSTS * 1e300)  # the paper's scale and far beyond is fine
    assert np.isfinite(opt.mean).all()


def test_covariance_ceiling_bounds_the_eigenvalues():
    # With learning rate 1 and a ceiling just above the floor, every covariance is squeezed
    # between them; a ceiling not above the floor is refused.
    opt = tiny(covariance_ceiling=2e-6)
    for _ in range(20):
        opt.ask()
        opt.tell(COSTS)
        eigenvalues = np.linalg.eigvalsh(opt.covariances[0])
        assert eigenvalues.min() >= 0.5e-6 * (1 - 1e-9)
        assert eigenvalues.max() <= 1e-6 * (1 + 1e-9)
    with pytest.raises(ValueError, match="covariance_ceiling"):
        tiny(covariance_ceiling=1e-7)


# --- Step-size control (docs/algorithms.md, "Step-size control") ---------------------------

# J after 40 updates, the sum of the covariances and of the mean, seed 5, the presets'
# exploration: computed by the library before step-size control existed (float.hex). The
# paper's update (pi2kcca.paper_update(): Eq. (4) for every mean, the default until elitist
# acceptance) with step_size_control "none" (the default) must reproduce them bit for bit.
PINNED = {
    ("scara-two-via", "pi2"): ("0x1.cce35a48013d5p+29", "0x1.1940000000000p+13",
                               "-0x1.9bd32f4231a72p+12"),
    ("scara-two-via", "pi2_cma"): ("0x1.91e3280071f37p+28", "0x1.3b102fba5777dp+13",
                                   "-0x1.c7b335dac0baap+12"),
    ("sawyer-one-via", "pi2"): ("0x1.d1351ee09373dp+33", "0x1.d4c0000000000p+15",
                                "-0x1.7df9df60e383cp+13"),
    ("sawyer-one-via", "pi2_cma"): ("0x1.8844405fa734dp+33", "0x1.2a6a7a7c868d0p+16",
                                    "-0x1.52129d3828300p+13"),
}


def _sanitized() -> bool:
    """Whether this process runs under AddressSanitizer (scripts/sanitize.sh preloads its
    runtime): a Debug build at -O1, whose floating-point results differ in their last bits
    from the Release build the pins come from (bit-identity holds for one build,
    docs/hardening.md, "Determinism")."""
    try:
        ctypes.CDLL(None).__asan_init  # noqa: B018 (the lookup is the test)
    except AttributeError:
        return False
    return True


def _pinned_measures(preset, algorithm, options):
    """J after 40 updates, the sum of the covariances and of the mean (float.hex), seed 5."""
    from pi2kcca.optimizers import core_optimizer
    from pi2kcca.task_files import resolve_task, task_of

    opt = core_optimizer(task_of(resolve_task(preset)), algorithm, 5, options)
    opt.run(40)
    assert opt.exploration_scale == 1.0
    assert "exploration_scale" not in opt.history
    return (float(opt.evaluate_mean()).hex(), float(opt.covariances.sum()).hex(),
            float(opt.mean.sum()).hex())


@pytest.mark.parametrize("preset, algorithm", sorted(PINNED))
@pytest.mark.parametrize("explicit", [False, True])
def test_without_step_size_control_the_results_are_todays_bit_for_bit(preset, algorithm,
                                                                        explicit):
    def run(options):
        return _pinned_measures(preset, algorithm, options)

    paper = pi2kcca.paper_update()
    got = run({**paper, "step_size_control": "none", "cost_to_go": "per_step"} if explicit
              else paper)
    if _sanitized():
        # The pins hold for the Release build (the first stage of .ci/run checks them); here,
        # the paper's readings named explicitly give the default's bits in this build.
        assert got == run(paper if explicit else {**paper, "step_size_control": "none",
                                                  "cost_to_go": "per_step"})
    else:
        assert got == PINNED[(preset, algorithm)]


# The KCCA variants, same measures: computed by the first release (before the gated outer loop).
# pi2kcca.kcca_paper_reading() must reproduce them bit for bit.
PINNED_KCCA = {
    ("scara-two-via", "pi2_kcca"): ("0x1.ffc96469e35fcp+29", "0x1.1940000000000p+13",
                                    "-0x1.8af1b6c4082eep+12"),
    ("scara-two-via", "pi2_cma_kcca"): ("0x1.00ed4784a1ce7p+30", "0x1.eb4ed3a57b1f3p+12",
                                        "-0x1.9207434524445p+12"),
    ("sawyer-one-via", "pi2_kcca"): ("0x1.25e8e4a0a3ac8p+34", "0x1.d4c0000000000p+15",
                                     "-0x1.70f32f3a9cd27p+13"),
    ("sawyer-one-via", "pi2_cma_kcca"): ("0x1.0b642cdacd4e6p+34", "0x1.112523088d981p+16",
                                         "-0x1.51b1f59ee40bep+13"),
    ("sawyer-one-via-task", "pi2_kcca"): ("0x1.c009b3870d821p+47", "0x1.5f90000000000p+17",
                                          "-0x1.33b21089ba9f3p+13"),
    ("sawyer-one-via-task", "pi2_cma_kcca"): ("0x1.81db23ed86327p+47", "0x1.1f6b37bc15379p+17",
                                              "-0x1.28aafeac1b728p+13"),
}


@pytest.mark.parametrize("preset, algorithm", sorted(PINNED_KCCA))
def test_the_papers_reading_of_the_outer_loop_is_the_first_release_bit_for_bit(preset,
                                                                                algorithm):
    def run(options):
        return _pinned_measures(preset, algorithm, options)

    got = run(pi2kcca.kcca_paper_reading())
    if _sanitized():
        # (see above) this build's bits differ from the Release build's; the reading still
        # differs from the gated default.
        assert got != run({})
    else:
        assert got == PINNED_KCCA[(preset, algorithm)]


def test_step_size_options_round_trip_and_are_recorded():
    config = pi2kcca.OptimizerConfig()
    assert (config.step_size_control, config.step_size_target, config.step_size_rate,
            config.step_size_decay, config.cost_to_go) == ("none", 0.2, 0.5, 0.995, "per_step")
    grid, dmp, cost = scara_problem()
    opt = pi2kcca.Optimizer(dmp, cost, exploration=300.0, seed=4, step_size_control="anneal",
                            step_size_decay=0.9)
    opt.run(5)
    assert opt.config.step_size_control == "anneal"
    np.testing.assert_allclose(opt.history["exploration_scale"], 0.9 ** np.arange(1, 6),
                               rtol=1e-14)
    assert opt.exploration_scale == opt.history["exploration_scale"][-1]


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(step_size_control="success"), "step_size_control must be one of"),
        (dict(step_size_target=1.0), "step_size_target must be in \\(0, 1\\)"),
        (dict(step_size_rate=-1.0), "step_size_rate must be in"),
        (dict(step_size_decay=1.01), "step_size_decay must be in \\(0, 1\\]"),
        (dict(cost_to_go="totals"), "cost_to_go must be 'per_step' or 'total'"),
    ],
)
def test_bad_step_size_options(options, message):
    with pytest.raises(ValueError, match=message):
        pi2kcca.Optimizer.external([[0.0, 0.0]], BASIS, **options)


def test_success_rule_needs_the_noise_free_cost():
    opt = pi2kcca.Optimizer.external([[0.0, 0.0]], BASIS, n_rollouts=3,
                                     step_size_control="success_rule")
    opt.ask()
    with pytest.raises(ValueError, match="success_rule' needs the noise-free cost"):
        opt.tell(COSTS)
    assert len(opt.history["noise_free_cost"]) == 0
    opt.tell(COSTS, noise_free_cost=1.0)
    assert opt.exploration_scale == 1.0  # nothing to compare the first J with


def test_success_rule_converges_on_a_quadratic_bowl_and_is_deterministic():
    target = np.array([3.0, -2.0])

    def run(seed, control):
        opt = pi2kcca.Optimizer.external([[0.0, 0.0]], BASIS, exploration=1.0, seed=seed,
                                         step_size_control=control)
        for _ in range(300):
            x = opt.ask()[:, 0, :]  # (K, D, M): one joint
            totals = ((x - target) ** 2).sum(axis=1)
            opt.tell(totals, noise_free_cost=float(((opt.mean[0] - target) ** 2).sum()))
        return opt

    a, b, fixed = run(3, "success_rule"), run(3, "success_rule"), run(3, "none")
    np.testing.assert_array_equal(a.history["noise_free_cost"], b.history["noise_free_cost"])
    assert a.exploration_scale < 0.05
    assert a.history["noise_free_cost"][-1] < 0.1 * fixed.history["noise_free_cost"][-1]
