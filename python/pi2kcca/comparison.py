"""The comparison of the four algorithms, under one written protocol (docs/results.md).

Protocol (the same for every algorithm, so that none is tuned in its favour):

1. Tuning budget: each algorithm gets the same five values of its one tuned parameter, the
   initial exploration lambda_init, as multiples {0.1, 0.3, 1, 3, 10} of the task's default;
   every other option stays at its documented default (docs/algorithms.md).
2. Tuning runs: 5 seeds per value, disjoint from the evaluation seeds (base seed 1000), the
   task's 80 iterations. The value with the lowest median final cost is kept.
3. Evaluation: the task's 20 repeats with the evaluation seeds of ``pi2kcca reproduce`` (base
   seed 0), 80 iterations, reporting the median and interquartile range of the final
   noise-free cost and of the decline rate, the best final cost (what the paper shows), and
   success: how many repeats end within the task's tolerances (mm) and the median number of
   roll-outs until the mean first met them (a repeat that never did counts as infinite).
   With ``--baselines``, pycma's CMA-ES and separable CMA-ES (pi2kcca.optimizers) go through
   steps 1-3 the same way: K = 10 candidates per iteration, started at the demonstration's
   weights, their step size sigma0 = sqrt(exploration) tuned over the same five values.
4. Ablations of the outer loop's options (PI^2-KCCA and PI^2-CMA-KCCA, at their tuned
   exploration, 10 evaluation seeds): the paper's reading, and the gated default without
   each of its parts in turn, the thresholds, the regularisation.
5. Controls of the outer loop (PI^2-KCCA and PI^2-CMA-KCCA, at their tuned exploration, the
   task's 20 evaluation seeds): KCCA fitted on shuffled pairs (``kcca_control="shuffled"``)
   and a constant offset that ignores joint 1 (``kcca_control="offset"``), beside the
   algorithm itself and PI^2-CMA. The linear way to learn structure between the joints, one
   full covariance over all D*M weights, is pycma's CMA-ES of ``--baselines``.
6. Long runs (``--long-runs``; the paper's three presets unless ``--long-run-tasks``): the
   task's evaluation seeds, 1,000 iterations, each algorithm at its tuned exploration, and
   PI^2-CMA and PI^2-CMA-KCCA (the default algorithm) also with the long-run options
   (``cost_to_go="total"``, ``step_size_control="success_rule"``,
   ``covariance_learning_rate=0.03``; docs/algorithms.md, "Long runs"), and, where the cost
   is a sum of per-joint terms (Eq. (17)), with per-joint credit on top
   (``credit="per_joint"``, at the same exploration; docs/algorithms.md, "Per-joint
   credit"). Reported: the median final cost over the task's reference minimum, and the
   largest rise of the noise-free cost above its running minimum after iteration 100 in the
   median run. The reference minimum is
   the lowest noise-free cost known: that of one separable-CMA-ES run of 3,000 iterations
   (pycma, seed apart from the others, sigma0 = sqrt of the task's exploration), or lower if
   a long run went lower. Needs pycma.
7. A task executed on a robot beside its model (``[robot.actual]``: the gap presets, asked
   for with ``--tasks``) takes this step instead of 1-6 (pi2kcca.gap_comparison): the model's
   optimum on each robot (0 roll-outs), and each optimiser from the model's warm start and from
   the demonstration, its exploration tuned by roll-outs to success (the fewest median roll-outs
   to the first success; ties: the most successes at the end, then the lowest median final cost).

Run: ``python -m pi2kcca.comparison --baselines --long-runs --output docs/results.md``
(8 minutes on this project's 2-core machine, 2026-12-18); step 7: ``--tasks NAME-gap``.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import sys
import time
from pathlib import Path

import numpy as np

import pi2kcca
from pi2kcca.optimizers import BASELINES, import_cma
from pi2kcca.plan import BASELINE_LABELS
from pi2kcca.executors import execute_spec, pool_context
from pi2kcca.files import write_text_atomic
from pi2kcca.gap_comparison import compare_gap, render_gap
from pi2kcca.paper import ALGORITHM_LABELS, ALGORITHMS, PAPER_NUMBERS
from pi2kcca.plan import MAX_ITERATIONS, RunSpec, derive_seed
from pi2kcca.report import DIAGNOSTIC_KEYS, outer_loop_statistics
from pi2kcca.runs import median_rollouts_to_success
from pi2kcca.task_files import default_tasks, resolve_task, task_of

SCALES = (0.1, 0.3, 1.0, 3.0, 10.0)
TUNING_SEEDS, TUNING_BASE_SEED = 5, 1000
ABLATION_REPEATS = 10
ABLATIONS = {
    "defaults (gated)": {},
    "the paper's reading": pi2kcca.kcca_paper_reading(),
    "no gate": {"kcca_gate": False},
    "no shrinking": {"kcca_shrink": False},
    "every roll-out predicted": {"kcca_predicted_fraction": 1.0},
    "raw deviations (no whitening)": {"kcca_whiten": False},
    "every elite (kcca_best 0)": {"kcca_best": 0},
    "joint 1 on PI^2": {"kcca_joint1_cma": False},
    "T_max 0.02, T_min 0.005": {"kcca_t_max": 0.02, "kcca_t_min": 0.005},
    "regularisation 0.3": {"kcca_regularisation": 0.3},
}
LONG_RUN_ITERATIONS = 1000
REFERENCE_ITERATIONS, REFERENCE_BASE_SEED = 3000, 2000
RISE_AFTER = 100  # issue 14's goal: after iteration 100, no rise above 5% in the median run
# The options docs/algorithms.md ("Long runs") found closest to issue 14's long-run goals.
LONG_RUN_OPTIONS = {"cost_to_go": "total", "step_size_control": "success_rule",
                    "covariance_learning_rate": 0.03}
LONG_RUN_LABEL = "long-run options"
PER_JOINT_LABEL = "per-joint credit"
CONTROLS = {
    "KCCA on shuffled pairs": {"kcca_control": "shuffled"},
    "constant offset": {"kcca_control": "offset"},
}


def _spec(source, algorithm, repeat, base_seed, iterations, options):
    seed = derive_seed(base_seed, source.name, algorithm, repeat)
    return RunSpec(source, algorithm, repeat, seed, iterations,
                   tuple(sorted(options.items())), ())


def _final(spec):
    record = execute_spec(spec)
    success = record.success
    # The outer loop's diagnostics (report.outer_loop_statistics reads them), for KCCA runs.
    history = record.history
    diagnostics = ({key: history[key] for key in DIAGNOSTIC_KEYS}
                   if all(key in history for key in DIAGNOSTIC_KEYS) else None)
    return (record.final_cost, record.decline_rate, success.at_end,
            success.rollouts_to_success, max(record.via_errors_mm, default=0.0),
            record.end_error_mm, diagnostics)


def _gates(diagnostics, options):
    """The gate's figures over the runs of one variant: report.outer_loop_statistics' share
    of opened gates, its number of record iterations, its median margin and its median shift
    cosine (NaN if nothing was predicted); None for a variant without KCCA fits (the offset
    control fits nothing)."""
    if dict(options).get("kcca_control") == "offset" or any(d is None for d in diagnostics):
        return None
    statistics = outer_loop_statistics(list(diagnostics))
    return None if statistics is None else {
        "fits": statistics["fits"], "gate_share": statistics["gate_share"],
        "margin": statistics["margin"] if statistics["gated"] else None,
        "shift_cosine": statistics["median_shift_cosine"]}


def largest_rise(curve, after=RISE_AFTER):
    """max over p >= after of J_p / min_{q <= p} J_q - 1: how far the noise-free cost came
    back up above the best it had reached (0 for a curve no longer than `after`)."""
    c = np.asarray(curve, dtype=float)
    running = np.minimum.accumulate(c)
    return float(np.max(c[after:] / running[after:] - 1.0)) if len(c) > after else 0.0


def _long(spec):
    record = execute_spec(spec)
    curve = record.learning_curve
    return (record.final_cost, largest_rise(curve), float(min(curve)), record.success.at_end)


def reference_minimum(source, iterations=REFERENCE_ITERATIONS, seeds=1, workers=1,
                      base_seed=REFERENCE_BASE_SEED):
    """The lowest noise-free cost of `seeds` separable-CMA-ES runs of `iterations` iterations
    (pycma, popsize 10, sigma0 = sqrt of the task's exploration; by default seeds of their
    own, base seed REFERENCE_BASE_SEED): the comparison's reference minimum of a task, before
    the long runs' own lows are taken into account."""
    import_cma()
    specs = [_spec(source, "sep_cma_es", r, base_seed, iterations, {}) for r in range(seeds)]
    return min(low for _, _, low, _ in _run_all(specs, workers, _long))


