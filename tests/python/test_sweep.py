"""Sweeps (pi2kcca.sweep, `pi2kcca sweep`): the TOML format and its one-line errors, the grid
and random configurations, the ranking, the same results on every executor, failures listed in
the report, and the tuning protocol of pi2kcca.comparison expressed as a sweep.

The sweeps are small (1 task x 2 algorithms x 2 configurations x 2 seeds x 3 iterations);
comparisons are exact (==), since a run depends only on its RunSpec.
"""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pi2kcca
from pi2kcca import comparison, executors
from pi2kcca import sweep as sweeps
from pi2kcca.paper import ALGORITHMS
from pi2kcca.plan import derive_seed
from pi2kcca.task_files import default_tasks, task_of

SMALL = """
format = "pi2kcca.sweep"
format_version = 1
name = "small"
tasks = ["scara-one-via"]
algorithms = ["pi2", "pi2_cma"]
seeds = 2
iterations = 3

[fixed]
n_rollouts = 8

[grid]
exploration_scale = [0.5, 2.0]
"""


def parse(text, **kw):
    return sweeps.parse_sweep(text, "test.toml", **kw)


def comparable(results):
    return {k: v for k, v in results.items() if k != "versions"}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    output = tmp_path_factory.mktemp("sweep-reference")
    results = sweeps.run_sweep(parse(SMALL), output, executors.LocalExecutor(1))
    return output, results


def test_grid_configurations_options_and_seeds():
    sweep = parse(SMALL)
    assert sweep.configurations == [{"n_rollouts": 8, "exploration_scale": 0.5},
                                    {"n_rollouts": 8, "exploration_scale": 2.0}]
    task = task_of(sweep.tasks[0])
    jobs = sweep.jobs(Path("out"))
    assert len(jobs) == 2 * 2 * 2
    spec, runs_dir, c = jobs[-1]
    assert (c, runs_dir.name, spec.algorithm, spec.repeat) == (1, "config-001", "pi2_cma", 1)
    assert dict(spec.options) == {"n_rollouts": 8, "exploration": task.exploration * 2.0}
    # Common random numbers: a seed depends on (task, algorithm, repeat), not the configuration.
    assert spec.seed == derive_seed(0, "scara-one-via", "pi2_cma", 1)
    assert spec.seed == jobs[3][0].seed and jobs[3][2] == 0


def test_ranking_is_by_median_final_cost(reference):
    _, results = reference
    assert results["format"] == "pi2kcca.sweep-results" and results["format_version"] == 1
    assert results["failed_runs"] == []
    for algorithm in ("pi2", "pi2_cma"):
        rows = results["ranking"]["scara-one-via"][algorithm]
        assert [r["rank"] for r in rows] == [1, 2]
        assert rows[0]["median"] <= rows[1]["median"]
        for row in rows:
            finals = [r["final_cost"] for r in results["runs"]
                      if r["configuration"] == row["configuration"]
                      and r["algorithm"] == algorithm]
            assert len(finals) == row["runs"] == 2
            assert row["median"] == pytest.approx(float(np.median(finals)), rel=1e-15)
            assert row["best"] == min(finals)


def test_sweep_on_ray_and_two_workers_matches_one_worker(reference, tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is not installed: pip install "
                              "\"pi2kcca[ray]\" (scripts/setup.sh --with-tests installs it)")
    two = sweeps.run_sweep(parse(SMALL), tmp_path / "two", executors.LocalExecutor(2))
    assert comparable(two) == comparable(reference[1])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = sweeps.run_sweep(parse(SMALL), tmp_path / "ray", executors.RayExecutor())
    finally:
        ray.shutdown()
    assert comparable(on_ray) == comparable(reference[1])
    for folder in (tmp_path / "two", tmp_path / "ray"):
        for path in (reference[0] / "runs").rglob("*.json"):
            mine = folder / "runs" / path.relative_to(reference[0] / "runs")
            assert mine.read_bytes() == path.read_bytes()


def test_failed_runs_are_listed_in_the_report(reference, tmp_path):
    sweep = parse(SMALL)
    results = sweeps.run_sweep(sweep, tmp_path, executors.LocalExecutor(2), retries=0,
                               execute=executors.FailOn(["scara-one-via/pi2/1"]))
    # The run fails in both configurations; the rest of each configuration is ranked.
    assert [(f["configuration"], f["key"]) for f in results["failed_runs"]] == [
        ("config-000", "scara-one-via/pi2/1"), ("config-001", "scara-one-via/pi2/1")]
    rows = results["ranking"]["scara-one-via"]["pi2"]
    assert all(r["runs"] == 1 and r["failed"] == 1 for r in rows)
    assert results["ranking"]["scara-one-via"]["pi2_cma"] == \
        reference[1]["ranking"]["scara-one-via"]["pi2_cma"]
    _, md = sweeps.write_sweep(results, tmp_path)
    text = md.read_text()
    assert "## Failed runs (2)" in text and "injected failure of scara-one-via/pi2/1" in text
    assert (tmp_path / "runs" / "config-001" / "scara-one-via" / "pi2" /
            "repeat-001.failed.json").exists()


