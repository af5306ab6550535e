"""Sharp edges a newcomer found (issue 16), each fixed: sizes that would overflow or exhaust
memory are refused before anything is allocated, limits are checked and stated alike, flags
that would be ignored are refused, and the command line's texts say what they mean."""

import errno
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pi2kcca
from pi2kcca.runs import large_task_note


def cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "pi2kcca", *args], capture_output=True,
                          text=True, timeout=timeout, check=False)


def one_line_error(out):
    assert out.returncode == 2, (out.returncode, out.stderr)
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr
    return out.stderr


@pytest.fixture(scope="module")
def task():
    return pi2kcca.load_task("scara-two-via")


@pytest.mark.parametrize("batch_size", [10_000_000, 100_000_000, 750_000_000, 1_000_000_000])
def test_huge_roll_out_batches_are_refused_before_allocating(task, batch_size):
    # 750e6 x 3 columns overflowed an int and killed the interpreter; 1e7 and 1e8 gave a bare
    # MemoryError.
    with pytest.raises(ValueError, match=rf"a DmpRollout of batch_size {batch_size} \(K\) x 3 "
                       r"joints x 501 steps needs [0-9.e+]+ GB of buffers; pi2kcca allocates "
                       r"at most [0-9.]+ GB"):
        pi2kcca.DmpRollout(task.dmp, task.grid, batch_size=batch_size)
    assert pi2kcca.DmpRollout(task.dmp, task.grid, batch_size=1000).batch_size == 1000


def test_huge_optimisers_are_refused_before_allocating(task):
    with pytest.raises(ValueError, match=r"an Optimizer with n_rollouts 1000000 \(K\) on 3 "
                       r"joints x 501 steps x 10 basis functions needs [0-9.]+ GB"):
        pi2kcca.Optimizer(task.dmp, task.cost, n_rollouts=10**6)
    with pytest.raises(ValueError, match=r"and time-varying noise needs"):
        pi2kcca.Optimizer(task.dmp, task.cost, n_rollouts=10**5, time_varying_noise=True)
    out = cli("run", "scara-two-via", "--n-rollouts", "100000000", "--no-figures")
    assert "needs" in one_line_error(out) and "GB of buffers" in out.stderr


def test_the_workspace_limit_is_at_most_16_gib():
    # (The check itself runs in C++; a DmpRollout well under the limit is accepted above.)
    with pytest.raises(ValueError, match="16 GiB, or half of this machine's memory") as error:
        pi2kcca.Optimizer(pi2kcca.load_task("sawyer-one-via").dmp,
                          pi2kcca.load_task("sawyer-one-via").cost, n_rollouts=2**30)
    # The limit the message states: 16 GiB = 17.2 GB at most, and half the memory at most.
    limit_gb = float(str(error.value).split("allocates at most ")[1].split(" GB")[0])
    pages = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    assert limit_gb <= 16 * 2**30 / 1e9 * 1.001
    assert limit_gb <= pages / 2 / 1e9 * 1.001


@pytest.mark.parametrize("args", [["run", "scara-two-via"], ["reproduce"]])
def test_iterations_and_repeats_are_capped_like_task_files(args, tmp_path):
    out = cli(*args, "--iterations", "100000000000000000000", "--output", str(tmp_path / "o"))
    assert "at most 1,000,000 iterations" in one_line_error(out)
    if args[0] == "reproduce":
        out = cli(*args, "--repeats", "1000001", "--output", str(tmp_path / "o"))
        assert "at most 1,000,000 repeats" in one_line_error(out)


def test_run_jsonl_starts_with_a_start_event(tmp_path):
    out = cli("run", "scara-one-via-task", "--iterations", "2", "--no-figures", "--jsonl",
              "--output", str(tmp_path))
    assert out.returncode == 0, out.stderr
    events = [json.loads(line) for line in out.stdout.splitlines()]
    assert events[0]["event"] == "start"
    assert events[0]["task"] == "scara-one-via-task" and events[0]["iterations"] == 2
    assert events[0]["cost_space"] == "task"
    assert [e["event"] for e in events[1:]] == ["iteration"] * 3 + ["done"]


def test_the_progress_header_counts_everything_in_good_english(tmp_path):
    out = cli("reproduce", "--tasks", "scara-one-via", "--algorithms", "pi2", "--repeats", "2",
              "--iterations", "2", "--workers", "1", "--output", str(tmp_path))
    assert out.returncode == 0, out.stderr
    header = next(line for line in out.stderr.splitlines() if "pi2kcca reproduce:" in line)
    assert "2 runs (1 task x 1 algorithm x 2 repeats), 1 worker process ->" in header


