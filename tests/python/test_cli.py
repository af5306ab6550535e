"""The command line: the main job and its error paths."""

import json
import re
import subprocess
import sys

import pytest

import pi2kcca


def run(*args):
    return subprocess.run([sys.executable, "-m", "pi2kcca", *args], capture_output=True,
                          text=True, timeout=300)


def test_fit_reports_the_reproduction_error(tmp_path):
    out = run("fit", "--save", str(tmp_path / "dmp.json"))
    assert out.returncode == 0, out.stderr
    assert "joint 1: RMS error" in out.stdout and "still joint" in out.stdout
    assert (tmp_path / "dmp.json").exists()


def test_user_errors_are_one_line_and_non_zero(tmp_path):
    out = run("fit", "--dt", "0")
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "dt must be > 0" in out.stderr
    out = run("fit", "--csv", str(tmp_path / "missing.csv"))
    assert out.returncode == 2 and "cannot open" in out.stderr
    assert "Traceback" not in out.stderr


# --- tasks, run, reproduce --------------------------------------------------------------------

PRESETS = ["sawyer-one-via", "scara-one-via", "scara-two-via"]


def one_line_error(out):
    """A user mistake: non-zero exit, exactly one line on stderr, no traceback."""
    assert out.returncode != 0
    assert out.stderr.count("\n") == 1 and out.stderr.startswith("pi2kcca"), out.stderr
    assert "Traceback" not in out.stderr
    return out.stderr


def test_python_m_and_help_list_the_commands():
    out = run("--help")
    assert out.returncode == 0
    for command in ("reproduce", "run", "tasks", "report", "fit"):
        assert command in out.stdout


def test_tasks_lists_the_presets_with_a_description():
    out = run("tasks")
    assert out.returncode == 0, out.stderr
    for name in PRESETS:
        line = next(line for line in out.stdout.splitlines() if line.startswith(name))
        assert pi2kcca.load_task(name).description in line


def test_tasks_show_prints_the_toml_as_shipped():
    out = run("tasks", "show", "scara-two-via")
    assert out.returncode == 0, out.stderr
    assert out.stdout == pi2kcca.preset_toml("scara-two-via")
    assert pi2kcca.Task.from_toml(out.stdout).name == "scara-two-via"


