"""Step 7 of the comparison (pi2kcca.gap_comparison, issue 25 item 4): the gap presets taken by
``python -m pi2kcca.comparison --tasks``. The tuning by roll-outs to success on constructed
outcomes, the 0-roll-out row against the warm start executed independently on each robot, the
robots shared by every optimiser and by ``pi2kcca reproduce``, and the command line on a tiny
budget (few seeds and iterations)."""

import math

import numpy as np
import pytest

import pi2kcca
from pi2kcca import comparison, gap_comparison
from pi2kcca.gap_comparison import choose_exploration, summary, tuning_key
from pi2kcca.plan import make_plan
from pi2kcca.task_files import resolve_task

GAP = "scara-two-via-gap"


def runs(*rollouts, cost=1.0):
    """Outcomes (roll-outs to the first success, success at the end, reached, final cost): a
    run that reached success keeps it, one that never did has None."""
    return [(n, n is not None, n is not None, cost) for n in rollouts]


def test_a_summary_counts_reached_and_kept_apart_from_success_at_the_end():
    outcomes = [(40, True, True, 3.0), (20, False, True, 1.0), (None, False, False, 2.0),
                (60, True, True, 5.0)]
    s = summary(outcomes)
    # Roll-outs sorted: 20, 40, 60, inf -> median (40 + 60) / 2 = 50.
    assert s == {"median_rollouts": 50.0, "at_end": 2, "reached": 3, "kept": 2, "n": 4,
                 "median_cost": 2.5}
    # Fewer than half successful: no median.
    assert summary(runs(10, None, None))["median_rollouts"] is None


def test_the_tuning_keeps_the_fewest_roll_outs_to_success():
    tuning = {
        1.0: summary(runs(50, 70, None)),      # median 70
        2.0: summary(runs(60, 80, 90)),        # median 80, every run successful
        3.0: summary(runs(10, None, None, cost=0.01)),  # fastest run, lowest cost, no median
    }
    assert [tuning_key(tuning[v])[0] for v in (1.0, 2.0, 3.0)] == [70, 80, math.inf]
    assert choose_exploration(tuning) == 1.0
    # The same median roll-outs: the most successes at the end wins...
    tuning[4.0] = summary(runs(20, 70, 70))
    assert choose_exploration(tuning) == 4.0
    # ... and with those equal too, the lowest median final cost.
    tuning[5.0] = summary(runs(30, 70, 90, cost=0.5))
    assert choose_exploration(tuning) == 5.0
    # Where nothing succeeds, the lowest median final cost.
    assert choose_exploration({1.0: summary(runs(None, None, cost=2.0)),
                               2.0: summary(runs(None, None, cost=1.0))}) == 2.0
    # Not the value the paper presets' protocol would keep (the lowest median final cost).
    assert choose_exploration({1.0: summary(runs(30, 40, 50, cost=9.0)),
                               2.0: summary(runs(100, 200, 300, cost=1.0))}) == 1.0


def test_every_optimiser_and_start_meets_the_same_robots_those_of_reproduce():
    source = resolve_task(GAP)
    specs = [gap_comparison.gap_spec(source, o, s, 1.0, r, 0, 80)
             for o in ("pi2", "cma_es") for s in gap_comparison.STARTS for r in range(3)]
    robots = {(s.algorithm, s.start): [x.robot_seed for x in specs
                                       if (x.algorithm, x.start) == (s.algorithm, s.start)]
              for s in specs}
    assert len({tuple(v) for v in robots.values()}) == 1  # the same three robots for all
    plan = make_plan([GAP], ["pi2"], repeats=3)
    assert robots[("pi2", "model")] == [spec.robot_seed for spec in plan.runs()]
    assert gap_comparison.robot_seeds(GAP, 3) == robots[("pi2", "model")]
    # Each optimiser has its own seeds; tuning (base seed 1000) has other robots and seeds.
    assert specs[0].seed != specs[6].seed and specs[0].seed == specs[3].seed
    tuning = gap_comparison.gap_spec(source, "pi2", "model", 1.0, 0, 1000, 80)
    assert tuning.robot_seed not in robots[("pi2", "model")] and tuning.seed != specs[0].seed
    assert specs[0].options == (("exploration", 1.0),) and specs[3].start == "demonstration"


def test_the_no_learning_row_is_the_model_warm_start_executed_on_each_robot():
    task = pi2kcca.load_task(GAP)
    seeds = gap_comparison.robot_seeds(GAP, 4)
    row = gap_comparison.model_optimum_on_robots(task, seeds)
    # Independently: the solver itself (not the starts' cache), the movement rolled out and
    # evaluated by each robot's report.
    weights = np.asarray(pi2kcca.model_warm_start(task).weights)
    movement = task.dmp.rollout(task.grid, weights)
    reports = [task.actual_robot(seed).evaluate(movement) for seed in seeds]
    np.testing.assert_allclose(row["via_mm"], [max(r.via_errors_mm) for r in reports],
                               rtol=1e-12)
    ok = [r.within_tolerances for r in reports]
    assert row["at_end"] == row["reached"] == row["kept"] == sum(ok) and row["n"] == 4
    assert row["median_cost"] == pytest.approx(np.median([r.cost for r in reports]), rel=1e-12)
    # The gap presets' robots are off their model by more than the tolerance.
    assert sum(ok) == 0 and row["median_rollouts"] is None
    assert min(row["via_mm"]) > task.tolerances.via_mm