def test_a_short_run_is_not_set_beside_the_papers_tables_without_a_caveat(tmp_path):
    out = cli("reproduce", "--tasks", "scara-one-via", "--repeats", "2", "--iterations", "3",
              "--output", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert "caveat: 3 iterations x 2 repeats, not the paper's 80 x 20" in out.stdout
    report = (tmp_path / "report.md").read_text()
    assert "**Caveat**: this experiment ran 3 iterations x 2 repeats" in report


def test_top_level_help_has_no_restructuredtext_markup():
    out = cli("--help")
    assert out.returncode == 0 and "``" not in out.stdout
    assert "pi2kcca._core" in out.stdout


def test_a_figure_iteration_beyond_the_run_is_refused(tmp_path):
    out = cli("reproduce", "--tasks", "scara-one-via", "--iterations", "2",
              "--figure-iteration", "100", "--output", str(tmp_path))
    assert "figure iteration 100 for 'scara-one-via' is beyond its 2 iterations" in (
        one_line_error(out))


def test_kcca_components_beyond_the_samples_are_refused(task, tmp_path):
    # Before: accepted, and every KCCA fit then failed (the run explored independently).
    out = cli("run", "scara-two-via", "--algorithm", "pi2_cma_kcca", "--kcca-components",
              "100000", "--iterations", "1", "--output", str(tmp_path))
    assert ("kcca_components = 100000 needs at least 100001 samples per KCCA fit, but the "
            "outer loop fits on at most 30: 10 iterations x 3 elites") in one_line_error(out)
    out = cli("run", "scara-two-via", "--algorithm", "pi2_cma_kcca", "--kcca-components",
              "100000", "--iterations", "1", "--paper-reading", "--output", str(tmp_path))
    assert ("kcca_components = 100000 needs at least 100001 samples per KCCA fit, but the "
            "outer loop fits on at most 21: every 25th of 501 steps") in one_line_error(out)
    with pytest.raises(ValueError, match="kcca_samples = 'elites'.*use at most 9"):
        pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2_kcca", kcca_samples="elites",
                          kcca_best=0, kcca_components=10)
    optimizer = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2_kcca",
                                  kcca_samples="elites", kcca_best=0, kcca_components=9)
    optimizer.run(3)


def test_a_csv_with_bytes_that_are_not_utf8_gets_an_error_naming_the_file(tmp_path):
    # Before: "'utf-8' codec can't decode byte 0x95 in position 31" (pybind11 could not turn
    # the C++ message, which quotes the cell, into a str), with no file and no line.
    csv = tmp_path / "recording.csv"
    csv.write_bytes(b"time,q1\n0.0,1\n0.01,\x95\n")
    with pytest.raises(ValueError, match=r"recording.csv line 3, column 2.*\\x95"):
        pi2kcca.load_demonstration_csv(str(csv), 0.01)
    out = cli("fit", "--csv", str(csv))
    assert "recording.csv line 3" in one_line_error(out) and "\\x95" in out.stderr


def test_a_full_disk_names_the_file_and_leaves_no_temporary_file(tmp_path, monkeypatch):
    from pi2kcca import files

    class FullDisk(io.StringIO):
        def write(self, text):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    real_fdopen = os.fdopen

    def fdopen(fd, *args, **kwargs):
        os.close(fd)
        return FullDisk()

    monkeypatch.setattr(files.os, "fdopen", fdopen)
    target = tmp_path / "runs" / "repeat-000.json"
    with pytest.raises(OSError) as caught:
        files.write_json_atomic(target, {"a": 1})
    monkeypatch.setattr(files.os, "fdopen", real_fdopen)
    assert caught.value.errno == errno.ENOSPC and caught.value.filename == str(target)
    assert str(caught.value) == f"[Errno 28] No space left on device: '{target}'"
    assert list(tmp_path.rglob("*")) == [target.parent]  # no file, no temporary file


def test_fit_refuses_flags_it_would_ignore(tmp_path):
    csv = tmp_path / "demo.csv"
    times = np.arange(0, 1.01, 0.01)
    rows = "\n".join(f"{t:.2f},{np.sin(t):.6f},{np.cos(t):.6f}" for t in times)
    csv.write_text("time,a,b\n" + rows + "\n")
    out = cli("fit", "--csv", str(csv), "--start", "1,2,3")
    assert "--start describe the minimum-jerk demonstration; with --csv" in one_line_error(out)
    out = cli("fit", "--csv", str(csv))
    assert out.returncode == 0, out.stderr


def test_time_grid_limits_are_stated_in_whole_numbers():
    with pytest.raises(ValueError, match=r"duration / dt = 100000000 steps is more than the "
                       r"99999999 a time grid holds \(task files allow 1000000\)"):
        pi2kcca.TimeGrid(1e6, 0.01)


def _scara_csv(path, header, columns):
    """A 1 s recording: time, then the given functions of t, one column each."""
    times = np.arange(0, 1.001, 0.01)
    rows = [",".join([f"{t:.2f}"] + [f"{f(t):.6f}" for f in columns]) for t in times]
    path.write_text((header + "\n" if header else "") + "\n".join(rows) + "\n")
    return path


