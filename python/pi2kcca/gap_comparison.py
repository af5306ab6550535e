"""The comparison on a robot that differs from its model (issue 25, item 4): step 7 of the
protocol of ``pi2kcca.comparison``, for a task whose file has ``[robot.actual]`` (the gap
presets sawyer-one-via-gap and scara-two-via-gap). ``benchmarks/bench_gap.py`` prints the same
measurements as plain text.

Every roll-out is executed on the task's actual robot (pi2kcca.evaluators.RobotEvaluator), its
calibration errors drawn from the repeat's robot seed, ``derive_seed(base, task, "robot",
repeat)``: each repeat is another robot, the same one for every optimiser and start. Reported:

1. the model's optimum executed on each evaluation robot without learning (0 roll-outs): the
   task's model warm start (pi2kcca.starts.warm_start(task, "model")), its success and via miss
   on each robot, and its cost there;
2. each optimiser (the four algorithms; with ``--baselines`` pycma's CMA-ES and separable
   CMA-ES, sigma0 = sqrt(exploration)) from the model's warm start and from the demonstration,
   under one protocol, the same for every optimiser and start:
   - tuning: the exploration lambda_init over the same grid for every optimiser and start,
     SCALES x the task's lambda_init (a warm start already near the optimum needs far less
     exploration than the demonstration: the grid reaches down to 0.001 x), on TUNING_SEEDS
     seeds and robots disjoint from the evaluation's (base seed 1000), the task's iterations.
     The task has tolerances, and success on the robot is what counts, so the value kept is
     the one with the fewest median roll-outs to the first success (``tuning_key``); ties
     (or no success at all) go to the most successes at the end, then the lowest median final
     cost;
   - evaluation: the task's repeats with the evaluation seeds of ``pi2kcca reproduce`` (base
     seed 0): success at the end, the median roll-outs on the robot to the first success (a run
     that never succeeded counts as infinite; none when fewer than half succeeded), and of the
     runs that reached success, how many kept it to the end, each under its own name;
3. the library's methods that take no exploration (registry kind "method": error-informed
   refinement, which learns from the measured errors; docs/algorithms.md), from the model's
   warm start, untuned, evaluated on the same robots.
"""

from __future__ import annotations

import concurrent.futures
import math
import statistics
from collections.abc import Callable, Sequence

import numpy as np

from pi2kcca.evaluators import RobotEvaluator, totals
from pi2kcca.executors import execute_spec, pool_context
from pi2kcca.optimizers import optimizer_info, optimizer_names
from pi2kcca.plan import RunSpec, derive_seed
from pi2kcca.runs import median_rollouts_to_success
from pi2kcca.starts import warm_start
from pi2kcca.task_files import task_of

STARTS = ("model", "demonstration")
# Multiples of the task's own exploration (its lambda_init, tuned for the demonstration's start).
SCALES = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0)
TUNING_SEEDS, TUNING_BASE_SEED, EVALUATION_BASE_SEED = 5, 1000, 0
NO_LEARNING = "the model's optimum, no learning"


def gap_spec(source, optimizer: str, start: str, exploration: float | None, repeat: int,
             base_seed: int, iterations: int) -> RunSpec:
    """The run of ``optimizer`` from ``start`` at ``exploration`` (None: a method without one)
    in repeat ``repeat``: its seed the optimiser's, its robot the repeat's (the same for every
    optimiser and start)."""
    name = source.name
    options = () if exploration is None else (("exploration", exploration),)
    return RunSpec(source, optimizer, repeat, derive_seed(base_seed, name, optimizer, repeat),
                   iterations, options, (), start,
                   derive_seed(base_seed, name, "robot", repeat))


def robot_seeds(name: str, repeats: int, base_seed: int = EVALUATION_BASE_SEED) -> list[int]:
    """The robots of the repeats 0..repeats-1 (those of gap_spec with this base seed)."""
    return [derive_seed(base_seed, name, "robot", r) for r in range(repeats)]


