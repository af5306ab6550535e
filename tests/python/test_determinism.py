"""Determinism: the same seed gives bit-identical results

- across runs: the same plan in this process twice, and in another process with another
  PYTHONHASHSEED (so that nothing depends on hash order or on what a process did before);
- across worker counts: 1 and 2 local worker processes, for `reproduce` and for a sweep;
- across entry points: the standalone C++ demo binary (`pi2kcca_demo --output`, the C++ core
  alone) and the Python API and command line give the same learning curve, optimiser history,
  learned weights and Cartesian errors, compared as exact floats (both write JSON with
  round-trip precision).

The demo binary is $PI2KCCA_DEMO (scripts/test.sh builds build/cpp and sets it); without it,
the test builds the demo into $PI2KCCA_DEMO_BUILD_DIR (default build/cpp) itself.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pi2kcca
import pytest
from pi2kcca import executors, experiment
from pi2kcca import sweep as sweeps
from pi2kcca.plan import RunSpec, make_plan
from pi2kcca.results import load_results
from pi2kcca.runs import execute_run
from pi2kcca.task_files import resolve_task

REPO = Path(__file__).resolve().parents[2]
TASKS = ["scara-one-via", "sawyer-one-via"]
ALGORITHMS = ["pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca"]


def run_files(output: Path) -> dict[str, bytes]:
    return {p.relative_to(output).as_posix(): p.read_bytes()
            for p in sorted((output / "runs").rglob("*.json"))}


def small_plan():
    return make_plan(tasks=TASKS, algorithms=ALGORITHMS, repeats=2, iterations=12,
                     seed=2024)


def test_reproduce_is_bit_identical_across_runs_processes_and_worker_counts(tmp_path):
    plan = small_plan()
    one = experiment.run_experiment(plan, tmp_path / "one", workers=1)
    again = experiment.run_experiment(plan, tmp_path / "again", workers=1)
    # Another process, another hash seed, two worker processes.
    script = ("import sys; from pi2kcca import experiment, plan, results; "
              "p = plan.make_plan(tasks=sys.argv[2].split(','), "
              "algorithms=sys.argv[3].split(','), repeats=2, iterations=12, seed=2024); "
              "results.write_results(experiment.run_experiment(p, sys.argv[1], workers=2), "
              "sys.argv[1])")
    out = subprocess.run([sys.executable, "-c", script, str(tmp_path / "two"), ",".join(TASKS),
                          ",".join(ALGORITHMS)], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONHASHSEED": "12345"})
    assert out.returncode == 0, out.stderr
    two = load_results(tmp_path / "two")
    assert len(one["runs"]) == len(TASKS) * len(ALGORITHMS) * 2
    assert one == again
    # results.json of the other process, read back: exactly the numbers of this one.
    assert json.loads(json.dumps(one)) == two
    assert run_files(tmp_path / "one") == run_files(tmp_path / "again") == \
        run_files(tmp_path / "two")


SWEEP = """
format = "pi2kcca.sweep"
format_version = 1
name = "determinism"
search = "random"
samples = 3
sample_seed = 9
tasks = ["scara-two-via"]
algorithms = ["pi2_cma", "pi2_cma_kcca"]
seeds = 2
iterations = 10

