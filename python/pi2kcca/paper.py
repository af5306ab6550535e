"""The paper's published numbers: its four algorithms and their names, the table and figure
numbers of each of its tasks, the iteration its joint-trajectory figures show, and its
Tables 2-5 (``paper_tables``, package data with their source)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

# The paper's four algorithms, in the order of its tables, and its names for them. The order is
# the paper's: paper_ordering_reproduced reads its finding (each algorithm better than the one
# before it) off it. plan.py takes this list from here (it also uses the numbers below).
ALGORITHMS = ("pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca")
ALGORITHM_LABELS = {
    "pi2": "PI2",
    "pi2_cma": "PI2-CMA",
    "pi2_kcca": "PI2-KCCA",
    "pi2_cma_kcca": "PI2-CMA-KCCA",
}
# The iteration at which the paper shows each task's joint trajectories: Figures 3, 5 and 7.
# Section 5.1's text says 35, the caption of its Figure 3 says 30; we follow the text.
PAPER_FIGURE_ITERATION = {"scara-one-via": 35, "scara-two-via": 50, "sawyer-one-via": 60}
# The paper's figure and table numbers per preset, for captions.
PAPER_NUMBERS = {
    "scara-one-via": {"table": 2, "learning_figure": 2, "joint_figure": 3},
    "scara-two-via": {"table": 3, "learning_figure": 4, "joint_figure": 5},
    "sawyer-one-via": {"table": 4, "learning_figure": 6, "joint_figure": 7},
}


def paper_tables() -> dict[str, Any]:
    """The paper's published Tables 2-5 (package data, with its source)."""
    path = Path(__file__).with_name("data") / "paper_tables.json"
    return json.loads(path.read_text(encoding="utf-8"))


def paper_key(task_name: str) -> str:
    return task_name.replace("-", "_")


def paper_values(task_name: str, tables: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """The paper's values for a preset: per algorithm the final cost as published (a number, or
    the list of five for PI2-CMA-KCCA), its best, and the average decline rate. None for a task
    that is not one of the paper's."""
    tables = tables or paper_tables()
    key = paper_key(task_name)
    if key not in tables["final_cost"]:
        return None
    out = {}
    for a in ALGORITHMS:
        published = tables["final_cost"][key][a]
        values = published if isinstance(published, list) else [published]
        out[a] = {"final_cost": published, "best": min(values),
                  "average_decline_rate": tables["average_decline_rate"][key][a]}
    return out


def paper_ordering_reproduced(stats: dict[str, dict[str, Any]], field: str) -> bool | None:
    """Whether PI2-CMA-KCCA < PI2-KCCA < PI2-CMA < PI2 holds for ``field`` of the final cost;
    None if not all four algorithms were run."""
    if any(a not in stats for a in ALGORITHMS):
        return None
    values = [stats[a][field] for a in reversed(ALGORITHMS)]
    return all(x < y for x, y in zip(values, values[1:]))
