"""The comparison's long-run protocol (step 6 of pi2kcca.comparison, issue 14): the rise
measure against hand-computed curves, the variants, the reference minimum, and the table.
pycma is the real library (the `baselines` extra)."""

import math

import pytest

from pi2kcca import comparison
from pi2kcca.task_files import resolve_task


def test_largest_rise_is_the_rise_above_the_running_minimum_after_the_cutoff():
    curve = [5.0, 4.0, 3.0, 3.3, 2.9, 3.48]
    # p = 3: 3.3 / 3 - 1 = 0.1; p = 4: 0 (a new low); p = 5: 3.48 / 2.9 - 1 = 0.2.
    assert comparison.largest_rise(curve, 3) == pytest.approx(0.2)
    assert comparison.largest_rise(curve, 5) == pytest.approx(0.2)
    # A rise before the cutoff does not count: from p = 4 on only p = 5 rises.
    assert comparison.largest_rise([1.0, 9.0, 9.0, 0.5, 0.5, 0.6], 4) == pytest.approx(0.2)
    assert comparison.largest_rise([3.0, 2.0, 1.0], 1) == 0.0  # falls throughout
    assert comparison.largest_rise([3.0, 2.0], 100) == 0.0  # shorter than the cutoff


def test_the_long_run_variants_add_the_long_run_options_to_pi2_cma_and_the_default():
    variants = comparison.long_run_variants(["pi2", "pi2_cma", "pi2_cma_kcca", "sep_cma_es"])
    labels = [label for label, _, _ in variants]
    assert labels == ["pi2", "pi2_cma", "pi2_cma_kcca", "sep_cma_es",
                      "pi2_cma, long-run options", "pi2_cma_kcca, long-run options"]
    assert all(options == comparison.LONG_RUN_OPTIONS
               for label, _, options in variants if "long-run" in label)
    assert comparison.long_run_variants(["pi2"]) == [("pi2", "pi2", {})]
    # A cost made of per-joint terms adds both with per-joint credit on top.
    extra = comparison.long_run_variants(["pi2_cma", "pi2_cma_kcca"], per_joint=True)[4:]
    assert [label for label, _, _ in extra] == [
        "pi2_cma, long-run options, per-joint credit",
        "pi2_cma_kcca, long-run options, per-joint credit"]
    assert all(options == {**comparison.LONG_RUN_OPTIONS, "credit": "per_joint"}
               for _, _, options in extra)


def test_the_long_runs_report_ratios_to_the_lowest_cost_known(monkeypatch):
    monkeypatch.setattr(comparison, "REFERENCE_ITERATIONS", 30)
    algorithms = ["pi2", "pi2_cma", "sep_cma_es"]
    sources, out = comparison.compare(["scara-one-via"], algorithms, workers=1, repeats=2,
                                      iterations=3, log=lambda m: None, ablations=False,
                                      long_run_tasks=("scara-one-via",), long_run_iterations=6)
    reference = out["reference"]["scara-one-via"]
    # The separable-CMA-ES reference run on its own: the same lowest J, from its own seed.
    separable = comparison.reference_minimum(resolve_task("scara-one-via"), 30)
    assert reference["separable_cma_es"] == separable
    assert reference["reference"] == min(separable, reference["long_runs"])
    # Eq. (17) is a sum of per-joint terms, so per-joint credit runs too.
    assert set(out["long"]) == {("scara-one-via", label) for label in
                                ["pi2", "pi2_cma", "sep_cma_es", "pi2_cma, long-run options",
                                 "pi2_cma, long-run options, per-joint credit"]}
    for e in out["long"].values():
        assert e["iterations"] == 6 and e["repeats"] == 2
        assert e["rise"] == 0.0  # 6 iterations never reach the cutoff at iteration 100
        q1, median, q3 = e["final"]
        assert q1 <= median <= q3 and median >= reference["long_runs"]
    # Each variant ran at its algorithm's tuned exploration, from the evaluation seeds.
    assert out["long"][("scara-one-via", "pi2_cma, long-run options")]["exploration"] == \
        out["evaluation"][("scara-one-via", "pi2_cma")]["exploration"]
    text = comparison.render(sources, algorithms, out, 1.0, "test")
    assert "## Long runs (6 iterations)" in text
    row = next(line for line in text.splitlines()
               if line.startswith("| scara-one-via | PI2-CMA, long-run options |"))
    median = out["long"][("scara-one-via", "pi2_cma, long-run options")]["final"][1]
    assert f"| {median / reference['reference']:.2f} |" in row
    assert "`cost_to_go='total'`" in text
    assert "| scara-one-via | PI2-CMA, long-run options, per-joint credit |" in text


def test_a_task_space_cost_gets_no_per_joint_variant(monkeypatch):
    monkeypatch.setattr(comparison, "REFERENCE_ITERATIONS", 5)
    _, out = comparison.compare(["scara-one-via-task"], ["pi2_cma"], workers=1, repeats=1,
                                iterations=2, log=lambda m: None, ablations=False,
                                long_run_tasks=("scara-one-via-task",), long_run_iterations=3)
    assert [label for _, label in out["long"]] == ["pi2_cma", "pi2_cma, long-run options"]


def test_without_long_runs_there_is_no_long_run_section():
    sources, out = comparison.compare(["scara-one-via"], ["pi2"], workers=1, repeats=1,
                                      iterations=2, log=lambda m: None, ablations=False)
    assert out["long"] == {} and out["reference"] == {}
    assert "## Long runs" not in comparison.render(sources, ["pi2"], out, 1.0, "test")


@pytest.mark.parametrize("argv, message", [
    (["--tasks", "scara-one-via", "--long-runs", "--long-run-tasks", "scara-two-via"],
     "--long-run-tasks scara-two-via: not among --tasks"),
    (["--tasks", "scara-one-via", "--long-runs", "--long-run-iterations", "0"],
     "--long-run-iterations must be in"),
])
def test_bad_long_run_arguments_are_refused_before_any_run(argv, message, capsys):
    with pytest.raises(SystemExit) as raised:
        comparison.main(argv)
    assert raised.value.code == 2
    assert message in capsys.readouterr().err


def test_the_reference_minimum_is_the_lowest_of_its_runs():
    source = resolve_task("scara-one-via")
    short, long = (comparison.reference_minimum(source, n) for n in (5, 20))
    # The same seed gives the same run, so the 5-iteration curve is the start of the 20's.
    assert math.isfinite(short) and long <= short
    assert comparison.reference_minimum(source, 5, seeds=2) <= short
    assert comparison.reference_minimum(source, 5, base_seed=0) != short  # seeds of its own
