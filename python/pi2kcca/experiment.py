"""The experiment runner: the paper's evaluation (Section 5) as a list of independent runs.

A run is one (task, algorithm, repeat): the optimiser starts from the task's demonstration DMP
and performs ``iterations`` updates. Runs are independent, so they are spread over worker
processes or a Ray cluster (``pi2kcca.executors``); each run's seed is derived from the base
seed and the run's names alone (``plan.derive_seed``), so the results do not depend on the
number of workers, on the order of the runs, or on which subset is run in one go.

Each finished run is written at once, atomically, by the calling process, as its own JSON file
under ``runs/`` of the output directory (``executors.perform_runs``, shared with sweeps): an
interrupted experiment keeps every finished run, and ``resume=True`` skips them.
``results.json`` aggregates the runs of the plan at the end (``pi2kcca.results``).

The parts live in modules of their own: ``plan`` (the plan and the optimiser's options),
``runs`` (one run), ``output`` (the output folder), ``results`` (the aggregate and its
definitions), ``task_files``, ``paper``, ``files`` and ``errors``. This module also re-exports
(``__all__``) the names that scripts of the previous release used through
``pi2kcca.experiment``, so that ``experiment.make_plan(...)`` and
``experiment.run_experiment(...)`` keep working.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable

from pi2kcca import executors
from pi2kcca.errors import ExperimentError, Interrupted
from pi2kcca.output import (
    check_output_dir,
    check_same_experiment,
    describe_status,
    output_lock,
    output_status,
    remove_temporary_files,
    write_plan,
)
from pi2kcca.paper import ALGORITHM_LABELS, ALGORITHMS
from pi2kcca.plan import ExperimentPlan, RunSpec, derive_seed, make_plan
from pi2kcca.results import aggregate, load_results, validate_results
from pi2kcca.runs import execute_run

__all__ = [
    "ALGORITHMS",
    "ALGORITHM_LABELS",
    "ExperimentError",
    "ExperimentPlan",
    "Interrupted",
    "RunSpec",
    "derive_seed",
    "describe_status",
    "execute_run",
    "load_results",
    "make_plan",
    "output_status",
    "run_experiment",
    "validate_results",
]


# --- The experiment -------------------------------------------------------------------------


def run_experiment(plan: ExperimentPlan, output: str | os.PathLike, workers: int | None = None,
                   resume: bool = False,
                   on_run: Callable[[Any, int, int, bool], None] | None = None,
                   on_start: Callable[[int, int], None] | None = None,
                   executor: Any = None, retries: int = 1,
                   on_failure: Callable[[dict[str, Any]], None] | None = None,
                   execute: Callable[[RunSpec], Any] | None = None,
                   command: str | None = None,
                   on_interrupt: Callable[[int], None] | None = None,
                   force: bool = False) -> dict[str, Any]:
    """Performs every run of the plan not already stored (with ``resume``), writing each to
    OUTPUT/runs/ as it finishes, then returns the aggregate (see ``results.aggregate``); it
    does not write results.json (``results.write_results`` does). First it locks the folder
    against other writers (``output.output_lock``), removes temporary files of killed writers
    and writes OUTPUT/plan.json (every planned run; ``command`` is recorded there, for the hint
    how to resume), so that an interrupted folder tells what is missing
    (``output.output_status``). A folder that holds another experiment (a plan.json of other
    runs) is refused with ExperimentError, or with ``force`` cleared of that experiment's files
    (``output.check_same_experiment``).

    ``executor`` is a ``pi2kcca.executors`` executor (default: local processes, ``workers`` of
    them); a run that raises is retried ``retries`` more times, and if it still fails, the
    other runs are finished and stored and ``executors.RunsFailed`` lists the failures.
    on_start(total, already_done) is called once; on_run(record, done, total, reused) after
    each run; on_failure(failure) after each failed attempt. Ctrl-C raises Interrupted after
    the runs in progress are stored (on_interrupt(n) first, n runs in progress; a second
    Ctrl-C gives them up). ``execute`` replaces ``executors.execute_spec`` (``runs.run``, for the
    four algorithms and the baselines alike; a test hook).
    """
    output = Path(output)
    check_output_dir(output)
    runs_dir = output / "runs"
    specs = plan.runs()
    jobs = [(spec, runs_dir) for spec in specs]
    with output_lock(output):
        remove_temporary_files(output)
        check_same_experiment(output, "reproduce", jobs, force, resume)
        write_plan(output, "reproduce", jobs, {"plan": plan.describe()}, command)
        if executor is None:
            executor = executors.LocalExecutor(max(1, min(workers or os.cpu_count() or 1,
                                                          len(specs) or 1)))
        records, failures = executors.perform_runs(
            jobs, executor, resume=resume, retries=retries, execute=execute,
            on_start=on_start, on_run=on_run, on_failure=on_failure,
            on_interrupt=on_interrupt)
    if failures:
        raise executors.RunsFailed(failures, len(specs))
    return aggregate(plan, records)