def test_fit_checks_a_recording_against_the_robot(tmp_path):
    # Without a robot, a CSV with the wrong number of columns fitted silently (item 17).
    two = _scara_csv(tmp_path / "two.csv", "time,a,b", [np.sin, np.cos])
    out = cli("fit", "--csv", str(two), "--task", "scara-two-via")
    assert ("has 2 joint columns, but scara from base_link to tool has 3 moving joints "
            "(q1, q2, q3)") in one_line_error(out)
    named = _scara_csv(tmp_path / "named.csv", "time,q1,q3,q2", [np.sin, np.cos, np.sin])
    out = cli("fit", "--csv", str(named), "--robot", "scara", "--tip-link", "tool",
              "--fixed-joint", "q4=0")
    assert "names the joints q1, q3, q2, but scara from base_link to tool has q1, q2, q3" in \
        one_line_error(out)
    # q2 reaches 3 rad at t = 1 s; the SCARA's q2 stops at 2.5 rad.
    far = _scara_csv(tmp_path / "far.csv", "", [np.sin, lambda t: 3 * t, np.cos])
    out = cli("fit", "--csv", str(far), "--task", "scara-two-via")
    assert ("joint q2 is at 2.52 at t = 0.84 s, outside its limits [-2.5, 2.5] (17 of 101 "
            "samples are outside)") in one_line_error(out)
    # A movement the robot can make is fitted and said to be checked; one too fast is noted.
    ok = _scara_csv(tmp_path / "ok.csv", "time,q1,q2,q3",
                    [np.sin, lambda t: 2 * t, lambda t: 0.1 * np.cos(80 * t)])
    out = cli("fit", "--csv", str(ok), "--robot", "scara", "--tip-link", "tool")
    assert "has 3 joint columns, but scara from base_link to tool has 4 moving joints (q1, q2, " \
        "q3, q4)" in one_line_error(out)  # the SCARA's q4 is not in the recording: lock it
    out = cli("fit", "--csv", str(ok), "--robot", "scara", "--tip-link", "tool",
              "--fixed-joint", "q4=0.0")
    assert out.returncode == 0, out.stderr
    assert "checked against scara (base_link to tool): joints and position limits match" in \
        out.stdout
    assert "note: joint q3 moves at 8" in out.stdout and "above its velocity limit 6" in out.stdout
    assert "note: joint q1" not in out.stdout and "note: joint q2" not in out.stdout
    # The flags that choose the chain are checked too.
    assert "--robot needs --tip-link" in one_line_error(cli("fit", "--robot", "scara"))
    assert "give --task or --robot, not both" in one_line_error(
        cli("fit", "--task", "scara-two-via", "--robot", "scara"))
    assert "--base-link, --tip-link and --fixed-joint need --robot" in one_line_error(
        cli("fit", "--tip-link", "tool"))
    assert "--fixed-joint expects NAME=VALUE with a finite value in rad or m, got 'q4'" in \
        one_line_error(cli("fit", "--robot", "scara", "--tip-link", "tool", "--fixed-joint", "q4"))
    # The default minimum-jerk demonstration is the paper's SCARA movement: it passes.
    out = cli("fit", "--task", "scara-one-via")
    assert out.returncode == 0 and "joints and position limits match" in out.stdout, out.stderr


def test_an_absurd_exploration_is_refused_in_both_languages(task):
    # --exploration 1e300 ran to J = 2.8e304 with exit status 0 (item 11).
    out = cli("run", "scara-two-via", "--exploration", "1e300", "--iterations", "1")
    assert "exploration (lambda_init) must be in (0, 1e+12] (a variance of the forcing-term " \
        "weights; the presets use 30 to 3000), got 1e+300" in one_line_error(out)
    with pytest.raises(ValueError, match=r"must be in \(0, 1e\+12\]"):
        pi2kcca.Optimizer(task.dmp, task.cost, exploration=1e13)
    pi2kcca.Optimizer(task.dmp, task.cost, exploration=1e12)  # the bound itself is accepted
    with pytest.raises(ValueError, match=r"has a variance of 2e\+12 on its diagonal"):
        pi2kcca.Optimizer(task.dmp, task.cost,
                          initial_covariances=np.stack([2e12 * np.eye(task.dmp.n_basis)] * 3))


