"""A run's folder, as ``pi2kcca run`` (and ``pi2kcca_demo --output DIR``) leaves it: run.json
(the RunRecord), the learned policy (dmp.json, trajectory.csv, trajectory.json:
``export.export_policy``) and, unless asked not to, its figures (learning-curve.png, joints.png,
end-effector.png) and animation (animation.gif). ``write_run_folder`` writes one from a record
in Python, so a script gets what the command line writes.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from pi2kcca.errors import ExperimentError
from pi2kcca.export import export_policy
from pi2kcca.files import write_json_atomic
from pi2kcca.optimizers import optimizer_info
from pi2kcca.output import check_output_dir, output_lock
from pi2kcca.records import RunRecord, read_run_record

RUN_FILE = "run.json"
POLICY_FILES = ("dmp.json", "trajectory.csv", "trajectory.json")
FIGURE_FILES = ("learning-curve.png", "joints.png", "end-effector.png")
ANIMATION_FILE = "animation.gif"


def task_of_record(record: RunRecord):
    """The preset a record was made on, if its task is one and its TOML's hash matches;
    ValueError otherwise (give the task)."""
    import pi2kcca
    from pi2kcca.task_files import resolve_task, task_of

    if record.task not in list(pi2kcca.task_names()):
        raise ValueError(f"the run's task '{record.task}' is not a preset: give the task")
    source = resolve_task(record.task)
    if record.task_sha256 is not None and record.task_sha256 != source.sha256:
        raise ValueError(f"the run's task is named '{record.task}' but is not that preset (its "
                         "task_sha256 differs): give the task")
    return task_of(source)


def check_run_folder(folder: str | os.PathLike, spec: Any, force: bool = False) -> None:
    """Before a run writes ``folder``: ExperimentError (one line) if it holds the run.json of
    another run (other settings than the RunSpec ``spec``'s: task, algorithm, seed, iterations,
    options, start), which would be replaced without a word (issue 27: `run --animate` replaced
    the 1,000-iteration run of the command before it). With ``force``, or a folder without
    run.json or with this very run's, nothing is said. A run.json that is not a run record is
    refused too: the folder is not a run folder."""
    path = Path(folder) / RUN_FILE
    if force or not path.exists():
        return
    record = read_run_record(path)
    if record is None:
        raise ExperimentError(f"{path} is not a readable run record: use another --output, or "
                              "--force to replace it")
    ours = spec.settings()
    theirs = record.settings()
    differs = [k for k in sorted(set(ours) | set(theirs)) if ours.get(k) != theirs.get(k)]
    if differs:
        shown = ", ".join(f"its {k} {theirs.get(k)!r}, not {ours.get(k)!r}" for k in differs
                          if k != "task_sha256")
        raise ExperimentError(
            f"{folder} holds another run ({shown or 'another task file'}): use another --output, "
            "or --force to replace it")


def write_run_folder(record: RunRecord, folder: str | os.PathLike, task: Any = None, *,
                     figures: bool = True, animate: bool = False) -> list[str]:
    """Writes the run's folder (see the module's docstring) and returns the names of the files
    written. ``task``: the built task the run was made on (default: the preset the record
    names). The folder is locked while it is written (another pi2kcca process writing it is an
    error), each file is written whole or not at all, and figures or an animation of an earlier
    run that this call does not draw are removed, so the folder never mixes two runs."""
    folder = Path(folder)
    task = task_of_record(record) if task is None else task
    check_output_dir(folder)
    info = optimizer_info(record.algorithm)
    updates = record.updates
    with output_lock(folder):
        write_json_atomic(folder / RUN_FILE, record.to_json())
        meta = {"task": record.task, "algorithm": record.algorithm, "seed": record.seed,
                "iterations": updates, "final_cost": record.final_cost}
        if record.evaluator != "model":
            meta["evaluator"] = record.evaluator
        export_policy(task, record.final_weights, folder, meta)
        files = [RUN_FILE, *POLICY_FILES]
        drawn = set()
        if figures:
            drawn |= set(_draw_figures(record, folder, task, info))
        if animate:
            from pi2kcca.animation import animate as draw

            draw(task, task.dmp.rollout(task.grid, record.final_weights),
                 folder / ANIMATION_FILE,
                 title=f"{record.task}: {info.label}, {updates} iterations")
            drawn.add(ANIMATION_FILE)
        for name in (*FIGURE_FILES, ANIMATION_FILE):
            if name not in drawn:
                (folder / name).unlink(missing_ok=True)  # an earlier run's
        files += [n for n in (*FIGURE_FILES, ANIMATION_FILE) if n in drawn]
    return files


def _draw_figures(record: RunRecord, folder: Path, task, info) -> list[str]:
    from pi2kcca import plotting

    updates = record.updates
    where = "" if record.evaluator == "model" else f", measured in {record.evaluator}"
    plotting.single_learning_curve(
        record.learning_curve, record.history.get("best_cost"), folder / FIGURE_FILES[0],
        f"{record.task}, {info.math_label}: learning curve (seed {record.seed}{where})",
        record.algorithm, task.cost_space)
    final = task.dmp.rollout(task.grid, record.final_weights)
    plotting.joint_trajectories(task, {record.algorithm: final}, folder / FIGURE_FILES[1],
                                f"{record.task}: joint trajectories after {updates} "
                                f"iterations of {info.label}")
    plotting.end_effector_paths(task, {record.algorithm: task.end_effector_path(final)},
                                folder / FIGURE_FILES[2],
                                f"{record.task}: end-effector path after {updates} "
                                f"iterations of {info.label}")
    return list(FIGURE_FILES)
