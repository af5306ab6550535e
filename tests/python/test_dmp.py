"""Tests of the DMP module (Section 2, Eqs. (1)-(2)) through the Python API.

References are independent of the C++ core: closed forms, and a numpy integration of Eq. (1)
by classical Runge-Kutta written here from the equation.
"""

import json

import numpy as np
import pytest

import pi2kcca

SCARA_START = np.array([0.0, 0.0, 0.0])
SCARA_END = np.array([0.7068, 1.1796, 0.0])


def reference_rollout(dmp, weights, duration, dt, substeps=20):
    """Eq. (1) integrated by RK4 with the forcing term evaluated in continuous time."""
    tau, ay, by, ax = dmp.tau, dmp.alpha_y, dmp.beta_y, dmp.alpha_x
    c, s = dmp.centres, dmp.widths
    y0, g = dmp.y0, dmp.goal
    scale = np.where(np.abs(g - y0) <= 1e-9, 0.0, g - y0)

    def forcing(t):
        x = np.exp(-ax * t / tau)
        psi = np.exp(-((x - c) ** 2) / (2 * s**2))
        return (weights @ psi) / psi.sum() * x * scale

    def derivative(t, state):
        y, yd = state
        ydd = (ay * (by * (g - y) - tau * yd) + forcing(t)) / tau**2
        return np.array([yd, ydd])

    steps = int(round(duration / dt))
    state = np.array([y0, np.zeros_like(y0)])
    positions = [state[0].copy()]
    h = dt / substeps
    t = 0.0
    for _ in range(steps):
        for _ in range(substeps):
            k1 = derivative(t, state)
            k2 = derivative(t + h / 2, state + h / 2 * k1)
            k3 = derivative(t + h / 2, state + h / 2 * k2)
            k4 = derivative(t + h, state + h * k3)
            state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
        positions.append(state[0].copy())
    return np.array(positions)


def test_canonical_system_matches_closed_form():
    dmp = pi2kcca.Dmp([0.0], [1.0], 2.0, alpha_x=3.0)
    for t in [0.0, 0.25, 1.0, 2.0, 4.0]:
        assert dmp.phase(t) == pytest.approx(np.exp(-3.0 * t / 2.0), rel=1e-14)
    grid = pi2kcca.TimeGrid(2.0, 0.01)
    basis = dmp.basis_matrix(grid)
    # Each row of the basis matrix sums to the phase: the activations are normalised.
    np.testing.assert_allclose(basis.sum(axis=1), np.exp(-3.0 * grid.times / 2.0), rtol=1e-12)


def test_zero_weights_are_a_critically_damped_spring():
    tau, y0, g = 1.5, -0.4, 0.9
    dmp = pi2kcca.Dmp([y0], [g], tau)
    assert dmp.beta_y == pytest.approx(dmp.alpha_y / 4)
    grid = pi2kcca.TimeGrid(3.0, 0.01)
    out = dmp.rollout(grid)
    w = dmp.alpha_y / (2 * tau)
    t = grid.times
    expected = g + (y0 - g) * (1 + w * t) * np.exp(-w * t)
    np.testing.assert_allclose(out.positions[:, 0], expected, atol=1e-12)
    assert np.all(out.positions[:, 0] <= g + 1e-12), "overshoot"
    assert np.all(np.diff(out.positions[:, 0]) >= -1e-14), "not monotonic"
    assert np.all(out.forcing == 0.0)


