"""Property-based (hypothesis) fuzzing of the Python API: the DMP, the optimiser's ask/tell, KCCA
and the kinematics, fed random shapes, dtypes, memory layouts and values (NaN, inf, 1e308,
-1e308, the subnormal 1e-320, empty arrays).

Every call must end in one of two ways:
- a result with a sensible property: finite, the documented shape, and bit-identical to the
  result for the same values as a C-contiguous float64 array (for strided, reversed,
  Fortran-ordered, list, int, bool, float32 and object input), or
- a ValueError / TypeError (or pi2kcca.NumericalError, a RuntimeError, where the docs say so)
  whose message names the offending argument.
Anything else (another exception, a crash of the interpreter, a hang) fails the test. A hang
cannot be interrupted from Python while C++ runs, so a watchdog (faulthandler) ends the whole
run with a traceback after HANG_SECONDS instead of letting CI sit until its time limit.

Deterministic and bounded: the "pi2kcca-fuzz" settings profile derandomises hypothesis, keeps
no example database and has a modest max_examples (PI2KCCA_FUZZ_EXAMPLES scales it for a
longer local run, e.g. PI2KCCA_FUZZ_EXAMPLES=2000). The whole file takes ~20 s.

"""

import faulthandler
import json
import os
import re
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import pi2kcca

EXAMPLES = int(os.environ.get("PI2KCCA_FUZZ_EXAMPLES", "40"))
settings.register_profile(
    "pi2kcca-fuzz",
    derandomize=True,  # the same examples on every run and machine
    database=None,  # nothing stored between runs: CI sees what a developer sees
    max_examples=EXAMPLES,
    deadline=None,  # first calls pay for imports and caches; hangs are the watchdog's
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    print_blob=True,
)
FUZZ = settings.get_profile("pi2kcca-fuzz")


