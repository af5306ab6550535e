"""Per-joint credit (OptimizerConfig.credit, docs/algorithms.md "Per-joint credit (issue 14)")
through the Python API: the option round-trips and reaches the plan, the command line and sweep
files; tell() takes (K, D, N) and (K, D) costs and names a wrong shape; the task-space cost is
refused by name; the default is shared credit.

The update itself is checked against Eqs. (3)-(5) and (7) evaluated per joint in numpy here
(tests/python/test_pi2.py's reference, applied to each joint's own costs).
"""

import json
import subprocess
import sys

import numpy as np
import pi2kcca
import pytest
from pi2kcca.errors import ExperimentError
from pi2kcca.plan import check_options, optimizer_option_defaults
from pi2kcca.task_files import resolve_task, task_of

BASIS = np.array([[0.8, 0.2], [0.5, 0.3], [0.2, 0.3], [0.05, 0.15]])  # N = 4, M = 2
W0 = np.array([[0.3, -0.7], [1.2, 0.4]])  # D = 2
# (K, D, N): joint 1's costs favour roll-out 2, joint 2's roll-out 0.
COSTS = np.array([[[1.0, 2.0, 0.5, 3.0], [0.1, 0.2, 0.1, 0.3]],
                  [[0.2, 1.0, 2.5, 1.0], [0.9, 0.4, 0.8, 0.2]],
                  [[0.3, 0.1, 0.2, 0.4], [2.0, 1.5, 1.0, 3.0]]])


def tiny(**options):
    defaults = {"algorithm": "pi2_cma", "n_rollouts": 3, "n_elites": 3, "exploration": 0.5,
                "covariance_learning_rate": 1.0, "covariance_floor": 1e-6, "seed": 42,
                "credit": "per_joint", "mean_acceptance": "always"}  # Eq. (4) as written
    defaults.update(options)
    return pi2kcca.Optimizer.external(W0, BASIS, **defaults)


def numpy_joint_update(costs, eps, h=10.0):
    """One joint's Eqs. (3)-(7), R = 0: (elites, P (K, N), correction (M,), covariance)."""
    N = costs.shape[1]
    S = np.cumsum(costs[:, ::-1], axis=1)[:, ::-1]  # Eq. (3)
    elites = np.argsort(S[:, 0], kind="stable")
    Se = S[elites]
    P = np.exp(-h * (Se - Se.min(axis=0)) / (Se.max(axis=0) - Se.min(axis=0)))  # Eq. (5)
    P /= P.sum(axis=0)
    per_step = np.array([sum(P[e, i] * np.outer(BASIS[i], BASIS[i]) / (BASIS[i] @ BASIS[i])
                             @ eps[k] for e, k in enumerate(elites)) for i in range(N)])
    weights = (N - np.arange(N))[:, None] * BASIS / BASIS.sum(axis=1, keepdims=True)
    correction = (weights * per_step).sum(axis=0) / weights.sum(axis=0)  # Eq. (4), averaged
    w = (N - np.arange(N)) / (N - np.arange(N)).sum()
    covariance = sum(w[i] * sum(P[e, i] * np.outer(eps[k], eps[k]) for e, k in enumerate(elites))
                     for i in range(N))  # Eqs. (6)-(7)
    return elites, P, correction, covariance


def test_the_update_is_each_joints_own():
    opt = tiny()
    samples = opt.ask()  # (K, D, M)
    opt.tell(COSTS)
    for d in range(2):
        elites, P, correction, covariance = numpy_joint_update(COSTS[:, d], samples[:, d] - W0[d])
        assert opt.elites[d] == list(elites)
        np.testing.assert_allclose(opt.probabilities[d], P, atol=1e-12)
        np.testing.assert_allclose(opt.mean[d], W0[d] + correction, atol=1e-12)
        np.testing.assert_allclose(opt.covariances[d], covariance, atol=1e-12)
        np.testing.assert_allclose(opt.cost_to_go[d],
                                   np.cumsum(COSTS[:, d, ::-1], 1)[:, ::-1], atol=1e-12)
    assert opt.elites[0] != opt.elites[1]  # each joint ranked by its own total
    # Shared credit on the summed costs gives one ranking and other means.
    shared = tiny(credit="shared")
    shared.ask()
    shared.tell(COSTS.sum(axis=1))
    assert isinstance(shared.elites[0], int)
    assert np.abs(shared.mean - opt.mean).max() > 1e-6


