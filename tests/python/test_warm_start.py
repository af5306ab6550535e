"""The warm starts from the model (issue 25, item 2) through the Python API: what they reach on
the presets, against the task's own measures (its cost, tip_errors) and an outside measurement
of the Sawyer's optimum. The residuals and their Jacobian are checked in numpy here too, against
the cost and central differences (tests/cpp/test_warm_start.cpp checks them in more cases)."""

import numpy as np
import pytest

import pi2kcca

# An outside measurement (issue 25): Levenberg-Marquardt on the known cost reaches the
# sawyer-one-via-task via point to 0.001 mm at J = 1.864e9.
SAWYER_OPTIMUM = 1.864e9


@pytest.fixture(scope="module")
def tasks():
    return {name: pi2kcca.load_task(name) for name in pi2kcca.task_names()}


@pytest.fixture(scope="module")
def model_starts(tasks):
    return {name: pi2kcca.model_warm_start(task) for name, task in tasks.items()}


def cost_of(task, weights):
    return float(np.sum(task.cost.evaluate(task.dmp.rollout(task.grid, weights))))


def test_the_exports():
    for name in ("model_warm_start", "kinematic_warm_start", "WarmStartResult", "CostResiduals"):
        assert name in pi2kcca.__all__
        assert hasattr(pi2kcca, name)


def test_the_residuals_are_the_cost_and_their_jacobian_its_derivative(tasks):
    task = tasks["sawyer-one-via-task"]
    problem = pi2kcca.CostResiduals(task)
    rng = np.random.default_rng(3)
    w = task.dmp.weights + 0.2 * np.abs(task.dmp.weights).max() * rng.standard_normal(
        task.dmp.weights.shape)
    r = problem.residuals(w)
    assert r.shape == (problem.n_residuals,)
    assert np.sum(r**2) == pytest.approx(cost_of(task, w), rel=1e-12)
    J = problem.jacobian(w)
    assert J.shape == (problem.n_residuals, problem.n_parameters)
    h = 1e-3 * np.abs(w).max()
    for column in (0, 17, 42, problem.n_parameters - 1):
        step = np.zeros(w.size)
        step[column] = h
        step = step.reshape(w.shape)  # row by row: column d M + i is w[d, i]
        difference = (problem.residuals(w + step) - problem.residuals(w - step)) / (2 * h)
        assert np.linalg.norm(difference - J[:, column]) <= 1e-6 * np.linalg.norm(J[:, column])


def test_the_model_warm_start_solves_the_sawyer_task(tasks, model_starts):
    task, result = tasks["sawyer-one-via-task"], model_starts["sawyer-one-via-task"]
    assert result.method == "model"
    assert result.weights.shape == (task.dmp.n_dofs, task.dmp.n_basis)
    errors = task.tip_errors(result.weights)
    assert errors.within_tolerances
    assert errors.via_mm[0] < 0.01  # the outside measurement: 0.001 mm
    assert SAWYER_OPTIMUM / 1.1 <= result.cost <= 1.1 * SAWYER_OPTIMUM
    assert result.cost == pytest.approx(cost_of(task, result.weights), rel=1e-15)
    assert result.status.startswith("converged"), result.status
    assert result.iterations >= 1 and result.evaluations >= result.iterations
    assert result.seconds > 0


def test_the_model_warm_start_never_raises_the_cost(tasks, model_starts):
    for name, task in tasks.items():
        result = model_starts[name]
        assert result.initial_cost == pytest.approx(cost_of(task, task.dmp.weights), rel=1e-15)
        assert result.cost <= result.initial_cost, name
        # Every preset starts far from its minimum: at least a tenfold reduction.
        assert result.cost < 0.1 * result.initial_cost, name


def test_the_model_warm_start_is_deterministic(tasks, model_starts):
    again = pi2kcca.model_warm_start(tasks["scara-two-via-task"])
    assert np.array_equal(again.weights, model_starts["scara-two-via-task"].weights)


def test_the_kinematic_warm_start_passes_the_via_points_closer(tasks):
    for name, task in tasks.items():
        result = pi2kcca.kinematic_warm_start(task)
        assert result.method == "kinematic" and result.iterations == 0
        before = task.tip_errors(task.dmp.weights).via_mm
        after = task.tip_errors(result.weights).via_mm
        assert all(a < 0.5 * b for a, b in zip(after, before)), (name, before, after)
    # The Sawyer: 300 mm from the via point with the demonstration; the issue measured 0.70 mm
    # for a position fit of a minimum-jerk path through the IK configuration, this path (from
    # rest to rest at the via point) gives 0.78 mm. Stated tolerance: 0.70 mm + 0.3 mm.
    sawyer = tasks["sawyer-one-via-task"]
    result = pi2kcca.kinematic_warm_start(sawyer)
    assert sawyer.tip_errors(result.weights).via_mm[0] <= 1.0


def test_bad_options_raise_value_error(tasks):
    task = tasks["scara-one-via"]
    with pytest.raises(ValueError, match=r"max_iterations must be in \[1, 100000\], got 0"):
        pi2kcca.model_warm_start(task, max_iterations=0)
    with pytest.raises(ValueError, match=r"function_tolerance must be in \[0, 1\), got -1"):
        pi2kcca.model_warm_start(task, function_tolerance=-1.0)
    with pytest.raises(ValueError, match=r"parameter_tolerance must be in \[0, 1\), got nan"):
        pi2kcca.model_warm_start(task, parameter_tolerance=float("nan"))
    with pytest.raises(ValueError, match=r"gradient_tolerance must be in \[0, 1\), got 2"):
        pi2kcca.model_warm_start(task, gradient_tolerance=2.0)
    problem = pi2kcca.CostResiduals(task)
    with pytest.raises(ValueError, match=r"weights \(D x M\) must have shape \(3, 10\)"):
        problem.residuals(np.zeros((2, 10)))
    capped = pi2kcca.model_warm_start(tasks["sawyer-one-via-task"], max_iterations=1)
    assert capped.iterations == 1 and capped.status == "stopped: max_iterations reached"