def outcome(spec: RunSpec) -> tuple[int | None, bool, bool, float]:
    """(roll-outs to the first success or None, success at the end, reached, final cost) of
    one run (a module-level function: worker processes run it)."""
    record = execute_spec(spec)
    s = record.success
    return (s.rollouts_to_success, s.at_end, s.reached, record.final_cost)


def summary(outcomes: Sequence[tuple[int | None, bool, bool, float]]) -> dict:
    """The figures of a set of runs' outcomes: median roll-outs to the first success
    (runs.median_rollouts_to_success), successes at the end, reached, kept (reached and
    successful at the end), the number of runs and the median final cost."""
    return {"median_rollouts": median_rollouts_to_success([o[0] for o in outcomes]),
            "at_end": sum(bool(o[1]) for o in outcomes),
            "reached": sum(bool(o[2]) for o in outcomes),
            "kept": sum(bool(o[1] and o[2]) for o in outcomes), "n": len(outcomes),
            "median_cost": float(statistics.median(o[3] for o in outcomes))}


def tuning_key(s: dict) -> tuple[float, int, float]:
    """The order of the tuning (lowest first): fewest median roll-outs to the first success
    (none: infinitely many), then most successes at the end, then lowest median final cost."""
    m = s["median_rollouts"]
    return (math.inf if m is None else m, -s["at_end"], s["median_cost"])


def choose_exploration(tuning: dict[float, dict]) -> float:
    """The exploration whose tuning summary comes first by ``tuning_key`` (of equal keys, the
    first in the grid's order)."""
    return min(tuning, key=lambda value: tuning_key(tuning[value]))


def model_optimum_on_robots(task, seeds: Sequence[int]) -> dict:
    """The model warm start executed on the robot of each seed, without learning: a summary
    (summary's keys, 0 roll-outs where it succeeds) with each robot's largest via miss (mm),
    ``via_mm``, and its cost on that robot."""
    weights = np.asarray(warm_start(task, "model").weights, dtype=float)
    outcomes, via = [], []
    for seed in seeds:
        evaluator = RobotEvaluator(task, seed)
        errors = evaluator.robot.tip_errors(weights)
        ok = bool(errors.within_tolerances)
        via.append(max(errors.via_mm))
        cost = float(totals(evaluator.costs(weights[None]))[0])
        outcomes.append((0 if ok else None, ok, ok, cost))
    return {**summary(outcomes), "via_mm": via}


# on_row(optimizer, start, exploration, summary): one evaluated row, as soon as it is known.
OnRow = Callable[[str, str, float, dict], None]