def fewer(divisor):
    """The profile with max_examples / divisor, for the slow targets (IK)."""
    return settings(FUZZ, max_examples=max(5, EXAMPLES // divisor))


HANG_SECONDS = max(120, 3 * EXAMPLES)  # per test; the slowest takes ~2 s at 40 examples

# Casting the extreme values to float32 or int for the layouts overflows, as it should.
pytestmark = [pytest.mark.filterwarnings("ignore:overflow encountered in cast:RuntimeWarning"),
              pytest.mark.filterwarnings("ignore:invalid value encountered in cast:RuntimeWarning")]


@pytest.fixture(autouse=True)
def watchdog():
    faulthandler.dump_traceback_later(HANG_SECONDS, exit=True)
    yield
    faulthandler.cancel_dump_traceback_later()


# --- Values, arrays and layouts -------------------------------------------------------------

EXTREMES = [0.0, -0.0, 1e308, -1e308, 1e-320, -1e-320, np.nan, np.inf, -np.inf]
any_float = st.one_of(st.floats(width=64), st.sampled_from(EXTREMES))
# Values a well-posed call could get; results from them must be finite.
sane_float = st.floats(-10.0, 10.0, allow_nan=False, allow_subnormal=False)


def arrays(shape, elements=any_float):
    return hnp.arrays(np.float64, shape, elements=elements)


def vectors(min_size=0, max_size=6, elements=any_float):
    return hnp.arrays(np.float64, st.integers(min_size, max_size), elements=elements)


def strided(a):
    """The same values in a non-contiguous view (every other element of a bigger array)."""
    if a.ndim == 0:
        return a.copy()
    big = np.full(tuple(2 * n + 1 for n in a.shape), -7.25)
    view = big[tuple(slice(1, None, 2) for _ in a.shape)]
    view[...] = a
    return view


def reversed_view(a):
    """The same values through negative strides."""
    index = tuple(slice(None, None, -1) for _ in a.shape)
    return a[index].copy()[index]


LAYOUTS = {
    "fortran": np.asfortranarray,
    "strided": strided,
    "reversed": reversed_view,
    "list": lambda a: a.tolist(),
    "object": lambda a: a.astype(object),
    "float32": lambda a: a.astype(np.float32),
    "int": lambda a: np.nan_to_num(a, posinf=9, neginf=-9).clip(-1e6, 1e6).astype(np.int64),
    "bool": lambda a: a > 0,
}
layouts = st.sampled_from(sorted(LAYOUTS))


def safe_norm(v):
    """The Euclidean norm without overflow for entries near 1e308."""
    scale = np.abs(v).max(initial=0.0)
    return 0.0 if scale == 0 else scale * np.linalg.norm(v / scale)


def as_float64(x):
    # np.array, not np.ascontiguousarray, which would make a 0-d array 1-d.
    return np.array(np.asarray(x, dtype=np.float64), order="C", copy=True)


ALLOWED = (ValueError, TypeError, pi2kcca.NumericalError)
TRACE = os.environ.get("PI2KCCA_FUZZ_TRACE") == "1"


def outcome(f, *args, **kwargs):
    """('ok', result) or ('error', type name, message) for an allowed exception; anything else
    is raised and fails the test. With PI2KCCA_FUZZ_TRACE=1 each call is printed first, so that
    the input of a crash is the last line on stderr."""
    if TRACE:
        print("fuzz call:", getattr(f, "__qualname__", f), args, kwargs, file=sys.stderr,
              flush=True)
    try:
        return ("ok", f(*args, **kwargs))
    except ALLOWED as error:
        message = str(error)
        assert message.strip(), f"{type(error).__name__} without a message"
        assert len(message) < 5000
        return ("error", type(error).__name__, message)


def names(message, *words):
    """True if the message names one of the words (an argument or option)."""
    return any(re.search(r"(?<![A-Za-z_])" + re.escape(w) + r"(?![A-Za-z])", message)
               for w in words)


def same(a, b):
    """Outcomes equal: the same error, or results equal bit for bit (NaN equal to NaN)."""
    if a[0] != b[0]:
        return False
    if a[0] == "error":
        return a == b
    x, y = a[1], b[1]
    if isinstance(x, tuple):
        return all(np.array_equal(p, q, equal_nan=True) for p, q in zip(x, y))
    return np.array_equal(x, y, equal_nan=True)


def check_layout(call, values, layout):
    """call(layout(values)) behaves exactly as call(the same values, C-contiguous float64)."""
    variant = LAYOUTS[layout](values)
    expected = outcome(call, as_float64(variant))
    got = outcome(call, variant)
    assert same(got, expected), (layout, got, expected)
    return got


def check_refused_dtypes(call, values, name):
    """Complex and string arrays are refused with a ValueError naming the argument and dtype,
    never cast (which would drop imaginary parts or parse strings)."""
    for bad in (values + 1j, values.astype(complex), values.astype(str), values.astype(bytes)):
        result = outcome(call, bad)
        assert result[0] == "error" and result[1] == "ValueError", result
        assert names(result[2], name) and "dtype" in result[2], result[2]


# --- DMP ------------------------------------------------------------------------------------

GRID = pi2kcca.TimeGrid(1.0, 0.02)  # 51 steps: enough for the properties, cheap


@FUZZ
@given(
    y0=vectors(),
    goal=vectors(),
    tau=any_float,
    n_basis=st.integers(-3, 30),
    alpha_y=any_float,
)
def test_dmp_constructor_takes_any_input(y0, goal, tau, n_basis, alpha_y):
    result = outcome(pi2kcca.Dmp, y0, goal, tau, n_basis=n_basis, alpha_y=alpha_y)
    if result[0] == "error":
        assert names(result[2], "y0", "goal", "tau", "n_basis", "alpha_y", "beta_y"), result
        return
    dmp = result[1]
    assert dmp.n_dofs == len(y0) == len(goal) and dmp.n_basis == n_basis
    np.testing.assert_array_equal(dmp.y0, y0)
    np.testing.assert_array_equal(dmp.goal, goal)
    assert np.isfinite(y0).all() and np.isfinite(goal).all() and np.isfinite(tau) and tau > 0
    rollout = outcome(dmp.rollout, GRID)
    if rollout[0] == "ok":
        assert rollout[1].positions.shape == (GRID.n_steps, len(y0))


@FUZZ
@given(
    y0=vectors(1, 4, sane_float),
    goal=vectors(1, 4, sane_float),
    tau=st.floats(0.5, 20.0),
    n_basis=st.integers(2, 15),
)
def test_dmp_rollouts_of_sane_input_are_finite(y0, goal, tau, n_basis):
    assume(len(y0) == len(goal))
    dmp = pi2kcca.Dmp(y0, goal, tau, n_basis=n_basis)
    trajectory = dmp.rollout(GRID)
    for part in (trajectory.positions, trajectory.velocities, trajectory.accelerations):
        assert part.shape == (GRID.n_steps, len(y0))
        assert np.isfinite(part).all()
    # The first sample is y0 to rounding (the rollout works relative to the goal).
    np.testing.assert_allclose(trajectory.positions[0], y0, rtol=1e-14, atol=1e-14)


# Reported to the lead (cpp/src/dmp/dmp.cpp): finite but extreme y0, goal, tau or weights give a
# rollout of inf/NaN without any error: g - y0 overflows for y0 = 1e308, goal = -1e308; the
# dynamics overflow for tau = 1e-320 or weights of 1e308.
@FUZZ
@given(
    y0=vectors(1, 3, st.sampled_from([1e308, -1e308, 1.0, 1e-320])),
    goal=vectors(1, 3, st.sampled_from([1e308, -1e308, 0.0])),
    tau=st.sampled_from([1.0, 1e-320, 1e-5]),
    weight=st.sampled_from([0.0, 1e308, -1e308]),
)
def test_dmp_rollouts_of_extreme_input_are_finite_or_refused(y0, goal, tau, weight):
    assume(len(y0) == len(goal))
    dmp = outcome(pi2kcca.Dmp, y0, goal, tau, n_basis=5)
    if dmp[0] == "error":  # g - y0 or 1 / tau^2 overflows
        assert dmp[1] == "ValueError" and "overflows a double" in dmp[2], dmp
        return
    result = outcome(dmp[1].rollout, GRID, np.full((len(y0), 5), weight))
    if result[0] == "ok":
        assert np.isfinite(result[1].positions).all()
    else:
        assert result[1] == "ValueError" and "overflows a double" in result[2], result


@FUZZ
@given(data=st.data(), n_dofs=st.integers(1, 3), n_basis=st.integers(2, 8), layout=layouts)
def test_dmp_weights_in_any_layout_give_the_same_rollout(data, n_dofs, n_basis, layout):
    dmp = pi2kcca.Dmp(np.zeros(n_dofs), np.arange(1.0, n_dofs + 1), 1.0, n_basis=n_basis)
    weights = data.draw(arrays((n_dofs, n_basis), st.floats(-100, 100)), label="weights")

    def rollout(w):
        return dmp.rollout(GRID, w).positions

    got = check_layout(rollout, weights, layout)
    assert got[0] == "ok" or (got[0] == "error" and names(got[2], "weights")), got
    if got[0] == "ok":
        assert got[1].shape == (GRID.n_steps, n_dofs) and np.isfinite(got[1]).all()
    check_refused_dtypes(rollout, weights, "weights")


@FUZZ
@given(shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4), value=any_float)
def test_dmp_weights_of_any_shape_or_value(shape, value):
    dmp = pi2kcca.Dmp([0.0, 0.0], [1.0, 2.0], 1.0, n_basis=4)
    weights = np.full(shape, value)
    result = outcome(dmp.rollout, GRID, weights)
    if shape == (2, 4) and np.isfinite(value) and abs(value) < 1e6:
        assert result[0] == "ok" and np.isfinite(result[1].positions).all()
    elif result[0] == "error":
        assert names(result[2], "weights"), result
    result = outcome(setattr, dmp, "weights", weights)
    assert result[0] == "ok" or names(result[2], "weights"), result


@FUZZ
@given(
    n_steps=st.integers(0, 12),
    n_dofs=st.integers(0, 3),
    data=st.data(),
    dt=st.one_of(st.sampled_from([0.01, 0.1, 0.0, -1.0, 1e-320, 1e308, np.nan]), any_float),
    layout=layouts,
)
def test_recorded_demonstrations_are_resampled_and_fitted(n_steps, n_dofs, data, dt, layout):
    times = data.draw(
        st.one_of(arrays(n_steps), st.just(np.linspace(0.0, 0.1 * max(n_steps - 1, 0), n_steps))),
        label="times")
    positions = data.draw(arrays((n_steps, n_dofs), st.one_of(sane_float, any_float)),
                          label="positions")

    def resample(p):
        return pi2kcca.resample_demonstration(times, p, dt)

    result = outcome(resample, positions)
    if result[0] == "error":
        assert names(result[2], "times", "positions", "dt", "duration", "demonstration"), result
        return
    demo = result[1]
    assert demo.positions.shape == (demo.n_steps, n_dofs)
    for part in (demo.positions, demo.velocities, demo.accelerations):
        assert np.isfinite(part).all()  # huge values that overflow are refused instead
    # The same values in another layout give the same demonstration, bit for bit.
    got = check_layout(lambda p: resample(p).positions, positions, layout)
    if LAYOUTS[layout] in (np.asfortranarray, strided, reversed_view):
        np.testing.assert_array_equal(got[1], demo.positions)
    fitted = outcome(pi2kcca.fit_dmp, demo, n_basis=5)
    if fitted[0] == "ok":
        assert np.isfinite(fitted[1].weights).all()
    else:
        assert names(fitted[2], "n_basis", "demonstration", "weights", "basis"), fitted


# Found here: a recording whose positions are finite but huge (or whose times are subnormally
# close) resampled to inf velocities without an error; so did minimum_jerk from 1e308 to -1e308.
@pytest.mark.parametrize("make", [
    lambda: pi2kcca.resample_demonstration([0.0, 0.1], [[1.8e307], [0.0]], 0.01),
    lambda: pi2kcca.resample_demonstration([0.0, 1e-320], [[1.0], [0.0]], 1e-320),
    lambda: pi2kcca.minimum_jerk([1e308], [-1e308], GRID),
])
def test_demonstrations_of_huge_values_are_finite_or_refused(make):
    result = outcome(make)
    if result[0] == "ok":
        demo = result[1]
        for part in (demo.positions, demo.velocities, demo.accelerations):
            assert np.isfinite(part).all()
    else:
        assert result[1] == "ValueError" and "overflows a double" in result[2], result


@FUZZ
@given(
    start=vectors(1, 3, st.one_of(sane_float, any_float)),
    goal_offset=vectors(1, 3, sane_float),
    options=st.fixed_dictionaries({}, optional={
        "n_basis": st.integers(-2, 60),
        "alpha_y": any_float,
        "beta_y": st.one_of(st.none(), any_float),
        "alpha_x": any_float,
        "basis_overlap": any_float,
        "method": st.sampled_from(["least_squares", "lwr", "LWR", "", "newton"]),
    }),
)
def test_fit_dmp_from_a_minimum_jerk_demonstration(start, goal_offset, options):
    assume(len(start) == len(goal_offset))
    demo = outcome(pi2kcca.minimum_jerk, start, start + goal_offset, GRID)
    if demo[0] == "error":
        assert names(demo[2], "start", "goal"), demo
        return
    # Reported to the lead (cpp/src/dmp/demonstration.cpp): minimum_jerk from 1e308 to -1e308
    # returns inf positions without an error; the fit below then refuses it.
    result = outcome(pi2kcca.fit_dmp, demo[1], **options)
    if result[0] == "error":
        assert names(result[2], "n_basis", "alpha_y", "beta_y", "alpha_x", "basis_overlap",
                     "method", "demonstration", "weights", "basis widths"), result
        return
    dmp = result[1]
    assert dmp.weights.shape == (len(start), options.get("n_basis", 10))
    assert np.isfinite(dmp.weights).all()
    np.testing.assert_array_equal(dmp.y0, demo[1].positions[0])
    np.testing.assert_array_equal(dmp.goal, demo[1].positions[-1])


@FUZZ
@given(batch=st.integers(1, 4), data=st.data(), layout=layouts)
def test_batched_rollouts_in_any_layout(batch, data, layout):
    dmp = pi2kcca.Dmp([0.0, 0.5], [1.0, -1.0], 1.0, n_basis=3)
    roller = pi2kcca.DmpRollout(dmp, GRID, batch_size=batch)
    shape = data.draw(st.one_of(st.just((batch, 2, 3)),
                                hnp.array_shapes(min_dims=0, max_dims=4, max_side=4)))
    weights = data.draw(arrays(shape, st.one_of(st.floats(-50, 50), any_float)), label="weights")

    def run(w):
        roller.run(w)
        return roller.positions.copy()

    got = check_layout(run, weights, layout)
    if got[0] == "ok":
        assert got[1].shape == (batch, GRID.n_steps, 2)
        assert np.isfinite(got[1]).all()
        for k in range(batch):  # each matrix of the batch is its own rollout
            single = dmp.rollout(GRID, as_float64(LAYOUTS[layout](weights))[k]).positions
            np.testing.assert_allclose(got[1][k], single, rtol=1e-12, atol=1e-12)
    else:
        assert names(got[2], "weights"), got


DMP_JSON = json.loads(pi2kcca.Dmp([0.0, 1.0], [1.0, 2.0], 1.0, n_basis=3).to_json())
json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-(2**64), 2**64), st.text(max_size=5),
              st.floats(allow_nan=False, allow_infinity=False), st.sampled_from([1e308, -1e308,
                                                                                  1e-320])),
    lambda inner: st.lists(inner, max_size=4), max_leaves=8)