def test_fit_reproduces_minimum_jerk_demonstration():
    grid = pi2kcca.TimeGrid(5.0, 0.01)
    demo = pi2kcca.minimum_jerk(SCARA_START, SCARA_END, grid)
    for method, bound in [("least_squares", 0.003), ("lwr", 0.015)]:
        dmp = pi2kcca.fit_dmp(demo, method=method)
        out = dmp.rollout(grid)
        rms = np.sqrt(np.mean((out.positions - demo.positions) ** 2, axis=0))
        # Bound: RMS error below 0.3% (least squares) / 1.5% (LWR) of each joint's range, M = 10.
        assert rms[0] < bound * 0.7068 and rms[1] < bound * 1.1796, (method, rms)
        # q3 does not move in the demonstration: no forcing term, it stays constant.
        assert np.all(dmp.weights[2] == 0.0) and np.all(out.positions[:, 2] == 0.0)
        np.testing.assert_allclose(out.positions[-1, :2], SCARA_END[:2], atol=1e-2)


def test_rollout_agrees_with_an_independent_numpy_integration():
    rng = np.random.default_rng(7)
    dmp = pi2kcca.Dmp([0.2, -0.1], [1.0, 0.6], 2.0, n_basis=8)
    weights = rng.normal(0.0, 40.0, size=(2, 8))
    grid = pi2kcca.TimeGrid(2.0, 0.005)
    ours = dmp.rollout(grid, weights).positions
    reference = reference_rollout(dmp, weights, 2.0, 0.005)
    # The core holds the forcing linear between grid points; RK4 sees it continuously. Their
    # difference is O(dt^2): below 1e-5 of the movement's range here.
    assert np.max(np.abs(ours - reference)) < 1e-5 * np.ptp(reference, axis=0).max()


@pytest.mark.parametrize("dofs", [1, 3, 8])  # the getters' copy is specialised up to 7 joints
def test_batched_rollout_matches_single_rollouts(dofs):
    rng = np.random.default_rng(1)
    dmp = pi2kcca.Dmp(np.linspace(0.0, 0.2, dofs), np.linspace(0.7, 0.2, dofs), 5.0)
    grid = pi2kcca.TimeGrid(5.0, 0.01)
    roller = pi2kcca.DmpRollout(dmp, grid, 4)
    weights = rng.normal(0.0, 30.0, size=(4, dofs, 10))
    roller.run(weights)
    assert roller.positions.shape == (4, 501, dofs)
    for k in range(4):
        single = dmp.rollout(grid, weights[k])
        for name in ("positions", "velocities", "accelerations", "forcing"):
            np.testing.assert_allclose(getattr(roller, name)[k], getattr(single, name), rtol=0,
                                       atol=1e-13, err_msg=name)
    if dofs != 3:
        return
    # Non-contiguous and Fortran-ordered input is read by value, not by memory layout.
    roller.run(np.asfortranarray(weights))
    np.testing.assert_allclose(roller.positions[2], dmp.rollout(grid, weights[2]).positions,
                               atol=1e-13)


def test_json_round_trip(tmp_path):
    grid = pi2kcca.TimeGrid(5.0, 0.01)
    dmp = pi2kcca.fit_dmp(pi2kcca.minimum_jerk(SCARA_START, SCARA_END, grid), n_basis=12)
    path = tmp_path / "dmp.json"
    dmp.save(path, ["q1", "q2", "q3"])
    doc = json.loads(path.read_text())
    assert doc["format"] == "pi2kcca.dmp" and doc["format_version"] == 1
    back = pi2kcca.Dmp.load(path)
    assert pi2kcca.load_dmp_joint_names(path) == ["q1", "q2", "q3"]
    np.testing.assert_array_equal(back.weights, dmp.weights)
    np.testing.assert_array_equal(back.rollout(grid).positions, dmp.rollout(grid).positions)
    doc["format_version"] = 99
    with pytest.raises(ValueError, match="format_version"):
        pi2kcca.Dmp.from_json(json.dumps(doc))
    assert list(tmp_path.iterdir()) == [path], "a temporary file was left behind"


