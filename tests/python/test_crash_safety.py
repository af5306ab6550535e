"""Crash safety of `pi2kcca reproduce` and `pi2kcca sweep`: the real command line, killed with
SIGKILL (its whole process group: the parent and its worker processes) at seeded random moments
early, in the middle and late (while the report is written), leaves a folder that

- loads: `pi2kcca status` and `output.output_status` read it and name the missing runs, and
  `pi2kcca report` says the results are not written and which runs are missing;
- holds only complete files under real names: every run announced before the kill is there,
  every run file there is a complete record, and a file cut short (as a full disk or an
  interrupted copy would leave) counts as missing, not as a finished run; temporary files of
  interrupted writes are never read and are removed by the next run;
- resumes (`--resume`) to a result bit-for-bit identical to an uninterrupted run elsewhere:
  every file under runs/ byte for byte, and results.json (sweep.json) apart from its timings.

The moments are tied to the progress events of --jsonl plus a seeded random delay, so that each
lands in its phase however loaded or fast the machine is; the plans are small (a run takes
~0.01 s on the development machine).
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pi2kcca.output import is_temporary_file, output_lock, output_status, temporary_files
from pi2kcca.results import load_results
from pi2kcca.runs import read_run_record

pytestmark = pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups")

REPRODUCE = ["reproduce", "--tasks", "scara-two-via", "--algorithms", "pi2", "pi2_cma_kcca",
             "--repeats", "5", "--iterations", "100", "--seed", "11"]
SWEEP = """
format = "pi2kcca.sweep"
format_version = 1
name = "crash"
tasks = ["scara-two-via"]
algorithms = ["pi2", "pi2_cma"]
seeds = 4
base_seed = 3
iterations = 100

