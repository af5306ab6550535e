"""The experiment runner and `pi2kcca reproduce`: every promised file, the structure of
results.json, independence from the number of workers, resume after an interruption, and the
exported trajectories.

The small configuration (2 repeats x 5 iterations of every task and algorithm) runs once per
module; the comparisons are exact (==), since a run depends only on its seed and the C++ core
is deterministic.
"""

import contextlib
import copy
import csv
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pi2kcca
from pi2kcca import cli
from pi2kcca.output import resume_command
from pi2kcca.plan import derive_seed, make_plan, optimizer_option_defaults
from pi2kcca.results import validate_results
from pi2kcca.runs import execute_run
from pi2kcca.task_files import preset_differences, resolve_task

PAPER_TASKS = ["scara-one-via", "scara-two-via", "sawyer-one-via"]
TASKS = PAPER_TASKS + [f"{t}-task" for t in PAPER_TASKS]  # the default: the paper's and twins
ALGORITHMS = ["pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca"]
SMALL = ["--repeats", "2", "--iterations", "5"]


def reproduce(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "pi2kcca", "reproduce", *args],
                          capture_output=True, text=True, timeout=timeout)


def comparable(results):
    """results.json without what legitimately differs between equal experiments: timings,
    worker count and command line (execution) and the output paths in them."""
    out = copy.deepcopy(results)
    out.pop("execution", None)
    return out


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """`pi2kcca reproduce` of the small configuration with 2 workers, through the command
    line as a user runs it."""
    output = tmp_path_factory.mktemp("small")
    out = reproduce(*SMALL, "--workers", "2", "--output", str(output))
    assert out.returncode == 0, out.stderr
    return output, out, json.loads((output / "results.json").read_text())


def test_reproduce_writes_every_promised_file(small, png_size):
    output, out, _ = small
    for name in ("results.json", "report.md", "summary.csv", "runs.csv", "learning_curves.csv"):
        assert (output / name).stat().st_size > 0, name
    for task in TASKS:
        for figure in ("learning-curves", "joints", "end-effector", "outer-loop"):
            width, height = png_size(output / "figures" / f"{task}-{figure}.png")
            assert width >= 600 and height >= 400
            assert (output / "figures" / f"{task}-{figure}.png").stat().st_size > 20_000
        for algorithm in ALGORITHMS:
            for repeat in range(2):
                assert (output / "runs" / task / algorithm / f"repeat-{repeat:03d}.json").exists()
            for name in ("dmp.json", "trajectory.csv", "trajectory.json"):
                assert (output / "learned" / task / algorithm / name).stat().st_size > 0
    # No temporary files are left behind by the atomic writes.
    assert not [p for p in output.rglob("*.tmp")]
    # The terminal summary names every task and where the report is.
    for task in TASKS:
        assert f"{task}:" in out.stdout
    assert f"report: {output / 'report.md'}" in out.stdout


def test_results_json_has_the_promised_structure(small):
    _, _, results = small
    validate_results(results)  # the library's own check ...
    # ... and the essentials spelled out here, independently of it.
    assert results["format"] == "pi2kcca.results" and results["format_version"] == 1
    assert set(results["versions"]) >= {"pi2kcca", "numpy", "python", "platform"}
    assert results["versions"]["pi2kcca"] == pi2kcca.__version__
    assert results["plan"]["tasks"] == TASKS and results["plan"]["algorithms"] == ALGORITHMS
    assert results["plan"]["seed"] == 0
    assert len(results["runs"]) == len(TASKS) * 4 * 2
    assert set(results["tasks"]) == set(TASKS)
    for task in TASKS:
        assert results["tasks"][task]["toml"] == pi2kcca.preset_toml(task)
    history_keys = {}
    for algorithm in ALGORITHMS:
        task = pi2kcca.load_task("scara-one-via")
        opt = pi2kcca.Optimizer(task.dmp, task.cost, algorithm=algorithm, seed=1)
        opt.step()
        history_keys[algorithm] = set(opt.history)
    seeds = set()
    for run in results["runs"]:
        assert run["iterations"] == 5
        curve = run["learning_curve"]
        assert len(curve) == 6 and all(c > 0 for c in curve)
        assert run["final_cost"] == curve[-1] and run["initial_cost"] == curve[0]
        assert run["decline_rate"] == pytest.approx((curve[0] - curve[-1]) / curve[0], rel=1e-12)
        n_via = len(results["tasks"][run["task"]]["via_points"])
        assert len(run["via_errors_mm"]) == n_via and run["end_error_mm"] >= 0
        # Every key of the optimiser's history is stored, one value per iteration.
        assert set(run["history"]) == history_keys[run["algorithm"]]
        assert all(len(v) == 5 for v in run["history"].values())
        assert run["history"]["noise_free_cost"] == curve[:-1]
        # All options are recorded, the task's lambda_init among them.
        assert run["options"]["algorithm"] == run["algorithm"]
        assert run["options"]["seed"] == run["seed"]
        assert run["options"]["exploration"] == results["tasks"][run["task"]][
            "exploration_default"]
        assert set(run["options"]) >= set(optimizer_option_defaults())
        assert run["seed"] == derive_seed(0, run["task"], run["algorithm"],
                                          run["repeat"])
        seeds.add(run["seed"])
        # The figure iteration (the last one here: 5 < the paper's 35, 50, 60) was recorded.
        assert list(run["snapshots"]) == ["5"]
        assert run["snapshots"]["5"] == run["final_weights"]
    assert len(seeds) == len(results["runs"])
    # The stored run files are exactly the aggregated runs.
    for run in results["runs"]:
        stored = json.loads((small[0] / "runs" / run["task"] / run["algorithm"] /
                             f"repeat-{run['repeat']:03d}.json").read_text())
        assert stored == run


