"""Where a run starts (issue 25, item 2): the demonstration's DMP, as in the paper, or a warm
start computed from what the library knows of the task (docs/tasks.md, "Warm start"):

- "model": the task's own cost minimised over the DMP weights on the planning model
  (``pi2kcca.model_warm_start``: Levenberg-Marquardt with exact derivatives through the DMP and
  the robot's Jacobians); on a robot that matches its model this solves the task with no
  roll-out, on one that does not (the gap presets) it is where learning should begin;
- "kinematic": the cheap variant (``pi2kcca.kinematic_warm_start``: the via configurations, a
  piecewise minimum-jerk path through them, a least-squares fit of the DMP on its positions).

A task file chooses with ``[learning] warm_start``; ``RunSpec.start`` (``run --warm-start``)
overrides it. A warm start is computed once per task and process: it depends on the task
alone, not on the run's seed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import pi2kcca

STARTS = ("demonstration", "model", "kinematic")

_CACHE: dict[tuple[str, str], Any] = {}


def task_start(task) -> str:
    """The start a task's file asks for ("demonstration" where it names none)."""
    return task.warm_start


def resolve_start(task, start: str | None) -> str:
    """``start`` if given (checked), else the task's own."""
    if start is None:
        return task_start(task)
    if start not in STARTS:
        raise ValueError(f"the start must be one of {', '.join(STARTS)}, got {start!r}")
    return start


def warm_start(task, method: str):
    """The WarmStartResult of ``method`` ("model" or "kinematic") on the task, computed once
    per task (by its TOML) and process."""
    key = (task.toml or task.name, method)
    if key not in _CACHE:
        if method == "model":
            _CACHE[key] = pi2kcca.model_warm_start(task)
        elif method == "kinematic":
            _CACHE[key] = pi2kcca.kinematic_warm_start(task)
        else:
            raise ValueError(f"a warm start is 'model' or 'kinematic', got {method!r}")
    return _CACHE[key]


def start_weights(task, start: str | None = None) -> tuple[str, np.ndarray | None]:
    """(the start used, its weights (D, M)); None for the demonstration's own weights (so that
    a run from the demonstration is bit for bit the paper's)."""
    start = resolve_start(task, start)
    if start == "demonstration":
        return start, None
    return start, np.asarray(warm_start(task, start).weights, dtype=float)
