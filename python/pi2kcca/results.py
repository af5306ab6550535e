"""The aggregate of an experiment, the content of results.json (``aggregate``): the plan, the
tasks, every run, and per task and algorithm the statistics over the repeats beside the
paper's values; writing, reading and checking it (``validate_results``).

Definitions (also in ``results.json`` under ``definitions`` and in docs/experiments.md):

- the *learning curve* of a run is the noise-free cost J (Eq. (17)) of the mean weights after
  p = 0, 1, ..., P updates (P + 1 values; p = 0 is the demonstration's DMP);
- the *final cost* is J after the last update, J_P (``Optimizer.evaluate_mean()``; with an
  elitist ``mean_acceptance`` J of the best mean evaluated, ``Optimizer.conclude()``);
- the *decline rate* is (J_0 - J_P) / J_0, the paper's "cost reduction from the first to the
  last iteration" (Table 5 averages it over the repeats).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pi2kcca.errors import ExperimentError
from pi2kcca.files import to_jsonable, write_json_atomic
from pi2kcca.paper import paper_ordering_reproduced, paper_tables, paper_values
from pi2kcca.plan import ExperimentPlan, optimizer_option_defaults
from pi2kcca.records import RunRecord, _need, validate_run
from pi2kcca.runs import FORMAT_VERSION, median_rollouts_to_success, tolerances_of, versions
from pi2kcca.task_files import TaskSource, preset_differences, task_of

RESULTS_FORMAT = "pi2kcca.results"

DEFINITIONS = {
    "learning_curve": "noise-free cost J (Eq. (17)) of the mean weights after p = 0..P updates "
    "(P + 1 values; p = 0 is the demonstration's DMP)",
    "final_cost": "J of the mean weights after the last update, J_P",
    "decline_rate": "(J_0 - J_P) / J_0: the cost reduction from the first to the last iteration",
    "via_errors_mm": "Cartesian distance of the tip from each via point at its time, mm, for "
    "the final mean",
    "end_error_mm": "Cartesian distance of the tip at the last step from the end point, mm, "
    "for the final mean",
    "snapshots": "mean weights (D x M) after p updates, for the iterations p the figures use",
    "success": "whether the noise-free mean met the task's tolerances (via_mm at every via "
    "point, end_mm at the end, orientation_deg at every via orientation): the first iteration "
    "p that did, rollouts_to_success = p K (the K perturbed roll-outs per iteration; the "
    "noise-free evaluations are not counted), at_end for the final mean, and the largest via "
    "error and the end error after every iteration (mm)",
    "success_rate": "fraction of the repeats whose final mean meets the tolerances",
    "median_rollouts_to_success": "median over the repeats of rollouts_to_success, a repeat "
    "that never met the tolerances counting as infinite (None: fewer than half met them)",
    "best": "lowest final cost of the repeats (what the paper's Tables 2-4 show)",
    "q1, median, q3": "quartiles of the final cost over the repeats (numpy linear percentiles)",
    "average_decline_rate": "mean decline rate over the repeats (the paper's Table 5)",
}
# Only in the results of a plan with baselines (reproduce --baselines), which are otherwise
# as before.
BASELINES_DEFINITION = (
    "summary.TASK.baselines: the same statistics for pycma's CMA-ES and separable CMA-ES "
    "(pi2kcca.optimizers) on the same task, repeats, iterations and roll-outs per iteration K "
    "(pycma's popsize), from the demonstration's weights with sigma0 = sqrt(exploration); "
    "not part of the paper's tables nor of its ordering")


# --- Aggregation ------------------------------------------------------------------------------


def _quartiles(values: Iterable[float]) -> tuple[float, float, float]:
    a = np.asarray(list(values), dtype=float)
    q1, median, q3 = np.percentile(a, [25, 50, 75])
    return float(q1), float(median), float(q3)


def summarise(runs: Sequence[RunRecord]) -> dict[str, Any]:
    """The statistics of one (task, algorithm) over its repeats."""
    finals = [r.final_cost for r in runs]
    declines = [r.decline_rate for r in runs if r.decline_rate is not None]
    best = min(range(len(runs)), key=lambda i: finals[i])
    q1, median, q3 = _quartiles(finals)
    via = [max(r.via_errors_mm) if r.via_errors_mm else 0.0 for r in runs]
    ends = [r.end_error_mm for r in runs]
    to_success = [r.success.rollouts_to_success for r in runs]
    return {
        "repeats": len(runs),
        "best": finals[best], "best_repeat": runs[best].repeat,
        "q1": q1, "median": median, "q3": q3,
        "mean": float(np.mean(finals)), "worst": float(np.max(finals)),
        "average_decline_rate": float(np.mean(declines)) if declines else None,
        "median_decline_rate": float(np.median(declines)) if declines else None,
        "median_max_via_error_mm": float(np.median(via)),
        "best_run_via_errors_mm": runs[best].via_errors_mm,
        "best_run_end_error_mm": runs[best].end_error_mm,
        "median_end_error_mm": float(np.median(ends)),
        "success_rate": sum(r.success.at_end for r in runs) / len(runs),
        "successes_at_end": sum(r.success.at_end for r in runs),
        "successes_reached": sum(r.success.reached for r in runs),
        "successes_kept": sum(r.success.kept for r in runs),
        "median_rollouts_to_success": median_rollouts_to_success(to_success),
        "tolerances": runs[0].success.tolerances,
    }


def describe_task(source: TaskSource, figure_iteration: int) -> dict[str, Any]:
    task = task_of(source)
    return to_jsonable({
        "name": task.name, "description": task.description, "origin": source.origin,
        "preset_differences": preset_differences(source),
        "base_dir": source.base_dir,
        "toml_sha256": source.sha256, "toml": source.toml,
        "joint_names": list(task.joint_names), "duration_s": task.grid.duration,
        "dt_s": task.grid.dt, "n_steps": task.grid.n_steps,
        "start_q": task.start_q, "end_q": task.end_q,
        "start_position_m": getattr(task, "start_position", None),
        "end_position_m": task.end_position,
        "via_points": [{"time_s": v.time, "q": v.q, "position_m": v.position}
                       for v in task.via_points],
        "exploration_default": task.exploration, "figure_iteration": figure_iteration,
        "cost_space": task.cost_space,
        "tolerances": tolerances_of(task),
    })


def aggregate(plan: ExperimentPlan, records: Sequence[RunRecord]) -> dict[str, Any]:
    """The content of results.json: the plan, the tasks, every run and the summaries beside the
    paper's values. Deterministic: the same plan gives the same aggregate, whatever the
    workers (timings go under ``execution``, added by the caller)."""
    tables = paper_tables()
    summary = {}
    for source in plan.tasks:
        stats = {}
        for a in plan.algorithms:
            runs = [r for r in records if r.task == source.name and r.algorithm == a]
            stats[a] = summarise(runs)
        # An edited copy of a preset that kept its name is not the paper's task.
        paper = paper_values(source.name, tables) if not preset_differences(source) else None
        summary[source.name] = {
            "algorithms": stats,
            "paper": paper,
            # Of the four algorithms only: the baselines are beside them, not in the ordering.
            # The paper's finding, so checked on the paper's tasks only (issue 27 item 10: it
            # was printed for the twins and for a user's own tasks).
            "ordering_reproduced_best": (paper_ordering_reproduced(stats, "best")
                                         if paper is not None else None),
            "ordering_reproduced_median": (paper_ordering_reproduced(stats, "median")
                                           if paper is not None else None),
        }
        if plan.baselines:
            summary[source.name]["baselines"] = {
                b: summarise([r for r in records
                              if r.task == source.name and r.algorithm == b])
                for b in plan.baselines}
    definitions = dict(DEFINITIONS)
    if plan.baselines:
        definitions["baselines"] = BASELINES_DEFINITION
    return {
        "format": RESULTS_FORMAT, "format_version": FORMAT_VERSION,
        "versions": versions(),
        "definitions": definitions,
        "paper": {"source": tables["source"], "note": tables["note"]},
        "plan": plan.describe(),
        "default_options": to_jsonable(optimizer_option_defaults()),
        "tasks": {s.name: describe_task(s, plan.figure_iterations[s.name]) for s in plan.tasks},
        "summary": summary,
        "runs": [r.to_json() for r in records],
    }


def write_results(results: dict[str, Any], output: str | os.PathLike) -> Path:
    path = Path(output) / "results.json"
    write_json_atomic(path, results)
    return path


def load_results(output: str | os.PathLike) -> dict[str, Any]:
    path = Path(output)
    path = path / "results.json" if path.is_dir() else path
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise ExperimentError(f"cannot read results from {path}: {error}") from None


def validate_results(results: dict[str, Any]) -> None:
    """Checks the structure of results.json; ValueError naming the first problem."""
    need, number = _need, (int, float)

    if not isinstance(results, dict):
        raise ValueError(f"expected a JSON object, got {type(results).__name__}")
    if results.get("format") != RESULTS_FORMAT:
        raise ValueError(f"format is {results.get('format')!r}, not {RESULTS_FORMAT!r}")
    need(results, "format_version", int, "results")
    for key in ("pi2kcca", "numpy", "python", "platform"):
        need(need(results, "versions", dict, "results"), key, str, "versions")
    plan = need(results, "plan", dict, "results")
    tasks = need(plan, "tasks", list, "plan")
    algorithms = need(plan, "algorithms", list, "plan")
    need(plan, "seed", int, "plan")
    repeats = need(plan, "repeats", dict, "plan")
    for t in tasks:
        if not isinstance(t, str):
            raise ValueError(f"plan.tasks: expected task names, got {t!r:.60}")
        need(repeats, t, int, "plan.repeats")
    baselines = plan.get("baselines", [])
    if not isinstance(baselines, list):
        raise ValueError(  # noqa: TRY004  (the file's content, not an argument)
            f"plan.baselines: expected a list, got {baselines!r:.60}")
    runs = need(results, "runs", list, "results")
    expected = sum(repeats[t] for t in tasks) * (len(algorithms) + len(baselines))
    if len(runs) != expected:
        raise ValueError(f"runs: {len(runs)} records, expected {expected}")
    for i, run in enumerate(runs):
        validate_run(run, f"runs[{i}]")
    summary = need(results, "summary", dict, "results")
    for t in tasks:
        task_summary = need(summary, t, dict, "summary")
        groups = [("algorithms", algorithms)] + ([("baselines", baselines)] if baselines else [])
        for group, names in groups:
            stats = need(task_summary, group, dict, f"summary.{t}")
            for a in names:
                s = need(stats, a, dict, f"summary.{t}.{group}")
                for key in ("best", "median", "q1", "q3"):
                    need(s, key, number, f"summary.{t}.{group}.{a}")
                if not s["q1"] <= s["median"] <= s["q3"] or s["best"] > s["q1"]:
                    raise ValueError(f"summary.{t}.{group}.{a}: quartiles out of order")
        need(need(results, "tasks", dict, "results"), t, dict, "tasks")