def _run_all(specs, workers, function=None):
    with concurrent.futures.ProcessPoolExecutor(workers,
                                                mp_context=pool_context()) as pool:
        return list(pool.map(function or _final, specs, chunksize=4))


def coupling(task, h=10.0):
    """How far a task's cost is from a sum of per-joint terms: the largest |mixed second
    difference| of J between a weight of joint 1 and a weight of another joint, over the
    largest second difference within joint 1, at the demonstration's DMP with steps h. 0 (to
    rounding) for a separable cost such as Eq. (17) in joint space."""
    w0 = np.asarray(task.dmp.weights, dtype=float)
    dofs, basis = w0.shape

    def cost(w):
        return task.cost.total(task.dmp.rollout(task.grid, w))

    j0, mixed, within = cost(w0), 0.0, 0.0
    for i in range(basis):
        a = w0.copy()
        a[0, i] += h
        ja = cost(a)
        aa = a.copy()
        aa[0, i] += h
        within = max(within, abs(cost(aa) - 2 * ja + j0))
        for d in range(1, dofs):
            for j in range(basis):
                b, ab = w0.copy(), a.copy()
                b[d, j] += h
                ab[d, j] += h
                mixed = max(mixed, abs(cost(ab) - ja - cost(b) + j0))
    return mixed / within


