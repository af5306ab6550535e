"""The KCCA outer loop's diagnostics in report.md and its figure (issue 13): the aggregation
over runs checked on hand-made histories, and a tiny `pi2kcca reproduce` of the gated default
and of the paper's reading."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pi2kcca
import pytest
from pi2kcca import cli, report

TASK = "scara-two-via-task"
NAN = None  # what results.json holds for NaN (files.to_jsonable)


def reproduce(output, *extra):
    assert cli.main(["reproduce", "--tasks", TASK, "--algorithms", "pi2_cma_kcca",
                     "--repeats", "2", "--iterations", "6", "-o", str(output), "-q",
                     *extra]) == 0
    return (json.loads((output / "results.json").read_text()),
            (output / "report.md").read_text())


@pytest.fixture(scope="module")
def gated(tmp_path_factory):
    output = tmp_path_factory.mktemp("gated")
    return (output, *reproduce(output))


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    output = tmp_path_factory.mktemp("paper")
    return (output, *reproduce(output, "--paper-reading"))


def table_row(text, label="PI²-CMA-KCCA"):
    """The outer loop table's row of an algorithm, as its cells."""
    header = text.index("| algorithm | fits | gates open |")
    row = next(line for line in text[header:].splitlines() if line.startswith(f"| {label} |"))
    return [cell.strip() for cell in row.strip("|").split("|")]


# --- the aggregation, on histories whose statistics are worked out by hand -----------------

# Two runs of a 3-joint task (joints 2 and 3 in the columns); run B is one iteration shorter
# (a run ended by --until-success). Row 0 has no fit: its gate_open (True, as the optimiser
# records it before any fit) must not count.
RUN_A = {
    "mode": ["independent", "record", "record", "predict"],
    "correlations": [[NAN, NAN], [0.8, 0.6], [0.7, 0.65], [0.7, 0.65]],
    "null_levels": [[NAN, NAN], [0.65, 0.65], [0.6, 0.6], [0.6, 0.6]],
    "gate_open": [[True, True], [True, False], [True, True], [True, True]],
    "shift_size": [[NAN, NAN], [NAN, NAN], [NAN, NAN], [0.2, NAN]],
    "shift_cosine": [[NAN, NAN], [NAN, NAN], [NAN, NAN], [0.9, NAN]],
}
RUN_B = {
    "mode": ["independent", "record", "predict"],
    "correlations": [[NAN, NAN], [0.5, 0.6], [0.5, 0.6]],
    "null_levels": [[NAN, NAN], [0.7, 0.7], [0.7, 0.7]],
    "gate_open": [[True, True], [False, False], [False, False]],
    "shift_size": [[NAN, NAN], [NAN, NAN], [0.5, 0.1]],
    "shift_cosine": [[NAN, NAN], [NAN, NAN], [-0.2, 0.4]],
}


def test_statistics_per_iteration_are_medians_and_shares_over_the_runs():
    s = report.outer_loop_statistics([RUN_A, RUN_B])
    # rho_1 averaged over the joints, then the median of the runs: p1 (0.7, 0.55), p2 (0.675,
    # 0.55), p3 run A alone.
    np.testing.assert_allclose(s["correlation"], [np.nan, 0.625, 0.6125, 0.675], atol=1e-12)
    np.testing.assert_allclose(s["null_level"], [np.nan, 0.675, 0.65, 0.6], atol=1e-12)
    # Gates open among runs x joints with a fit: p1 1 of 4, p2 2 of 4, p3 2 of 2.
    np.testing.assert_allclose(s["gate_open"], [np.nan, 0.25, 0.5, 1.0])
    # Shifts: only the iterations that predicted (p2: run B's 0.5 and 0.1; p3: run A's 0.2).
    np.testing.assert_allclose(s["shift_size"], [np.nan, np.nan, 0.3, 0.2], atol=1e-12)
    np.testing.assert_allclose(s["shift_cosine"], [np.nan, np.nan, 0.1, 0.9], atol=1e-12)


