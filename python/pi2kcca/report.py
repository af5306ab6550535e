"""What an experiment leaves for people: report.md, CSV summaries, figures and the learned
policies, all from the aggregate of ``pi2kcca.results`` (the content of results.json).

Everything here is computed from results.json alone (it holds each task's TOML), so a report
can be redrawn without redoing the runs.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import csv
import io
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from pi2kcca.executors import init_worker, pool_context
from pi2kcca.export import export_policy
from pi2kcca.files import to_jsonable, write_json_atomic, write_text_atomic
from pi2kcca.output import remove_stale_products
from pi2kcca.paper import ALGORITHM_LABELS, PAPER_NUMBERS
from pi2kcca.plan import BASELINE_LABELS, outer_loop_reading, update_reading
from pi2kcca.results import write_results
from pi2kcca.runs import policy_trajectory
from pi2kcca.task_files import TaskSource, task_of

_READINGS = {
    "gated": "the gated default (docs/algorithms.md, \"The outer loop\"; `--paper-reading` "
             "runs the paper's literal reading)",
    "paper": "the paper's literal reading (`--paper-reading`, the first release's defaults)",
    "custom": "options of its own (neither the gated default nor the paper's reading)",
}
_UPDATES = {"default": "the elitist default (`mean_acceptance` \"elitist_update\"; `--paper-"
                       "update` runs Eq. (4) as the paper writes it; docs/algorithms.md)",
            "paper": "Eq. (4) for every mean, as the paper writes it (`--paper-update`)"}

MD_LABELS = {"pi2": "PI²", "pi2_cma": "PI²-CMA", "pi2_kcca": "PI²-KCCA",
             "pi2_cma_kcca": "PI²-CMA-KCCA"}
ORDERING_TEXT = "PI²-CMA-KCCA < PI²-KCCA < PI²-CMA < PI²"


def paper_numbers(results: dict[str, Any], name: str) -> dict[str, Any] | None:
    """The paper's table and figure numbers of a task, None for a task that is not one of the
    paper's, including an edited copy of a preset that kept the preset's name."""
    if results["tasks"][name].get("preset_differences"):
        return None
    return PAPER_NUMBERS.get(name)


def edited_preset_sentence(results: dict[str, Any], name: str) -> list[str]:
    """For an edited copy of a preset that kept its name: say so (Markdown lines)."""
    differences = results["tasks"][name].get("preset_differences")
    if not differences:
        return []
    return [f"This task is named like the preset {name} but is not the preset: it differs in "
            f"{', '.join(f'`{k}`' for k in differences)}. It is not compared with the paper.",
            ""]


def sci(x: float | None, digits: int = 4) -> str:
    """2.2341e8 style: short, and the same in Markdown, CSV and on a terminal."""
    if x is None or not np.isfinite(x):
        return "n/a"
    mantissa, exponent = f"{x:.{digits - 1}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def percent(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f}%"


def task_of_results(results: dict[str, Any], name: str):
    """The Task a results file was made with, rebuilt from the TOML it stores."""
    info = results["tasks"][name]
    return task_of(TaskSource(name, info["toml"], info.get("base_dir", "."),
                              info.get("origin", name)))


def runs_of(results: dict[str, Any], task: str, algorithm: str) -> list[dict[str, Any]]:
    return [r for r in results["runs"] if r["task"] == task and r["algorithm"] == algorithm]


def best_run(results: dict[str, Any], task: str, algorithm: str) -> dict[str, Any]:
    return min(runs_of(results, task, algorithm), key=lambda r: r["final_cost"])


def baselines_of(results: dict[str, Any]) -> list[str]:
    """The baselines the experiment ran beside the four algorithms (reproduce --baselines)."""
    return list(results["plan"].get("baselines", []))


def baseline_label(name: str) -> str:
    """A baseline's row label in report.md: marked, so that it is not read as the paper's."""
    return f"baseline: {BASELINE_LABELS.get(name, name)}"


def baseline_rows(results: dict[str, Any], name: str) -> list[tuple[str, dict[str, Any]]]:
    """(baseline, its statistics) of a task, in the plan's order; none without baselines."""
    stats = results["summary"][name].get("baselines", {})
    return [(b, stats[b]) for b in baselines_of(results) if b in stats]


# --- Files --------------------------------------------------------------------------------


def figure_paths(task: str) -> dict[str, str]:
    """Figure files of a task, relative to the output directory."""
    return {"learning_curves": f"figures/{task}-learning-curves.png",
            "joints": f"figures/{task}-joints.png",
            "end_effector": f"figures/{task}-end-effector.png",
            "animation": f"figures/{task}-animation.gif",
            "outer_loop": f"figures/{task}-outer-loop.png"}


# The report's animations: 10 frames per second of the movement (31 for the Sawyer's 3 s, 51
# for the SCARA's 5 s) keep them at about 1 s to draw each; pi2kcca animate makes 20.
REPORT_FPS = 10.0


def best_of_task(results: dict[str, Any], task: str) -> dict[str, Any]:
    """The run of a task with the lowest final cost, whatever its algorithm."""
    return min((best_run(results, task, a) for a in results["plan"]["algorithms"]),
               key=lambda r: r["final_cost"])


def learned_dir(task: str, algorithm: str) -> str:
    return f"learned/{task}/{algorithm}"


