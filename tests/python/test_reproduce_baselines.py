"""`pi2kcca reproduce --baselines` (issue 14, item 3): pycma's CMA-ES and separable CMA-ES in
the plan beside the four algorithms, through the same executors, files, resume and report, and
kept out of the paper's tables and ordering. pycma is the real library (the `baselines` extra).
Small: one SCARA preset, 2 repeats, 3 iterations."""

from __future__ import annotations

import csv
import json
import math
import shutil
import sys

import pytest

from pi2kcca import cli, executors
from pi2kcca.optimizers import import_cma
from pi2kcca.output import output_status
from pi2kcca.paper import ALGORITHMS, paper_ordering_reproduced
from pi2kcca.plan import BASELINE_LABELS, BASELINES, derive_seed, make_plan
from pi2kcca.results import validate_results
from pi2kcca.records import RUN_FORMAT, read_run_record
from pi2kcca.task_files import resolve_task, task_of

cma = import_cma()

TASK = "scara-two-via"
SMALL = ["--tasks", TASK, "--repeats", "2", "--iterations", "3"]


def reproduce(output, *extra, workers="1"):
    return cli.main(["reproduce", *SMALL, "--workers", workers, "--quiet", *extra,
                     "-o", str(output)])


def run_file(output, algorithm, repeat):
    return output / "runs" / TASK / algorithm / f"repeat-{repeat:03d}.json"


