"""The census of bad inputs (issue 16): runs every case of the corpus (this package) and
counts, per class, how each ended.

Each class runs in a worker process of its own (``python -m bad_inputs.census --worker CLASS``),
one case after the other, in a scratch folder that is also the worker's working directory (so
a command line's default ./results lands there). The worker announces each case before it
starts and reports its outcome after, one JSON line each; the parent watches:

- a case that does not report within HANG_SECONDS is a *hang*: the worker is killed and a new
  one goes on with the next case;
- a worker that dies during a case (a signal, an abort, the out-of-memory killer) is a *crash*
  of that case, and a new worker goes on with the next case.

So neither a hang nor a crash stops the census, and each is counted against its input. The
worker limits its address space (not under the sanitizers, which reserve terabytes of it):
an allocation that runs away is then a MemoryError, counted as a traceback, and not the
machine's out-of-memory killer at work.

Outcomes of a bad input (``expect="refuse"``): ``clean`` (refused with an expected exception
type, or for the command line a non-zero status and a short message on stderr, and the message
names what the case says it must), ``unclear`` (refused, but the message is empty or does not
name the bad value), ``accepted`` (not refused at all), ``traceback`` (an exception of another
type: SystemError, RuntimeError, KeyError, MemoryError...; for the command line one that
escapes ``main`` or a "Traceback" on stderr), ``crash``, ``hang``. A valid control
(``expect="accept"``) ends ``ok`` or ``refused``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import select
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from pathlib import Path

TESTS = Path(__file__).resolve().parent.parent  # tests/python, where the package is
HANG_SECONDS = float(os.environ.get("PI2KCCA_CENSUS_HANG_SECONDS", "30"))
MAX_MESSAGE = 2000  # characters: a refusal's message is read by a person
BAD_OUTCOMES = ("unclear", "accepted", "traceback", "crash", "hang")


# --- In the worker --------------------------------------------------------------------------


def _limit_memory() -> None:
    """At most the library's own cap on one object (16 GiB, or half the memory) plus 4 GiB of
    address space, unless a sanitizer runs (it reserves far more address space than it uses)."""
    if os.environ.get("ASAN_OPTIONS") or "asan" in os.environ.get("LD_PRELOAD", ""):
        return
    import resource

    pages = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    limit = int(min(16 * 2**30, pages / 2) + 4 * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _message_problem(case, message: str) -> str | None:
    """Why a refusal's message is not clear enough, or None."""
    if not message.strip():
        return "empty message"
    missing = [w for w in case.words if w not in message]
    if missing:
        return f"message does not name {', '.join(repr(w) for w in missing)}"
    wrong = [w for w in case.avoid if w in message]
    if wrong:
        return f"message says {', '.join(repr(w) for w in wrong)}, which is not the reason"
    if len(message) > MAX_MESSAGE:
        return f"a message of {len(message):,} characters"
    return None


def _cli_outcome(case, workdir: Path) -> dict:
    from pi2kcca import cli

    argv = case.argv(workdir)
    out, err = io.StringIO(), io.StringIO()
    status, escaped = None, None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(argv)
        except SystemExit as stop:  # argparse's errors, --help and --version
            status = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
        except BaseException as error:  # noqa: BLE001 - a real process shows a traceback
            escaped = error
    stderr = err.getvalue()
    detail = {"argv": argv, "status": status, "stderr": stderr[-2000:]}
    if escaped is not None:
        return {**detail, "outcome": "traceback", "error": type(escaped).__name__,
                "message": str(escaped)[:2000], "where": traceback.format_exc(limit=-3)[-1500:]}
    if "Traceback" in stderr:
        return {**detail, "outcome": "traceback"}
    if case.expect == "accept":
        return {**detail, "outcome": "ok" if status == case.status else "refused"}
    if status == 0:
        return {**detail, "outcome": "accepted"}
    lines = [line for line in stderr.splitlines() if line.strip()]
    problem = _message_problem(case, stderr)
    if status != case.status:
        problem = f"exit status {status}, expected {case.status}"
    elif len(lines) > case.max_lines:
        problem = f"{len(lines)} lines on stderr, expected at most {case.max_lines}"
    elif problem is None and not stderr.startswith("pi2kcca"):
        problem = "stderr does not start with the program's name"
    return {**detail, "outcome": "unclear" if problem else "clean", "problem": problem}