def test_per_joint_totals_give_hand_computed_probabilities():
    opt = tiny(algorithm="pi2")
    opt.ask()
    opt.tell(np.array([[1.0, 6.0], [2.0, 4.0], [3.0, 5.0]]))  # (K, D) per-joint totals
    # exponents -h (S - min) / (max - min): 0, -5, -10 for either joint, best first
    z = 1 + np.exp(-5) + np.exp(-10)
    expected = np.array([1, np.exp(-5), np.exp(-10)]) / z
    assert opt.elites == [[0, 1, 2], [1, 2, 0]]
    for d in range(2):
        np.testing.assert_allclose(opt.probabilities[d], np.repeat(expected[:, None], 4, 1),
                                   atol=1e-15)


@pytest.mark.parametrize("bad, shape", [
    (np.ones((3, 4)), r"\(3, 4\)"),          # summed per-step costs
    (np.ones(3), r"\(3,\)"),                 # summed totals
    (np.ones((3, 3, 4)), r"\(3, 3, 4\)"),    # wrong D
    (np.ones((2, 2, 4)), r"\(2, 2, 4\)"),    # wrong K
    (np.ones((3, 2, 5)), r"\(3, 2, 5\)"),    # wrong N
    (np.ones((3, 2, 4, 1)), r"\(3, 2, 4, 1\)"),
])
def test_tell_names_the_shape_received_and_the_shapes_expected(bad, shape):
    opt = tiny()
    opt.ask()
    mean, cov = opt.mean, opt.covariances
    expected = (r"costs with credit 'per_joint' must be \(K, D, N\) = \(3, 2, 4\) per joint and "
                r"step or \(K, D\) = \(3, 2\) per-joint totals, got shape " + shape)
    with pytest.raises(ValueError, match=expected):
        opt.tell(bad)
    np.testing.assert_array_equal(opt.mean, mean)
    np.testing.assert_array_equal(opt.covariances, cov)
    assert len(opt.history["noise_free_cost"]) == 0
    with pytest.raises(ValueError, match="finite"):
        opt.tell(np.full((3, 2, 4), np.nan))
    opt.tell(COSTS)  # the ask still stands
    assert len(opt.history["noise_free_cost"]) == 1


def test_shared_credit_names_per_joint_costs():
    opt = tiny(credit="shared")
    opt.ask()
    with pytest.raises(ValueError, match=r"costs must have shape \(K, N\) = \(3, 4\) per time "
                                         r"step or \(K,\) = \(3,\) totals, got \(3, 2, 4\); "
                                         r"\(K, D, N\) per-joint costs need credit 'per_joint'"):
        opt.tell(COSTS)


def test_the_option_round_trips_and_defaults_to_shared():
    assert pi2kcca.OptimizerConfig().credit == "shared"
    assert optimizer_option_defaults()["credit"] == "shared"
    config = pi2kcca.OptimizerConfig()
    config.credit = "per_joint"
    assert config.credit == "per_joint"
    assert tiny().config.credit == "per_joint"
    task = pi2kcca.load_task("scara-one-via")
    opt = pi2kcca.Optimizer(task.dmp, task.cost, config, exploration=task.exploration)
    assert opt.config.credit == "per_joint"
    with pytest.raises(ValueError, match="credit must be 'shared' .* or 'per_joint' .*, got "
                                         "'joint'"):
        pi2kcca.Optimizer(task.dmp, task.cost, credit="joint")
    # cost_to_go's names, now parsed in the core, keep their message.
    with pytest.raises(ValueError, match="cost_to_go must be 'per_step' or 'total', got 'x'"):
        pi2kcca.Optimizer(task.dmp, task.cost, cost_to_go="x")


