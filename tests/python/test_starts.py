"""Where a run starts (pi2kcca.starts, issue 25 item 2): from the demonstration by default (the
paper's presets unchanged: no `start` in their settings or records), or from a warm start that
the run loop computes once and starts the optimiser's mean at."""

from __future__ import annotations

import numpy as np
import pytest

import pi2kcca
from pi2kcca import cli
from pi2kcca.errors import ExperimentError
from pi2kcca.plan import RunSpec, make_plan
from pi2kcca.records import read_run_record
from pi2kcca.runs import run
from pi2kcca.starts import start_weights, warm_start
from pi2kcca.task_files import resolve_task, task_of


def spec(task="scara-one-via-task", start=None, iterations=2, algorithm="pi2_cma"):
    return RunSpec(resolve_task(task), algorithm, 0, 5, iterations, (), (0,), start)


def test_the_demonstration_start_is_the_papers_and_records_nothing_new():
    record = run(spec("scara-one-via"))
    task = task_of(resolve_task("scara-one-via"))
    assert record.start is None and "start" not in record.to_json()
    assert "start" not in spec("scara-one-via").settings()
    np.testing.assert_array_equal(record.snapshots["0"], task.dmp.weights)
    assert start_weights(task) == ("demonstration", None)


@pytest.mark.parametrize("method", ["model", "kinematic"])
def test_a_warm_start_is_where_the_mean_starts(method):
    task = task_of(resolve_task("scara-one-via-task"))
    solved = warm_start(task, method)
    assert warm_start(task, method) is solved  # computed once per task and process
    record = run(spec(start=method))
    assert record.start == method and record.settings()["start"] == method
    np.testing.assert_array_equal(record.snapshots["0"], solved.weights)
    # J of the start, as the warm start measured it (the run measures it with its roll-outs).
    assert record.learning_curve[0] == pytest.approx(solved.cost, rel=1e-12)
    assert record.learning_curve[0] < task.cost.total(task.dmp.rollout(task.grid))


def test_the_model_warm_start_succeeds_with_no_roll_out_on_a_task_that_matches_its_model():
    # sawyer-one-via-task: the model's optimum passes the via point (0.001 mm measured), so
    # the mean meets the tolerances before the first update: 0 roll-outs to success.
    record = run(spec("sawyer-one-via-task", start="model", iterations=1))
    assert record.success.first_iteration == 0 and record.success.rollouts_to_success == 0
    assert record.success.max_via_error_curve_mm[0] < 0.01


def test_a_plan_starts_every_run_where_it_is_told_and_resume_compares_it(tmp_path):
    plan = make_plan(tasks=["scara-one-via-task"], algorithms=["pi2"], repeats=1,
                     iterations=2, start="kinematic")
    assert plan.describe()["start"] == "kinematic"
    assert all(s.settings()["start"] == "kinematic" for s in plan.runs())
    with pytest.raises(ExperimentError, match="the start must be one of demonstration, model, "
                                              "kinematic, got 'ik'"):
        make_plan(tasks=["scara-one-via-task"], start="ik")
    out = tmp_path / "r"
    args = ["reproduce", "--tasks", "scara-one-via-task", "--algorithms", "pi2", "--repeats",
            "1", "--iterations", "2", "--workers", "1", "-o", str(out)]
    assert cli.main([*args, "--warm-start", "kinematic"]) == 0
    stored = read_run_record(out / "runs" / "scara-one-via-task" / "pi2" / "repeat-000.json")
    assert stored.start == "kinematic"
    # Resuming with another start is refused rather than mixed in.
    assert cli.main([*args, "--resume"]) == 2


def test_run_on_the_command_line_says_where_it_starts(tmp_path, capsys):
    assert cli.main(["run", "scara-one-via-task", "--iterations", "1", "--warm-start", "model",
                     "-o", str(tmp_path), "--no-figures"]) == 0
    assert "from the model warm start" in capsys.readouterr().out
    assert read_run_record(tmp_path / "run.json").start == "model"