def _api_outcome(case, workdir: Path) -> dict:
    try:
        result = case.call(workdir)
    except BaseException as error:  # each is classified below
        if isinstance(error, (KeyboardInterrupt, SystemExit)):
            raise
        message = str(error)
        detail = {"error": type(error).__name__, "message": message[:2000]}
        unexpected = isinstance(error, case.never) or not isinstance(error, case.errors)
        if unexpected:
            return {**detail, "outcome": "traceback",
                    "where": traceback.format_exc(limit=-3)[-1500:]}
        if case.expect == "accept":
            return {**detail, "outcome": "refused"}
        problem = _message_problem(case, message)
        return {**detail, "outcome": "unclear" if problem else "clean", "problem": problem}
    if case.expect == "accept":
        return {"outcome": "ok"}
    return {"outcome": "accepted", "result": repr(result)[:300]}


def worker(class_name: str, start: int) -> None:
    """Runs the cases of one class from `start` on, reporting on the original stdout."""
    import faulthandler

    import bad_inputs

    report = os.fdopen(os.dup(1), "w", buffering=1)
    # What the library or a case prints at the C level must not mix with the reports.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    faulthandler.enable()  # a crash leaves the Python stack of the case on stderr
    _limit_memory()
    cases = bad_inputs.cases_of(class_name)
    root = Path.cwd()
    for index in range(start, len(cases)):
        case = cases[index]
        report.write(json.dumps({"begin": index, "timeout": case.timeout}) + "\n")
        print(f"--- case {index}: {case.name}", file=sys.stderr, flush=True)
        workdir = root / f"case-{index:04d}"
        workdir.mkdir(exist_ok=True)
        started = time.perf_counter()
        outcome = _cli_outcome(case, workdir) if case.kind == "cli" else _api_outcome(
            case, workdir)
        outcome["seconds"] = round(time.perf_counter() - started, 4)
        report.write(json.dumps({"index": index, **outcome}, default=str) + "\n")
    report.write(json.dumps({"done": True}) + "\n")


# --- In the parent ------------------------------------------------------------------------