def _figure_jobs(results: dict[str, Any], output: Path) -> list[tuple[str, dict[str, Any]]]:
    """One small, picklable job per figure: what to draw and where, with the task as its TOML
    (so that a worker process can rebuild it) and only the weights or curves it needs."""
    algorithms = results["plan"]["algorithms"]
    jobs = []
    for name in results["plan"]["tasks"]:
        info = results["tasks"][name]
        source = (name, info["toml"], info.get("base_dir", "."), info.get("origin", name))
        files = figure_paths(name)
        numbers = paper_numbers(results, name) or {}
        cf = (lambda k: f" (cf. the paper's Figure {numbers[k]})") if numbers else (lambda k: "")
        repeats = results["plan"]["repeats"][name]
        iterations = results["plan"]["iterations"][name]
        p = results["plan"]["figure_iterations"][name]
        best = {a: best_run(results, name, a) for a in algorithms}
        jobs.append(("joints", {
            "source": source, "path": output / files["joints"],
            "weights": {a: best[a]["snapshots"][str(p)] for a in algorithms},
            "title": f"{name}: joint trajectories after {p} iterations, best repeat of each "
                     f"algorithm{cf('joint_figure')}"}))
        jobs.append(("end_effector", {
            "source": source, "path": output / files["end_effector"],
            "weights": {a: best[a]["final_weights"] for a in algorithms},
            "title": f"{name}: end-effector path after {iterations} iterations (best repeat)"}))
        top = best_of_task(results, name)
        jobs.append(("animation", {
            "source": source, "path": output / files["animation"],
            "weights": top["final_weights"],
            "title": f"{name}: the best run ({ALGORITHM_LABELS.get(top['algorithm'])}, "
                     f"repeat {top['repeat']}) after {iterations} iterations"}))
        curves = {a: np.array([r["learning_curve"] for r in runs_of(results, name, a)],
                              dtype=float) for a in algorithms}
        # The baselines' curves too, keyed by their labels (the figure's legend shows the key
        # of a curve it has no label of its own for).
        curves.update({BASELINE_LABELS[b]: np.array(
            [r["learning_curve"] for r in runs_of(results, name, b)], dtype=float)
            for b in baselines_of(results)})
        jobs.append(("learning_curves", {
            "path": output / files["learning_curves"],
            "curves": curves, "cost_space": results["tasks"][name].get("cost_space", "joint"),
            "title": f"{name}: learning curves{cf('learning_figure')}",
            "subtitle": f"noise-free cost of the mean after each iteration, {repeats} repeats "
                        "per algorithm" + (" and baseline" if baselines_of(results) else "")}))
        statistics = outer_loop_statistics_of_task(results, name)
        if statistics:
            jobs.append(("outer_loop", {
                "path": output / files["outer_loop"], "statistics": statistics,
                "title": f"{name}: the KCCA outer loop per iteration, {repeats} repeats per "
                         "algorithm"}))
    return jobs


def _draw(job: tuple[str, dict[str, Any]]) -> Path:
    from pi2kcca import plotting

    kind, args = job[0], dict(job[1])
    if kind == "learning_curves":
        plotting.learning_curves(args["curves"], args["path"], args["title"], args["subtitle"],
                                 args["cost_space"])
        return args["path"]
    if kind == "outer_loop":
        plotting.outer_loop_diagnostics(args["statistics"], args["path"], args["title"])
        return args["path"]
    task = task_of(TaskSource(*args["source"]))
    if kind == "animation":
        from pi2kcca.animation import animate

        animate(task, policy_trajectory(task, args["weights"]), args["path"], fps=REPORT_FPS,
                title=args["title"])
        return args["path"]
    movements = {a: policy_trajectory(task, w) for a, w in args["weights"].items()}
    if kind == "joints":
        plotting.joint_trajectories(task, movements, args["path"], args["title"])
    else:
        paths = {a: task.end_effector_path(m) for a, m in movements.items()}
        plotting.end_effector_paths(task, paths, args["path"], args["title"])
    return args["path"]


def _drawing_time(job: tuple[str, dict[str, Any]]) -> float:
    """About how long a figure takes to draw, in seconds on the project's 2-core machine
    (measured): 0.2 s per panel of the joint trajectories, 0.7 s for the learning curves,
    0.5 s for the end-effector path, 1 s for the animation, 0.6 s for the outer loop's."""
    kind, args = job
    if kind == "animation":
        return 1.0
    if kind == "joints":
        weights = next(iter(args["weights"].values()), [])  # D x M: one panel per joint
        return 0.2 * len(weights)
    if kind == "outer_loop":
        return 0.6
    return 0.7 if kind == "learning_curves" else 0.5


@contextlib.contextmanager
def drawing_figures(results: dict[str, Any], output: str | os.PathLike, workers: int = 1):
    """Starts drawing the figures of every task (three PNGs, pi2kcca.plotting, a fourth of
    the KCCA outer loop if the task has a KCCA algorithm, and its animation,
    pi2kcca.animation) in up to
    ``workers`` processes (matplotlib is single-threaded and the figures are independent), and
    yields a function that waits for them and returns their paths, so that the caller can
    write other files meanwhile. With one worker they are drawn when that function is called.
    Leaving the block by an exception cancels the figures not yet begun."""
    from pi2kcca import plotting  # noqa: F401  (imported before the workers fork)

    output = Path(output)
    (output / "figures").mkdir(parents=True, exist_ok=True)
    jobs = _figure_jobs(results, output)
    workers = max(1, min(workers, len(jobs)))
    if workers == 1:
        yield lambda: [_draw(job) for job in jobs]
        return
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=pool_context(),
                                                  initializer=init_worker,
                                                  initargs=(os.getpid(),))
    try:
        # The longest first, so that the workers finish at about the same time.
        futures = {i: pool.submit(_draw, jobs[i])
                   for i in sorted(range(len(jobs)), key=lambda i: -_drawing_time(jobs[i]))}
        yield lambda: [futures[i].result() for i in range(len(jobs))]
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def write_figures(results: dict[str, Any], output: str | os.PathLike,
                  workers: int = 1) -> list[Path]:
    """The figures of every task (see drawing_figures), drawn by up to ``workers``
    processes."""
    with drawing_figures(results, output, workers) as figures:
        return figures()