def test_summary_matches_the_runs_and_the_paper(small):
    output, _, results = small
    paper = json.loads(Path(pi2kcca.__file__).with_name("data").joinpath(
        "paper_tables.json").read_text())
    assert "Applied Sciences, 2020" in paper["source"]
    for task in TASKS:
        s = results["summary"][task]
        for algorithm in ALGORITHMS:
            finals = [r["final_cost"] for r in results["runs"]
                      if r["task"] == task and r["algorithm"] == algorithm]
            st = s["algorithms"][algorithm]
            assert st["best"] == min(finals)
            assert st["median"] == pytest.approx(np.median(finals), rel=1e-12)
            if task not in PAPER_TASKS:
                assert s["paper"] is None  # a twin is not the paper's task
                continue
            published = paper["final_cost"][task.replace("-", "_")][algorithm]
            assert s["paper"][algorithm]["best"] == min(np.atleast_1d(published))
            assert s["paper"][algorithm]["average_decline_rate"] == paper[
                "average_decline_rate"][task.replace("-", "_")][algorithm]
        best = {a: s["algorithms"][a]["best"] for a in ALGORITHMS}
        expected = best["pi2_cma_kcca"] < best["pi2_kcca"] < best["pi2_cma"] < best["pi2"]
        # The paper's ordering is its finding on its own tasks, not checked on the twins
        # (issue 27 item 10).
        assert s["ordering_reproduced_best"] == (expected if task in PAPER_TASKS else None)
    with open(output / "summary.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == len(TASKS) * 4
    row = next(r for r in rows if r["task"] == "scara-two-via" and r["algorithm"] == "pi2")
    assert float(row["best"]) == results["summary"]["scara-two-via"]["algorithms"]["pi2"]["best"]
    assert float(row["paper_final_cost_best"]) == 7.1203e9
    with open(output / "runs.csv", newline="") as stream:
        assert len(list(csv.DictReader(stream))) == len(TASKS) * 8
    with open(output / "learning_curves.csv", newline="") as stream:
        assert len(list(csv.DictReader(stream))) == len(TASKS) * 8 * 6


def test_report_shows_tables_2_to_5_beside_the_paper(small):
    output, _, results = small
    report = (output / "report.md").read_text()
    for table in ("Table 2", "Table 3", "Table 4", "Table 5"):
        assert table in report
    assert "2.234e8" in report and "7.120e9" in report  # the paper's PI^2 values
    assert "96.5%" in report and "91.5%" in report  # the paper's Table 5
    # the summary; best and median per task
    # Once in the summary, twice in each paper task's section; never in a twin's (issue 27
    # item 10: the paper's ordering was printed for tasks that are not the paper's).
    assert report.count("The paper's ordering") == 1 + 2 * len(PAPER_TASKS)
    for task in TASKS:
        section = report.split(f"\n## {task}\n")[1].split("\n## ")[0] if (
            f"\n## {task}\n" in report) else None
        if task not in PAPER_TASKS:
            assert results["summary"][task]["ordering_reproduced_best"] is None
            assert section is not None and "paper's ordering" not in section
            continue
        verdict = results["summary"][task]["ordering_reproduced_best"]
        assert ("**reproduced**" if verdict else "**not reproduced**") in report
        for figure in ("learning-curves", "joints", "end-effector", "outer-loop"):
            assert f"](figures/{task}-{figure}.png)" in report


def test_exported_trajectory_is_the_learned_dmp_on_the_task_grid(small):
    output, _, results = small
    task = pi2kcca.load_task("sawyer-one-via")
    folder = output / "learned" / "sawyer-one-via" / "pi2_cma_kcca"
    dmp = pi2kcca.Dmp.load(str(folder / "dmp.json"))
    assert pi2kcca.load_dmp_joint_names(str(folder / "dmp.json")) == task.joint_names
    best = min((r for r in results["runs"]
                if r["task"] == "sawyer-one-via" and r["algorithm"] == "pi2_cma_kcca"),
               key=lambda r: r["final_cost"])
    np.testing.assert_array_equal(dmp.weights, best["final_weights"])
    rollout = dmp.rollout(task.grid)
    doc = json.loads((folder / "trajectory.json").read_text())
    assert doc["joint_names"] == task.joint_names and doc["repeat"] == best["repeat"]
    assert len(doc["points"]) == task.grid.n_steps
    assert doc["points"][0]["time_from_start"] == 0.0
    assert doc["points"][-1]["time_from_start"] == pytest.approx(task.grid.duration, abs=1e-12)
    np.testing.assert_array_equal([p["positions"] for p in doc["points"]], rollout.positions)
    np.testing.assert_array_equal([p["velocities"] for p in doc["points"]], rollout.velocities)
    with open(folder / "trajectory.csv", newline="") as stream:
        rows = list(csv.reader(stream))
    names = task.joint_names
    assert rows[0] == (["time"] + [f"{n}_position" for n in names] +
                       [f"{n}_velocity" for n in names] + [f"{n}_acceleration" for n in names])
    table = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(table[:, 1:7], rollout.positions)  # repr() round-trips
    # The task's report of the exported movement is the one stored for the run.
    assert task.evaluate(rollout).via_errors_mm == pytest.approx(best["via_errors_mm"], rel=1e-12)


def test_one_and_two_workers_give_identical_results(small, tmp_path):
    _, _, two = small
    code = cli.main(["reproduce", *SMALL, "--workers", "1", "--output", str(tmp_path),
                     "--quiet"])
    assert code == 0
    one = json.loads((tmp_path / "results.json").read_text())
    assert one["execution"]["workers"] == 1 and two["execution"]["workers"] == 2
    assert comparable(one) == comparable(two)
    for path in (small[0] / "runs").rglob("*.json"):
        assert (tmp_path / "runs" / path.relative_to(small[0] / "runs")).read_bytes() == \
            path.read_bytes()
    # What is drawn from the runs too: with two workers the figures are drawn by two processes,
    # longest first, while this one writes the CSVs and the learned policies; with one, all in
    # turn. The files are the same bytes.
    drawn = [*(small[0] / "figures").glob("*.png"), *(small[0] / "learned").rglob("*.*"),
             *small[0].glob("*.csv")]
    # 4 figures per task (the outer loop's: every task has a KCCA algorithm), 3 files per
    # learned policy, 3 CSVs.
    assert len(drawn) == 4 * len(TASKS) + 3 * len(TASKS) * len(ALGORITHMS) + 3
    for path in drawn:
        assert (tmp_path / path.relative_to(small[0])).read_bytes() == path.read_bytes(), path


def test_json_files_are_the_compact_json_text_that_reads_back_exactly(small, tmp_path):
    from pi2kcca.files import write_json_atomic

    # results.json is json.dumps's text of what it holds: every float in its shortest repr,
    # which reads back to the same double.
    text = (small[0] / "results.json").read_text()
    assert text == json.dumps(json.loads(text)) + "\n"
    # write_json_atomic encodes in pieces (dictionaries key by key, long lists in slices):
    # the same bytes as json.dumps, for the awkward cases too.
    floats = [0.1, -0.0, 5e-324, 1.7976931348623157e308, 1 / 3, 2.0**53 + 2, 1e16, 1e-7]
    document = {"runs": [{"curve": floats * 300, "n": 3}] * 3, "empty": {}, "none": [],
                "long": list(range(2500)), "nested": {"a": {"b": [floats] * 1001}},
                "tuple": (1, 2.5), "unicode": "PI² → é", "keys": {7: "int", 0.5: "float"},
                "flag": True}
    path = tmp_path / "doc.json"
    write_json_atomic(path, document)
    assert path.read_text(encoding="utf-8") == json.dumps(document) + "\n"
    assert json.loads(path.read_text())["runs"][0]["curve"] == floats * 300
    for plain in ([], {}, "text", 1.5, None, list(range(1001))):
        write_json_atomic(path, plain)
        assert path.read_text() == json.dumps(plain) + "\n"
    # JSON has no NaN: refused, and nothing is left behind (the last complete file stays).
    with pytest.raises(ValueError, match="not JSON compliant"):
        write_json_atomic(path, {"curve": [1.0] * 2000 + [float("nan")]})
    assert path.read_text() == json.dumps(list(range(1001))) + "\n"
    assert [p.name for p in tmp_path.iterdir()] == ["doc.json"]


def test_a_subset_then_resume_gives_the_same_result(small, tmp_path):
    # The first invocation stops after part of the plan (as an interruption would) ...
    code = cli.main(["reproduce", *SMALL, "--tasks", "scara-two-via",
                     "--algorithms", "pi2_cma", "pi2_kcca", "--output", str(tmp_path), "-q"])
    assert code == 0
    kept = {p: p.stat().st_mtime_ns for p in (tmp_path / "runs").rglob("*.json")}
    assert len(kept) == 4
    # ... and resume does the rest without redoing it.
    code = cli.main(["reproduce", *SMALL, "--output", str(tmp_path), "--resume", "--jsonl"])
    assert code == 0
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())
    resumed = json.loads((tmp_path / "results.json").read_text())
    assert comparable(resumed) == comparable(small[2])