def test_on_a_robot_equal_to_its_model_the_models_optimum_succeeds_with_no_roll_out(tmp_path):
    # sawyer-one-via-gap with an actual robot of zero errors: the model's warm start meets the
    # tolerances on the model (docs/tasks.md, "Warm start"), hence on every such robot.
    text = resolve_task("sawyer-one-via-gap").toml
    start, end = text.index("\n[robot.actual]\n"), text.index("\n[movement]\n")
    path = tmp_path / "no-gap.toml"
    path.write_text(text[:start] + "\n[robot.actual]\nbase_offset_mm = [0.0, 0.0, 0.0]\n\n"
                    + text[end:], encoding="utf-8")
    task = pi2kcca.load_task(str(path))
    row = gap_comparison.model_optimum_on_robots(task, [1, 2, 3])
    assert row["at_end"] == row["kept"] == 3 and row["median_rollouts"] == 0.0
    assert max(row["via_mm"]) <= task.tolerances.via_mm


def test_a_task_without_an_actual_robot_is_refused():
    with pytest.raises(ValueError, match="'scara-two-via-task' has no \\[robot.actual\\]"):
        gap_comparison.compare_gap(resolve_task("scara-two-via-task"), ["pi2"])


def test_the_comparison_takes_the_gap_presets_on_the_command_line(tmp_path, capsys):
    output = tmp_path / "results.md"
    assert comparison.main(["--tasks", "scara-one-via", GAP, "--algorithms", "pi2",
                            "--repeats", "2", "--iterations", "2", "--tuning-seeds", "1",
                            "--workers", "1", "--no-ablations", "--output", str(output)]) == 0
    text = output.read_text(encoding="utf-8")
    assert (f"`python -m pi2kcca.comparison --tasks scara-one-via {GAP} --repeats 2 "
            "--iterations 2 --tuning-seeds 1 --output") in text
    assert "## scara-one-via\n" in text and f"### {GAP}\n" in text
    assert "| scara-one-via | Eq. (17) |" in text and f"| {GAP} |" not in text  # no coupling
    rows = [line for line in text.splitlines() if line.startswith("| PI2 | ")
            and line.split(" | ")[1] in gap_comparison.STARTS]
    assert [line.split(" | ")[1] for line in rows] == ["model", "demonstration"]
    assert "| Error-informed refinement | model | - | " in text
    assert f"| {gap_comparison.NO_LEARNING} | model | - | 0/2 | - | 0, 0 |" in text
    assert "Every roll-out is executed on the task's actual robot" in text  # its protocol


def test_the_gap_evaluation_is_the_runs_of_its_specs_at_the_tuned_exploration():
    source = resolve_task(GAP)
    scales = (0.01, 1.0)
    result = gap_comparison.compare_gap(source, ["pi2"], repeats=2, iterations=3,
                                        scales=scales, tuning_seeds=1)
    base = pi2kcca.load_task(GAP).exploration
    for start in gap_comparison.STARTS:
        tuning = result["tuning"][("pi2", start)]
        assert list(tuning) == [s * base for s in scales]
        row = result["evaluation"][("pi2", start)]
        exploration = row["exploration"]
        assert exploration == choose_exploration(tuning)
        expected = summary([gap_comparison.outcome(gap_comparison.gap_spec(
            source, "pi2", start, exploration, r, 0, 3)) for r in range(2)])
        assert {k: v for k, v in row.items() if k != "exploration"} == expected
        tuned = summary([gap_comparison.outcome(gap_comparison.gap_spec(
            source, "pi2", start, scales[0] * base, 0, 1000, 3))])
        assert tuning[scales[0] * base] == tuned
    # Error-informed refinement (a method without exploration) follows, from the warm start
    # only, untuned, on the same robots.
    assert list(result["evaluation"]) == [("pi2", "model"), ("pi2", "demonstration"),
                                          ("error_informed", "model")]
    assert result["tuning"][("error_informed", "model")] == {}
    row = result["evaluation"][("error_informed", "model")]
    assert row["exploration"] is None
    expected = summary([gap_comparison.outcome(gap_comparison.gap_spec(
        source, "error_informed", "model", None, r, 0, 3)) for r in range(2)])
    assert {k: v for k, v in row.items() if k != "exploration"} == expected


@pytest.mark.parametrize("argv, message", [
    (["--tasks", GAP, "--tuning-seeds", "0"], "--tuning-seeds 0: expected >= 1"),
    (["--tasks", "scara-one-via", GAP, "--long-runs", "--long-run-tasks", GAP],
     f"--long-run-tasks {GAP}: not among --tasks without a robot beside the model"),
])
def test_bad_gap_arguments_are_refused_before_any_run(argv, message, capsys):
    with pytest.raises(SystemExit) as raised:
        comparison.main(argv)
    assert raised.value.code == 2
    assert message in capsys.readouterr().err