def write_learned(results: dict[str, Any], output: str | os.PathLike) -> list[Path]:
    """The best repeat's learned DMP and trajectory per task and algorithm (and baseline)."""
    output = Path(output)
    written = []
    for name in results["plan"]["tasks"]:
        task = task_of_results(results, name)
        for a in results["plan"]["algorithms"] + baselines_of(results):
            run = best_run(results, name, a)
            directory = output / learned_dir(name, a)
            export_policy(task, run["final_weights"], directory,
                          {"task": name, "algorithm": a, "repeat": run["repeat"],
                           "seed": run["seed"], "iterations": run["iterations"],
                           "final_cost": run["final_cost"]})
            written.append(directory)
    return written


def write_csv(results: dict[str, Any], output: str | os.PathLike) -> list[Path]:
    """summary.csv (one row per task and algorithm, beside the paper's values), runs.csv (one
    row per run) and learning_curves.csv (one row per run and iteration)."""
    output = Path(output)
    rows = [["task", "algorithm", "repeats", "iterations", "best", "q1", "median", "q3", "mean",
             "worst", "average_decline_rate", "median_max_via_error_mm", "median_end_error_mm",
             "success_rate", "median_rollouts_to_success", "paper_final_cost_best",
             "paper_average_decline_rate"]]
    for name, s in results["summary"].items():
        # The baselines' rows after the four algorithms' (no paper values: not in the paper).
        for a, st in [*s["algorithms"].items(), *s.get("baselines", {}).items()]:
            paper = (s["paper"] or {}).get(a, {}) if a in s["algorithms"] else {}
            rows.append([name, a, st["repeats"], results["plan"]["iterations"][name], st["best"],
                         st["q1"], st["median"], st["q3"], st["mean"], st["worst"],
                         st["average_decline_rate"], st["median_max_via_error_mm"],
                         st["median_end_error_mm"], st["success_rate"],
                         st["median_rollouts_to_success"], paper.get("best", ""),
                         paper.get("average_decline_rate", "")])
    runs = [["task", "algorithm", "repeat", "seed", "iterations", "initial_cost", "final_cost",
             "decline_rate", "via_errors_mm", "end_error_mm", "within_tolerances",
             "rollouts_to_success", "joint_limit_violations", "velocity_limit_violations"]]
    curves = [["task", "algorithm", "repeat", "iteration", "noise_free_cost"]]
    for r in results["runs"]:
        runs.append([r["task"], r["algorithm"], r["repeat"], r["seed"], r["iterations"],
                     r["initial_cost"], r["final_cost"], r["decline_rate"],
                     ";".join(repr(v) for v in r["via_errors_mm"]), r["end_error_mm"],
                     r["success"]["at_end"], r["success"]["rollouts_to_success"],
                     r["joint_limit_violations"], r["velocity_limit_violations"]])
        for p, c in enumerate(r["learning_curve"]):
            curves.append([r["task"], r["algorithm"], r["repeat"], p, c])
    written = []
    for file, table in (("summary.csv", rows), ("runs.csv", runs),
                        ("learning_curves.csv", curves)):
        buffer = io.StringIO()
        csv.writer(buffer, lineterminator="\n").writerows(
            [["" if v is None else v for v in row] for row in table])
        write_text_atomic(output / file, buffer.getvalue())
        written.append(output / file)
    return written


# --- report.md ------------------------------------------------------------------------------


def measured_order(stats: dict[str, Any], field: str) -> str:
    ordered = sorted(stats, key=lambda a: stats[a][field])
    return " < ".join(f"{MD_LABELS.get(a, a)} ({sci(stats[a][field], 3)})" for a in ordered)


def unlike_paper(results: dict[str, Any], name: str) -> str | None:
    """Why a paper task's numbers do not compare with the paper's tables (another number of
    iterations or repeats than its 80 and 20), or None when they do or the task is not the
    paper's."""
    if results["summary"][name]["paper"] is None:
        return None
    its, reps = results["plan"]["iterations"][name], results["plan"]["repeats"][name]
    if (its, reps) == (80, 20):
        return None
    return (f"{its} iterations x {reps} repeats, not the paper's 80 x 20: the paper's values "
            "and its ordering do not compare like for like")


def ordering_line(summary: dict[str, Any], field: str, what: str) -> str:
    verdict = summary[f"ordering_reproduced_{field}"]
    if verdict is None:
        return (f"- The paper's ordering ({ORDERING_TEXT} in final cost) was not checked on the "
                f"{what}: it needs all four algorithms.")
    word = "**reproduced**" if verdict else "**not reproduced**"
    return (f"- The paper's ordering {ORDERING_TEXT} in final cost, on the {what}: {word}. "
            f"Measured: {measured_order(summary['algorithms'], field)}.")


def _paper_cost(paper: dict[str, Any] | None, a: str) -> str:
    if not paper:
        return "—"
    published = paper[a]["final_cost"]
    if isinstance(published, list):
        return (f"{sci(min(published))} – {sci(max(published))} ({len(published)} runs shown)")
    return sci(published)