@FUZZ
@given(changes=st.dictionaries(st.sampled_from(sorted(DMP_JSON) + ["extra"]),
                               st.one_of(st.just("delete"), json_values), max_size=3),
       cut=st.one_of(st.none(), st.integers(0, 400)))
def test_dmp_from_json_of_any_document(changes, cut):
    doc = dict(DMP_JSON)
    for key, value in changes.items():
        if value == "delete":
            doc.pop(key, None)
        else:
            doc[key] = value
    text = json.dumps(doc)[:cut]
    result = outcome(pi2kcca.Dmp.from_json, text)
    if result[0] == "ok":
        dmp = result[1]
        assert np.isfinite(dmp.weights).all() and dmp.weights.shape == (dmp.n_dofs, dmp.n_basis)
        assert outcome(dmp.rollout, GRID)[0] in ("ok", "error")
    else:
        assert result[1] == "ValueError", result


# Found here: a number beyond the range of a double in a DMP file ("tau": 1e400 written out as
# digits) raised nlohmann's RuntimeError "[json.exception.out_of_range.406] number overflow".
def test_dmp_from_json_with_a_number_beyond_double_range():
    text = json.dumps(dict(DMP_JSON, tau=10**400))
    with pytest.raises(ValueError, match="tau|number"):
        pi2kcca.Dmp.from_json(text)