def load(path):
    return json.loads(path.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """One small experiment with --baselines (in this process: --workers 1)."""
    output = tmp_path_factory.mktemp("baselines")
    assert reproduce(output, "--baselines") == 0
    return output


# --- the plan ---------------------------------------------------------------------------------


def test_the_plan_adds_each_baselines_runs_with_seeds_derived_from_their_names():
    plain = make_plan(tasks=[TASK], repeats=2, iterations=3)
    plan = make_plan(tasks=[TASK], repeats=2, iterations=3, baselines=list(BASELINES))
    runs = plan.runs()
    # The four algorithms' runs are the plan without baselines, unchanged, then the baselines'.
    assert runs[:len(plain.runs())] == plain.runs()
    extra = runs[len(plain.runs()):]
    assert [s.key for s in extra] == [f"{TASK}/{b}/{r}" for b in BASELINES for r in range(2)]
    for s in extra:
        # Derived like the four's, with the baseline's name in place of the algorithm's: so
        # its seeds differ from every algorithm's for the same repeat.
        assert s.seed == derive_seed(0, TASK, s.algorithm, s.repeat)
        assert s.seed not in {derive_seed(0, TASK, a, s.repeat) for a in ALGORITHMS}
        assert (s.iterations, s.options, s.snapshot_iterations) == (3, (), (3,))
    assert plan.describe()["baselines"] == list(BASELINES)
    assert "baselines" not in plain.describe()


def test_without_baselines_the_plan_is_the_one_before_them():
    # The keys and seeds a plan had before baselines existed: task x algorithm x repeat, in
    # that order, and nothing else.
    plan = make_plan(tasks=[TASK], repeats=2, iterations=3)
    assert [(s.key, s.seed) for s in plan.runs()] == [
        (f"{TASK}/{a}/{r}", derive_seed(0, TASK, a, r)) for a in ALGORITHMS for r in range(2)]
    assert plan.baselines == []
    assert set(plan.describe()) == {"tasks", "algorithms", "repeats", "iterations", "seed",
                                    "option_overrides", "figure_iterations"}


def test_the_baselines_get_only_exploration_and_n_rollouts_of_the_options():
    options = {"kcca_components": 2, "n_rollouts": 6, "exploration": 150.0}
    plan = make_plan(tasks=[TASK], algorithms=["pi2_cma_kcca"], repeats=1, iterations=2,
                     options=options, baselines=["sep_cma_es"])
    four, baseline = plan.runs()
    assert dict(four.options) == options
    assert dict(baseline.options) == {"n_rollouts": 6, "exploration": 150.0}
    record = executors.execute_spec(baseline)
    assert record.options["n_rollouts"] == 6
    assert record.options["sigma0"] == math.sqrt(150.0)
    assert len(record.history["best_cost"]) == 2


def test_unknown_or_repeated_baselines_are_refused():
    with pytest.raises(ValueError, match="unknown baseline 'pycma'; expected one of cma_es, "
                                         "sep_cma_es"):
        make_plan(tasks=[TASK], repeats=1, iterations=1, baselines=["pycma"])
    with pytest.raises(ValueError, match="a baseline is given more than once"):
        make_plan(tasks=[TASK], repeats=1, iterations=1, baselines=["cma_es", "cma_es"])


# --- the command line -------------------------------------------------------------------------


def test_the_runs_are_stored_with_their_seeds_and_results_json_holds_them(folder):
    for b in BASELINES:
        for r in range(2):
            record = load(run_file(folder, b, r))
            assert record["format"] == RUN_FORMAT  # one format for every optimiser
            assert record["seed"] == derive_seed(0, TASK, b, r)
            assert record["options"]["pycma"] == cma.__version__
            assert len(record["learning_curve"]) == 4
            assert read_run_record(run_file(folder, b, r)).to_json() == record  # complete
    assert load(run_file(folder, "pi2", 0))["format"] == RUN_FORMAT
    results = load(folder / "results.json")
    validate_results(results)
    assert results["plan"]["baselines"] == list(BASELINES)
    assert len(results["runs"]) == 2 * (4 + 2)
    summary = results["summary"][TASK]
    assert list(summary["algorithms"]) == list(ALGORITHMS)  # the four only
    for b in BASELINES:
        finals = sorted(r["final_cost"] for r in results["runs"] if r["algorithm"] == b)
        stats = summary["baselines"][b]
        assert stats["best"] == finals[0] and stats["median"] == (finals[0] + finals[1]) / 2
    assert "baselines" in results["definitions"]
    status = output_status(folder)
    assert status["complete"] and status["final_state"] == "complete"
    assert status["planned"] == 12


def test_the_csv_files_hold_the_baselines_rows(folder):
    with open(folder / "summary.csv", newline="") as f:
        rows = {r["algorithm"]: r for r in csv.DictReader(f)}
    results = load(folder / "results.json")
    for b in BASELINES:
        assert float(rows[b]["median"]) == results["summary"][TASK]["baselines"][b]["median"]
        assert rows[b]["paper_final_cost_best"] == ""  # not in the paper
    with open(folder / "runs.csv", newline="") as f:
        assert sum(r["algorithm"] in BASELINES for r in csv.DictReader(f)) == 4
    with open(folder / "learning_curves.csv", newline="") as f:
        assert sum(r["algorithm"] == "cma_es" for r in csv.DictReader(f)) == 2 * 4
    for b in BASELINES:
        assert (folder / "learned" / TASK / b / "dmp.json").is_file()


def test_report_md_puts_them_beside_the_four_but_not_in_the_papers_tables(folder):
    text = (folder / "report.md").read_text(encoding="utf-8")
    results = load(folder / "results.json")
    summary = results["summary"][TASK]
    for b in BASELINES:
        st = summary["baselines"][b]
        label = f"baseline: {BASELINE_LABELS[b]}"
        # Final-cost table of the task (Table 3 for this preset), success table, summary.
        assert f"| {label} | not in the paper |" in text
        assert f"| {label} | {st['successes_at_end']}/2 |" in text
        assert f"| | {label} | — |" in text
    task = task_of(resolve_task(TASK))
    assert f"pycma {cma.__version__}" in text
    assert "popsize K = 10" in text
    assert f"sigma0 = sqrt(lambda_init) = {math.sqrt(task.exploration):g}" in text
    # The paper's ordering and Table 5 are of the four algorithms only.
    assert summary["ordering_reproduced_best"] == paper_ordering_reproduced(
        summary["algorithms"], "best")
    ordering = [line for line in text.splitlines() if line.startswith("- The paper's ordering")]
    assert ordering and not any("CMA-ES" in line for line in ordering)
    table5 = text.split("## Table 5")[1].split("\n\n", 2)[2].splitlines()[0]
    assert "pycma" not in table5 and "baseline" not in table5
    assert (folder / "figures" / f"{TASK}-learning-curves.png").stat().st_size > 0


def test_the_console_summary_prints_the_baselines_medians(folder, capsys):
    from pi2kcca import report

    results = load(folder / "results.json")
    lines = report.console_summary(results).splitlines()
    for b in BASELINES:
        row = next(line for line in lines if line.strip().startswith(BASELINE_LABELS[b]))
        assert report.sci(results["summary"][TASK]["baselines"][b]["median"]) in row


def test_the_same_seed_gives_the_same_baseline_runs_whatever_else_and_however_many_workers(
        folder, tmp_path):
    # Another plan (one algorithm only) in 2 worker processes: the baselines' records are the
    # same, since their seeds come from their names.
    assert reproduce(tmp_path, "--algorithms", "pi2", "--baselines", workers="2") == 0
    for b in BASELINES:
        for r in range(2):
            assert load(run_file(tmp_path, b, r)) == load(run_file(folder, b, r))
    # Another base seed gives other baseline runs.
    other = tmp_path / "seed-1"
    assert reproduce(other, "--algorithms", "pi2", "--baselines", "--seed", "1") == 0
    assert (load(run_file(other, "cma_es", 0))["learning_curve"]
            != load(run_file(folder, "cma_es", 0))["learning_curve"])


def test_resume_keeps_the_finished_baseline_runs_and_redoes_a_missing_one(folder, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    kept = run_file(copy, "cma_es", 0)
    # A reused file is read, not redone: a mark in a field of the record that resume does not
    # compare comes through to results.json.
    marked = {**load(kept), "command": "kept by resume"}
    kept.write_text(json.dumps(marked), encoding="utf-8")
    missing = run_file(copy, "sep_cma_es", 1)
    original = load(missing)
    missing.unlink()
    assert reproduce(copy, "--baselines", "--resume") == 0
    assert load(kept)["command"] == "kept by resume"
    assert load(missing) == original
    results = load(copy / "results.json")
    assert any(r.get("command") == "kept by resume" for r in results["runs"])


def test_resume_with_baselines_of_a_folder_made_without_adds_them(folder, tmp_path):
    assert reproduce(tmp_path) == 0
    plan = load(tmp_path / "plan.json")
    # Without --baselines: the plan, the runs and the report are the four algorithms' only.
    assert [r["key"] for r in plan["runs"]] == [f"{TASK}/{a}/{r}" for a in ALGORITHMS
                                                for r in range(2)]
    assert "baselines" not in plan["description"]["plan"]
    assert not any((tmp_path / "runs" / TASK / b).exists() for b in BASELINES)
    results = load(tmp_path / "results.json")
    assert "baselines" not in results["summary"][TASK] and "baselines" not in results["plan"]
    assert set(results["definitions"]) == set(load(folder / "results.json")["definitions"]) - {
        "baselines"}
    text = (tmp_path / "report.md").read_text(encoding="utf-8")
    # (the folder's name, in the command line the report shows, has "baselines" in it)
    assert "baseline:" not in text and "*Baselines*" not in text and "pycma" not in text
    with open(tmp_path / "summary.csv", newline="") as f:
        assert [r["algorithm"] for r in csv.DictReader(f)] == list(ALGORITHMS)
    # The four's runs are the same as in the folder made with --baselines.
    for a in ALGORITHMS:
        assert load(run_file(tmp_path, a, 1)) == load(run_file(folder, a, 1))
    first = run_file(tmp_path, "pi2", 0)
    first.write_text(json.dumps({**load(first), "marker": "kept"}), encoding="utf-8")
    # Then --resume --baselines: the four's runs are kept, the baselines' added.
    assert reproduce(tmp_path, "--baselines", "--resume") == 0
    assert load(first)["marker"] == "kept"
    for b in BASELINES:
        assert load(run_file(tmp_path, b, 0)) == load(run_file(folder, b, 0))
    results = load(tmp_path / "results.json")
    validate_results(results)
    assert results["plan"]["baselines"] == list(BASELINES)
    assert output_status(tmp_path)["complete"]


def test_without_pycma_baselines_is_one_clear_error_before_any_run(monkeypatch, tmp_path,
                                                                      capsys):
    monkeypatch.setitem(sys.modules, "cma", None)  # what `import cma` meets when it is absent
    assert reproduce(tmp_path / "out", "--baselines") == 2
    err = capsys.readouterr().err
    assert "pi2kcca: error: the baselines need pycma" in err
    assert "pip install 'pi2kcca[baselines]'" in err
    assert not (tmp_path / "out").exists()


def test_options_of_the_four_algorithms_do_not_reach_the_baselines(tmp_path, capsys):
    status = cli.main(["reproduce", "--tasks", TASK, "--algorithms", "pi2_cma_kcca",
                       "--repeats", "1", "--iterations", "2", "--workers", "1", "--baselines",
                       "--paper-reading", "--kcca-components", "2", "--n-rollouts", "6",
                       "-o", str(tmp_path)])
    assert status == 0
    err = capsys.readouterr().err
    assert "the baselines take only --exploration and --n-rollouts" in err
    assert "--kcca-components" in err
    for b in BASELINES:
        record = load(run_file(tmp_path, b, 0))
        assert record["option_overrides"] == {"n_rollouts": 6}
        assert record["options"]["n_rollouts"] == 6
    four = load(run_file(tmp_path, "pi2_cma_kcca", 0))
    assert four["option_overrides"]["kcca_components"] == 2
    text = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "popsize K = 6" in text


def test_pi2kcca_report_redraws_a_folder_with_baselines(folder, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    (copy / "report.md").unlink()
    assert cli.main(["report", str(copy)]) == 0
    assert (copy / "report.md").read_text(encoding="utf-8") == (
        folder / "report.md").read_text(encoding="utf-8")


def test_a_failing_baseline_run_is_retried_by_the_same_machinery(folder, tmp_path):
    # FailOn performs runs with executors.execute_spec: a baseline key fails once (its failed
    # attempt is written, then removed by the retry's success) and the retry gives the record
    # the fixture's experiment stored.
    from pi2kcca import experiment

    plan = make_plan(tasks=[TASK], algorithms=["pi2"], repeats=2, iterations=3,
                     baselines=["cma_es"])
    key = f"{TASK}/cma_es/1"
    failures = []
    results = experiment.run_experiment(
        plan, tmp_path / "out", workers=1, on_failure=failures.append,
        execute=executors.FailOn([key], once=str(tmp_path / "once")))
    assert [f["key"] for f in failures] == [key] and not failures[0]["final"]
    stored = run_file(tmp_path / "out", "cma_es", 1)
    assert not stored.with_name("repeat-001.failed.json").exists()
    assert load(stored) == load(run_file(folder, "cma_es", 1))
    assert [r["algorithm"] for r in results["runs"]] == ["pi2", "pi2", "cma_es", "cma_es"]