def test_statistics_over_the_fits_and_the_predictions():
    s = report.outer_loop_statistics([RUN_A, RUN_B])
    assert s["fits"] == 3  # run A's rows 1 and 2, run B's row 1
    # Gates of the fits: A (T, F), A (T, T), B (F, F).
    assert s["gate_share"] == pytest.approx(3 / 6)
    np.testing.assert_allclose(s["gate_share_per_joint"], [2 / 3, 1 / 3])
    assert s["gated"]
    # rho_1 - null level at the fits: 0.15, -0.05, 0.1, 0.05, -0.2, -0.1: median 0.
    assert s["margin"] == pytest.approx(0.0, abs=1e-12)
    assert s["predicted"] == 2  # run A's row 3, run B's row 2
    assert s["median_shift_size"] == pytest.approx(0.2)  # of 0.2, 0.5, 0.1
    assert s["median_shift_cosine"] == pytest.approx(0.4)  # of 0.9, -0.2, 0.4


def test_statistics_without_a_gate_and_without_the_keys():
    no_gate = copy.deepcopy(RUN_A)
    no_gate["null_levels"] = [[NAN, NAN]] * 4
    no_gate["gate_open"] = [[True, True]] * 4
    s = report.outer_loop_statistics([no_gate])
    assert not s["gated"] and s["gate_share"] == 1.0 and math.isnan(s["margin"])
    assert np.isnan(s["null_level"]).all()
    # NaN as an array (the optimiser's own history) reads like None (results.json's).
    as_arrays = {k: np.array(v, dtype=float) if k != "mode" else v for k, v in RUN_A.items()}
    as_arrays["gate_open"] = np.array(RUN_A["gate_open"])
    np.testing.assert_array_equal(report.outer_loop_statistics([as_arrays])["correlation"],
                                  report.outer_loop_statistics([RUN_A])["correlation"])
    old = {k: v for k, v in RUN_A.items() if k != "shift_cosine"}
    assert report.outer_loop_statistics([RUN_A, old]) is None


# --- reproduce ------------------------------------------------------------------------------


def test_reproduce_draws_the_outer_loop_figure_and_its_table(gated, png_size):
    output, results, text = gated
    figure = output / report.figure_paths(TASK)["outer_loop"]
    width, height = png_size(figure)
    assert (width, height) == (1210, 770)  # 11 x 7 inches at 110 dpi
    assert figure.stat().st_size > 20_000  # drawn, not blank
    assert f"![{TASK}: the KCCA outer loop](figures/{TASK}-outer-loop.png)" in text
    assert "the 0.95 quantile of rho_1 between independent samples" in text
    cells = table_row(text)
    histories = [r["history"] for r in results["runs"]]
    fits = sum(m == "record" for h in histories for m in h["mode"])
    assert fits > 0 and cells[1] == str(fits)
    s = report.outer_loop_statistics(histories)
    assert cells[2] == report.percent(s["gate_share"])
    assert cells[3].startswith("q2 ") and ", q3 " in cells[3]  # the joints d >= 2, by name
    assert cells[4] == f"{s['margin']:.3f}"
    assert cells[5] == str(s["predicted"])


def test_the_report_says_which_update_its_runs_used(gated, paper):
    # The gated default runs the elitist default update; the paper's reading Eq. (4).
    assert ("The mean's update: the elitist default (`mean_acceptance` \"elitist_update\""
            in gated[2])
    assert "The mean's update: Eq. (4) for every mean, as the paper writes it" in paper[2]
    assert all(r["options"]["mean_acceptance"] == "always" for r in paper[1]["runs"])
    assert all(r["options"]["mean_acceptance"] == "elitist_update" for r in gated[1]["runs"])


def test_the_papers_reading_reports_no_gate(paper, png_size):
    output, results, text = paper
    assert results["plan"]["option_overrides"] == pi2kcca.kcca_paper_reading()
    assert png_size(output / report.figure_paths(TASK)["outer_loop"]) == (1210, 770)
    cells = table_row(text)
    assert cells[2] == "100.0% (no gate)" and cells[4] == "no gate"
    assert "q2 100.0%, q3 100.0%" == cells[3]


def test_old_results_without_the_diagnostics_get_a_note_and_no_figure(gated, tmp_path):
    _, results, _ = gated
    old = copy.deepcopy(results)
    for run in old["runs"]:
        for key in ("null_levels", "gate_open", "shift_size", "shift_cosine"):
            del run["history"][key]
    text = report.report_markdown(old)
    assert "diagnostics are not shown" in text and "outer-loop.png" not in text
    assert all(kind != "outer_loop" for kind, _ in report._figure_jobs(old, tmp_path))
    # Without a KCCA algorithm there is neither the section nor the note.
    plain = copy.deepcopy(results)
    plain["plan"]["algorithms"] = ["pi2_cma"]
    assert report.outer_loop_section(plain, TASK) == []