def test_run_prints_the_learning_curve_and_writes_the_policy(tmp_path):
    out = run("run", "scara-one-via", "--algorithm", "pi2_cma", "--iterations", "4",
              "--seed", "3", "--output", str(tmp_path))
    assert out.returncode == 0, out.stderr
    lines = [line for line in out.stdout.splitlines() if line.strip().startswith("iteration")]
    assert [line.split()[1] for line in lines] == ["0", "1", "2", "3", "4"]
    for name in ("run.json", "dmp.json", "trajectory.csv", "trajectory.json",
                 "learning-curve.png", "joints.png", "end-effector.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["seed"] == 3 and record["algorithm"] == "pi2_cma"
    printed = float(lines[-1].split("J = ")[1].split()[0])
    assert printed == pytest.approx(record["final_cost"], rel=1e-6)
    assert f"via-point errors {record['via_errors_mm'][0]:.3f} mm" in out.stdout
    # The same seed gives the same run, also through the Python API.
    task = pi2kcca.load_task("scara-one-via")
    opt = pi2kcca.Optimizer(task.dmp, task.cost, algorithm="pi2_cma", seed=3,
                            exploration=task.exploration)
    opt.run(4)
    assert opt.evaluate_mean() == record["final_cost"]


def test_run_takes_every_optimiser_option_as_a_flag(tmp_path):
    out = run("run", "--help")
    assert out.returncode == 0
    from pi2kcca.plan import optimizer_option_defaults
    for name in optimizer_option_defaults():
        if name != "initial_covariances":  # (D, M, M) arrays: Python API only
            assert "--" + name.rstrip("_").replace("_", "-") in out.stdout, name
    out = run("run", "scara-one-via", "--iterations", "2", "--n-rollouts", "6", "--n-elites",
              "4", "--exploration", "50", "--no-normalise-costs", "--lambda", "1e9",
              "--kcca-t-max", "0.1", "--control-cost", "1e-3", "--no-figures", "--jsonl",
              "--output", str(tmp_path))
    assert out.returncode == 0, out.stderr
    events = [json.loads(line) for line in out.stdout.splitlines()]
    assert [e["event"] for e in events] == ["start"] + ["iteration"] * 3 + ["done"]
    options = json.loads((tmp_path / "run.json").read_text())["options"]
    assert options["n_rollouts"] == 6 and options["n_elites"] == 4
    assert options["exploration"] == 50 and options["normalise_costs"] is False
    assert options["lambda_"] == 1e9 and options["kcca_t_max"] == 0.1
    assert options["control_cost"][0][0] == 1e-3 and options["control_cost"][0][1] == 0
    assert not (tmp_path / "joints.png").exists()


def test_run_accepts_a_task_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(pi2kcca.preset_toml("scara-one-via").replace("time = 1.8", "time = 2.0"))
    out = run("run", str(path), "--iterations", "2", "--no-figures", "-q",
              "--output", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith(str(tmp_path / "out"))


@pytest.mark.parametrize("args, expected", [
    (["run", "no-such-task"], "unknown task 'no-such-task'"),
    (["reproduce", "--tasks", "no-such-task"], "unknown task 'no-such-task'"),
    (["tasks", "show", "no-such-task"], "no-such-task"),
    (["reproduce", "--algorithms", "pi3"], "unknown algorithm 'pi3'"),
    (["reproduce", "--iterations", "0"], "expected a number >= 1, got 0"),
    (["reproduce", "--repeats", "many"], "expected a whole number, got 'many'"),
    (["reproduce", "--seed", "-1"], "seed"),
    (["reproduce", "--workers", "0"], "expected a number >= 1"),
    (["run", "scara-one-via", "--algorithm", "pi3"], "invalid choice: 'pi3'"),
    (["run", "scara-one-via", "--n-elites", "20"], "n_elites"),
    (["run", "scara-one-via", "--covariance-samples", "bogus"], "covariance_samples"),
    (["run", "scara-one-via", "--exploration", "-1"], "exploration"),
    (["run", "scara-one-via", "--sharpness", "sharp"], "expected a number, got 'sharp'"),
    (["reproduce", "--figure-iteration", "x"], "--figure-iteration"),
    (["report", "/no/such/results"], "cannot read results"),
])
def test_user_mistakes_are_one_line(args, expected):
    assert expected in one_line_error(run(*args))


def test_unreadable_task_files_are_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("format = \n")
    assert "bad.toml" in one_line_error(run("run", str(bad)))
    (tmp_path / "folder.toml").mkdir()
    assert "folder.toml" in one_line_error(run("run", str(tmp_path / "folder.toml")))


def test_an_unwritable_output_directory_is_one_line(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    message = one_line_error(run("reproduce", "--tasks", "scara-one-via", "--repeats", "1",
                                 "--iterations", "1", "--output", str(blocker / "results")))
    assert "cannot write to the output directory" in message
    message = one_line_error(run("run", "scara-one-via", "--iterations", "1", "--output",
                                 str(blocker)))
    assert "cannot write to the output directory" in message


def test_run_max_rollouts_is_a_budget_and_until_success_stops_at_the_first_success(tmp_path):
    # 55 roll-outs at K = 10 are 5 iterations; with --iterations 3, the fewer.
    out = run("run", "scara-one-via", "-a", "pi2", "--max-rollouts", "55", "--no-figures",
              "--quiet", "--output", str(tmp_path / "budget"))
    assert out.returncode == 0, out.stderr
    record = json.loads((tmp_path / "budget" / "run.json").read_text())
    assert record["iterations"] == 5 and len(record["learning_curve"]) == 6
    out = run("run", "scara-one-via", "-a", "pi2", "--max-rollouts", "55", "--iterations", "3",
              "--n-rollouts", "5", "--no-figures", "--quiet", "--output", str(tmp_path / "b2"))
    assert out.returncode == 0, out.stderr
    assert json.loads((tmp_path / "b2" / "run.json").read_text())["iterations"] == 3
    # PI^2-CMA on scara-one-via meets the tolerances within about ten iterations (every
    # repeat of reproduce does): the run stops there, and says so in its record and events.
    out = run("run", "scara-one-via", "-a", "pi2_cma", "--until-success", "--no-figures",
              "--jsonl", "--output", str(tmp_path / "success"))
    assert out.returncode == 0, out.stderr
    record = json.loads((tmp_path / "success" / "run.json").read_text())
    first = record["success"]["first_iteration"]
    assert first is not None and record["stopped_at_success"] == first < 80
    assert len(record["learning_curve"]) == first + 1 and record["success"]["at_end"]
    events = [json.loads(line) for line in out.stdout.splitlines()]
    assert events[0]["event"] == "start" and events[0]["until_success"] is True
    assert events[-1]["event"] == "done" and events[-1]["stopped_at_success"] == first
    # A budget smaller than one iteration is refused in one line.
    out = run("run", "scara-one-via", "--max-rollouts", "9", "--output", str(tmp_path / "x"))
    assert out.returncode == 2
    assert one_line_error(out) == ("pi2kcca: error: --max-rollouts 9 is less than one "
                                   "iteration's 10 roll-outs (n_rollouts)\n")


@pytest.mark.parametrize("name", ["../../../../escape-test", "a/b"])
def test_a_task_name_cannot_leave_or_nest_the_output_folder(tmp_path, monkeypatch, capsys,
                                                            name):
    # `pi2kcca run task.toml` wrote ../escape-test-pi2/ above the working folder, and "a/b"
    # nested folders (issue 27): the name is refused when the file is read, and nothing is
    # written anywhere.
    from pi2kcca import cli

    work = tmp_path / "deep" / "er" / "still" / "work"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    path = work / "task.toml"
    path.write_text(pi2kcca.preset_toml("scara-one-via").replace(
        'name = "scara-one-via"', f'name = "{name}"'))
    assert cli.main(["run", str(path), "--iterations", "1", "--no-figures"]) == 2
    assert capsys.readouterr().err == (
        f'pi2kcca: error: {path}:6: name "{name}" is not a valid task name: expected 1 to 100 '
        "characters, each a letter (a-z, A-Z), a digit, '-', '_' or '.', not starting with "
        "'.'\n")
    assert sorted(p.name for p in tmp_path.rglob("*")) == sorted(
        ["deep", "er", "still", "work", "task.toml"])


def test_run_says_nothing_for_a_missing_description_and_fit_gives_units(tmp_path):
    # Issue 27 item 15: a task without a description printed "()", and `fit` printed its errors
    # without units.
    path = tmp_path / "bare.toml"
    text = pi2kcca.preset_toml("scara-one-via")
    path.write_text("\n".join(line for line in text.splitlines()
                              if not line.startswith("description")) + "\n")
    out = run("run", str(path), "--iterations", "1", "--no-figures", "-o", str(tmp_path / "o"))
    assert out.returncode == 0, out.stderr
    assert "pi2kcca run: scara-one-via with " in out.stdout and "()" not in out.stdout
    fit = run("fit", "--task", "scara-one-via")
    assert fit.returncode == 0, fit.stderr
    assert re.search(r"joint 1: RMS error \S+ rad, max error \S+ rad", fit.stdout), fit.stdout
    bare = run("fit")
    assert "RMS error" in bare.stdout and " rad or m, max error" in bare.stdout, bare.stdout