def _quartiles(values):
    return tuple(float(v) for v in np.percentile(values, [25, 50, 75]))


def long_run_variants(algorithms, per_joint=False):
    """(label, algorithm, options) of step 6: each algorithm as tuned, and PI^2-CMA and
    PI^2-CMA-KCCA with the long-run options too; with `per_joint` (a cost made of per-joint
    terms, docs/algorithms.md "Per-joint credit") also with per-joint credit on top."""
    variants = [(a, a, {}) for a in algorithms]
    tuned = [a for a in ("pi2_cma", "pi2_cma_kcca") if a in algorithms]
    variants += [(f"{a}, {LONG_RUN_LABEL}", a, LONG_RUN_OPTIONS) for a in tuned]
    if per_joint:
        variants += [(f"{a}, {LONG_RUN_LABEL}, {PER_JOINT_LABEL}", a,
                      {**LONG_RUN_OPTIONS, "credit": "per_joint"}) for a in tuned]
    return variants


def compare(tasks, algorithms, workers, repeats=None, iterations=None, log=print,
            ablations=True, long_run_tasks=(), long_run_iterations=LONG_RUN_ITERATIONS,
            tuning_seeds=TUNING_SEEDS):
    sources = [resolve_task(t) for t in tasks]
    out = {"tuning": {}, "evaluation": {}, "ablation": {}, "coupling": {}, "control": {},
           "long": {}, "reference": {}, "gap": {}}
    for source in sources:
        task = task_of(source)
        if task.has_actual_robot:  # 7: on a robot beside the model
            out["gap"][source.name] = compare_gap(source, algorithms, workers, repeats,
                                                  iterations, tuning_seeds=tuning_seeds, log=log)
            log(f"{source.name}: done")
            continue
        out["coupling"][source.name] = coupling(task)
        its = iterations or task.iterations
        reps = repeats or task.repeats
        # 1-2: tuning.
        grid = [task.exploration * s for s in SCALES]
        specs = [_spec(source, a, r, TUNING_BASE_SEED, its, {"exploration": e})
                 for a in algorithms for e in grid for r in range(tuning_seeds)]
        results = iter(_run_all(specs, workers))
        chosen = {}
        for a in algorithms:
            medians = []
            for e in grid:
                finals = [next(results)[0] for _ in range(tuning_seeds)]
                medians.append(float(np.median(finals)))
            chosen[a] = grid[int(np.argmin(medians))]
            out["tuning"][(source.name, a)] = list(zip(grid, medians))
        log(f"{source.name}: tuned exploration {chosen}")
        # 3: evaluation.
        specs = [_spec(source, a, r, 0, its, {"exploration": chosen[a]})
                 for a in algorithms for r in range(reps)]
        results = iter(_run_all(specs, workers))
        for a in algorithms:
            finals, declines, at_end, rollouts, via, end, gates = zip(
                *[next(results) for _ in range(reps)])
            out["evaluation"][(source.name, a)] = {
                "exploration": chosen[a], "final": _quartiles(finals), "best": min(finals),
                "decline": _quartiles(declines), "mean_decline": float(np.mean(declines)),
                "successes": sum(at_end), "repeats": reps,
                "reached": sum(n is not None for n in rollouts),
                "kept": sum(e and n is not None for e, n in zip(at_end, rollouts)),
                "median_rollouts": median_rollouts_to_success(rollouts),
                "median_via_mm": float(np.median(via)),
                "median_end_mm": float(np.median(end)),
                "gates": _gates(gates, {}) if "kcca" in a else None}
        # 4: ablations of the outer loop.
        kcca = [a for a in algorithms if "kcca" in a and ablations]
        specs = [_spec(source, a, r, 0, its, {"exploration": chosen[a], **options})
                 for a in kcca for options in ABLATIONS.values() for r in range(ABLATION_REPEATS)]
        results = iter(_run_all(specs, workers))
        for a in kcca:
            for name, options in ABLATIONS.items():
                runs = [next(results) for _ in range(ABLATION_REPEATS)]
                out["ablation"][(source.name, a, name)] = {
                    "final": _quartiles([r[0] for r in runs]),
                    "gates": _gates([r[6] for r in runs], options)}
        # 5: controls, on the evaluation seeds.
        specs = [_spec(source, a, r, 0, its, {"exploration": chosen[a], **options})
                 for a in kcca for options in CONTROLS.values() for r in range(reps)]
        results = iter(_run_all(specs, workers))
        for a in kcca:
            for name, options in CONTROLS.items():
                finals, _, at_end, rollouts, _, _, gates = zip(
                    *[next(results) for _ in range(reps)])
                out["control"][(source.name, a, name)] = {
                    "final": _quartiles(finals), "successes": sum(at_end), "repeats": reps,
                    "reached": sum(n is not None for n in rollouts),
                    "median_rollouts": median_rollouts_to_success(rollouts),
                    "gates": _gates(gates, options)}
        # 6: long runs.
        if source.name in long_run_tasks:
            _long_runs(source, algorithms, chosen, reps, long_run_iterations, workers, out, log)
        log(f"{source.name}: done")
    return sources, out