def test_resume_with_jsonl_reports_reused_runs(tmp_path, capsys):
    assert cli.main(["reproduce", "--tasks", "scara-one-via", "--algorithms", "pi2",
                     *SMALL, "--output", str(tmp_path), "-q"]) == 0
    capsys.readouterr()
    assert cli.main(["reproduce", "--tasks", "scara-one-via", "--algorithms", "pi2",
                     *SMALL, "--output", str(tmp_path), "--resume", "--jsonl"]) == 0
    events = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert events[0]["event"] == "start" and events[0]["reused"] == 2
    runs = [e for e in events if e["event"] == "run"]
    assert len(runs) == 2 and all(e["reused"] for e in runs)
    assert events[-1]["event"] == "done"
    assert events[-1]["summary"]["scara-one-via"]["pi2"]["best"] > 0


def test_resume_refuses_runs_made_with_other_settings(tmp_path):
    args = ["--tasks", "scara-one-via", "--algorithms", "pi2", "--repeats", "1"]
    assert cli.main(["reproduce", *args, "--iterations", "3", "-o", str(tmp_path), "-q"]) == 0
    out = reproduce(*args, "--iterations", "4", "-o", str(tmp_path), "--resume")
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "other settings (iterations 3, not 4)" in out.stderr
    # Without --resume the old run is simply redone.
    assert cli.main(["reproduce", *args, "--iterations", "4", "-o", str(tmp_path), "-q"]) == 0
    out = reproduce(*args, "--iterations", "4", "--n-rollouts", "8", "-o", str(tmp_path),
                    "--resume")
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "option_overrides {}, not {'n_rollouts': 8}" in out.stderr
    # Every optimiser option counts, defaults included: a run stored when the core's default
    # sharpness was another (simulated by editing the file) is not reused.
    path = tmp_path / "runs" / "scara-one-via" / "pi2" / "repeat-000.json"
    record = json.loads(path.read_text())
    record["options"]["sharpness"] = 5.0
    path.write_text(json.dumps(record))
    out = reproduce(*args, "--iterations", "4", "-o", str(tmp_path), "--resume")
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "optimiser options sharpness 5.0, not 10.0" in out.stderr