def test_a_kcca_fit_beyond_memory_is_refused_at_once():
    # A 1,000,000-step task: PI^2-CMA-KCCA did not finish one iteration in 120 s (item 9),
    # since its KCCA fits would have 40,001 time-indexed samples (~100 GB each).
    text = pi2kcca.preset_toml("scara-two-via").replace("duration = 5.0", "duration = 10000.0")
    big = pi2kcca.Task.from_toml(text.replace('name = "scara-two-via"', 'name = "big"'))
    assert big.grid.n_steps == 1_000_001
    paper = pi2kcca.kcca_paper_reading()
    with pytest.raises(ValueError, match=r"a KCCA fit on 40001 samples \(every 25th of 1000001 "
                       r"steps .*a larger kcca_time_stride gives fewer\) needs 102 GB"):
        pi2kcca.Optimizer(big.dmp, big.cost, algorithm="pi2_cma_kcca", **paper)
    pi2kcca.Optimizer(big.dmp, big.cost, algorithm="pi2_cma_kcca",
                      **{**paper, "kcca_time_stride": 50_000})
    # The gated default fits at most 30 samples, whatever the movement's length.
    pi2kcca.Optimizer(big.dmp, big.cost, algorithm="pi2_cma_kcca")


def test_a_large_task_is_announced_before_it_runs(tmp_path):
    # A 1,000,000-step task ran for minutes and wrote 380 MB without a word (item 9).
    text = pi2kcca.preset_toml("scara-two-via").replace("duration = 5.0", "duration = 2000.0")
    path = tmp_path / "long.toml"
    path.write_text(text.replace('name = "scara-two-via"', 'name = "long"'))
    task = pi2kcca.load_task(str(path))
    note = large_task_note(task, 10)
    assert note == ("long has 200001 time steps (the presets have 301 to 501): every iteration "
                    "integrates 10 roll-outs of them, and trajectory.csv and trajectory.json "
                    "will take about 76 MB and minutes to write")
    assert large_task_note(pi2kcca.load_task("sawyer-one-via"), 10) is None
    out = cli("run", str(path), "--algorithm", "pi2", "--iterations", "1", "--no-figures",
              "--output", str(tmp_path / "run"))
    assert out.returncode == 0, out.stderr
    assert out.stderr.startswith("pi2kcca: note: long has 200001 time steps"), out.stderr
    # The estimate is of the order of what is written.
    written = sum((tmp_path / "run" / f).stat().st_size
                  for f in ("trajectory.csv", "trajectory.json"))
    assert 0.8 < written / 76e6 < 1.25, written


# --- Issue 27: the Python API's quiet surprises -------------------------------------------------


def test_a_rollouts_buffers_before_any_run_are_an_error():
    # DmpRollout(...).positions before run() returned zeros, which read like a roll-out that
    # stands at the goal.
    task = pi2kcca.load_task("scara-one-via")
    rollout = pi2kcca.DmpRollout(task.dmp, task.grid, 2)
    for name in ("positions", "velocities", "accelerations", "forcing"):
        with pytest.raises(RuntimeError, match=rf"DmpRollout\.{name} before any roll-out: call "
                                               r"run\(weights\)"):
            getattr(rollout, name)
    rollout.run(np.stack([task.dmp.weights] * 2))
    np.testing.assert_array_equal(rollout.positions[0], task.dmp.rollout(task.grid).positions)


def test_an_optimisers_mean_and_covariances_are_read_only():
    # optimizer.mean[0, 0] = 1e9 changed a copy and nothing else, without a word.
    task = pi2kcca.load_task("scara-one-via")
    optimizer = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2_cma")
    before = optimizer.mean.copy()
    for array in (optimizer.mean, optimizer.covariances):
        assert not array.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            array[0, 0] = 1e9
    np.testing.assert_array_equal(optimizer.mean, before)
    optimizer.step()  # the optimiser itself still changes them
    assert not np.array_equal(optimizer.mean, before)


def test_make_plan_takes_one_task_by_name_and_refuses_an_empty_list():
    from pi2kcca.errors import ExperimentError
    from pi2kcca.plan import make_plan

    # A str was iterated letter by letter ("unknown task 's'"); [] planned all six presets.
    plan = make_plan(tasks="scara-one-via", algorithms="pi2", repeats=1, iterations=1)
    assert [s.name for s in plan.tasks] == ["scara-one-via"] and plan.algorithms == ["pi2"]
    assert [s.name for s in make_plan(tasks=[Path(pi2kcca.__file__).parent / "data" / "tasks" /
                                             "scara-one-via.toml"], repeats=1).tasks] == \
        ["scara-one-via"]
    for kwargs, message in [
            ({"tasks": []}, "tasks is empty: give at least one of the task names or task files, "
                            "or None for the default"),
            ({"algorithms": []}, "algorithms is empty"),
            ({"tasks": 5}, "tasks must be a list of task names or task files, got int 5"),
            ({"tasks": ["scara-one-via", 3]}, "but it holds int 3")]:
        with pytest.raises(ExperimentError) as error:
            make_plan(**kwargs)
        assert message in str(error.value)
    assert make_plan(tasks=["scara-one-via"], baselines=[], repeats=1).baselines == []
