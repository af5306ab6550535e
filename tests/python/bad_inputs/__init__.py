"""The corpus of bad inputs of issue 16's census, by class, with a few valid controls per class
so that the census can fail both ways (a bad input accepted, a good one refused).

Each ``Case`` is one input: a call of the Python API, or a command line run in-process
through ``pi2kcca.cli.main``. A bad input must be refused cleanly: by the API with an exception
of an expected type (ValueError, TypeError, OSError, or what the case names) whose message
contains the case's ``words`` (the key, argument or value it is about); by the command line
with a non-zero exit status (2 unless the case says otherwise) and a message of at most
``max_lines`` lines on stderr that contains the words. ``census`` runs the cases and counts the
outcomes; ``python tests/python/bad_inputs --defects`` prints the table and every case that did
not end as it should.

The classes, one module each: task files (``task_files``), URDF files (``robots``), CSV
recordings (``demonstrations``), the Python API (``api``) and the command line (``cli``).
Families are generated where the input space is a product (every numeric key of a preset task
file x NaN, inf, -inf, -1, 0, 1e300, a string, an array, a boolean and a date), and each
entry's expected outcome is worked out from the loader's rules (cpp/src/tasks/task_config.cpp,
the URDF and CSV readers, the bindings and cli.py): a combination those rules accept (a cost
weight of 0, say) is a control, not a bad input.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from pathlib import Path
from typing import Any, Callable

NAN, INF = math.nan, math.inf

# Never a clean refusal, whatever a case allows: errors of the interpreter or of the library's
# internals. (UnicodeError is a ValueError, but one the library should not let through.)
NEVER = (SystemError, MemoryError, RecursionError, UnicodeError, KeyError, IndexError,
         AttributeError, AssertionError, NotImplementedError)
USER_ERRORS = (ValueError, TypeError)
FILE_ERRORS = (ValueError, TypeError, OSError)


@dataclasses.dataclass(frozen=True)
class Case:
    cls: str  # the census class
    name: str  # unique id
    text: str  # the input, for people (unique too: no input is counted twice)
    kind: str = "api"  # "api" (call) or "cli" (argv)
    expect: str = "refuse"  # or "accept" for a valid control
    words: tuple[str, ...] = ()  # what the message must contain
    avoid: tuple[str, ...] = ()  # what it must not say (a misleading reason)
    call: Callable[[Path], Any] | None = None  # the API call, given a scratch folder
    argv: Callable[[Path], list[str]] | None = None  # the command line, given a scratch folder
    errors: tuple[type, ...] = USER_ERRORS
    never: tuple[type, ...] = NEVER
    status: int = 2  # the command line's exit status for this input
    max_lines: int = 1
    timeout: float | None = None  # seconds after which it hangs (default: the census's)

    def describe(self) -> str:
        return self.text


class Corpus:
    """Collects the cases of the classes."""

    def __init__(self):
        self.cases: list[Case] = []

    def api(self, cls: str, name: str, call: Callable[[Path], Any], text: str,
            words: tuple[str, ...] | str = (), **options) -> None:
        words = (words,) if isinstance(words, str) else tuple(words)
        self.cases.append(Case(cls, name, text, "api", call=call, words=words, **options))

    def control(self, cls: str, name: str, call: Callable[[Path], Any], text: str,
                **options) -> None:
        self.cases.append(Case(cls, name, text, "api", "accept", call=call, **options))

    def cli(self, cls: str, name: str, argv, words: tuple[str, ...] | str = (),
            text: str | None = None, expect: str = "refuse", **options) -> None:
        """A command line: argv is a list, or a function of the scratch folder giving one."""
        make = argv if callable(argv) else (lambda folder, argv=list(argv): list(argv))
        words = (words,) if isinstance(words, str) else tuple(words)
        shown = text or "pi2kcca " + " ".join(argv if not callable(argv) else ["<files>"])
        self.cases.append(Case(cls, name, shown, "cli", expect, words=words, argv=make,
                               **options))


def is_number(value) -> bool:
    """An int or a float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def write(folder: Path, name: str, content: str | bytes) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


# --- The classes ------------------------------------------------------------------------------

TASK = "task files"
URDF = "URDF files"
CSV = "CSV demonstrations"
API_DMP = "API: TimeGrid, Dmp, DmpRollout, fit_dmp"
API_COST = "API: ViaPointCost, TaskSpaceCost"
API_OPT = "API: Optimizer, ask/tell"
API_TASK = "API: Task, KinematicsSolver"
API_KCCA = "API: Kcca"
CLI_RUN = "CLI: pi2kcca run"
CLI_REPRODUCE = "CLI: pi2kcca reproduce"
CLI_SWEEP = "CLI: pi2kcca sweep"
CLI_FIT = "CLI: pi2kcca fit"
CLI_OTHER = "CLI: tasks, report, status, top level"

# The classes in the census's order: the module and function that add each one's cases.
CLASSES = {
    TASK: ("task_files", "task_file_cases"),
    URDF: ("robots", "urdf_cases"),
    CSV: ("demonstrations", "csv_cases"),
    API_DMP: ("api", "dmp_api_cases"),
    API_COST: ("api", "cost_api_cases"),
    API_OPT: ("api", "optimizer_api_cases"),
    API_TASK: ("api", "task_api_cases"),
    API_KCCA: ("api", "kcca_api_cases"),
    CLI_RUN: ("cli", "cli_run_cases"),
    CLI_REPRODUCE: ("cli", "cli_reproduce_cases"),
    CLI_SWEEP: ("cli", "cli_sweep_cases"),
    CLI_FIT: ("cli", "cli_fit_cases"),
    CLI_OTHER: ("cli", "cli_other_cases"),
}
# Roughly how long each class takes (the census starts the slow ones first).
CLASS_WEIGHT = {TASK: 3, URDF: 7, CLI_RUN: 9, CLI_REPRODUCE: 12, CLI_SWEEP: 3, CLI_FIT: 8,
                CLI_OTHER: 3}

_CACHE: dict[str, list[Case]] = {}


def class_names() -> list[str]:
    return list(CLASSES)


def cases_of(name: str) -> list[Case]:
    """The cases of a class, made once per process."""
    if name not in _CACHE:
        module, function = CLASSES[name]
        corpus = Corpus()
        getattr(importlib.import_module(f"{__name__}.{module}"), function)(corpus)
        _CACHE[name] = corpus.cases
    return _CACHE[name]