def test_random_search_is_reproducible_and_within_bounds():
    text = SMALL.replace('[grid]\nexploration_scale = [0.5, 2.0]', """search_marker""")
    text = text.replace("search_marker", """[random]
exploration_scale = { min = 0.1, max = 10.0, log = true }
n_elites = { min = 2, max = 6, integer = true }
kcca_width = { choices = [0.5, 1.0] }
""").replace('iterations = 3', 'iterations = 3\nsearch = "random"\nsamples = 6\nsample_seed = 4')
    a, b = parse(text), parse(text)
    assert a.configurations == b.configurations and len(a.configurations) == 6
    for config in a.configurations:
        assert 0.1 <= config["exploration_scale"] <= 10.0
        assert isinstance(config["n_elites"], int) and 2 <= config["n_elites"] <= 6
        assert config["kcca_width"] in (0.5, 1.0) and config["n_rollouts"] == 8
    assert parse(text.replace("sample_seed = 4", "sample_seed = 5")).configurations != \
        a.configurations


# SMALL's lines: 2 format, 3 format_version, 5 tasks, 6 algorithms, 7 seeds, 8 iterations,
# 10 [fixed], 11 n_rollouts, 13 [grid], 14 exploration_scale; an inserted line shifts the rest.
@pytest.mark.parametrize("change, line, message", [
    (("format_version = 1", "format_version = 2"), 3, "format_version 2 is not supported"),
    (('format = "pi2kcca.sweep"', 'format = "other"'), 2, "format must be \"pi2kcca.sweep\""),
    (("seeds = 2", "seeds = 2\nrepeats = 3"), 8, "unknown key 'repeats'"),
    (("[grid]", "[grid]\nsharpnes = [1.0]"), 14, "unknown optimiser option 'sharpnes' in [grid]"),
    (("n_rollouts = 8", "n_rolouts = 8"), 11, "unknown optimiser option 'n_rolouts' in [fixed]"),
    (("n_rollouts = 8", "n_rollouts = -3"), 11, "bad optimiser option"),
    (("seeds = 2", "seeds = 0"), 7, "'seeds' must be >= 1"),
    (("seeds = 2", "seeds = \"two\""), 7, "'seeds' must be a whole number"),
    (('"scara-one-via"', '"no-such-task"'), 5, "unknown task 'no-such-task'"),
    (('"pi2_cma"]', '"pi3"]'), 6, "unknown algorithm 'pi3'"),
    (("iterations = 3", "iterations = 3\nsamples = 3"), 9,
     "'samples' is for search = \"random\" only"),
    (("[0.5, 2.0]", "[]"), 14, "[grid] exploration_scale must be a non-empty list"),
    (("[0.5, 2.0]", "0.5"), 14, "[grid] exploration_scale must be a non-empty list"),
    (("[0.5, 2.0]", "[-1.0]"), 14, "exploration_scale must be a number > 0"),
    (("[fixed]", "[fixed]\nexploration_scale = 1.0"), 11, "both fixed and searched"),
    (("[grid]", "[grid]\nexploration = [1.0]"), 14, "exploration or exploration_scale, not both"),
    (("seeds = 2", "seeds = 2 2"), 7, "not valid TOML"),
    (("[grid]", "[grid]\nn_elites = [100]"), 14, "bad optimiser option"),
    (("[fixed]\nn_rollouts = 8", "fixed.n_rollouts = 0"), 10, "bad optimiser option"),
])
def test_sweep_file_errors_are_one_line_with_the_line_number(change, line, message):
    # Sweep-file errors start with "<file>:<line>:" as task-file errors do (issue 16, item 14).
    with pytest.raises(sweeps.SweepError) as caught:
        parse(SMALL.replace(*change))
    text = str(caught.value)
    assert text.startswith(f"test.toml:{line}: ") and message in text and "\n" not in text, text


def test_random_space_errors_are_one_line():
    text = SMALL.replace("[grid]\nexploration_scale = [0.5, 2.0]",
                         "[random]\nexploration_scale = { min = 1.0, max = 2.0, step = 1 }")
    text = text.replace("iterations = 3", 'iterations = 3\nsearch = "random"')
    with pytest.raises(sweeps.SweepError, match=r"\[random\] exploration_scale: unknown key "
                       "'step'"):
        parse(text)
    with pytest.raises(sweeps.SweepError, match=r"\[grid\] is given but search = \"random\""):
        parse(text.replace("[random]", "[grid]"))