def task_section(results: dict[str, Any], name: str) -> list[str]:
    s = results["summary"][name]
    info = results["tasks"][name]
    plan = results["plan"]
    numbers = paper_numbers(results, name)
    table = f"Table {numbers['table']}" if numbers else "Final cost"
    files = figure_paths(name)
    via = ", ".join(f"{v['time_s']:g} s" for v in info["via_points"]) or "none"
    lines = [f"## {name}", "", f"{info['description']}", "",
             *edited_preset_sentence(results, name),
             f"Joints {', '.join(info['joint_names'])}; via points at {via}; "
             f"{plan['repeats'][name]} repeats x {plan['iterations'][name]} iterations; "
             f"lambda_init = {_exploration(results, name)}; cost: {_space(info)}.", "",
             success_sentence(results, name), "",
             *success_table(results, name), "",
             f"**{table}: final cost J after {plan['iterations'][name]} iterations.** The paper "
             "shows the best of 20 runs for PI², PI²-CMA and PI²-KCCA and five of the 20 runs "
             "for PI²-CMA-KCCA; median and interquartile range are ours (the paper gives none). "
             "Via and end errors are those of the best repeat's final movement (Cartesian, mm).",
             "",
             "| algorithm | paper | best (measured) | median | interquartile range | "
             "via error, mm | end error, mm |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for a, st in s["algorithms"].items():
        via_err = ", ".join(f"{e:.2f}" for e in st["best_run_via_errors_mm"]) or "—"
        lines.append(f"| {MD_LABELS.get(a, a)} | {_paper_cost(s['paper'], a)} | "
                     f"{sci(st['best'])} | {sci(st['median'])} | {sci(st['q1'])} – "
                     f"{sci(st['q3'])} | {via_err} | {st['best_run_end_error_mm']:.2f} |")
    for b, st in baseline_rows(results, name):
        via_err = ", ".join(f"{e:.2f}" for e in st["best_run_via_errors_mm"]) or "—"
        lines.append(f"| {baseline_label(b)} | not in the paper | {sci(st['best'])} | "
                     f"{sci(st['median'])} | {sci(st['q1'])} – {sci(st['q3'])} | {via_err} | "
                     f"{st['best_run_end_error_mm']:.2f} |")
    lines += baselines_sentence(results, name)
    if s["paper"] is not None:  # the paper's finding, on its own tasks only
        lines += ["", ordering_line(s, "best", "best of the repeats"),
                  ordering_line(s, "median", "median of the repeats")]
    caveat = unlike_paper(results, name)
    if caveat:
        lines.append(f"- **Caveat**: this experiment ran {caveat}.")
    lines.append("")
    p = plan["figure_iterations"][name]
    best = best_of_task(results, name)
    cf = (lambda k: f" (cf. the paper's Figure {numbers[k]})") if numbers else (lambda k: "")
    lines += [f"![{name}: learning curves]({files['learning_curves']})", "",
              f"*Learning curves{cf('learning_figure')}: noise-free cost per iteration, median "
              "and interquartile band over the repeats.*", "",
              f"![{name}: joint trajectories]({files['joints']})", "",
              f"*Joint trajectories after {p} iterations{cf('joint_figure')}: the demonstration "
              "(dashed) and the best repeat of each algorithm; circles: the via points in joint "
              "space.*", "",
              f"![{name}: end-effector path]({files['end_effector']})", "",
              "*End-effector path of each algorithm's best repeat after the last iteration, "
              "with the start, via and end points.*", "",
              f"![{name}: the best run's movement]({files['animation']})", "",
              f"*The best run's learned movement (the lowest final cost of all algorithms' "
              f"repeats: {MD_LABELS.get(best['algorithm'], best['algorithm'])}, repeat "
              f"{best['repeat']}), the arm drawn from its forward kinematics: grey, the "
              "demonstration; red crosses, the via points; orange, the tool's trail; "
              f"{REPORT_FPS:g} frames per second of the movement.*", ""]
    lines += outer_loop_section(results, name)
    return lines


def baselines_sentence(results: dict[str, Any], name: str) -> list[str]:
    """What the baseline rows of a task are (Markdown lines; none without baselines): pycma's
    version, its population K and sigma0, read from the runs themselves."""
    rows = baseline_rows(results, name)
    if not rows:
        return []
    runs = [r for b, _ in rows for r in runs_of(results, name, b)]

    def values(key: str) -> str:
        found = sorted({r["options"].get(key) for r in runs}, key=str)
        return ", ".join(f"{v:g}" if isinstance(v, (int, float)) else str(v) for v in found)

    names = " and ".join(BASELINE_LABELS.get(b, b) for b, _ in rows)
    return ["", (f"*Baselines* (`--baselines`, not in the paper): {names}, pycma "
             f"{values('pycma')} (`cma.CMAEvolutionStrategy`; the separable one keeps its "
             "covariance diagonal, `CMA_diagonal`), each treating the D x M weights as one "
             f"vector: every iteration it draws popsize K = {values('n_rollouts')} candidates, "
             "the same roll-outs per iteration as the four algorithms, costed by the same J, "
             "starting at the demonstration's weights with step size sigma0 = "
             f"sqrt(lambda_init) = {values('sigma0')}; the same repeats, iterations and seed "
             "derivation, and the task's defaults, as for the four algorithms (no tuning). "
             "Their final cost is J of pycma's mean. The paper's values and its ordering "
             "concern the four algorithms only.")]


def _space(info: dict[str, Any]) -> str:
    if info.get("cost_space", "joint") == "task":
        return "task space (via and end points for the tool, docs/tasks.md)"
    return "Eq. (17) in joint space (the paper's)"


def rollouts_text(st: dict[str, Any], short: bool = False) -> str:
    """The median roll-outs to success of a summary, or why there is none ("-" if short)."""
    n = st["median_rollouts_to_success"]
    if n is not None:
        return f"{n:g}"
    return "-" if short else f"not reached ({st['successes_reached']}/{st['repeats']})"


def success_sentence(results: dict[str, Any], name: str) -> str:
    t = next(iter(results["summary"][name]["algorithms"].values()))["tolerances"]
    return (f"**Success** (the noise-free movement within {t['via_mm']:g} mm of every via point "
            f"and {t['end_mm']:g} mm of the end point), three figures under their own names: "
            "*success at the end* (the final movement succeeds), *roll-outs to the first "
            "success* (the median over the repeats of the roll-outs until the mean first "
            "succeeded; on a real robot, roll-outs are the price) and *reached, kept* (how many "
            "repeats ever succeeded, and how many of those still succeed at the end).")


def kept_text(st: dict[str, Any]) -> str:
    """"reached, kept" of a summary: e.g. "18, 9" (a results.json of release 0.1.0 has no
    kept count: "18, -")."""
    kept = st.get("successes_kept")
    return f"{st['successes_reached']}, {'-' if kept is None else kept}"


def success_table(results: dict[str, Any], name: str) -> list[str]:
    lines = ["| algorithm | success at the end | roll-outs to the first success (median) | "
             "reached, kept | median via error, mm | median end error, mm |",
             "|---|---:|---:|---:|---:|---:|"]
    rows = [(MD_LABELS.get(a, a), st)
            for a, st in results["summary"][name]["algorithms"].items()]
    rows += [(baseline_label(b), st) for b, st in baseline_rows(results, name)]
    for label, st in rows:
        lines.append(f"| {label} | {st['successes_at_end']}/{st['repeats']} | "
                     f"{rollouts_text(st)} | {kept_text(st)} | "
                     f"{st['median_max_via_error_mm']:.2f} | {st['median_end_error_mm']:.2f} |")
    return lines


def _exploration(results: dict[str, Any], name: str) -> str:
    runs = [r for r in results["runs"] if r["task"] == name]
    values = sorted({r["options"].get("exploration") for r in runs}, key=str)
    return ", ".join(f"{v:g}" if isinstance(v, (int, float)) else str(v) for v in values)


def decline_table(results: dict[str, Any]) -> list[str]:
    algorithms = results["plan"]["algorithms"]
    lines = ["## Table 5: average decline rate", "",
             "Decline rate of a run = (J_0 - J_P) / J_0, the cost reduction from the first to "
             "the last iteration (J_0: the demonstration's DMP, J_P: after P iterations), "
             "averaged over the repeats. Each cell: measured (paper).", "",
             "| task | " + " | ".join(MD_LABELS.get(a, a) for a in algorithms) + " |",
             "|---|" + "---:|" * len(algorithms)]
    for name, s in results["summary"].items():
        cells = []
        for a in algorithms:
            paper = (s["paper"] or {}).get(a)
            theirs = f" ({percent(paper['average_decline_rate'])})" if paper else ""
            cells.append(percent(s["algorithms"][a]["average_decline_rate"]) + theirs)
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines + [""]


def summary_table(results: dict[str, Any]) -> list[str]:
    """Final cost per task and algorithm, best and median of the repeats beside the paper's
    best, then the ordering verdict per task (Markdown lines)."""
    lines = ["| task | algorithm | paper (best) | measured best | measured median | success | "
             "median roll-outs to success |",
             "|---|---|---:|---:|---:|---:|---:|"]
    verdicts = []
    for name, s in results["summary"].items():
        numbers = paper_numbers(results, name)
        first = name + (f" (Table {numbers['table']})" if numbers else "")
        for i, (a, st) in enumerate(s["algorithms"].items()):
            paper = sci(s["paper"][a]["best"]) if s["paper"] else "—"
            lines.append(f"| {first if i == 0 else ''} | {MD_LABELS.get(a, a)} | {paper} | "
                         f"{sci(st['best'])} | {sci(st['median'])} | "
                         f"{st['successes_at_end']}/{st['repeats']} | {rollouts_text(st)} |")
        for b, st in baseline_rows(results, name):
            lines.append(f"| | {baseline_label(b)} | — | {sci(st['best'])} | "
                         f"{sci(st['median'])} | {st['successes_at_end']}/{st['repeats']} | "
                         f"{rollouts_text(st)} |")
        verdict = {True: "reproduced", False: "not reproduced", None: "not checked"}
        caveat = unlike_paper(results, name)
        if s["paper"] is None:
            continue  # not one of the paper's tasks: its ordering is not the paper's to check
        verdicts.append(f"{name}: {verdict[s['ordering_reproduced_best']]} on the best, "
                        f"{verdict[s['ordering_reproduced_median']]} on the median"
                        + (f" (with {caveat})" if caveat else ""))
    if verdicts:
        lines += ["", f"The paper's ordering {ORDERING_TEXT} in final cost: "
                  + "; ".join(verdicts) + "."]
    if baselines_of(results):
        lines += ["", ("Rows marked *baseline* are pycma's optimisers on the same tasks and "
                       "budget (see each task's section); they are not in the paper's tables "
                       "nor in its ordering.")]
    return lines


def report_markdown(results: dict[str, Any], command: str | None = None) -> str:
    plan = results["plan"]
    v = results["versions"]
    execution = results.get("execution", {})
    update = update_reading(plan["option_overrides"])
    lines = ["# pi2kcca: the paper's evaluation, reproduced", "",
             f"Paper: {results['paper']['source']}.", ""]
    if command:
        lines += [f"Made by `{command}`"
                  + (f" in {execution['wall_time_s']:.1f} s with {execution['workers']} worker "
                     "processes" if "wall_time_s" in execution else "") + ".", ""]
    lines += [f"pi2kcca {v['pi2kcca']}, numpy {v['numpy']}, matplotlib "
              f"{v.get('matplotlib', '?')}, Python {v['python']}, {v['platform']}. Base seed "
              f"{plan['seed']}; each run's seed is derived from it and the run's task, "
              "algorithm and repeat (results.json has every seed). Optimiser options beyond the "
              f"defaults: {plan['option_overrides'] or 'none'}. KCCA outer loop: "
              f"{_READINGS[outer_loop_reading(plan['option_overrides'])]}. The mean's update: "
              f"{_UPDATES.get(update, f'`mean_acceptance` {update}')}.", "",
             "Definitions: the *final cost* of a run is the noise-free cost J of the mean "
             "weights after the last iteration (Eq. (17) for the paper's tasks, the task-space "
             "cost for their `-task` twins, docs/tasks.md); the *learning curve* is J after 0, "
             "1, ..., P iterations; a run *succeeds* when its noise-free movement passes every "
             "via point and ends within the task's tolerances (mm), and its *roll-outs to "
             "success* are K times the first iteration after which it did. The paper's absolute costs depend on details it does not give "
             "(via point of the one-via task, exploration level, time step, the Sawyer's "
             "demonstration), so the comparable quantities are the ordering of the algorithms "
             "and the decline rates; docs/tasks.md gives our choices.", ""]
    # The summary (also the README's table), then one section per task, then Table 5.
    lines += ["## Summary", ""] + summary_table(results) + [""]
    for name in plan["tasks"]:
        lines += task_section(results, name)
    lines += decline_table(results)
    lines += simulation_section(results)
    lines += ["## Files", "",
              "- `results.json`: every run (learning curve, final cost, decline rate, via and end "
              "errors, optimiser history, options, seed), the tasks, the summaries, versions;",
              ("- `runs/TASK/ALGORITHM/repeat-NNN.json`: each run as it finished (what "
               "`--resume` reuses)"
               + (", the baselines' under `runs/TASK/BASELINE/`" if baselines_of(results)
                  else "") + ";"),
              "- `summary.csv`, `runs.csv`, `learning_curves.csv`: the same numbers as tables;",
              "- `figures/`: the figures above;",
              "- `learned/TASK/ALGORITHM/`: the best repeat's learned DMP (`dmp.json`) and its "
              "movement (`trajectory.csv`, `trajectory.json`: joint names, time stamps, "
              "positions, velocities, accelerations).", ""]
    return "\n".join(lines)


# --- the KCCA outer loop's diagnostics (issue 13) -------------------------------------------

KCCA_ALGORITHMS = ("pi2_kcca", "pi2_cma_kcca")
DIAGNOSTIC_KEYS = ("correlations", "null_levels", "gate_open", "shift_size", "shift_cosine",
                    "mode")


def _per_joint(history: dict[str, Any], key: str, rows: int, joints: int) -> np.ndarray:
    # JSON stores NaN as null (files.to_jsonable); float() of a list with None gives NaN.
    values = np.array(history[key], dtype=float)
    return values.reshape(rows, joints) if values.size else np.full((rows, joints), np.nan)


def _median(values: np.ndarray, axis: int | None = None) -> np.ndarray:
    """The median of the finite values (along ``axis``), NaN where there are none (without
    numpy's all-NaN warning)."""
    values = np.asarray(values, dtype=float)
    if axis is None:
        finite = values[np.isfinite(values)]
        return np.asarray(np.median(finite) if finite.size else np.nan)
    moved = np.moveaxis(values, axis, -1)
    out = np.full(moved.shape[:-1], np.nan)
    for index in np.ndindex(out.shape):
        out[index] = _median(moved[index])
    return out


def _share(flags: np.ndarray, counted: np.ndarray, axis: int | tuple[int, ...] | None = None):
    """The share of True among the ``counted`` entries of ``flags``, NaN where none count."""
    n = np.sum(counted, axis=axis)
    k = np.sum(flags & counted, axis=axis)
    return np.where(n > 0, k / np.maximum(n, 1), np.nan)


def outer_loop_statistics(histories: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The KCCA outer loop's diagnostics over the runs of one task and algorithm, from their
    histories (Optimizer.history, as a run record stores it): None if a history lacks one of
    the keys (a run recorded before they existed).

    Per iteration p (arrays of the longest run's length, NaN where nothing counts):
    ``correlation`` and ``null_level``, the median over the runs of rho_1 of the latest fit and
    of the gate's null level, each averaged over the joints d >= 2; ``gate_open``, the share
    of gates open among the runs x joints with a fit; ``shift_size`` and ``shift_cosine``, the
    median over the runs x joints whose iteration p predicted.

    Over all record iterations (the rows whose mode is "record": a fit was made there) of all
    runs: ``fits``, their number; ``gate_share`` (overall) and ``gate_share_per_joint``, the
    share of their gates that opened; ``gated``, whether any fit had a null level (False with
    the paper's reading, whose gate is always open); ``margin``, the median of rho_1 minus the
    null level over fits x joints (NaN without a gate). Over the iterations that predicted
    (some shift_size finite): ``predicted``, their number; ``median_shift_size`` and
    ``median_shift_cosine`` over their runs x joints."""
    runs = []
    for history in histories:
        if any(key not in history for key in DIAGNOSTIC_KEYS):
            return None
        rows = len(history["mode"])
        if rows == 0:
            continue
        joints = max(1, np.array(history["correlations"], dtype=float).size // rows)
        runs.append({key: _per_joint(history, key, rows, joints)
                     for key in ("correlations", "null_levels", "shift_size", "shift_cosine")}
                    | {"gate_open": np.array(history["gate_open"], dtype=bool
                                             ).reshape(rows, joints),
                       "record": np.array([m == "record" for m in history["mode"]])})
    if not runs:
        return None
    length = max(len(r["record"]) for r in runs)
    joints = runs[0]["correlations"].shape[1]

    def padded(key: str, fill: Any) -> np.ndarray:  # runs x iterations x joints
        out = np.full((len(runs), length, joints), fill,
                      dtype=bool if key == "gate_open" else float)
        for i, r in enumerate(runs):
            out[i, :len(r[key])] = r[key]
        return out

    rho, null = padded("correlations", np.nan), padded("null_levels", np.nan)
    gate = padded("gate_open", False)
    size, cosine = padded("shift_size", np.nan), padded("shift_cosine", np.nan)
    record = np.zeros((len(runs), length), dtype=bool)
    for i, r in enumerate(runs):
        record[i, :len(r["record"])] = r["record"]

    def joint_mean(values: np.ndarray) -> np.ndarray:  # runs x iterations, NaN if no joint
        finite = np.isfinite(values)
        n = finite.sum(axis=2)
        return np.where(n > 0, np.where(finite, values, 0.0).sum(axis=2) / np.maximum(n, 1),
                        np.nan)

    fitted = np.isfinite(rho)
    at_fits = np.broadcast_to(record[:, :, None], rho.shape) & fitted
    predicted = np.isfinite(size).any(axis=2)
    return {
        "correlation": _median(joint_mean(rho), axis=0),
        "null_level": _median(joint_mean(null), axis=0),
        "gate_open": _share(gate, fitted, axis=(0, 2)),
        "shift_size": _median(np.moveaxis(size, 1, 0).reshape(length, -1), axis=1),
        "shift_cosine": _median(np.moveaxis(cosine, 1, 0).reshape(length, -1), axis=1),
        "fits": int(record.sum()),
        "gate_share": float(_share(gate, at_fits)),
        "gate_share_per_joint": _share(gate, at_fits, axis=(0, 1)),
        "gated": bool(np.isfinite(null[at_fits]).any()),
        "margin": float(_median((rho - null)[at_fits])),
        "predicted": int(predicted.sum()),
        "median_shift_size": float(_median(size)),
        "median_shift_cosine": float(_median(cosine)),
    }


def outer_loop_statistics_of_task(results: dict[str, Any], name: str
                                  ) -> dict[str, dict[str, Any]] | None:
    """outer_loop_statistics per KCCA algorithm of a task (None if it has none, or if a run
    was recorded without the diagnostics)."""
    out = {}
    for a in results["plan"]["algorithms"]:
        if a in KCCA_ALGORITHMS:
            statistics = outer_loop_statistics([r.get("history", {})
                                                for r in runs_of(results, name, a)])
            if statistics is None:
                return None
            out[a] = statistics
    return out or None


def _fixed(x: float, digits: int = 2) -> str:
    return f"{x:.{digits}f}" if np.isfinite(x) else "n/a"


def outer_loop_section(results: dict[str, Any], name: str) -> list[str]:
    """report.md's figure, paragraph and table of the KCCA outer loop of a task (nothing for a
    task without a KCCA algorithm; a note for runs recorded without the diagnostics)."""
    if not any(a in KCCA_ALGORITHMS for a in results["plan"]["algorithms"]):
        return []
    statistics = outer_loop_statistics_of_task(results, name)
    if statistics is None:
        return ["*The KCCA outer loop's diagnostics are not shown: these runs were recorded "
                "before the history held them (`null_levels`, `gate_open`, `shift_size`, "
                "`shift_cosine`).*", ""]
    joints = results["tasks"][name]["joint_names"][1:]
    lines = [f"![{name}: the KCCA outer loop]({figure_paths(name)['outer_loop']})", "",
             "*The KCCA outer loop (docs/algorithms.md, \"The outer loop\"). In record mode "
             "each iteration fits KCCA between joint 1 and each joint d ≥ 2; rho_1 is the "
             "fit's first canonical correlation and the null level the 0.95 quantile of rho_1 "
             "between independent samples of the same size, dimensions, kernel and "
             "regularisation. A gate is open (joint d's predictions are used) when rho_1 stands "
             "above its null level; the paper's reading has no gate (always open). In "
             "prediction mode the shift size is the RMS shift of the predicted roll-outs' "
             "exploration mean over the RMS exploration length, and the shift cosine the cosine "
             "between the average shift and the way back to the mean at the latest fit (near "
             "1: the prediction pulls the mean back to where the patterns were recorded). The "
             "figure: medians over the repeats (rho_1 and its level averaged over the joints). "
             "The table: over every record iteration (fit) of every repeat, the share of gates "
             "that opened and the median rho_1 minus its null level; over every iteration that "
             "predicted, the median shift size and cosine.*", "",
             "| algorithm | fits | gates open | per joint | median rho_1 - null level | "
             "predicting iterations | median shift size | median shift cosine |",
             "|---|---:|---:|---|---:|---:|---:|---:|"]
    for a, s in statistics.items():
        if s["fits"] == 0:
            gates, per_joint = "no fit", "—"
        else:
            gates = percent(s["gate_share"]) + ("" if s["gated"] else " (no gate)")
            per_joint = ", ".join(f"{j} {percent(v) if np.isfinite(v) else 'n/a'}"
                                  for j, v in zip(joints, s["gate_share_per_joint"]))
        margin = _fixed(s["margin"], 3) if s["gated"] else "no gate"
        lines.append(f"| {MD_LABELS.get(a, a)} | {s['fits']} | {gates} | {per_joint} | "
                     f"{margin} | {s['predicted']} | {_fixed(s['median_shift_size'])} | "
                     f"{_fixed(s['median_shift_cosine'])} |")
    return lines + [""]


# --- the simulation (reproduce --simulate, docs/simulation.md) ------------------------------


def simulate_learned(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The best repeat's learned movement per task and algorithm, tracked in MuJoCo (on the
    run's actual robot, for a task that has one): the SimulationReport.to_dict() of each, by
    task and algorithm (results["simulation"])."""
    from pi2kcca import simulation

    out: dict[str, dict[str, Any]] = {}
    for name in results["plan"]["tasks"]:
        task = task_of_results(results, name)
        simulator = simulation.Simulator(task, threads=1)
        for a in results["plan"]["algorithms"]:
            run = best_run(results, name, a)
            movement = policy_trajectory(task, run["final_weights"])
            seed = run.get("robot_seed") if task.has_actual_robot else None
            on = simulator if seed is None else simulation.Simulator(
                task, threads=1, robot=task.actual_robot(seed))
            out.setdefault(name, {})[a] = on.simulate(movement).to_dict()
    return out


def simulation_section(results: dict[str, Any]) -> list[str]:
    """report.md's table of the simulated learned movements, if reproduce --simulate ran."""
    simulated = results.get("simulation")
    if not simulated:
        return []
    intro = ("The best repeat's learned movement per task and algorithm, tracked by the "
             "computed-torque controller at 1 kHz on the robot's rigid-body dynamics (a "
             "gap task's: the run's actual robot; docs/simulation.md): the tool's error at each via point and at the end (mm), "
             "the largest torque per joint as a share of its effort limit, and the limits "
             "broken.")
    header = ("| task | algorithm | via errors (mm) | end error (mm) | peak torque / limit | "
              "violations |")
    lines = ["## Simulated execution (MuJoCo)", "", intro, "", header, "|---|---|---|---|---|---|"]
    for name, per_algorithm in simulated.items():
        for a, r in per_algorithm.items():
            via = ", ".join(f"{e:.3f}" for e in r["via_errors_mm"]) or "-"
            torque = ", ".join(f"{j['joint']} {100 * j['fraction_of_limit']:.0f}%"
                               if j["fraction_of_limit"] is not None else f"{j['joint']} -"
                               for j in r["joints"])
            broken = [v["description"] for key in ("torque_violations",
                                                   "velocity_limit_violations",
                                                   "joint_limit_violations") for v in r[key]]
            lines.append(f"| {name} | {ALGORITHM_LABELS.get(a, a)} | {via} | "
                         f"{r['end_error_mm']:.3f} | {torque} | "
                         f"{'; '.join(broken) or 'none'} |")
    return lines + [""]


def write_report(results: dict[str, Any], output: str | os.PathLike,
                 command: str | None = None) -> Path:
    path = Path(output) / "report.md"
    write_text_atomic(path, report_markdown(results, command))
    return path


def write_all(results: dict[str, Any], output: str | os.PathLike, command: str | None = None,
              workers: int = 1, started: float | None = None) -> dict[str, list[Path]]:
    """results.json first, then what is drawn from it: the figures (drawn by up to ``workers``
    processes while this one writes the CSVs and the learned policies), and report.md last.

    results.json comes first so that a failure never leaves a report, CSVs or figures without
    the numbers they show (issue 27: with results.json unwritable, reproduce left all the rest
    behind); once report.md is there, so is everything else. A writer killed between the two
    leaves results.json without the report: ``pi2kcca report DIR`` draws the rest from it (and
    ``output.output_status`` says so). With ``started`` (``time.perf_counter()`` when the
    command began), ``execution.wall_time_s``, which both files show, is set to the time from
    then until results.json is written (the runs and their summary, not the figures)."""
    if started is not None:
        results.setdefault("execution", {})["wall_time_s"] = time.perf_counter() - started
    out = {"results": [write_results(results, output)]}
    with drawing_figures(results, output, workers) as figures:
        out["csv"] = write_csv(results, output)
        out["learned"] = write_learned(results, output)
        out["figures"] = figures()
    remove_stale_products(Path(output), out["figures"], out["learned"])
    out["report"] = [write_report(results, output, command)]
    return out



def console_summary(results: dict[str, Any]) -> str:
    """The best final cost per task and algorithm beside the paper's, for a terminal."""
    lines = []
    # Wider names only with baselines (pycma's labels are longer): the table is otherwise as
    # before.
    width = max([14] + [len(BASELINE_LABELS.get(b, b)) + 1 for b in baselines_of(results)])
    for name, s in results["summary"].items():
        lines.append(f"{name}:")
        lines.append(f"  {'algorithm':<{width}}{'best':>12}{'median':>12}{'paper':>12}"
                     f"{'decline':>10}{'paper':>8}{'success':>9}{'roll-outs':>11}")
        for a, st in s["algorithms"].items():
            paper = (s["paper"] or {}).get(a)
            lines.append(
                f"  {ALGORITHM_LABELS.get(a, a):<{width}}{sci(st['best']):>12}"
                f"{sci(st['median']):>12}"
                f"{sci(paper['best']) if paper else '-':>12}"
                f"{percent(st['average_decline_rate']):>10}"
                f"{percent(paper['average_decline_rate']) if paper else '-':>8}"
                f"{str(st['successes_at_end']) + '/' + str(st['repeats']):>9}"
                f"{rollouts_text(st, short=True):>11}")
        for b, st in s.get("baselines", {}).items():
            # pycma's optimisers beside the four (reproduce --baselines): not in the paper.
            lines.append(
                f"  {BASELINE_LABELS.get(b, b):<{width}}{sci(st['best']):>12}"
                f"{sci(st['median']):>12}{'-':>12}{percent(st['average_decline_rate']):>10}"
                f"{'-':>8}{str(st['successes_at_end']) + '/' + str(st['repeats']):>9}"
                f"{rollouts_text(st, short=True):>11}")
        verdict = s["ordering_reproduced_best"]
        if verdict is not None:
            caveat = unlike_paper(results, name)
            lines.append(f"  paper's ordering (best final cost): "
                         f"{'reproduced' if verdict else 'not reproduced'}"
                         + (f" (caveat: {caveat})" if caveat else ""))
    return "\n".join(lines)


__all__ = ["write_all", "write_report", "write_csv", "write_figures", "drawing_figures",
           "write_learned", "export_policy", "report_markdown", "console_summary", "sci"]