def _long_runs(source, algorithms, chosen, repeats, iterations, workers, out, log):
    name = source.name
    variants = long_run_variants(algorithms, task_of(source).cost.supports_per_joint)
    specs = [_spec(source, a, r, 0, iterations, {"exploration": chosen[a], **options})
             for _, a, options in variants for r in range(repeats)]
    results = iter(_run_all(specs, workers, _long))
    lowest = float("inf")
    for label, a, _ in variants:
        finals, rises, lows, at_end = zip(*[next(results) for _ in range(repeats)])
        lowest = min(lowest, min(lows))
        out["long"][(name, label)] = {"final": _quartiles(finals),
                                      "rise": float(np.median(rises)),
                                      "successes": sum(at_end), "repeats": repeats,
                                      "iterations": iterations, "exploration": chosen[a]}
    separable = reference_minimum(source, REFERENCE_ITERATIONS, workers=workers)
    out["reference"][name] = {"separable_cma_es": separable, "long_runs": lowest,
                              "reference": min(separable, lowest)}
    log(f"{name}: long runs done, reference minimum {min(separable, lowest):.4g}")


def _gate_cell(gates):
    if gates is None:
        return "no KCCA fit"
    cosine = gates["shift_cosine"]
    return (f"gates {100 * gates['gate_share']:.1f}%, shift cosine "
            + (f"{cosine:+.2f}" if np.isfinite(cosine) else "n/a"))