def compare_gap(source, optimizers: Sequence[str], workers: int = 1, repeats: int | None = None,
                iterations: int | None = None, scales: Sequence[float] = SCALES,
                tuning_seeds: int = TUNING_SEEDS, on_row: OnRow | None = None,
                log: Callable[[str], None] | None = None, methods: bool = True) -> dict:
    """Step 7 on one task with an actual robot (module docstring): {"iterations", "repeats",
    "scales", "tuning_seeds", "tolerances", "no_learning": model_optimum_on_robots' summary,
    "tuning": {(optimizer, start): {exploration: summary}}, "evaluation": {(optimizer, start):
    {**summary, "exploration"}}}. ``workers`` processes run the runs; ``log`` (if given) is
    told each row as it is done. With ``methods`` the registry's methods (item 3 of the
    module docstring) follow ``optimizers``."""
    task = task_of(source)
    if not task.has_actual_robot:
        raise ValueError(f"the task '{source.name}' has no [robot.actual]: step 7 of the "
                         "comparison is for a task executed on a robot beside its model")
    its = iterations or task.iterations
    reps = repeats or task.repeats
    grid = [s * task.exploration for s in scales]
    t = task.tolerances
    out = {"iterations": its, "repeats": reps, "scales": list(scales),
           "tuning_seeds": tuning_seeds, "tolerances": (t.via_mm, t.end_mm),
           "no_learning": model_optimum_on_robots(task, robot_seeds(source.name, reps)),
           "tuning": {}, "evaluation": {}}
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=pool_context()) as pool:
        extra = [m for m in optimizer_names("method") if methods and m not in optimizers]
        for optimizer in [*optimizers, *extra]:
            tuned = optimizer_info(optimizer).kind != "method"
            for start in STARTS if tuned else ("model",):
                tuning = {}
                for value in grid if tuned else ():
                    specs = [gap_spec(source, optimizer, start, value, r, TUNING_BASE_SEED, its)
                             for r in range(tuning_seeds)]
                    tuning[value] = summary(list(pool.map(outcome, specs)))
                best = choose_exploration(tuning) if tuned else None
                specs = [gap_spec(source, optimizer, start, best, r, EVALUATION_BASE_SEED, its)
                         for r in range(reps)]
                row = {**summary(list(pool.map(outcome, specs))), "exploration": best}
                out["tuning"][(optimizer, start)] = tuning
                out["evaluation"][(optimizer, start)] = row
                if on_row is not None:
                    on_row(optimizer, start, best, row)
                if log is not None:
                    shown = "none" if best is None else f"{best:g}"
                    log(f"{source.name}: {optimizer} from {start}: exploration {shown}, "
                        f"{row['at_end']}/{row['n']} successes at the end")
    return out


def _cells(s: dict) -> str:
    m = s["median_rollouts"]
    return (f"{s['at_end']}/{s['n']} | {'-' if m is None else f'{m:g}'} | "
            f"{s['reached']}, {s['kept']} | {s['median_cost']:.4g}")


def render_gap(results: dict[str, dict], labels: dict[str, str]) -> list[str]:
    """The Markdown of step 7: its protocol (this module's docstring) and a section per task,
    from {task name: compare_gap's result} ([] for none); ``labels``: the optimisers' names as
    shown."""
    if not results:
        return []
    lines = ["## Step 7: on a robot beside the model (the gap presets)", "",
             "Every roll-out" + __doc__.split("Every roll-out", 1)[1].rstrip(), ""]
    for name, result in results.items():
        lines += _render_task(name, result, labels)
    return lines


def _render_task(name: str, result: dict, labels: dict[str, str]) -> list[str]:
    via_mm, end_mm = result["tolerances"]
    none = result["no_learning"]
    seeds = result["tuning_seeds"]
    lines = [f"### {name}", "",
             f"Success: within {via_mm:g} mm of every via point and {end_mm:g} mm of the end "
             f"point, on the robot. {result['repeats']} evaluation robots, "
             f"{result['iterations']} iterations; exploration tuned over "
             + ", ".join(f"{s:g}" for s in result["scales"])
             + f" x the task's lambda_init on {seeds} other robot{'s' * (seeds != 1)}, by the "
             "fewest median roll-outs to the first success. *Roll-outs*: the median to the first "
             "success on the robot (`-`: fewer than half succeeded); *reached, kept*: how many "
             "runs ever met the tolerances, and how many of those still met them at the end.", "",
             "| optimiser | start | exploration | success at the end | roll-outs to the first "
             "success (median) | reached, kept | median final cost |",
             "|---|---|---:|---:|---:|---:|---:|",
             f"| {NO_LEARNING} | model | - | {_cells(none)} |"]
    for (optimizer, start), row in result["evaluation"].items():
        shown = "-" if row["exploration"] is None else f"{row['exploration']:.4g}"
        label = labels.get(optimizer) or optimizer_info(optimizer).label
        lines.append(f"| {label} | {start} | {shown} | "
                     f"{_cells(row)} |")
    via = none["via_mm"]
    lines += ["", f"The model's optimum misses the via points on the evaluation robots by "
              f"{min(via):.2f}-{max(via):.2f} mm (median {statistics.median(via):.2f}).", ""]
    return lines