# --- Optimiser ------------------------------------------------------------------------------

BASIS = pi2kcca.Dmp([0.0], [1.0], 1.0, n_basis=4).basis_matrix(pi2kcca.TimeGrid(1.0, 0.1))
N_STEPS = BASIS.shape[0]
ALGORITHMS = ["pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca"]

option_values = st.one_of(
    st.integers(-3, 40), st.integers(2**31 - 2, 2**32), st.integers(-(2**63), -(2**31)),
    any_float, st.booleans(), st.none(), st.text(max_size=6),
    st.sampled_from(ALGORITHMS + ["exploration", "corrections", "rbf", "linear", "buffer"]),
    arrays(st.sampled_from([(2, 4, 4), (4, 4), (3,), (1, 4, 4)]), st.floats(-2, 2)),
)
OPTION_NAMES = [
    "algorithm", "n_rollouts", "n_elites", "exploration", "initial_covariances",
    "normalise_costs", "sharpness", "lambda_", "time_varying_noise", "control_cost",
    "covariance_learning_rate", "covariance_floor", "covariance_samples", "kcca_t_max",
    "kcca_t_min", "kcca_samples", "kcca_buffer_iterations", "kcca_time_stride",
    "kcca_deviations", "kcca_kernel", "kcca_width", "kcca_degree", "kcca_offset",
    "kcca_regularisation", "kcca_components", "seed", "cost_to_go", "step_size_control",
    "step_size_target", "step_size_rate", "step_size_decay", "step_size_max", "mean_acceptance",
    "not_an_option", "_private",
]


def option_words(name):
    """How a message may name an option: as given, or as the config calls it inside."""
    words = {name, name.rstrip("_"), name.replace("kcca_", "")}
    extra = {
        "n_rollouts": ["K"], "n_elites": ["K_e"], "exploration": ["lambda_init"],
        "lambda_": ["lambda"], "sharpness": ["h"], "control_cost": ["R", "control cost"],
        "initial_covariances": ["initial covariance"], "kcca_components": ["n_components"],
        "covariance_learning_rate": ["learning rate"], "kcca_width": ["kernel width"],
        "kcca_degree": ["degree"], "kcca_offset": ["offset"],
        "kcca_regularisation": ["regularisation"], "kcca_buffer_iterations": ["buffer"],
        "kcca_time_stride": ["stride"], "kcca_t_max": ["T_max"], "kcca_t_min": ["T_min"],
        "kcca_samples": ["samples"],
    }
    return sorted(words | set(extra.get(name, [])))


@FUZZ
@given(options=st.dictionaries(st.sampled_from(OPTION_NAMES), option_values, max_size=4),
       n_dofs=st.integers(1, 3))
def test_optimizer_keywords_take_any_value(options, n_dofs):
    result = outcome(pi2kcca.Optimizer.external, np.zeros((n_dofs, 4)), BASIS, **options)
    if result[0] == "error":
        words = [w for name in options for w in option_words(name)]
        # D = 1 with a KCCA algorithm: the message is about the joints, not an option.
        words += ["joint", "joints", "D", "initial weights"]
        assert names(result[2], *words), (options, result)
        return
    optimizer = result[1]
    samples = optimizer.ask()
    assert samples.shape[0] == optimizer.n_rollouts
    assert samples.shape[-2:] == (n_dofs, 4)
    assert np.isfinite(samples).all()
    # J of the mean, which the elitist acceptance (the default), the success rule and the KCCA
    # variants need (the paper's Eq. (4) takes it and ignores it).
    optimizer.tell(np.arange(optimizer.n_rollouts, dtype=float), noise_free_cost=1.0)
    assert np.isfinite(optimizer.mean).all() and np.isfinite(optimizer.covariances).all()


cost_arrays = st.one_of(
    arrays(st.sampled_from([(6,), (6, N_STEPS)]), st.floats(0, 1e6)),
    arrays(st.sampled_from([(6,), (6, N_STEPS)]), any_float),
    arrays(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=7), any_float),
)


@FUZZ
@given(costs=cost_arrays, algorithm=st.sampled_from(ALGORITHMS), layout=layouts)
def test_tell_takes_any_cost_array(costs, algorithm, layout):
    def tell(c):
        optimizer = pi2kcca.Optimizer.external(
            np.zeros((2, 4)), BASIS, algorithm=algorithm, n_rollouts=6, seed=3)
        optimizer.ask()
        optimizer.tell(c, noise_free_cost=1.0)  # the KCCA variants need it
        return optimizer.mean, optimizer.covariances

    got = check_layout(tell, costs, layout)
    if got[0] == "error":
        assert names(got[2], "costs"), got
        return
    mean, covariances = got[1]
    assert mean.shape == (2, 4) and covariances.shape == (2, 4, 4)
    assert np.isfinite(mean).all() and np.isfinite(covariances).all()
    np.testing.assert_allclose(covariances, covariances.transpose(0, 2, 1), atol=1e-12)
    check_refused_dtypes(tell, costs, "costs")


# Found here: costs as large as 1e308 and -1e308 in one tell() (finite, but their spread
# overflows the softmax) gave a NaN mean with no error. Now refused with an error.
@FUZZ
@given(costs=arrays((6,), st.sampled_from([1e308, -1e308, 0.0, 1.0])),
       algorithm=st.sampled_from(ALGORITHMS))