def test_the_tuning_protocol_is_a_shipped_sweep():
    """data/sweeps/tuning-protocol.toml performs exactly the tuning runs of comparison.py: the
    same grid, seeds, tasks and algorithms, so the same RunSpecs."""
    assert "tuning-protocol" in sweeps.packaged_sweeps()
    sweep = sweeps.load_sweep("tuning-protocol")
    assert [c["exploration_scale"] for c in sweep.configurations] == list(comparison.SCALES)
    assert sweep.seeds == comparison.TUNING_SEEDS
    assert sweep.base_seed == comparison.TUNING_BASE_SEED
    assert [s.name for s in sweep.tasks] == default_tasks()
    assert sweep.algorithms == list(ALGORITHMS)
    ours = {spec for spec, _, _ in sweep.jobs(Path("out"))}
    theirs = set()
    for source in sweep.tasks:
        task = task_of(source)
        for a in ALGORITHMS:
            for s in comparison.SCALES:
                for r in range(comparison.TUNING_SEEDS):
                    theirs.add(comparison._spec(source, a, r, comparison.TUNING_BASE_SEED,
                                                task.iterations,
                                                {"exploration": task.exploration * s}))
    assert ours == theirs and len(ours) == 600  # 5 values x 6 tasks x 4 algorithms x 5 seeds


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "pi2kcca", "sweep", *args],
                          capture_output=True, text=True, timeout=120)


def test_cli_sweep_writes_the_report_and_resumes(reference, tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    out = run_cli(str(path), "--workers", "2", "--output", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    results = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert comparable(results) | {"sweep": None} == comparable(reference[1]) | {"sweep": None}
    text = (tmp_path / "out" / "sweep.md").read_text()
    assert "## scara-one-via, PI2-CMA" in text and "| 1 | config-00" in text
    assert "scara-one-via PI2: best config-00" in out.stdout
    out = run_cli(str(path), "--output", str(tmp_path / "out"), "--resume", "--jsonl")
    assert out.returncode == 0, out.stderr
    events = [json.loads(line) for line in out.stdout.splitlines()]
    assert events[0]["event"] == "start" and events[0]["reused"] == 8


def test_cli_sweep_errors_are_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(SMALL.replace("seeds = 2", "seeds = 2\nrepeats = 3"))
    out = run_cli(str(path))
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "unknown key 'repeats'" in out.stderr
    out = run_cli(str(tmp_path / "missing.toml"))
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "cannot read the sweep file" in out.stderr and "tuning-protocol" in out.stderr
    # A task file given for a sweep file is named as such, not by its first "unknown key".
    task = tmp_path / "my-task.toml"
    task.write_text(pi2kcca.preset_toml("scara-one-via"))
    out = run_cli(str(task))
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "my-task.toml:4: this is a task file" in out.stderr and "pi2kcca run" in out.stderr


def test_a_huge_grid_is_refused_at_once_naming_the_cap_and_the_count(tmp_path):
    # A 1000 x 1000 [grid] wrote and printed nothing for more than 120 s (issue 27): the
    # number of configurations is capped, like the sizes of task files.
    values = ", ".join(f"{0.1 + 0.001 * i:.3f}" for i in range(1000))
    text = SMALL.replace("exploration_scale = [0.5, 2.0]",
                         f"exploration_scale = [{values}]\nsharpness = [{values}]")
    started = time.monotonic()
    with pytest.raises(sweeps.SweepError) as error:
        parse(text)
    assert time.monotonic() - started < 10
    assert str(error.value) == (
        "test.toml:14: [grid] has 1,000,000 points (1000 exploration_scale x 1000 sharpness), "
        "more than the 1,000 configurations a sweep may have; use fewer values, or search = "
        "\"random\" with samples")
    with pytest.raises(sweeps.SweepError, match=r"'samples' must be in \[1, 1,000\] \(the "
                                                r"configurations a sweep may have\), got 1,001"):
        parse(SMALL.replace("[grid]\nexploration_scale = [0.5, 2.0]",
                            "[random]\nexploration_scale = { min = 0.5, max = 2.0 }")
              .replace('name = "small"', 'name = "small"\nsearch = "random"\nsamples = 1001'))
    # The cap itself is allowed.
    at_cap = SMALL.replace("exploration_scale = [0.5, 2.0]",
                           f"exploration_scale = [{', '.join(values.split(', ')[:500])}]\n"
                           "sharpness = [5.0, 10.0]")
    assert len(parse(at_cap.replace('algorithms = ["pi2", "pi2_cma"]',
                                    'algorithms = ["pi2"]')).configurations) == 1000


def test_a_large_sweep_says_what_it_checks_before_it_does(tmp_path):
    # The long part of reading a large sweep (every configuration checked on every task and
    # algorithm) is announced first; here the last configuration is refused after it.
    values = ", ".join(str(3 + i % 5) for i in range(999)) + ", 1000"
    path = tmp_path / "large.toml"
    path.write_text(SMALL.replace("exploration_scale = [0.5, 2.0]", f"n_elites = [{values}]")
                    .replace("[fixed]\nn_rollouts = 8\n", ""))
    out = subprocess.run([sys.executable, "-m", "pi2kcca", "sweep", str(path), "--output",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.splitlines()
    assert lines[0] == ("pi2kcca sweep: checking 1000 configurations on 1 task x 2 algorithms "
                        "(about 4 s)"), lines
    assert len(lines) == 2 and "n_elites" in lines[1] and "1000" in lines[1], lines