[grid]
exploration_scale = [0.5, 1.0]
"""
MOMENTS = ["early", "middle", "late"]


def cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "pi2kcca", *args], capture_output=True,
                          text=True, timeout=timeout)


def run_files(output: Path) -> dict[str, bytes]:
    """Every file under runs/ by its path relative to the folder (the temporary files too)."""
    return {p.relative_to(output).as_posix(): p.read_bytes()
            for p in sorted((output / "runs").rglob("*")) if p.is_file()}


def without_timings(results: dict) -> dict:
    return {k: v for k, v in results.items() if k != "execution"}


def key_of(event: dict) -> str:
    return f"{event['task']}/{event['algorithm']}/{event['repeat']}"


def kill_at(args: list[str], moment: str, seed: int, late: float,
            report_started: Path | None = None) -> tuple[list[dict], int]:
    """Starts `pi2kcca ARGS --jsonl` in its own process group and kills the group with SIGKILL
    at `moment`: early (soon after the plan is written and the runs start), middle (after a
    random number of runs, at most half, has finished) or late (after the last run, while the report is
    written: once `report_started` exists, if given; up to `late` seconds): each time after a
    further random delay drawn from `seed`. Returns the events printed before the kill and the
    number of planned runs."""
    rng = random.Random(seed)
    process = subprocess.Popen([sys.executable, "-m", "pi2kcca", *args, "--jsonl"],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                               start_new_session=True)
    events, total, target, started = [], None, None, time.monotonic()
    try:
        for line in process.stdout:
            event = json.loads(line)
            events.append(event)
            if event["event"] == "start":
                total, started = event["total"], time.monotonic()
                # Middle: at most half of the runs done, so that however fast the machine,
                # the delay below (at most one interval between finished runs) ends first.
                target = {"early": 0, "middle": rng.randint(2, total // 2), "late": total}[moment]
            finished = sum(e["event"] == "run" for e in events)
            if target is not None and finished >= target:
                deadline = time.monotonic() + 60
                while (moment == "late" and report_started is not None
                       and not report_started.exists() and time.monotonic() < deadline
                       and process.poll() is None):
                    time.sleep(0.005)
                interval = (time.monotonic() - started) / max(finished, 1)
                time.sleep({"early": rng.uniform(0.0, 0.03), "middle": rng.uniform(0.0, interval),
                            "late": rng.uniform(0.0, late)}[moment])
                break
    finally:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:  # it had finished
            pass
        process.wait(timeout=60)
        process.stdout.close()
    assert total is not None, "killed before the runs started"
    return events, total


def check_killed_folder(output: Path, events: list[dict], total: int, final_file: str) -> dict:
    """What any folder left by a kill must satisfy; returns its status."""
    status = output_status(output)
    assert status["planned"] == total
    groups = ("finished", "missing", "unreadable", "failed", "other_settings")
    assert sum(len(status[g]) for g in groups) == total
    assert not status["unreadable"] and not status["failed"] and not status["other_settings"]
    # Every run announced before the kill was stored first.
    announced = [e for e in events if e["event"] == "run"]
    assert len(status["finished"]) >= len(announced)
    if all("configuration" not in r for r in status["finished"]):  # reproduce: unique keys
        assert {key_of(e) for e in announced} <= {r["key"] for r in status["finished"]}
    # Under a real name there is only ever a complete record (or a failed attempt's file).
    for path in (output / "runs").rglob("*.json"):
        if not is_temporary_file(path) and not path.name.endswith(".failed.json"):
            assert read_run_record(path) is not None, path
    # The command line reads the folder too and names every missing run.
    out = cli("status", str(output))
    complete = status["complete"] and status["final_state"] == "complete"
    # results.json comes before the report drawn from it: a kill in between leaves no report.
    assert out.returncode == (0 if complete and status["report_written"] else 1), out.stderr
    if complete and not status["report_written"]:
        assert f"to finish: pi2kcca report {output}" in out.stdout
    for run in status["missing"]:
        assert run["key"] in out.stdout
    if status["final_state"] != "complete":
        assert "--resume" in out.stdout
    assert (output / final_file).exists() == (status["final_state"] == "complete")
    return status


def damage(output: Path, status: dict, reference: Path) -> str:
    """What a full disk, an interrupted copy or a killed writer of another program could leave:
    temporary files with part of a record, and a run file cut short (both from the record of
    that run in `reference`). Returns the damaged run."""
    target = (status["missing"] or status["finished"])[-1]
    path = output / target["file"]
    data = (reference / target["file"]).read_bytes()
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.parent / f".{path.name}.k1ll3d.tmp").write_bytes(data[: len(data) // 3])
    (path.parent / f"{path.name}.tmp.99999").write_bytes(data[:100])  # the C++ writer's kind
    path.write_bytes(data[: len(data) // 2])
    after = output_status(output)
    assert ident(target) in map(ident, after["unreadable"])
    assert ident(target) not in map(ident, after["finished"])
    assert len(after["temporary_files"]) >= 2
    return target["key"]


def ident(run: dict) -> tuple:
    """A run of a status: its key, and in a sweep its configuration."""
    return run.get("configuration"), run["key"]


@pytest.fixture(scope="module")
def reproduce_reference(tmp_path_factory):
    output = tmp_path_factory.mktemp("reference")
    out = cli(*REPRODUCE, "--workers", "1", "--output", str(output), "-q")
    assert out.returncode == 0, out.stderr
    return output


@pytest.mark.parametrize("moment", MOMENTS)
def test_reproduce_killed_at_a_random_moment_resumes_to_the_same_result(
        moment, reproduce_reference, tmp_path):
    output = tmp_path / "killed"
    # Late: while the figures are drawn (the CSV files come first, the figures take ~1 s).
    events, total = kill_at([*REPRODUCE, "--workers", "2", "--output", str(output)], moment,
                            seed=MOMENTS.index(moment), late=0.8,
                            report_started=output / "summary.csv")
    status = check_killed_folder(output, events, total, "results.json")
    if moment != "late":
        assert status["missing"], "the kill came too late to test anything"
        # `pi2kcca report` of the unfinished folder: not an error trace, the missing runs.
        out = cli("report", str(output))
        assert out.returncode == 1 and "Traceback" not in out.stderr
        assert "not written" in out.stderr and status["missing"][0]["key"] in out.stderr
    damaged = damage(output, status, reproduce_reference)

    out = cli(*REPRODUCE, "--workers", "2", "--output", str(output), "--resume", "--jsonl")
    assert out.returncode == 0, out.stderr
    events = [json.loads(line) for line in out.stdout.splitlines()]
    assert damaged in {key_of(e) for e in events if e["event"] == "run" and not e["reused"]}
    assert not temporary_files(output)
    assert run_files(output) == run_files(reproduce_reference)
    resumed = load_results(output)
    assert without_timings(resumed) == without_timings(load_results(
        reproduce_reference))
    # And what is drawn from it (report.md names the command and the time: not compared).
    for name in ("summary.csv", "runs.csv", "learning_curves.csv"):
        assert (output / name).read_bytes() == (reproduce_reference / name).read_bytes()
    learned = sorted(p.relative_to(output) for p in (output / "learned").rglob("*.*"))
    assert learned and all((output / p).read_bytes() == (reproduce_reference / p).read_bytes()
                           for p in learned)
    assert cli("status", str(output)).returncode == 0


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "crash.toml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def sweep_reference(sweep_file):
    output = sweep_file.parent / "reference"
    out = cli("sweep", str(sweep_file), "--workers", "1", "--output", str(output), "-q")
    assert out.returncode == 0, out.stderr
    return output


@pytest.mark.parametrize("moment", MOMENTS)
def test_sweep_killed_at_a_random_moment_resumes_to_the_same_result(
        moment, sweep_file, sweep_reference, tmp_path):
    output = tmp_path / "killed"
    args = ["sweep", str(sweep_file), "--workers", "2", "--output", str(output)]
    events, total = kill_at(args, moment, seed=10 + MOMENTS.index(moment), late=0.03)
    status = check_killed_folder(output, events, total, "sweep.json")
    if moment != "late":
        assert status["missing"], "the kill came too late to test anything"
        assert all(r["configuration"].startswith("config-") for r in status["missing"])
    damage(output, status, sweep_reference)

    out = cli(*args, "--resume", "-q")
    assert out.returncode == 0, out.stderr
    assert not temporary_files(output)
    assert run_files(output) == run_files(sweep_reference)
    assert (output / "sweep.json").read_bytes() == (sweep_reference / "sweep.json").read_bytes()
    assert cli("status", str(output)).returncode == 0


def live_processes_of_session(session: int) -> list[int]:
    """Processes of a session that are not zombies (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[3]) == session and fields[0] != "Z":
            out.append(int(entry.name))
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_die_with_a_parent_killed_alone_and_free_the_folder(tmp_path):
    """The out-of-memory killer may kill only the parent: its worker processes must not wait
    for work forever, nor keep the folder locked against the resume."""
    output = tmp_path / "killed"
    args = [*REPRODUCE, "--workers", "2", "--output", str(output)]
    process = subprocess.Popen([sys.executable, "-m", "pi2kcca", *args, "--jsonl"],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                               start_new_session=True)
    for line in process.stdout:
        if json.loads(line)["event"] == "run":
            break
    assert len(live_processes_of_session(process.pid)) >= 2  # the parent and its workers
    process.kill()  # the parent only
    process.wait(timeout=60)
    process.stdout.close()
    deadline = time.monotonic() + 30
    while live_processes_of_session(process.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not live_processes_of_session(process.pid), "orphaned worker processes"
    # ... and the folder is free for the resume.
    with output_lock(output):
        pass


def test_one_writer_per_folder(tmp_path):
    """A second command on a folder in use is refused in one line (it would redo the same runs
    and remove the first one's temporary files); the lock goes with the process."""
    output = tmp_path / "busy"
    with output_lock(output):
        out = cli(*REPRODUCE, "--output", str(output))
        assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
        assert "in use by another pi2kcca process" in out.stderr
        assert f"pid {os.getpid()}" in out.stderr
        with output_lock(output):  # re-entrant within a process
            pass
    with output_lock(output):
        pass