def test_tell_with_huge_costs_keeps_the_mean_finite(costs, algorithm):
    optimizer = pi2kcca.Optimizer.external(
        np.zeros((2, 4)), BASIS, algorithm=algorithm, n_rollouts=6, seed=3)
    optimizer.ask()
    result = outcome(optimizer.tell, costs, 1.0)
    if result[0] == "ok":
        assert np.isfinite(optimizer.mean).all()
        assert np.isfinite(optimizer.covariances).all()


# Found here: when the elites' costs-to-go at a step differ by less than h / 1.8e308 (costs
# like 5e-324 or 2.2e-308), h / range was inf and 0 * inf NaN. Such steps now divide by the range.
@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("tiny", [5e-324, 2.2250738585072014e-308])
def test_tell_with_a_tiny_cost_spread(algorithm, tiny):
    optimizer = pi2kcca.Optimizer.external(
        np.zeros((2, 4)), BASIS, algorithm=algorithm, n_rollouts=6, seed=1)
    optimizer.ask()
    costs = np.zeros((6, N_STEPS))
    costs[0, 0] = tiny
    optimizer.tell(costs, noise_free_cost=1.0)
    assert np.isfinite(optimizer.mean).all()


@FUZZ
@given(costs=arrays((6, N_STEPS), st.one_of(st.just(0.0), st.floats(1e-300, 1e15))),
       iterations=st.integers(1, 6), algorithm=st.sampled_from(ALGORITHMS))
def test_ask_tell_loops_stay_finite(costs, iterations, algorithm):
    optimizer = pi2kcca.Optimizer.external(
        np.zeros((2, 4)), BASIS, algorithm=algorithm, n_rollouts=6, seed=1)
    for p in range(iterations):
        samples = optimizer.ask()
        assert np.isfinite(samples).all()
        optimizer.tell(np.roll(costs, p, axis=0), noise_free_cost=float(costs.sum()))
    assert np.isfinite(optimizer.mean).all()
    eigenvalues = np.linalg.eigvalsh(optimizer.covariances)
    assert (eigenvalues > 0).all()


def test_tell_without_ask_and_twice_is_refused():
    optimizer = pi2kcca.Optimizer.external(np.zeros((1, 4)), BASIS, n_rollouts=6)
    with pytest.raises(ValueError, match=r"ask\(\)"):
        optimizer.tell(np.zeros(6))
    optimizer.ask()
    optimizer.tell(np.zeros(6), noise_free_cost=0.0)
    with pytest.raises(ValueError, match=r"ask\(\)"):
        optimizer.tell(np.zeros(6), noise_free_cost=0.0)


@FUZZ
@given(basis=arrays(hnp.array_shapes(min_dims=0, max_dims=3, max_side=6), any_float),
       weights=arrays(hnp.array_shapes(min_dims=0, max_dims=3, max_side=6), any_float))
def test_external_optimizer_with_any_basis_and_weights(basis, weights):
    result = outcome(pi2kcca.Optimizer.external, weights, basis)
    if result[0] == "error":
        assert names(result[2], "basis", "initial_weights", "initial weights", "weights"), result
    else:
        assert np.isfinite(result[1].ask()).all()


# --- KCCA -----------------------------------------------------------------------------------

kcca_options = st.fixed_dictionaries({}, optional={
    "kernel": st.sampled_from(["rbf", "polynomial", "linear", "gauss"]),
    "width": st.one_of(st.none(), any_float),
    "degree": st.integers(-1, 6),
    "offset": any_float,
    "regularisation": any_float,
    "n_components": st.one_of(st.none(), st.integers(-1, 5)),
    "prediction_regularisation": any_float,
})
KCCA_WORDS = ["kernel", "width", "degree", "offset", "regularisation", "n_components",
              "prediction_regularisation", "ridge", "X", "Y", "samples", "KCCA", "kernel matrix",
              "component"]


@FUZZ
@given(n=st.integers(0, 14), p=st.integers(0, 3), q=st.integers(0, 3), data=st.data(),
       options=kcca_options)
def test_kcca_fit_takes_any_matrices(n, p, q, data, options):
    x = data.draw(arrays((n, p), st.one_of(sane_float, any_float)), label="X")
    y = data.draw(arrays((data.draw(st.sampled_from([n, n, max(n - 1, 0)])), q),
                         st.one_of(sane_float, any_float)), label="Y")
    kcca = outcome(pi2kcca.Kcca, **options)
    if kcca[0] == "error":
        assert names(kcca[2], *KCCA_WORDS), kcca
        return
    kcca = kcca[1]
    result = outcome(kcca.fit, x, y)
    if result[0] == "error":
        assert names(result[2], *KCCA_WORDS), result
        assert not kcca.is_fitted
        return
    c = kcca.n_components
    assert 1 <= c <= n - 1
    rho = kcca.correlations
    # In [0, 1): 1 / (1 + r)^2 at most, which rounds to 1.0 for a subnormal r.
    assert rho.shape == (c,) and np.isfinite(rho).all() and (rho >= 0).all() and (rho <= 1).all()
    assert (np.diff(rho) <= 1e-12).all()
    u = kcca.transform(x)
    assert u.shape == (n, c) and np.isfinite(u).all()
    prediction = kcca.predict(x)
    assert prediction.shape == (n, q) and np.isfinite(prediction).all()


@FUZZ
@given(n=st.integers(3, 14), data=st.data(), layout=layouts,
       kernel=st.sampled_from(["rbf", "polynomial", "linear"]))
def test_kcca_in_any_layout_gives_the_same_fit(n, data, layout, kernel):
    x = data.draw(arrays((n, 3), st.floats(-5, 5)), label="X")
    y = data.draw(arrays((n, 2), st.floats(-5, 5)), label="Y")

    def fit_x(xs):
        kcca = pi2kcca.Kcca(kernel=kernel).fit(xs, y)
        return kcca.correlations, kcca.transform(xs), kcca.predict(xs)

    def fit_y(ys):
        kcca = pi2kcca.Kcca(kernel=kernel).fit(x, ys)
        return kcca.correlations, kcca.transform_y(ys)

    for got in (check_layout(fit_x, x, layout), check_layout(fit_y, y, layout)):
        if got[0] == "ok":
            assert all(np.isfinite(part).all() for part in got[1])
        else:
            assert names(got[2], *KCCA_WORDS), got
    check_refused_dtypes(fit_x, x, "X")
    check_refused_dtypes(fit_y, y, "Y")


