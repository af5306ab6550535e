"""The errors of experiments and sweeps: a user's mistake (``ExperimentError``, one line) and a
stop by Ctrl-C (``Interrupted``)."""

from __future__ import annotations

from pathlib import Path


class ExperimentError(ValueError):
    """A user mistake in an experiment's settings or output directory (one line)."""


class Interrupted(Exception):
    """The experiment was stopped (Ctrl-C); the finished runs are kept on disk."""

    def __init__(self, finished: int, total: int, runs_dir: Path, at_once: bool = False):
        super().__init__(f"{finished} of {total} runs finished")
        self.finished, self.total, self.runs_dir = finished, total, runs_dir
        # A second Ctrl-C: the runs in progress were ended, not waited for.
        self.at_once = at_once