def test_per_joint_costs_of_the_cost_sum_to_its_costs():
    task = pi2kcca.load_task("scara-two-via")
    assert task.cost.supports_per_joint
    trajectory = task.dmp.rollout(task.grid, task.dmp.weights)
    per_joint = task.cost.evaluate_per_joint(trajectory)
    assert per_joint.shape == (task.dmp.n_dofs, task.grid.n_steps)
    np.testing.assert_allclose(per_joint.sum(axis=0), task.cost.evaluate(trajectory),
                               rtol=1e-13, atol=1e-13 * task.cost.evaluate(trajectory).max())


def test_the_task_space_cost_is_refused_by_name():
    task = pi2kcca.load_task("scara-one-via-task")
    assert not task.cost.supports_per_joint
    with pytest.raises(ValueError, match="credit 'per_joint' needs a cost that is a sum of "
                                         "per-joint terms .* TaskSpaceCost is not: .* couples "
                                         "the joints"):
        pi2kcca.Optimizer(task.dmp, task.cost, credit="per_joint")
    with pytest.raises(ValueError, match="TaskSpaceCost cannot report per-joint costs"):
        task.cost.evaluate_per_joint(task.dmp.rollout(task.grid, task.dmp.weights))
    # The plan's check (the command line's and sweeps') says so as one line.
    with pytest.raises(ExperimentError, match="bad optimiser option: credit 'per_joint'"):
        check_options(task_of(resolve_task("scara-one-via-task")), "pi2", {"credit": "per_joint"})


def test_step_with_per_joint_credit_is_deterministic_and_learns():
    task = pi2kcca.load_task("scara-one-via")

    def run(seed):
        opt = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2", seed=seed,
                                exploration=task.exploration, credit="per_joint")
        opt.run(30)
        return opt

    a, b = run(4), run(4)
    np.testing.assert_array_equal(a.mean, b.mean)
    assert a.evaluate_mean() < 0.5 * a.history["noise_free_cost"][0]
    assert a.cost_to_go.shape == (task.dmp.n_dofs, 10, task.grid.n_steps)
    # The history's totals are the joints' S summed.
    assert a.history["best_cost"][-1] == pytest.approx(a.cost_to_go[:, :, 0].sum(0).min(),
                                                       rel=1e-12)


def test_the_command_line_and_a_sweep_file_take_the_option(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pi2kcca", "run", "scara-one-via",
                          "--iterations", "2", "--credit", "per_joint", "--no-figures", "-q",
                          "--output", str(tmp_path / "run")],
                         check=False, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["options"]["credit"] == "per_joint"
    out = subprocess.run([sys.executable, "-m", "pi2kcca", "run", "scara-one-via-task",
                          "--iterations", "2", "--credit", "per_joint", "--no-figures", "-q",
                          "--output", str(tmp_path / "refused")],
                         check=False, capture_output=True, text=True, timeout=300)
    assert out.returncode != 0
    assert "credit 'per_joint'" in out.stderr and "TaskSpaceCost" in out.stderr
    assert "Traceback" not in out.stderr
    from pi2kcca.sweep import parse_sweep
    sweep = parse_sweep('format = "pi2kcca.sweep"\nformat_version = 1\nname = "c"\n'
                        'search = "grid"\ntasks = ["scara-one-via"]\nalgorithms = ["pi2"]\n'
                        'seeds = 1\niterations = 2\n[fixed]\ncredit = "per_joint"\n'
                        '[grid]\nexploration_scale = [1.0]\n')
    assert all(c["credit"] == "per_joint" for c in sweep.configurations)