@FUZZ
@given(x_new=arrays(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5),
                    st.one_of(sane_float, any_float)),
       kernel=st.sampled_from(["rbf", "polynomial", "linear"]))
def test_kcca_predict_and_transform_take_any_array(x_new, kernel):
    rng = np.random.default_rng(5)
    x = rng.standard_normal((12, 3))
    kcca = pi2kcca.Kcca(kernel=kernel).fit(x, x[:, :2] ** 2 + 0.1 * rng.standard_normal((12, 2)))
    for call, width in ((kcca.predict, 2), (kcca.transform, kcca.n_components)):
        result = outcome(call, x_new)
        if result[0] == "error":
            assert names(result[2], "X", "kernel"), result
            continue
        out = result[1]
        if x_new.ndim == 1:
            assert call == kcca.predict and out.shape == (2,)
        else:
            assert out.shape == (x_new.shape[0], width)
        assert np.isfinite(out).all(), (x_new, out)


# Found here: predict()/transform() of samples near 1e308 with the linear or polynomial kernel
# returned NaN without an error; they now raise NumericalError.
@pytest.mark.parametrize("kernel", ["linear", "polynomial"])
def test_kcca_predict_of_huge_samples_is_finite_or_refused(kernel):
    rng = np.random.default_rng(5)
    x = rng.standard_normal((12, 3))
    kcca = pi2kcca.Kcca(kernel=kernel).fit(x, x[:, :2])
    result = outcome(kcca.predict, np.full((2, 3), 1e308))
    assert result[0] == "error" or np.isfinite(result[1]).all(), result


# --- Kinematics -----------------------------------------------------------------------------

SCARA_MODEL = pi2kcca.RobotModel.builtin("scara")
SAWYER_MODEL = pi2kcca.RobotModel.builtin("sawyer")
CHAINS = {
    "scara3": pi2kcca.KinematicChain(SCARA_MODEL, "base_link", "tool", {"q4": 0.0}),
    "scara4": pi2kcca.KinematicChain(SCARA_MODEL, "base_link", "tool"),  # with the prismatic q4
    "sawyer7": pi2kcca.KinematicChain(SAWYER_MODEL, "base", "right_hand"),
    "sawyer6": pi2kcca.KinematicChain(SAWYER_MODEL, "base", "right_hand", {"right_j6": 0.0}),
}
SOLVERS = {name: pi2kcca.KinematicsSolver(chain) for name, chain in CHAINS.items()}
chain_names = st.sampled_from(sorted(CHAINS))


def in_limits(chain):
    lower = np.nan_to_num(chain.lower_limits, neginf=-np.pi)
    upper = np.nan_to_num(chain.upper_limits, posinf=np.pi)
    return st.tuples(*[st.floats(lo, hi) for lo, hi in zip(lower, upper)]).map(np.array)


@FUZZ
@given(name=chain_names, data=st.data(), layout=layouts)
def test_forward_kinematics_and_jacobian_of_any_joint_vector(name, data, layout):
    solver, chain = SOLVERS[name], CHAINS[name]
    q = data.draw(st.one_of(in_limits(chain), vectors(0, 8)), label="q")
    link = data.draw(st.sampled_from(["", chain.tip_link, chain.base_link, "no_such_link"]))
    for call, shape in ((solver.forward_kinematics, (4, 4)), (solver.jacobian, (6, len(q))),
                        (solver.position, (3,))):
        got = check_layout(lambda v, call=call: call(v, link), q, layout)
        if got[0] == "error":
            assert names(got[2], "q", "link", "joint values", "Jacobian"), got
            continue
        out = got[1]
        assert out.shape == shape and np.isfinite(out).all(), (name, q, out)
        if call == solver.forward_kinematics:
            rotation = out[:3, :3]
            np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-9)
            np.testing.assert_array_equal(out[3], [0, 0, 0, 1])
    check_refused_dtypes(solver.position, np.asarray(q, dtype=float), "q")


@FUZZ
@given(name=chain_names, data=st.data(), layout=layouts)
def test_positions_along_any_trajectory(name, data, layout):
    solver, chain = SOLVERS[name], CHAINS[name]
    rows = data.draw(st.integers(0, 5))
    trajectory = data.draw(st.one_of(
        st.lists(in_limits(chain), min_size=rows, max_size=rows).map(
            lambda r: np.array(r).reshape(rows, chain.n_joints)),
        arrays((rows, data.draw(st.integers(0, 8))), any_float)), label="trajectory")
    got = check_layout(solver.positions, trajectory, layout)
    if got[0] == "error":
        assert names(got[2], "trajectory", "q"), got
        return
    assert got[1].shape == (rows, 3) and np.isfinite(got[1]).all()
    for n in range(rows):
        np.testing.assert_array_equal(got[1][n], solver.position(as_float64(
            LAYOUTS[layout](trajectory))[n]))


ik_options = st.fixed_dictionaries({}, optional={
    "n_seeds": st.one_of(st.integers(0, 3), st.sampled_from([-1, 10001, 2**31 - 1])),
    "seed": st.one_of(st.integers(0, 2**64 - 1), st.sampled_from([-1, 2**64])),
    "position_tolerance": st.one_of(st.sampled_from([1e-6, 1e-3]), any_float),
    "orientation_tolerance": st.one_of(st.sampled_from([1e-6, 1e-3]), any_float),
    "max_iterations": st.one_of(st.integers(1, 100), st.sampled_from([0, -5, 2**31 - 1])),
    "rotation_weight": st.one_of(st.just(1.0), any_float),
})
IK_WORDS = ["position", "reference", "rotation", "n_seeds", "seed", "position_tolerance",
            "orientation_tolerance", "max_iterations", "rotation_weight", "inverse kinematics",
            "target position", "target rotation"]


