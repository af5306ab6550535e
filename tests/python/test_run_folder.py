"""A run's folder (pi2kcca.run_folder.write_run_folder, issue 24 item 2; issue 27 items 5 and
11): what `pi2kcca run` writes is a library call; the folder is locked while a run writes it, so
two runs into one folder cannot mix; an earlier run's figures are not left beside a new run;
the progress lines number the mean after p updates."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from pi2kcca import cli
from pi2kcca.plan import RunSpec
from pi2kcca.records import read_run_record
from pi2kcca.run_folder import FIGURE_FILES, write_run_folder
from pi2kcca.runs import run
from pi2kcca.task_files import resolve_task, task_of


def spec(iterations=3):
    return RunSpec(resolve_task("scara-one-via"), "pi2", 0, 2, iterations, (), ())


def test_write_run_folder_writes_what_the_command_line_writes(tmp_path):
    record = run(spec())
    files = write_run_folder(record, tmp_path / "api", task_of(resolve_task("scara-one-via")))
    assert files == ["run.json", "dmp.json", "trajectory.csv", "trajectory.json", *FIGURE_FILES]
    assert read_run_record(tmp_path / "api" / "run.json") == record
    assert cli.main(["run", "scara-one-via", "--algorithm", "pi2", "--seed", "2",
                     "--iterations", "3", "-o", str(tmp_path / "cli"), "--quiet"]) == 0
    from_cli = read_run_record(tmp_path / "cli" / "run.json")
    assert from_cli.command.startswith("pi2kcca run scara-one-via")
    from_cli.command = from_cli.wall_time_s = None
    assert from_cli == record
    for name in ("dmp.json", "trajectory.json", "trajectory.csv"):
        assert (tmp_path / "api" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    # The preset is found from the record when no task is given.
    assert write_run_folder(record, tmp_path / "again", figures=False) == [
        "run.json", "dmp.json", "trajectory.csv", "trajectory.json"]


def test_a_new_run_leaves_no_figure_of_the_old_one(tmp_path):
    record = run(spec())
    write_run_folder(record, tmp_path)
    assert all((tmp_path / f).is_file() for f in FIGURE_FILES)
    write_run_folder(record, tmp_path, figures=False)
    assert not any((tmp_path / f).exists() for f in FIGURE_FILES)


def test_two_runs_into_one_folder_cannot_mix(tmp_path, capsys):
    # Another process holds the folder (as a run in progress does): this run is refused at once,
    # naming the process, and writes nothing.
    folder = tmp_path / "shared"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom pi2kcca.output import output_lock\n"
         f"with output_lock({str(folder)!r}):\n    print('held', flush=True)\n"
         "    time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        started = time.perf_counter()
        status = cli.main(["run", "scara-one-via", "--iterations", "2", "-o", str(folder)])
        assert time.perf_counter() - started < 30
    finally:
        holder.kill()
        holder.wait()
    assert status == 2
    assert f"in use by another pi2kcca process (pid {holder.pid})" in capsys.readouterr().err
    assert not (folder / "run.json").exists()


def test_a_run_does_not_replace_another_run_without_force(tmp_path, capsys):
    # Issue 27 item 6: `run sawyer-one-via --animate` replaced the 1,000-iteration run the
    # command before it wrote into the same default folder.
    folder = str(tmp_path / "run")
    base = ["run", "scara-one-via", "--algorithm", "pi2", "--seed", "2", "-o", folder,
            "--quiet", "--no-figures"]
    assert cli.main([*base, "--iterations", "3"]) == 0
    first = (tmp_path / "run" / "run.json").read_bytes()
    capsys.readouterr()
    assert cli.main([*base, "--iterations", "2"]) == 2
    err = capsys.readouterr().err
    assert "holds another run (its iterations 3, not 2)" in err and "--force" in err
    assert (tmp_path / "run" / "run.json").read_bytes() == first  # untouched
    # The same run again is not another run; --force replaces another one.
    assert cli.main([*base, "--iterations", "3"]) == 0
    assert cli.main([*base, "--iterations", "2", "--force"]) == 0
    assert read_run_record(tmp_path / "run" / "run.json").iterations == 2


def test_the_progress_lines_number_the_mean_after_p_updates(tmp_path, capsys):
    assert cli.main(["run", "scara-one-via", "--algorithm", "pi2", "--seed", "2",
                     "--iterations", "3", "-o", str(tmp_path), "--no-figures"]) == 0
    out = capsys.readouterr().out
    record = json.loads((tmp_path / "run.json").read_text())
    for p, cost in enumerate(record["learning_curve"]):
        assert f"iteration {p:>4}  J = {cost:.6e}" in out
    assert "iteration    4" not in out
    # Each line but the last names the best of the roll-outs drawn around that mean.
    assert out.count("best roll-out") == 3


def test_a_baseline_runs_from_the_command_line(tmp_path):
    # pycma is in the test extra (CI installs it).
    assert cli.main(["run", "scara-one-via", "--algorithm", "sep_cma_es", "--iterations", "2",
                     "-o", str(tmp_path), "--no-figures", "--quiet"]) == 0
    record = read_run_record(tmp_path / "run.json")
    assert record.algorithm == "sep_cma_es" and record.options["CMA_diagonal"] is True
    assert cli.main(["run", "scara-one-via", "--algorithm", "sep_cma_es", "--kcca-t-max", "0.2",
                     "-o", str(tmp_path / "x")]) == 2