def test_csv_demonstration_round_trips(tmp_path):
    fine = pi2kcca.TimeGrid(2.0, 0.004)  # recorded at 250 Hz
    truth = pi2kcca.minimum_jerk([0.1, -0.3], [0.8, 0.4], fine)
    path = tmp_path / "demo.csv"
    rows = np.column_stack([fine.times + 3.0, truth.positions])
    np.savetxt(path, rows, delimiter=",", header="t,shoulder,elbow", comments="")
    demo = pi2kcca.load_demonstration_csv(path, 0.01)
    assert demo.n_steps == 201 and demo.joint_names == ["shoulder", "elbow"]
    expected = pi2kcca.minimum_jerk([0.1, -0.3], [0.8, 0.4], pi2kcca.TimeGrid(2.0, 0.01))
    np.testing.assert_allclose(demo.positions, expected.positions, atol=1e-8)
    out = pi2kcca.fit_dmp(demo).rollout(demo.grid)
    assert np.max(np.abs(out.positions - expected.positions)) < 0.01 * 0.7


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: pi2kcca.Dmp([0.0, 1.0], [1.0], 1.0), "goal must have shape"),
        (lambda: pi2kcca.Dmp([[0.0]], [1.0], 1.0), "y0 must have shape"),
        (lambda: pi2kcca.Dmp(["a"], [1.0], 1.0), "y0 must be an array of numbers"),
        (lambda: pi2kcca.Dmp([np.nan], [1.0], 1.0), "y0 must be finite"),
        (lambda: pi2kcca.Dmp([0.0], [np.inf], 1.0), "goal must be finite"),
        (lambda: pi2kcca.Dmp([0.0], [1.0], 1.0, n_basis=1), "n_basis"),
        (lambda: pi2kcca.Dmp([0.0], [1.0], 0.0), "tau must be > 0"),
        (lambda: pi2kcca.TimeGrid(1.0, 0.0), "dt must be > 0"),
        (lambda: pi2kcca.TimeGrid(1.0, -0.1), "dt must be > 0"),
        (lambda: pi2kcca.TimeGrid(0.001, 0.01), "at least one time step"),
        (lambda: pi2kcca.TimeGrid(1.005, 0.01), "whole number of time steps"),
        (lambda: pi2kcca.TimeGrid(1.0, 0.01).index_of(0.123), "not on the time grid"),
        (lambda: pi2kcca.fit_dmp(pi2kcca.minimum_jerk([0], [1], pi2kcca.TimeGrid(1, 0.01)),
                                 method="magic"), "method must be"),
    ],
)
def test_bad_input_raises_value_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_bad_weights_raise_value_error():
    dmp = pi2kcca.Dmp([0.0, 0.0], [1.0, 1.0], 1.0)
    grid = pi2kcca.TimeGrid(1.0, 0.01)
    with pytest.raises(ValueError, match=r"weights must have shape \(2, 10\)"):
        dmp.weights = np.zeros((3, 10))
    with pytest.raises(ValueError, match="finite"):
        dmp.rollout(grid, np.full((2, 10), np.nan))
    roller = pi2kcca.DmpRollout(dmp, grid, 3)
    with pytest.raises(ValueError, match=r"\(3, 2, 10\)"):
        roller.run(np.zeros((2, 2, 10)))
    with pytest.raises(ValueError, match="finite"):
        roller.run(np.full((3, 2, 10), np.inf))


@pytest.mark.parametrize(
    "text, message",
    [
        ("t,q\n0,0\n0.1,1\n0.1,2\n", "strictly increasing"),
        ("t,q1,q2\n0,0,1\n0.1,1\n", "expected 3 columns"),
        ("t\n0\n0.1\n", "at least one joint column"),
        ("t,q\n0,0\n0.1,abc\n", "not a number"),
        ("t,q\n0,0\n0.1,nan\n", "finite"),
        ("t,q\n0,0\n", "at least 2 samples"),
    ],
)
def test_bad_csv_names_the_problem(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        pi2kcca.load_demonstration_csv(path, 0.01)


def test_missing_csv_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="cannot open"):
        pi2kcca.load_demonstration_csv(tmp_path / "nope.csv", 0.01)