@fewer(2)
@given(name=chain_names, data=st.data(), options=ik_options)
def test_inverse_kinematics_of_any_target(name, data, options):
    solver, chain = SOLVERS[name], CHAINS[name]
    options = dict(options)
    options.setdefault("n_seeds", 2)
    options.setdefault("max_iterations", 60)
    q_goal = data.draw(in_limits(chain), label="q_goal")
    reachable = solver.position(q_goal)
    position = data.draw(st.one_of(
        st.just(reachable), vectors(0, 4), st.just(reachable * 3.0),
        arrays((3,), st.sampled_from([1e308, -1e308, 1e-320, 0.0, 1e17]))), label="position")
    reference = data.draw(st.one_of(
        in_limits(chain), vectors(chain.n_joints, chain.n_joints), vectors(0, 8)),
        label="reference")
    rotation = data.draw(st.one_of(
        st.none(), st.just(solver.forward_kinematics(q_goal)[:3, :3]),
        arrays(st.sampled_from([(3, 3), (3,), (4, 4)]), any_float)), label="rotation")

    result = outcome(solver.solve_ik, position, reference, rotation=rotation, **options)
    if result[0] == "error":
        assert names(result[2], *IK_WORDS), result
        return
    ik = result[1]
    assert ik.q.shape == (chain.n_joints,) and np.isfinite(ik.q).all()
    assert chain.within_limits(ik.q, 1e-12), (ik.q, chain.lower_limits, chain.upper_limits)
    assert 0 <= ik.n_solutions <= ik.n_attempts == options["n_seeds"] + 1
    if ik.success:
        tolerance = options.get("position_tolerance", 1e-6)
        assert safe_norm(solver.position(ik.q) - position) <= tolerance
    else:
        assert "inverse kinematics" in ik.message
        q = outcome(solver.inverse_kinematics, position, reference, rotation=rotation, **options)
        assert q[0] == "error" and q[1] == "ValueError" and "inverse kinematics" in q[2]


@FUZZ
@given(name=chain_names, q=vectors(0, 8), tolerance=any_float)
def test_within_limits_of_any_vector(name, q, tolerance):
    chain = CHAINS[name]
    result = outcome(chain.within_limits, q, tolerance)
    if result[0] == "error":
        assert names(result[2], "q", "tolerance"), result
    else:
        assert isinstance(result[1], bool)
        assert len(q) == chain.n_joints and np.isfinite(q).all() and not np.isnan(tolerance)


link_names = st.sampled_from(SAWYER_MODEL.link_names + ["", "nope", "base\0", "右"])


@FUZZ
@given(base=link_names, tip=link_names,
       fixed=st.dictionaries(st.sampled_from(SAWYER_MODEL.joint_names + ["nope"]), any_float,
                             max_size=3))
def test_kinematic_chains_between_any_links(base, tip, fixed):
    result = outcome(pi2kcca.KinematicChain, SAWYER_MODEL, base, tip, fixed)
    if result[0] == "error":
        assert names(result[2], "link", "joint", "fixed joint", "fixed_joints", "chain"), result
        return
    chain = result[1]
    assert chain.n_joints >= 1 and chain.tip_link == tip
    assert not set(chain.joint_names) & set(fixed)
    solver = pi2kcca.KinematicsSolver(chain)
    assert np.isfinite(solver.forward_kinematics(np.zeros(chain.n_joints))).all()


# --- Regressions of what this file found -----------------------------------------------------


def test_regression_complex_and_string_arrays_are_refused_not_cast():
    # Complex y0 lost its imaginary part (with a ComplexWarning only); strings were parsed.
    with pytest.raises(ValueError, match=r"y0 must be an array of numbers, got an array of "
                                         r"dtype complex128 \(complex numbers and text"):
        pi2kcca.Dmp(np.array([1 + 2j, 0.0]), [0.0, 0.0], 1.0)
    with pytest.raises(ValueError, match=r"y0 must be an array of numbers, got .*<U3"):
        pi2kcca.Dmp(["1.5", "2.0"], [0.0, 0.0], 1.0)
    with pytest.raises(ValueError, match=r"costs must be an array of numbers, got .*complex"):
        optimizer = pi2kcca.Optimizer.external(np.zeros((1, 4)), BASIS, n_rollouts=6)
        optimizer.ask()
        optimizer.tell(np.zeros(6, dtype=complex))
    # Input numpy cannot make an array of names the argument and shows the value.
    with pytest.raises(ValueError, match=r"y0 must be an array of numbers, got <class 'list'> "
                                         r"\[\[1\], \[1, 2\]\]"):
        pi2kcca.Dmp([[1], [1, 2]], [0.0], 1.0)


@pytest.mark.parametrize("option, value", [("n_rollouts", 2**31), ("seed", -1),
                                           ("exploration", "2"), ("kcca_width", "wide")])
def test_regression_optimizer_type_errors_name_the_option(option, value):
    # pybind11's TypeError named neither the option nor the value's role.
    with pytest.raises(TypeError, match=rf"optimiser option '{option}' cannot be "):
        pi2kcca.Optimizer.external(np.zeros((1, 4)), BASIS, **{option: value})


@pytest.mark.parametrize("far", [1e17, 1e300, -1e308])
def test_regression_ik_from_a_far_away_reference_terminates(far):
    # This hung solve_ik for ever (a loop over whole turns k as a double, k >= 2^53).
    solver = SOLVERS["scara3"]
    ik = solver.solve_ik([0.15, 0.05, 0.0], [far, 0.0, 0.0])
    assert ik.success and CHAINS["scara3"].within_limits(ik.q)


def test_regression_ik_seed_and_iteration_counts_are_bounded():
    # 2**31 - 1 seeds were drawn up front: tens of GB before the first attempt.
    with pytest.raises(ValueError, match=r"n_seeds must be in \[0, 10000\], got 2147483647"):
        SOLVERS["scara3"].solve_ik([0.15, 0.05, 0.0], [0, 0, 0], n_seeds=2**31 - 1)
    with pytest.raises(ValueError, match=r"max_iterations must be in \[1, 100000\]"):
        SOLVERS["scara3"].solve_ik([0.15, 0.05, 0.0], [0, 0, 0], max_iterations=2**31 - 1)