def test_reproduce_does_not_mix_two_experiments_in_one_folder(tmp_path, capsys):
    # Issue 27 item 6: `reproduce --tasks scara-two-via` into the folder of another experiment
    # replaced its report with a one-task one and left figures that nothing pointed to.
    out = str(tmp_path)
    small = ["--algorithms", "pi2", "--repeats", "1", "--iterations", "2", "-o", out, "-q"]
    assert cli.main(["reproduce", "--tasks", "scara-one-via", *small]) == 0
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    capsys.readouterr()
    assert cli.main(["reproduce", "--tasks", "scara-two-via", *small]) == 2
    err = capsys.readouterr().err
    assert "holds another reproduce (1 of its 1 runs not in this one)" in err
    assert "--force" in err
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    # With --force the other experiment's files go: nothing of scara-one-via is left.
    assert cli.main(["reproduce", "--tasks", "scara-two-via", *small, "--force"]) == 0
    left = [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")]
    assert left and not [p for p in left if "scara-one-via" in p]
    assert list(json.loads((tmp_path / "results.json").read_text())["summary"]) == [
        "scara-two-via"]
    # A plan that extends the stored one (its runs and more) is the same experiment.
    assert cli.main(["reproduce", "--tasks", "scara-two-via", "scara-one-via", *small]) == 0
    # --resume of a smaller plan continues the folder; its report, figures and learned
    # policies are then the smaller plan's alone (the other runs stay under runs/).
    assert cli.main(["reproduce", "--tasks", "scara-one-via", *small, "--resume"]) == 0
    assert not list((tmp_path / "figures").glob("scara-two-via-*"))
    assert not (tmp_path / "learned" / "scara-two-via").exists()
    assert (tmp_path / "runs" / "scara-two-via" / "pi2" / "repeat-000.json").is_file()


def test_ctrl_c_keeps_finished_runs_and_resume_completes_them(tmp_path):
    # Runs of 500 iterations (~0.05 s each here), so that after the second finished run the
    # other 14 take far longer than the signal needs to arrive, on any machine: with 60
    # iterations a whole plan took 0.17 s and CI once saw it finish before the Ctrl-C.
    args = ["--tasks", "scara-two-via", "--repeats", "4", "--iterations", "500", "--workers", "2"]
    # As from a terminal: SIGINT at its default. A test run started in the background by a
    # non-interactive shell inherits SIGINT ignored, and Python then keeps ignoring it (as a
    # nohup'd pi2kcca run should).
    process = subprocess.Popen([sys.executable, "-m", "pi2kcca", "reproduce", *args,
                                "--output", str(tmp_path / "interrupted")],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    runs = tmp_path / "interrupted" / "runs"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(runs.rglob("*.json"))) < 2:
        time.sleep(0.005)
    # Ctrl-C reaches the whole foreground process group: the parent and its workers.
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    message = [line for line in stderr.splitlines() if line.startswith("pi2kcca:")]
    # What it waits for, then what it kept.
    assert len(message) == 2 and "Ctrl-C: waiting for the" in message[0], message
    assert "interrupted" in message[1] and "--resume" in message[1]
    assert "Traceback" not in stderr
    finished = sorted(runs.rglob("*.json"))
    assert 2 <= len(finished) < 16, "the interruption came too late to test anything"
    assert not (tmp_path / "interrupted" / "results.json").exists()
    before = {p: p.read_bytes() for p in finished}

    out = reproduce(*args, "--output", str(tmp_path / "interrupted"), "--resume", "-q")
    assert out.returncode == 0, out.stderr
    assert all(p.read_bytes() == data for p, data in before.items())
    out = reproduce(*args, "--output", str(tmp_path / "reference"), "-q")
    assert out.returncode == 0, out.stderr
    resumed = json.loads((tmp_path / "interrupted" / "results.json").read_text())
    reference = json.loads((tmp_path / "reference" / "results.json").read_text())
    assert comparable(resumed) == comparable(reference)


def _start_as_from_a_terminal(*args, **kw):
    """pi2kcca in a session of its own with SIGINT at its default, as from a terminal (see the
    test above), so that os.killpg reaches it and its workers as Ctrl-C does."""
    return subprocess.Popen([sys.executable, "-m", "pi2kcca", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
                            **kw)


def test_ctrl_c_on_run_writes_the_run_so_far(tmp_path):
    # Ctrl-C on a long `run` kept nothing (issue 16, item 15): now it stops after the
    # iteration in progress and writes what was learned, marked as interrupted.
    output = tmp_path / "run"
    process = _start_as_from_a_terminal("run", "scara-two-via", "--iterations", "1000000",
                                        "--jsonl", "--no-figures", "--output", str(output))
    for line in process.stdout:
        event = json.loads(line)
        if event["event"] == "iteration" and event["iteration"] >= 3:
            break
    os.killpg(process.pid, signal.SIGINT)
    try:
        stdout, stderr = process.communicate(timeout=120)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    events = [json.loads(line) for line in stdout.splitlines()]
    assert [e["event"] for e in events][-2:] == ["stopping", "interrupted"] or \
        events[-1]["event"] == "interrupted", events[-3:]
    record = json.loads((output / "run.json").read_text())
    stopped = record["interrupted_after_iteration"]
    assert stopped >= 3 and stopped == events[-1]["iteration"] and record["iterations"] == 10**6
    assert len(record["learning_curve"]) == stopped + 1
    assert len(record["success"]["end_error_curve_mm"]) == stopped + 1
    assert f"interrupted after iteration {stopped} of 1000000" in stderr
    # The learned DMP is the mean after those iterations: its cost is the record's final cost.
    task = pi2kcca.load_task("scara-two-via")
    dmp = pi2kcca.Dmp.load(str(output / "dmp.json"))
    assert task.cost.total(dmp.rollout(task.grid)) == pytest.approx(record["final_cost"],
                                                                    rel=1e-12)


def _quick_then_long(folder: Path) -> list[str]:
    """Two task files: "quick" (2 runs of 2 iterations) planned before "long" (3 runs of a
    million iterations, far longer than any test waits): once both quick runs are stored,
    the workers are on long runs, on any machine."""
    text = pi2kcca.preset_toml("scara-two-via")
    paths = []
    for name, iterations, repeats in (("quick", 2, 2), ("long", 1000000, 3)):
        path = folder / f"{name}.toml"
        path.write_text(text.replace('name = "scara-two-via"', f'name = "{name}"')
                        .replace("iterations = 80 ", f"iterations = {iterations} ")
                        .replace("repeats = 20 ", f"repeats = {repeats} "))
        paths.append(str(path))
    return paths


# Where the second Ctrl-C lands: as soon as the first one's "waiting" line is out, and a little
# later, each three times: a double Ctrl-C hung 3 times in 4 (issue 27). (Not both at once: a
# SIGINT sent while another is pending reaches the process as one, as POSIX does not queue
# them; that is one Ctrl-C, and it waits for the runs under way, as the first should.)
@pytest.mark.parametrize("second", ["after-the-message", "later"] * 3)
def test_ctrl_c_on_reproduce_says_it_waits_and_a_second_one_stops_at_once(tmp_path, second):
    output = tmp_path / "out"
    process = _start_as_from_a_terminal(
        "reproduce", "--tasks", *_quick_then_long(tmp_path), "--algorithms", "pi2",
        "--workers", "2", "--output", str(output))
    try:
        _interrupt_twice(process, output, second)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)  # whatever happened: no runs left behind
        process.communicate()


def _session_alive(session: int) -> list[int]:
    """The processes of a session that are not zombies (Linux /proc), [] elsewhere."""
    out = []
    for entry in Path("/proc").glob("[0-9]*"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            stat = (entry / "stat").read_text()
            fields = stat[stat.rindex(")") + 2:].split()
            if int(fields[3]) == session and fields[0] != "Z":
                out.append(int(entry.name))
    return out


def _interrupt_twice(process, output, second):
    # The first Ctrl-C once both quick runs are stored, not after a guessed sleep.
    quick = [output / "runs" / "quick" / "pi2" / f"repeat-{r:03d}.json" for r in (0, 1)]
    deadline = time.monotonic() + 120
    while not all(p.exists() for p in quick):
        assert process.poll() is None, process.communicate()[1]
        assert time.monotonic() < deadline, "the quick runs took more than 120 s"
        time.sleep(0.01)
    os.killpg(process.pid, signal.SIGINT)
    waiting = ""
    deadline = time.monotonic() + 30
    while "waiting for the" not in waiting and time.monotonic() < deadline:
        waiting += process.stderr.readline()
    assert re.search(r"pi2kcca: Ctrl-C: waiting for the [23] runs under way to finish and "
                     "be stored; Ctrl-C again stops at once, without them", waiting), waiting
    if second == "later":
        time.sleep(0.3)
    sent = time.monotonic()
    os.killpg(process.pid, signal.SIGINT)
    try:
        _, stderr = process.communicate(timeout=30)  # (a hang fails here, not at the CI limit)
    except subprocess.TimeoutExpired:
        pytest.fail(f"a second Ctrl-C ({second}) did not stop reproduce within 30 s")
    stderr = waiting + stderr
    assert time.monotonic() - sent < 15, "the second Ctrl-C waited for the runs"
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr
    last = [line for line in stderr.splitlines() if line.startswith("pi2kcca:")][-1]
    assert last == (f"pi2kcca: interrupted: 2 of 5 runs finished and kept in {output / 'runs'} "
                    "(the runs under way were stopped); add --resume to continue"), last
    assert not list((output / "runs" / "long").rglob("repeat-*.json"))
    # Nothing of it is left running: the workers were ended, not waited for.
    deadline = time.monotonic() + 5
    while _session_alive(process.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _session_alive(process.pid), "worker processes outlived the command"


def test_seeds_depend_only_on_the_base_seed_and_the_run():
    a = derive_seed(0, "scara-one-via", "pi2", 3)
    assert a == derive_seed(0, "scara-one-via", "pi2", 3)
    others = {derive_seed(1, "scara-one-via", "pi2", 3),
              derive_seed(0, "scara-two-via", "pi2", 3),
              derive_seed(0, "scara-one-via", "pi2_cma", 3),
              derive_seed(0, "scara-one-via", "pi2", 4)}
    assert a not in others and len(others) == 4 and 0 <= a < 2**64
    plan = make_plan(tasks=["scara-one-via"], algorithms=["pi2"], repeats=3)
    assert [r.seed for r in plan.runs()] == [
        derive_seed(0, "scara-one-via", "pi2", k) for k in range(3)]


def test_a_run_is_reproducible_from_its_record():
    plan = make_plan(tasks=["scara-one-via"], algorithms=["pi2_cma_kcca"],
                     repeats=1, iterations=4, figure_iterations=2)
    spec = plan.runs()[0]
    record = execute_run(spec)
    task = pi2kcca.load_task("scara-one-via")
    opt = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2_cma_kcca", seed=record.seed,
                            exploration=task.exploration)
    opt.run(2)
    np.testing.assert_array_equal(opt.mean, record.snapshots["2"])
    opt.run(2)
    np.testing.assert_array_equal(opt.mean, record.final_weights)
    assert opt.evaluate_mean() == record.final_cost


def test_default_plan_is_the_papers_evaluation():
    plan = make_plan()
    assert [t.name for t in plan.tasks] == TASKS
    assert plan.algorithms == ALGORITHMS
    assert plan.repeats == dict.fromkeys(TASKS, 20)
    assert plan.iterations == dict.fromkeys(TASKS, 80)
    paper = {"scara-one-via": 35, "scara-two-via": 50, "sawyer-one-via": 60}
    assert plan.figure_iterations == {**paper, **{f"{t}-task": p for t, p in paper.items()}}
    assert len(plan.runs()) == 480


def test_a_task_file_can_be_reproduced(tmp_path, png_size):
    text = pi2kcca.preset_toml("scara-one-via").replace(
        'name = "scara-one-via"', 'name = "my-task"')
    assert text.count('name = "my-task"') == 1
    (tmp_path / "my-task.toml").write_text(text)
    out = tmp_path / "out"
    assert cli.main(["reproduce", "--tasks", str(tmp_path / "my-task.toml"), "--algorithms",
                     "pi2", "pi2_cma", "--repeats", "2", "--iterations", "3", "-o", str(out),
                     "-q"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["plan"]["tasks"] == ["my-task"]
    assert results["summary"]["my-task"]["paper"] is None
    # A user's own task is not the paper's: no word of the paper's ordering (issue 27 item 10).
    assert "paper's ordering" not in (out / "report.md").read_text()
    assert png_size(out / "figures" / "my-task-joints.png")[0] > 0


def test_status_of_a_copied_folder_resumes_the_copy_not_the_original(tmp_path, capsys):
    # A folder copied (or moved) after it was interrupted: `status` must finish the copy.
    original, copy_ = tmp_path / "original", tmp_path / "copied folder"
    assert cli.main(["reproduce", "--tasks", "scara-one-via", "--algorithms", "pi2", *SMALL,
                     "-o", str(original), "-q"]) == 0
    shutil.copytree(original, copy_)
    (copy_ / "results.json").unlink()
    (copy_ / "runs" / "scara-one-via" / "pi2" / "repeat-001.json").unlink()
    capsys.readouterr()
    assert cli.main(["status", str(copy_)]) == 1
    (advice,) = [line for line in capsys.readouterr().out.splitlines()
                 if line.startswith("to finish: ")]
    command = shlex.split(advice.removeprefix("to finish: "))
    assert command[0] == "pi2kcca" and str(original) not in command
    assert command[-2:] == ["--output", str(copy_)] and "--resume" in command
    # The advice works as given and leaves the original alone.
    before = {p: p.stat().st_mtime_ns for p in original.rglob("*")}
    assert cli.main(command[1:] + ["-q"]) == 0
    assert cli.main(["status", str(copy_)]) == 0
    assert {p: p.stat().st_mtime_ns for p in original.rglob("*")} == before
    assert resume_command("python -c 'x'", copy_) is None
    assert resume_command("pi2kcca run --output='unclosed", copy_) is None
    assert resume_command("pi2kcca sweep s.toml --output=a -ob", "c") == \
        "pi2kcca sweep s.toml --resume --output c"


def test_an_edited_copy_of_a_preset_does_not_pass_for_it(tmp_path, monkeypatch, capsys):
    # `tasks show scara-two-via > t.toml`, a via point moved, the name kept (issue 16, item 4):
    # it is not the paper's task, so it gets no "Table 3" and no folder of the preset's.
    text = pi2kcca.preset_toml("scara-two-via")
    edited = tmp_path / "t.toml"
    edited.write_text(text.replace("position_cm = [18.2, 8.1, 0.0]",
                                   "position_cm = [18.0, 8.1, 0.0]"))
    assert preset_differences(resolve_task(str(edited))) == ["via"]
    # The preset itself, and a copy without its comments, are the preset.
    assert preset_differences(resolve_task("scara-two-via")) == []
    bare = tmp_path / "bare.toml"
    bare.write_text("\n".join(line.split("#")[0].rstrip() for line in text.splitlines()))
    assert preset_differences(resolve_task(str(bare))) == []
    renamed = tmp_path / "mine.toml"
    renamed.write_text(text.replace('name = "scara-two-via"', 'name = "mine"'))
    assert preset_differences(resolve_task(str(renamed))) is None
    # reproduce: the copy is reported as a task of its own.
    assert cli.main(["reproduce", "--tasks", str(edited), "--algorithms", "pi2", *SMALL,
                     "-o", str(tmp_path / "out"), "-q"]) == 0
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results["summary"]["scara-two-via"]["paper"] is None
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Table 3" not in report and "Figure 5" not in report
    assert "named like the preset scara-two-via but is not the preset: it differs in `via`" in \
        report
    # ... while the preset itself still is the paper's.
    assert cli.main(["reproduce", "--tasks", str(bare), "--algorithms", "pi2", *SMALL,
                     "-o", str(tmp_path / "bare-out"), "-q"]) == 0
    assert "Table 3" in (tmp_path / "bare-out" / "report.md").read_text()
    # run: its own default folder, and a note that says why.
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert cli.main(["run", str(edited), "--iterations", "2", "-q"]) == 0
    assert (tmp_path / "results" / "run-scara-two-via-edited-pi2_cma_kcca" / "run.json").exists()
    assert not (tmp_path / "results" / "run-scara-two-via-pi2_cma_kcca").exists()
    assert f"note: {edited} is named 'scara-two-via' like the preset but differs from it in " \
        "via" in capsys.readouterr().err


def test_until_success_ends_a_run_at_the_first_iteration_that_meets_the_tolerances():
    from pi2kcca.plan import RunSpec

    source = resolve_task("scara-one-via")
    for seed in range(6):  # every repeat of reproduce meets them within 7-13 iterations
        spec = RunSpec(source, "pi2_cma", 0, seed, 40, (), ())
        full = execute_run(spec)
        first = full.success.first_iteration
        if first is not None and first > 0:
            break
    else:
        pytest.fail("no seed of 0..5 met the tolerances within 40 iterations")
    short = execute_run(spec, until_success=True)
    assert short.stopped_at_success == first and short.interrupted_after_iteration is None
    # The same run, cut there: the same curve and mean after `first` updates.
    assert short.learning_curve[:-1] == full.learning_curve[:first]
    assert len(short.learning_curve) == first + 1
    assert short.success.first_iteration == first and short.success.at_end
    assert short.success.rollouts_to_success == full.success.rollouts_to_success
    assert full.stopped_at_success is None


def test_results_json_comes_first_so_a_failure_leaves_no_report_without_it(tmp_path):
    # With results.json unwritable (here a folder in its place), reproduce wrote report.md,
    # the CSVs and the figures and then failed, leaving a report of numbers stored nowhere
    # (issue 27). results.json is written first now: nothing is drawn after it fails.
    output = tmp_path / "out"
    (output / "results.json").mkdir(parents=True)
    out = reproduce("--tasks", "scara-one-via", "--algorithms", "pi2", "--repeats", "1",
                    "--iterations", "2", "--output", str(output), "-q")
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "results.json" in out.stderr and "Traceback" not in out.stderr
    left = sorted(p.relative_to(output).as_posix() for p in output.rglob("*")
                  if p.is_file() and "runs" not in p.parts)
    assert left == [".pi2kcca.lock", "plan.json"], left  # no report, CSV, figure or policy
    assert not (output / "figures").exists() or not any((output / "figures").iterdir())
    # A writer stopped between the results and the report: status says how to finish.
    (output / "results.json").rmdir()
    assert reproduce("--tasks", "scara-one-via", "--algorithms", "pi2", "--repeats", "1",
                     "--iterations", "2", "--output", str(output), "--resume",
                     "-q").returncode == 0
    (output / "report.md").unlink()
    status = subprocess.run([sys.executable, "-m", "pi2kcca", "status", str(output)],
                            capture_output=True, text=True, timeout=120)
    assert status.returncode == 1, status.stdout
    assert "report.md: not written yet" in status.stdout
    assert f"to finish: pi2kcca report {output}" in status.stdout
