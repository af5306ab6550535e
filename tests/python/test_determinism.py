"""Determinism: the same seed gives bit-identical results

- across runs: the same plan in this process twice, and in another process with another
  PYTHONHASHSEED (so that nothing depends on hash order or on what a process did before);
- across worker counts: 1 and 2 local worker processes, for `reproduce` and for a sweep;
- across entry points: the standalone C++ demo binary (`pi2kcca_demo --output DIR`, the C++
  core alone) writes the run folder of `pi2kcca run`: its run.json is a valid run record equal
  to the Python API's key by key (but the command line), every float to the last bit, and its
  dmp.json, trajectory.csv and trajectory.json are the command line's byte for byte;
  `pi2kcca animate` takes the folder. The same holds on a gap task (an actual robot beside the
  model, a warm start): the demo's roll-outs, costs, success and final errors are the actual
  robot's, as the Python run's are.

The demo binary is $PI2KCCA_DEMO (scripts/test.sh sets it to .venv/bin/pi2kcca_demo, built with
the module); without it, the test builds the demo into $PI2KCCA_DEMO_BUILD_DIR (default
build/cpp) itself.
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pi2kcca
import pytest
from pi2kcca import executors, experiment
from pi2kcca import sweep as sweeps
from pi2kcca.plan import RunSpec, make_plan
from pi2kcca.results import load_results
from pi2kcca.records import RUN_FORMAT_VERSION, RunRecord
from pi2kcca.runs import execute_run, read_run_record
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
    $PI2KCCA_DEMO_BUILD_DIR (default build/cpp, the plain CMake build)."""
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
             iterations: int, *extra: str) -> tuple[dict, Path]:
    """The demo's run folder (--output DIR) and its record, read as the package reads a stored
    run: runs.read_run_record, which is None unless the record passes runs.validate_run."""
    folder = tmp_path / f"demo-{Path(task).stem}-{algorithm}-{seed}"
    out = subprocess.run([str(demo), task, "--algorithm", algorithm, "--seed", str(seed),
                          "--iterations", str(iterations), *extra, "--output", str(folder)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert f"wrote run.json, dmp.json, trajectory.csv, trajectory.json to {folder}/" in out.stdout
    assert read_run_record(folder / "run.json") is not None, (
        "the demo's run.json is not a valid run record")
    # Compared as JSON, key by key and type by type (int against float, bool against int).
    return json.loads((folder / "run.json").read_text()), folder


# What the demo's record holds beside execute_run's: the command line, which `pi2kcca run`
# adds too (with its own program and arguments), and `pi2kcca run`'s wall time, which the demo
# does not record. Every other key is compared, whole.
NOT_COMPARED = ("command", "wall_time_s")


STALE = ("; if the demo binary and the installed pi2kcca module were not built from the same "
         "C++ sources, rebuild both (scripts/test.sh does)")


def assert_identical(cpp, python, where: str) -> None:
    """The same JSON value: the same types (a float is not an int, True is not 1) and floats
    equal to the last bit (the sign of a zero included)."""
    assert type(cpp) is type(python), f"{where}: {type(cpp).__name__} against " \
                                      f"{type(python).__name__}" + STALE
    if isinstance(cpp, dict):
        assert set(cpp) == set(python), f"{where}: keys {sorted(set(cpp) ^ set(python))} differ"
        for key in python:
            assert_identical(cpp[key], python[key], f"{where}.{key}")
    elif isinstance(cpp, list):
        assert len(cpp) == len(python), f"{where}: {len(cpp)} values, not {len(python)}"
        for i, (a, b) in enumerate(zip(cpp, python)):
            assert_identical(a, b, f"{where}[{i}]")
    elif isinstance(cpp, float):
        assert struct.pack("<d", cpp) == struct.pack("<d", python), \
            f"{where}: {cpp!r} against {python!r}" + STALE
    else:
        assert cpp == python, f"{where}: {cpp!r} against {python!r}" + STALE


def assert_same_run(cpp: dict, python) -> None:
    """The demo's record is the Python one (a RunRecord or its JSON), key by key and bit for
    bit, but NOT_COMPARED."""
    if isinstance(python, RunRecord):
        python = python.to_json()
    assert cpp["format"] == "pi2kcca.run" and cpp["format_version"] == RUN_FORMAT_VERSION == 2
    assert cpp["command"].startswith("pi2kcca_demo ")
    assert set(cpp) - set(NOT_COMPARED) == set(python) - set(NOT_COMPARED)
    for key in python:
        if key not in NOT_COMPARED:
            assert_identical(cpp[key], python[key], key)
    # The comparison is not vacuous: a whole curve of distinct, finite values.
    curve = cpp["learning_curve"]
    assert len(curve) == cpp["iterations"] + 1 and len(set(curve)) > 1
    assert all(isinstance(c, float) for c in curve)


@pytest.mark.parametrize("task", TASKS + ["scara-two-via"])
def test_the_cpp_demo_and_the_python_api_give_the_same_bits(demo, tmp_path, task):
    for algorithm in ALGORITHMS:
        seed, iterations = 3 + ALGORITHMS.index(algorithm), 15
        cpp, _ = demo_run(demo, tmp_path, task, algorithm, seed, iterations)
        assert cpp["pi2kcca_version"] == pi2kcca.__version__
        spec = RunSpec(resolve_task(task), algorithm, 0, seed, iterations, (), ())
        assert_same_run(cpp, execute_run(spec))


@pytest.mark.parametrize("algorithm", ["pi2_cma", "pi2_cma_kcca"])
def test_the_demos_paper_update_is_pythons(demo, tmp_path, algorithm):
    # --paper-update (Eq. (4) for every mean) against the elitist default: both the record of
    # `pi2kcca run --paper-update`'s options, and different runs.
    paper, _ = demo_run(demo, tmp_path, "scara-two-via-task", algorithm, 5, 40, "--paper-update")
    assert paper["option_overrides"] == {"mean_acceptance": "always"}
    spec = RunSpec(resolve_task("scara-two-via-task"), algorithm, 0, 5, 40,
                   (("mean_acceptance", "always"),), ())
    assert_same_run(paper, execute_run(spec))
    (tmp_path / "d").mkdir()
    default, _ = demo_run(demo, tmp_path / "d", "scara-two-via-task", algorithm, 5, 40)
    assert default["options"]["mean_acceptance"] == "elitist_update"
    assert default["learning_curve"] != paper["learning_curve"]


def test_the_demo_records_its_exploration_and_a_task_file_as_python_does(demo, tmp_path):
    # A task file with Windows line ends, named apart from the preset: task_sha256 is of the
    # text as Python reads it (universal newlines), not of the file's bytes.
    text = pi2kcca.preset_toml("scara-one-via").replace('name = "scara-one-via"',
                                                        'name = "crlf-copy"')
    assert 'name = "crlf-copy"' in text
    path = tmp_path / "crlf-copy.toml"
    path.write_bytes(text.replace("\n", "\r\n").encode())
    cpp, _ = demo_run(demo, tmp_path, str(path), "pi2_cma_kcca", 11, 8, "--exploration", "250")
    source = resolve_task(str(path))
    assert cpp["task"] == "crlf-copy"
    assert cpp["task_sha256"] == source.sha256 != hashlib.sha256(path.read_bytes()).hexdigest()
    assert cpp["option_overrides"] == {"exploration": 250.0}
    spec = RunSpec(source, "pi2_cma_kcca", 0, 11, 8, (("exploration", 250.0),), ())
    assert_same_run(cpp, execute_run(spec))


def test_the_cpp_demo_writes_the_run_folder_of_the_command_line(demo, tmp_path):
    cpp, folder = demo_run(demo, tmp_path, "scara-two-via", "pi2_cma_kcca", 7, 25)
    out = subprocess.run([sys.executable, "-m", "pi2kcca", "run", "scara-two-via", "--algorithm",
                          "pi2_cma_kcca", "--seed", "7", "--iterations", "25", "--no-figures",
                          "--output", str(tmp_path / "run"), "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    python = json.loads((tmp_path / "run" / "run.json").read_text())
    assert_same_run(cpp, python)
    # The policy files are export_policy's, byte for byte (the same DMP writer; Python's repr
    # of every float).
    for name in ("dmp.json", "trajectory.csv", "trajectory.json"):
        assert (folder / name).read_bytes() == (tmp_path / "run" / name).read_bytes(), name
    # The record writes every number with 17 significant digits: it reads back exactly.
    text = (folder / "run.json").read_text()
    assert all(format(c, ".17g") in text for c in cpp["learning_curve"])
    assert cpp["command"] == (f"pi2kcca_demo scara-two-via --algorithm pi2_cma_kcca --seed 7 "
                              f"--iterations 25 --output {shlex.quote(str(folder))}")
    # `pi2kcca animate` takes the demo's folder (and finds the preset by its task_sha256).
    out = subprocess.run([sys.executable, "-m", "pi2kcca", "animate", str(folder), "--fps", "2"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert (folder / "animation.gif").stat().st_size > 0
    assert "frames at 2 fps" in out.stdout


def test_a_json_output_is_the_run_record_alone(demo, tmp_path):
    # The demo's first --output form: a file name ending in .json gets the record only.
    path = tmp_path / "out" / "run.json"
    path.parent.mkdir()
    out = subprocess.run([str(demo), "sawyer-one-via", "--algorithm", "pi2", "--iterations", "4",
                          "--output", str(path)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in path.parent.iterdir()) == ["run.json"]
    assert read_run_record(path) is not None
    cpp = json.loads(path.read_text())
    spec = RunSpec(resolve_task("sawyer-one-via"), "pi2", 0, 0, 4, (), ())
    assert_same_run(cpp, execute_run(spec))


def test_an_output_folder_that_cannot_be_written_fails_before_the_run(demo, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    out = subprocess.run([str(demo), "--iterations", "1000000", "--output",
                          str(blocker / "run")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.startswith(f"pi2kcca_demo: cannot write to the output folder {blocker}/run")
    assert "iteration" not in out.stdout


# --- Gap tasks and warm starts: the actual robot, the start ----------------------------------

GAP = "sawyer-one-via-gap"


@pytest.mark.parametrize(("task", "algorithm", "start"), [
    (GAP, "pi2_cma_kcca", None),            # the file's warm start ("model"), on the robot
    (GAP, "pi2", "demonstration"),          # on the robot from the demonstration
    ("scara-two-via-gap", "pi2_cma", "kinematic"),
    ("sawyer-one-via-task", "pi2_kcca", "model"),  # a warm start on the model (no gap)
])
def test_the_demo_runs_gap_tasks_and_warm_starts_as_python_does(demo, tmp_path, task,
                                                                   algorithm, start):
    seed, iterations = 4, 6
    extra = () if start is None else ("--warm-start", start)
    cpp, _ = demo_run(demo, tmp_path, task, algorithm, seed, iterations, *extra)
    python = execute_run(RunSpec(resolve_task(task), algorithm, 0, seed, iterations, (), (),
                                 start))
    gap = task.endswith("-gap")
    # Not vacuous: the Python run is the robot's (or the model's) from the start asked for.
    assert python.evaluator == ("robot" if gap else "model")
    assert python.start == (None if start == "demonstration" else start or "model")
    assert python.robot_seed == (seed if gap else None)
    assert_same_run(cpp, python)


def test_the_demos_errors_on_a_gap_task_are_the_actual_robots(demo, tmp_path):
    seed = 3
    cpp, folder = demo_run(demo, tmp_path, GAP, "pi2_cma", seed, 4)
    task = pi2kcca.load_task(GAP)
    weights = np.array(cpp["final_weights"])
    robot = task.actual_robot(seed).tip_errors(weights)
    model = task.tip_errors(weights)
    # The robot misses by millimetres where the model's optimum is on the via point: the two
    # differ by far more than the 3 decimals printed.
    assert abs(robot.via_mm[0] - model.via_mm[0]) > 0.5
    assert cpp["via_errors_mm"] == list(robot.via_mm)
    assert cpp["end_error_mm"] == robot.end_mm
    assert cpp["success"]["max_via_error_curve_mm"][-1] == robot.via_mm[0]
    assert cpp["success"]["at_end"] == robot.within_tolerances
    assert cpp["measured"] == {"model_via_errors_mm": list(model.via_mm),
                               "model_end_error_mm": model.end_mm}
    # Its costs are the robot's: J of the final mean with the robot's cost, not the model's.
    movement = task.dmp.rollout(task.grid, weights)
    on_robot = float(np.sum(task.actual_robot(seed).cost.evaluate(movement)))
    assert cpp["final_cost"] == pytest.approx(on_robot, rel=1e-12)
    assert cpp["final_cost"] != pytest.approx(float(np.sum(task.cost.evaluate(movement))),
                                              rel=1e-6)
    # What it prints is the robot's, the model's beside it.
    out = subprocess.run([str(demo), GAP, "--algorithm", "pi2_cma", "--seed", str(seed),
                          "--iterations", "4"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert (f"via point 1 at 1.2 s: Cartesian error {robot.via_mm[0]:.3f} mm on the robot "
            f"({model.via_mm[0]:.3f} mm on the model)") in out.stdout
    assert f"drawn from seed {seed};" in out.stdout


def test_the_demo_writes_the_run_folder_of_the_command_line_on_a_gap_task(demo, tmp_path):
    args = ["--algorithm", "pi2_cma_kcca", "--seed", "6", "--iterations", "5",
            "--warm-start", "kinematic"]
    cpp, folder = demo_run(demo, tmp_path, GAP, "pi2_cma_kcca", 6, 5, "--warm-start",
                           "kinematic")
    out = subprocess.run([sys.executable, "-m", "pi2kcca", "run", GAP, *args, "--no-figures",
                          "--output", str(tmp_path / "run"), "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    python = json.loads((tmp_path / "run" / "run.json").read_text())
    assert python["evaluator"] == "robot" and python["start"] == "kinematic"
    assert python["robot_seed"] == 6
    assert_same_run(cpp, python)
    for name in ("dmp.json", "trajectory.csv", "trajectory.json"):
        assert (folder / name).read_bytes() == (tmp_path / "run" / name).read_bytes(), name