[random]
exploration_scale = { min = 0.3, max = 3.0, log = true }
n_elites = { min = 4, max = 10, integer = true }
"""


def test_a_sweep_is_bit_identical_across_runs_and_worker_counts(tmp_path):
    results = {}
    for name, workers in (("one", 1), ("two", 2), ("again", 1)):
        sweep = sweeps.parse_sweep(SWEEP, "determinism.toml")
        results[name] = sweeps.run_sweep(sweep, tmp_path / name,
                                         executors.LocalExecutor(workers))
    assert results["one"] == results["two"] == results["again"]
    assert run_files(tmp_path / "one") == run_files(tmp_path / "two") == \
        run_files(tmp_path / "again")


# --- The C++ demo binary against the Python API and command line ------------------------------


def demo_binary() -> Path:
    """$PI2KCCA_DEMO, or the demo built (incrementally: a no-op when it is up to date) in
    $PI2KCCA_DEMO_BUILD_DIR (default build/cpp, where scripts/test.sh builds it)."""
    given = os.environ.get("PI2KCCA_DEMO")
    if given:
        path = Path(given)
        assert path.is_file(), f"PI2KCCA_DEMO={given} does not exist"
        return path
    build = Path(os.environ.get("PI2KCCA_DEMO_BUILD_DIR", REPO / "build" / "cpp"))
    if not shutil.which("cmake"):
        pytest.skip("no demo binary: set PI2KCCA_DEMO, or install CMake to build it")
    if not (build / "CMakeCache.txt").exists():
        generator = ["-G", "Ninja"] if shutil.which("ninja") else []
        subprocess.run(["cmake", "-S", str(REPO), "-B", str(build), *generator,
                        "-DCMAKE_BUILD_TYPE=Release"], check=True, capture_output=True,
                       timeout=600)
    out = subprocess.run(["cmake", "--build", str(build), "--target", "pi2kcca_demo", "-j2"],
                         capture_output=True, text=True, timeout=1800)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return build / "cpp" / "pi2kcca_demo"


@pytest.fixture(scope="module")
def demo():
    return demo_binary()


def demo_run(demo: Path, tmp_path: Path, task: str, algorithm: str, seed: int,
             iterations: int) -> dict:
    path = tmp_path / f"demo-{task}-{algorithm}-{seed}.json"
    out = subprocess.run([str(demo), task, "--algorithm", algorithm, "--seed", str(seed),
                          "--iterations", str(iterations), "--output", str(path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(path.read_text())


COMPARED = ("initial_cost", "final_cost", "learning_curve", "final_weights", "via_errors_mm",
            "end_error_mm")


STALE = ("; if the demo binary and the installed pi2kcca module were not built from the same "
         "C++ sources, rebuild both (scripts/test.sh does)")


def assert_same_run(cpp: dict, python: dict) -> None:
    """Exact equality (floats with ==, i.e. to the last bit) of what both entry points record."""
    for key in COMPARED:
        assert cpp[key] == python[key], key + STALE
    assert set(cpp["history"]) <= set(python["history"])
    for key, values in cpp["history"].items():
        assert values == python["history"][key], f"history.{key}" + STALE
    # The comparison is not vacuous: a whole curve of distinct, finite values.
    curve = cpp["learning_curve"]
    assert len(curve) == cpp["iterations"] + 1 and len(set(curve)) > 1
    assert all(isinstance(c, float) for c in curve)


@pytest.mark.parametrize("task", TASKS + ["scara-two-via"])
def test_the_cpp_demo_and_the_python_api_give_the_same_bits(demo, tmp_path, task):
    for algorithm in ALGORITHMS:
        seed, iterations = 3 + ALGORITHMS.index(algorithm), 15
        cpp = demo_run(demo, tmp_path, task, algorithm, seed, iterations)
        assert cpp["pi2kcca_version"] == pi2kcca.__version__
        spec = RunSpec(resolve_task(task), algorithm, 0, seed, iterations, (), ())
        python = execute_run(spec).to_json()
        assert cpp["exploration"] == python["options"]["exploration"]
        assert_same_run(cpp, python)


def test_the_cpp_demo_and_the_command_line_give_the_same_bits(demo, tmp_path):
    cpp = demo_run(demo, tmp_path, "scara-two-via", "pi2_cma_kcca", 7, 25)
    out = subprocess.run([sys.executable, "-m", "pi2kcca", "run", "scara-two-via", "--algorithm",
                          "pi2_cma_kcca", "--seed", "7", "--iterations", "25", "--no-figures",
                          "--output", str(tmp_path / "run"), "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert_same_run(cpp, json.loads((tmp_path / "run" / "run.json").read_text()))
    # The demo's JSON writes every number with 17 significant digits: it reads back exactly.
    text = (tmp_path / "demo-scara-two-via-pi2_cma_kcca-7.json").read_text()
    assert all(format(c, ".17g") in text for c in cpp["learning_curve"])