def _environment() -> dict:
    env = dict(os.environ)
    if env.get("ASAN_OPTIONS"):
        # No address-space limit under AddressSanitizer (see _limit_memory): an allocation of
        # more than 4 GiB (no case needs one) is an ASan report, not the out-of-memory killer.
        env["ASAN_OPTIONS"] += ":max_allocation_size_mb=4096"
    package = str(Path(__import__("pi2kcca").__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(TESTS), package] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    env.setdefault("MPLBACKEND", "Agg")
    env["OMP_NUM_THREADS"] = env["OPENBLAS_NUM_THREADS"] = "1"  # classes run side by side
    return env


class _Lines:
    """The lines a worker writes, read with a deadline (select on the descriptor itself: a
    buffered reader could hold a line that select no longer sees)."""

    def __init__(self, fd: int):
        self.fd, self.buffer = fd, b""

    def next(self, deadline: float) -> bytes | None:
        """The next line; b"" at the end of the stream, None if none came by the deadline."""
        while b"\n" not in self.buffer:
            ready, _, _ = select.select([self.fd], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                return None
            chunk = os.read(self.fd, 1 << 16)
            if not chunk:
                return b""
            self.buffer += chunk
        line, self.buffer = self.buffer.split(b"\n", 1)
        return line + b"\n"


def run_class(class_name: str, n_cases: int, scratch: Path) -> list[dict]:
    """Every case of a class, in workers started as needed; one outcome per case."""
    results: dict[int, dict] = {}
    start = 0
    log = scratch / "worker.log"
    while start < n_cases:
        with open(log, "ab") as errors:
            process = subprocess.Popen(
                [sys.executable, "-m", "bad_inputs.census", "--worker", class_name,
                 "--start", str(start)],
                stdout=subprocess.PIPE, stderr=errors, cwd=scratch, env=_environment())
        # The case in progress (None between cases), and the one the worker does next.
        current, following = None, start
        begun, limit = time.monotonic(), HANG_SECONDS
        lines = _Lines(process.stdout.fileno())
        try:
            while True:
                line = lines.next(begun + limit)
                if line is None:  # no report in time: the case in progress hangs
                    process.kill()
                    process.wait()
                    index = following if current is None else current
                    results[index] = {"index": index, "outcome": "hang",
                                      "message": f"no outcome after {limit:g} s"}
                    start = index + 1
                    break
                if not line:  # the worker is gone
                    code = process.wait()
                    index = following if current is None else current
                    text = log.read_text(errors="replace")
                    # What the case printed: for a crash, faulthandler's stack of it.
                    tail = text[text.rfind(f"--- case {index}:"):][:2000]
                    results[index] = {"index": index, "outcome": "crash",
                                      "message": f"worker exit status {code}", "stderr": tail}
                    start = index + 1
                    break
                message = json.loads(line)
                if "begin" in message:
                    current, begun = message["begin"], time.monotonic()
                    limit = message["timeout"] or HANG_SECONDS
                elif "done" in message:
                    process.wait()
                    start = n_cases
                    break
                else:
                    results[message["index"]] = message
                    current, following = None, message["index"] + 1
                    begun, limit = time.monotonic(), HANG_SECONDS
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
            process.stdout.close()
    return [results[i] for i in range(n_cases)]


class Census(dict):
    """{class name: [(case, outcome), ...]}, and in ``seconds`` each class's wall time."""

    seconds: dict[str, float]


def census(class_names: list[str] | None = None, jobs: int | None = None) -> Census:
    """The outcome of every case of every class (or of those named), `jobs` classes at a time
    (default: the number of cores)."""
    import bad_inputs

    names = class_names or bad_inputs.class_names()
    corpus = {name: bad_inputs.cases_of(name) for name in names}
    # The slowest classes first, so that the last to finish is a short one.
    pending = sorted(names, key=lambda n: -bad_inputs.CLASS_WEIGHT.get(n, 1))
    out: dict[str, list] = {}
    seconds: dict[str, float] = {}
    lock = threading.Lock()

    def work() -> None:
        while True:
            with lock:
                if not pending:
                    return
                name = pending.pop(0)
            started = time.perf_counter()
            with tempfile.TemporaryDirectory(prefix="pi2kcca-census-") as scratch:
                outcomes = run_class(name, len(corpus[name]), Path(scratch))
            with lock:
                out[name] = list(zip(corpus[name], outcomes))
                seconds[name] = time.perf_counter() - started

    threads = [threading.Thread(target=work) for _ in range(jobs or os.cpu_count() or 1)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    result = Census((name, out[name]) for name in names)
    result.seconds = {name: seconds[name] for name in names}
    return result


def table(results: Census) -> str:
    """The census as a Markdown table: per class the bad inputs tried and how they ended, the
    valid controls, and the class's wall time."""
    head = ("| class | bad inputs | clean errors | unclear messages | accepted | tracebacks | "
            "crashes | hangs | controls ok | s |")
    rows = [head, "|---|" + "---:|" * 9]
    totals = [0] * 9
    for name, pairs in results.items():
        bad = [o["outcome"] for c, o in pairs if c.expect == "refuse"]
        controls = [o["outcome"] for c, o in pairs if c.expect == "accept"]
        counts = [len(bad), bad.count("clean"), bad.count("unclear"), bad.count("accepted"),
                  bad.count("traceback"), bad.count("crash"), bad.count("hang"),
                  controls.count("ok"), len(controls)]
        totals = [t + c for t, c in zip(totals, counts)]
        rows.append(f"| {name} | " + " | ".join(str(c) for c in counts[:7])
                    + f" | {counts[7]} of {counts[8]} | {results.seconds[name]:.1f} |")
    rows.append("| **all** | " + " | ".join(f"**{c}**" for c in totals[:7])
                + f" | **{totals[7]} of {totals[8]}** | |")
    return "\n".join(rows)


def defects(pairs) -> list[str]:
    """One line per case that did not end as it should."""
    lines = []
    for case, outcome in pairs:
        wrong = (outcome["outcome"] in BAD_OUTCOMES if case.expect == "refuse"
                 else outcome["outcome"] != "ok")
        if wrong:
            what = {k: outcome[k] for k in ("error", "message", "problem", "status", "stderr",
                                            "result") if outcome.get(k)}
            lines.append(f"{case.name} [{outcome['outcome']}]: {case.describe()} -> "
                         + json.dumps(what)[:1500])
    return lines


def main(argv: list[str]) -> int:
    import argparse

    parser = argparse.ArgumentParser(description="The census of bad inputs (issue 16).")
    parser.add_argument("--worker", metavar="CLASS", help=argparse.SUPPRESS)
    parser.add_argument("--start", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--classes", nargs="+", metavar="CLASS",
                        help="only these classes (default: all)")
    parser.add_argument("--jobs", type=int, help="classes at a time (default: the cores)")
    parser.add_argument("--defects", action="store_true",
                        help="also list every case that did not end as it should")
    parser.add_argument("--messages", action="store_true",
                        help="also print every case's outcome and message")
    args = parser.parse_args(argv)
    if args.worker:
        worker(args.worker, args.start)
        return 0
    started = time.perf_counter()
    results = census(args.classes, args.jobs)
    print(table(results))
    print(f"\n({time.perf_counter() - started:.1f} s)")
    if args.messages:
        for pairs in results.values():
            for case, outcome in pairs:
                said = outcome.get("message") or outcome.get("stderr") or ""
                print(f"{case.name} [{outcome['outcome']}] {outcome.get('seconds', '')}: "
                      f"{said.strip()[:400]!r}")
    found = [line for pairs in results.values() for line in defects(pairs)]
    if args.defects and found:
        print("\n" + "\n".join(found))
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