def test_regression_within_limits_refuses_a_nan_tolerance():
    # It answered False for every q.
    with pytest.raises(ValueError, match="tolerance must be a number, got nan"):
        CHAINS["scara3"].within_limits([0.0, 0.0, 0.0], float("nan"))


def test_regression_forward_kinematics_that_overflows_is_an_error():
    # Two prismatic joints at 1e308 m: finite input, infinite position, no error.
    urdf = """<robot name="long"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
        <limit lower="-1e308" upper="1e308" velocity="1" effort="1"/></joint>
      <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="1 0 0"/>
        <limit lower="-1e308" upper="1e308" velocity="1" effort="1"/></joint></robot>"""
    solver = pi2kcca.KinematicsSolver(
        pi2kcca.KinematicChain(pi2kcca.RobotModel.from_urdf_string(urdf), "a", "c"))
    assert solver.position([1.0, 2.0])[0] == 3.0
    with pytest.raises(ValueError, match="non-finite pose"):
        solver.position([1e308, 1e308])


# --- Regressions of what the loader fuzz targets (fuzz/) found --------------------------------

TWO_VIA = pi2kcca.preset_toml("scara-two-via")


def edited(old, new, text=TWO_VIA):
    assert text.count(old) == 1, old
    return text.replace(old, new)


@pytest.mark.parametrize("old, new, message", [
    # 2^63 - 1 is a TOML integer that a double cannot hold exactly: toml++ gave no value and
    # the loader raised RuntimeError("bad optional access").
    ("duration = 5.0", "duration = 9223372036854775807", r"\[movement\]"),
    ("q = [0.7068, 1.1796, 0.0]", "q = [9223372036854775807, 0, 0]", r"outside its limits"),
    ("q4 = 0.0", "q4 = -9223372036854775807", r"outside its limits"),
    # Tasks that took minutes and GBs to build: 10,000 basis functions on 20,001 steps, 1e8
    # steps.
    ("n_basis = 10", "n_basis = 10000", r"\[dmp\] n_basis must be in \[2, 1000\], got 10000"),
    ("duration = 5.0", "duration = 999999.99", r"99999999 steps is more than the 1000000"),
])
def test_regression_task_files_that_broke_the_loader(old, new, message):
    with pytest.raises(ValueError, match=message):
        pi2kcca.Task.from_toml(edited(old, new))


def test_regression_directories_are_not_task_urdf_or_csv_files(tmp_path):
    with pytest.raises(ValueError, match="it is a directory"):
        pi2kcca.Task.from_file(tmp_path)
    with pytest.raises(ValueError, match="cannot read the URDF file .* it is a directory"):
        pi2kcca.Task.from_toml(edited('builtin = "scara"', f'urdf = "{tmp_path}"'))
    with pytest.raises(ValueError, match="cannot read the recording .* it is a directory"):
        pi2kcca.Task.from_toml(
            edited('type = "minimum_jerk"', f'type = "csv"\npath = "{tmp_path}"'))
    with pytest.raises(ValueError, match="it is a directory"):
        pi2kcca.RobotModel.from_urdf_file(tmp_path)


def test_regression_urdfs_with_unreachable_links_or_bad_utf8_are_refused():
    cycle = """<robot name="c"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="k" type="fixed"><parent link="b"/><child link="c"/></joint>
      <joint name="m" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"""
    with pytest.raises(ValueError, match=r"link\(s\) b, c cannot be reached from the root link"):
        pi2kcca.RobotModel.from_urdf_string(cycle)
    # Parsed, then robot.link_names raised UnicodeDecodeError.
    with pytest.raises(ValueError, match="not valid UTF-8"):
        pi2kcca.RobotModel.from_urdf_string(b"<robot name='r'><link name='a\xff'/></robot>")
    assert pi2kcca.RobotModel.from_urdf_string("<robot name='r\u00e9'><link name='a'/></robot>"
                                               ).name == "r\u00e9"


# --- The loader fuzz targets themselves, on their seeds and a few structured mutations --------
# scripts/fuzz.sh runs them under atheris for minutes; this keeps them working in CI, where
# atheris is not installed, with a deterministic handful of inputs.

FUZZ_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "fuzz")


@pytest.fixture(scope="module")
def fuzz_targets():
    sys.path.insert(0, FUZZ_DIR)
    try:
        import fuzz_task
        import fuzz_urdf
        yield fuzz_urdf, fuzz_task
    finally:
        sys.path.remove(FUZZ_DIR)


def seed_files(*folders):
    root = os.path.join(FUZZ_DIR, "..")
    for folder in folders:
        path = os.path.join(root, folder)
        for name in sorted(os.listdir(path)):
            with open(os.path.join(path, name), "rb") as f:
                yield name, f.read()


JUNK = [b"", b" ", b"\xff\xfe\x00", b"<robot", b"<robot name='r'/>", b"[[via]]\n", b"a = [",
        b"format = 'pi2kcca.task'\nformat_version = 1\n", b"\x00" * 40]


def test_fuzz_targets_on_their_seeds_junk_and_mutations(fuzz_targets):
    import random
    import xml.etree.ElementTree as ET

    fuzz_urdf, fuzz_task = fuzz_targets
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        import tomli as tomllib
    urdfs = list(seed_files("fuzz/seeds/urdf", "python/pi2kcca/data/robots"))
    tasks = list(seed_files("fuzz/seeds/task", "python/pi2kcca/data/tasks"))
    for _, data in urdfs:
        fuzz_urdf.test_one_input(data)
    for _, data in tasks:
        fuzz_task.test_one_input(data)
    for data in JUNK:
        fuzz_urdf.test_one_input(data)
        fuzz_task.test_one_input(data)
    rng = random.Random(8)
    for _ in range(25):
        root = ET.fromstring(rng.choice(urdfs)[1])
        for _ in range(rng.randint(1, 3)):
            fuzz_urdf.mutate_tree(root, rng)
        fuzz_urdf.test_one_input(ET.tostring(root))
        doc = tomllib.loads(rng.choice(tasks)[1].decode())
        for _ in range(rng.randint(1, 3)):
            fuzz_task.mutate_document(doc, rng)
        fuzz_task.test_one_input(fuzz_task.to_toml(doc).encode())