def render(sources, algorithms, out, seconds, command):
    import json
    from importlib import resources

    tables = json.loads(resources.files("pi2kcca").joinpath("data/paper_tables.json").read_text())
    key = {"scara-one-via": "scara_one_via", "scara-two-via": "scara_two_via",
           "sawyer-one-via": "sawyer_one_via"}
    label = {**ALGORITHM_LABELS, **BASELINE_LABELS}
    lines = ["# Results: the four algorithms under one protocol", "",
             f"Produced by `{command}` in {seconds:.0f} s on this project's 2-core machine "
             f"(pi2kcca {pi2kcca.__version__}).", "",
             "## Protocol", "", __doc__.split("Protocol (the same for every algorithm, so that "
                                                "none is tuned in its favour):")[1]
             .split("Run:")[0].strip(), ""]
    gap = out.get("gap", {})  # step 7's tasks, apart from the others' sections
    sources = [s for s in sources if s.name not in gap]
    if sources:
        lines += ["## Are the joints coupled?", "",
                  "The largest |mixed second difference| of J between a weight of joint 1 and "
                  "one of another joint, over the largest second difference within joint 1 "
                  "(weight steps of 10 at the demonstration's DMP; "
                  "`pi2kcca.comparison.coupling`). A cost that is a sum of per-joint terms gives "
                  "0 to rounding: then there is no relation between the joints for the KCCA "
                  "outer loop to find.", "", "| task | cost | coupling |", "|---|---|---:|"]
        for source in sources:
            space = task_of(source).cost_space
            lines.append(f"| {source.name} | {'task space' if space == 'task' else 'Eq. (17)'}"
                         f" | {out['coupling'][source.name]:.2g} |")
        lines += ["", "## Summary", ""]
    paper_order = ["pi2_cma_kcca", "pi2_kcca", "pi2_cma", "pi2"]
    for source in sources:
        name = source.name
        order = sorted(algorithms, key=lambda a: out["evaluation"][(name, a)]["final"][1])
        reproduced = [a for a in order if a in paper_order] == [
            a for a in paper_order if a in algorithms]
        best = min(algorithms, key=lambda a: out["evaluation"][(name, a)]["final"][1])
        edge = [label[a] for a in algorithms
                if out["evaluation"][(name, a)]["exploration"] in (
                    out["tuning"][(name, a)][0][0], out["tuning"][(name, a)][-1][0])]
        line = (f"- **{name}**: the paper's ordering was {'' if reproduced else 'not '}"
                f"reproduced; lowest median final cost: {label[best]}.")
        kcca = [a for a in algorithms if "kcca" in a and (name, a, next(iter(ABLATIONS)))
                in out["ablation"]]
        if kcca:
            for a in kcca:
                option = min(ABLATIONS, key=lambda o: out["ablation"][(name, a, o)]["final"][1])
                line += f" Best outer-loop option for {label[a]}: {option}."
        ours = [a for a in algorithms if a not in BASELINES]
        if "sep_cma_es" in algorithms and ours:
            best_ours = min(ours, key=lambda a: out["evaluation"][(name, a)]["final"][1])
            ratio = (out["evaluation"][(name, best_ours)]["final"][1]
                     / out["evaluation"][(name, "sep_cma_es")]["final"][1])
            line += (f" Best of the library ({label[best_ours]}) against separable CMA-ES: "
                     f"{ratio:.2f}x its median final cost.")
        for a in [a for a in kcca if (name, a, next(iter(CONTROLS))) in out["control"]]:
            if "pi2_cma" not in algorithms:
                break
            base = out["evaluation"][(name, "pi2_cma")]["final"][1]
            own = out["evaluation"][(name, a)]["final"][1] / base
            controls = {c: out["control"][(name, a, c)]["final"][1] / base for c in CONTROLS}
            line += (f" {label[a]} against PI2-CMA: {own:.2f}x its median final cost; its "
                     "controls: " + ", ".join(f"{c} {v:.2f}x" for c, v in controls.items()))
            # What KCCA's learned relation adds is the difference to the better control.
            line += ("; the learned relation adds no gain over its controls."
                     if own >= 0.95 * min(controls.values()) else
                     "; better than both controls by more than 5%.")
        if edge:
            line += (" Tuned at the edge of the grid (the grid may be too narrow): "
                     + ", ".join(edge) + ".")
        lines.append(line)
    lines.append("")
    for source in sources:
        name = source.name
        task = task_of(source)
        t = task.tolerances
        lines += [f"## {name}", "",
                  f"Cost: {'task space' if task.cost_space == 'task' else 'Eq. (17), joint space'}"
                  f". Success: within {t.via_mm:g} mm of every via point and {t.end_mm:g} mm of "
                  "the end point.", "",
                  "| algorithm | success at the end | roll-outs to the first success (median) | "
                  "reached, kept | median via error, mm | median end error, mm |",
                  "|---|---:|---:|---:|---:|---:|"]
        for a in algorithms:
            e = out["evaluation"][(name, a)]
            n = e["median_rollouts"]
            rollouts = f"{n:g}" if n is not None else f"not reached ({e['reached']}/{e['repeats']})"
            lines.append(f"| {label[a]} | {e['successes']}/{e['repeats']} | {rollouts} | "
                         f"{e['reached']}, {e['kept']} | "
                         f"{e['median_via_mm']:.2f} | {e['median_end_mm']:.2f} |")
        lines += ["",
                  "| algorithm | tuned exploration | final cost: median [q1, q3] | best | paper "
                  "(best; PI2-CMA-KCCA: 5 runs) | decline rate: median [q1, q3] | mean | paper |",
                  "|---|---|---|---|---|---|---|---|"]
        for a in algorithms:
            e = out["evaluation"][(name, a)]
            q1, med, q3 = e["final"]
            d1, dm, d3 = e["decline"]
            p_final = p_decline = "-"
            if name in key and a in tables["final_cost"][key[name]]:
                value = tables["final_cost"][key[name]][a]
                p_final = (f"{min(value):.3g} .. {max(value):.3g}" if isinstance(value, list)
                           else f"{value:.3g}")
                p_decline = f"{100 * tables['average_decline_rate'][key[name]][a]:.1f}%"
            lines.append(f"| {label[a]} | {e['exploration']:g} | {med:.3g} [{q1:.3g}, {q3:.3g}] "
                         f"| {e['best']:.3g} | {p_final} | {100 * dm:.1f}% [{100 * d1:.1f}, "
                         f"{100 * d3:.1f}] | {100 * e['mean_decline']:.1f}% | {p_decline} |")
        order = sorted(algorithms, key=lambda a: out["evaluation"][(name, a)]["final"][1])
        lines += ["", "Measured order by median final cost (best first): "
                  + " < ".join(label[a] for a in order)
                  + ". The paper's: PI2-CMA-KCCA < PI2-KCCA < PI2-CMA < PI2.", ""]
        lines += ["Tuning (median final cost over the 5 tuning seeds per exploration value):", "",
                  "| algorithm | " + " | ".join(f"{v:g}" for v, _ in
                                                 out["tuning"][(name, algorithms[0])]) + " |",
                  "|---|" + "---|" * len(SCALES)]
        for a in algorithms:
            lines.append(f"| {label[a]} | " + " | ".join(
                f"{m:.3g}" for _, m in out["tuning"][(name, a)]) + " |")
        kcca = [a for a in algorithms if "kcca" in a and (name, a, next(iter(ABLATIONS)))
                in out["ablation"]]
        if kcca:
            lines += ["", "Ablation of the outer loop (median [q1, q3] final cost, "
                      f"{ABLATION_REPEATS} seeds, tuned exploration; the share of the fits x "
                      "joints whose gate opened, and the median cosine between a "
                      "prediction's shift and the way back to the mean of its fit):", "",
                      "| option | " + " | ".join(label[a] for a in kcca) + " |",
                      "|---|" + "---|" * len(kcca)]
            for option in ABLATIONS:
                cells = []
                for a in kcca:
                    e = out["ablation"][(name, a, option)]
                    q1, med, q3 = e["final"]
                    cells.append(f"{med:.3g} [{q1:.3g}, {q3:.3g}]; " + _gate_cell(e["gates"]))
                lines.append(f"| {option} | " + " | ".join(cells) + " |")
        if kcca and (name, kcca[0], next(iter(CONTROLS))) in out["control"]:
            lines += ["", "Controls of the outer loop (the task's evaluation seeds, tuned "
                      "exploration; ratios to PI2-CMA's median; roll-outs to success: median, "
                      "a repeat that never succeeded counts as infinite; the gate over every "
                      "fit, a record iteration and joint d >= 2, of every repeat: at the 0.95 "
                      "quantile of independent samples' rho_1 about 5% of the fits would open "
                      "by chance, and a relation KCCA can use shows as a positive margin):", "",
                      "| variant | final cost: median [q1, q3] | x PI2-CMA | success | "
                      "median roll-outs to success | x PI2-CMA | gates opened (share of the "
                      "fits x joints) | median rho_1 - null level | median shift cosine |",
                      "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
            reference = out["evaluation"].get((name, "pi2_cma"))
            rows = []
            for a in kcca:
                rows.append((label[a], out["evaluation"][(name, a)]))
                rows += [(f"{label[a]}, {c}", out["control"][(name, a, c)]) for c in CONTROLS]
            if "cma_es" in algorithms:
                rows.append((label["cma_es"] + ", one full covariance",
                             out["evaluation"][(name, "cma_es")]))
            for row, e in rows:
                q1, med, q3 = e["final"]
                n = e["median_rollouts"]
                ratio = ratio_n = "-"
                if reference is not None:
                    ratio = f"{med / reference['final'][1]:.2f}"
                    m = reference["median_rollouts"]
                    if n is not None and m is not None:
                        ratio_n = f"{n / m:.2f}"
                gates, margin, cosine = "no KCCA fit", "-", "-"
                if e.get("gates") is not None:
                    g = e["gates"]
                    gates = f"{100 * g['gate_share']:.1f}% ({g['fits']} record iterations)"
                    if g["margin"] is not None:
                        margin = f"{g['margin']:+.3f}"
                    if np.isfinite(g["shift_cosine"]):
                        cosine = f"{g['shift_cosine']:+.2f}"
                lines.append(f"| {row} | {med:.3g} [{q1:.3g}, {q3:.3g}] | {ratio} | "
                             f"{e['successes']}/{e['repeats']} | "
                             f"{f'{n:g}' if n is not None else 'not reached'} | {ratio_n} | "
                             f"{gates} | {margin} | {cosine} |")
        lines.append("")
    lines += render_gap(gap, label)
    lines += _render_long_runs(sources, out, label)
    return "\n".join(lines) + "\n"


def _render_long_runs(sources, out, label):
    names = [s.name for s in sources if s.name in out["reference"]]
    if not names:
        return []
    iterations = next(iter(out["long"].values()))["iterations"]
    lines = [f"## Long runs ({iterations:,} iterations)", "",
             "Step 6 of the protocol. The reference minimum of each task is the lowest "
             "noise-free cost known: that of one separable-CMA-ES run of "
             f"{REFERENCE_ITERATIONS:,} iterations (pycma, popsize 10, sigma0 = sqrt of the "
             "task's exploration, a seed of its own), or a long run's if one went lower. "
             f"\"Rise\" is each run's largest J_p / min_(q <= p) J_q - 1 for p >= {RISE_AFTER}, "
             "median over the runs (issue 14's goal: at most 5%). The long-run options are "
             + ", ".join(f"`{k}={v!r}`" for k, v in LONG_RUN_OPTIONS.items())
             + " (docs/algorithms.md, \"Long runs\").", "",
             "| task | separable CMA-ES, lowest J | lowest J of the long runs | reference |",
             "|---|---:|---:|---:|"]
    for name in names:
        r = out["reference"][name]
        lines.append(f"| {name} | {r['separable_cma_es']:.4g} | {r['long_runs']:.4g} | "
                     f"{r['reference']:.4g} |")
    lines += ["", "| task | variant | exploration | final cost: median [q1, q3] | x reference "
              "| rise after 100 | success (final movement) |", "|---|---|---:|---|---:|---:|---:|"]
    for name in names:
        reference = out["reference"][name]["reference"]
        for (task, variant), e in out["long"].items():
            if task != name:
                continue
            algorithm, _, options = variant.partition(", ")
            shown = label[algorithm] + (f", {options}" if options else "")
            q1, med, q3 = e["final"]
            lines.append(f"| {name} | {shown} | {e['exploration']:g} | {med:.4g} [{q1:.3g}, "
                         f"{q3:.3g}] | {med / reference:.2f} | {100 * e['rise']:.1f}% | "
                         f"{e['successes']}/{e['repeats']} |")
    return lines + [""]


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m pi2kcca.comparison", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=default_tasks())
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS))
    parser.add_argument("--repeats", type=int, help="evaluation repeats (default: the task's)")
    parser.add_argument("--iterations", type=int, help="default: the task's")
    parser.add_argument("--tuning-seeds", type=int, metavar="N",
                        help=f"seeds per tuned value (default {TUNING_SEEDS})")
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    parser.add_argument("--output", help="write the Markdown here (default: print it)")
    parser.add_argument("--baselines", action="store_true",
                        help="also pycma's CMA-ES and separable CMA-ES, under the same protocol "
                             "(needs pip install 'pi2kcca[baselines]')")
    parser.add_argument("--no-ablations", action="store_true",
                        help="skip step 4, the outer loop's ablations")
    parser.add_argument("--long-runs", action="store_true",
                        help="also step 6, the long runs and the reference minima (needs "
                             "pip install 'pi2kcca[baselines]')")
    parser.add_argument("--long-run-tasks", nargs="+", metavar="TASK",
                        help="the tasks of step 6 (default: the paper's three presets "
                             "among --tasks)")
    parser.add_argument("--long-run-iterations", type=int, default=LONG_RUN_ITERATIONS,
                        metavar="N", help=f"iterations of step 6 (default {LONG_RUN_ITERATIONS})")
    args = parser.parse_args(argv)
    algorithms = list(args.algorithms)
    if args.baselines or args.long_runs:
        import_cma()  # before any run: a missing pycma is one clear line
    if args.baselines:
        algorithms += [b for b in BASELINES if b not in algorithms]
    long_run_tasks = ()
    if args.long_runs:
        names = [s.name for s in map(resolve_task, args.tasks)
                 if not task_of(s).has_actual_robot]  # step 7's tasks take no step 6
        if args.long_run_tasks is None:
            long_run_tasks = tuple(n for n in names if n in PAPER_NUMBERS)
        else:
            long_run_tasks = tuple(resolve_task(t).name for t in args.long_run_tasks)
            missing = [t for t in long_run_tasks if t not in names]
            if missing:
                parser.error(f"--long-run-tasks {' '.join(missing)}: not among --tasks "
                             f"without a robot beside the model ({' '.join(names)})")
        if not 1 <= args.long_run_iterations <= MAX_ITERATIONS:
            parser.error(f"--long-run-iterations must be in [1, {MAX_ITERATIONS}], got "
                         f"{args.long_run_iterations}")
    given = {f"--{k.replace('_', '-')}": v for k in ("repeats", "iterations", "tuning_seeds")
             if (v := getattr(args, k)) is not None}
    if any(v < 1 for v in given.values()):
        parser.error(", ".join(f"{k} {v}" for k, v in given.items() if v < 1) + ": expected >= 1")
    start = time.perf_counter()
    sources, out = compare(args.tasks, algorithms, args.workers, args.repeats,
                           args.iterations, log=lambda m: print(m, file=sys.stderr),
                           ablations=not args.no_ablations, long_run_tasks=long_run_tasks,
                           long_run_iterations=args.long_run_iterations,
                           tuning_seeds=args.tuning_seeds or TUNING_SEEDS)
    command = ("python -m pi2kcca.comparison"
               + ("" if args.tasks == default_tasks() else " --tasks " + " ".join(args.tasks))
               + "".join(f" {k} {v}" for k, v in given.items())
               + (" --baselines" if args.baselines else "")
               + (" --long-runs" if args.long_runs else "")
               + (f" --output {args.output}" if args.output else ""))
    text = render(sources, algorithms, out, time.perf_counter() - start, command)
    if args.output:
        write_text_atomic(Path(args.output), text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
