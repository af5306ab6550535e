"""Where the runs of an experiment or a sweep are performed: local worker processes or Ray.

An executor only moves work: it takes RunSpecs, performs each with ``execute_spec`` (the run
loop, ``runs.run``, for the four algorithms and the baselines alike) or another picklable
function somewhere, and hands back outcomes as they finish. Everything that must
be the same whichever executor ran the runs lives once, in ``perform_runs``, in the calling
process: which runs resume reuses, writing each finished run atomically under ``runs/``,
recording a failed attempt in its own file, retrying it, the progress callbacks and Ctrl-C.
Since a run's result depends only on its RunSpec (its seed is derived from names, see
``plan.derive_seed``), the records are identical whichever executor and however many
workers performed them.

- ``LocalExecutor``: a ``concurrent.futures.ProcessPoolExecutor`` (no extra dependency); with
  one worker, the runs are performed in the calling process.
- ``RayExecutor``: one Ray task per run (``pip install "pi2kcca[ray]"``), on a local Ray
  instance or the cluster at ``address``; Ray is imported only when this executor is chosen.

Every worker process of the package (runs, figures, comparisons) is set up here too
(``pool_context``, ``init_worker``).
"""

from __future__ import annotations

import collections
import concurrent.futures
import contextlib
import logging
import os
import queue
import signal
import sys
import threading
import time
import traceback
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from pi2kcca import runs
from pi2kcca.errors import ExperimentError, Interrupted
from pi2kcca.files import write_json_atomic
from pi2kcca.output import _HELD_LOCKS
from pi2kcca.plan import RunSpec
from pi2kcca.records import RunRecord

EXECUTORS = ("local", "ray")
FAILED_FORMAT = "pi2kcca.failed-run"


class RunsFailed(RuntimeError):
    """Some runs still failed after their retries; every other run finished and is stored."""

    def __init__(self, failures: list[dict[str, Any]], total: int):
        first = failures[0]
        super().__init__(f"{len(failures)} of {total} runs failed (first: {first['key']}: "
                         f"{first['error']}); see {first['file']}")
        self.failures, self.total = failures, total


# --- What a worker does ----------------------------------------------------------------------


def execute_spec(spec: RunSpec) -> RunRecord:
    """Performs one run of a plan (``runs.run`` on the task's model): one of the four
    algorithms' or a baseline's, through the same workers, files, retries, resume and Ctrl-C."""
    return runs.run(spec)


def load_stored(spec: RunSpec, runs_dir: Path) -> RunRecord | None:
    """The stored record of a run made with the same settings (``runs.load_stored_run``)."""
    return runs.load_stored_run(spec, runs_dir)


def attempt(execute: Callable[[RunSpec], RunRecord], spec: RunSpec) -> tuple[str, Any]:
    """Performs one run in a worker: ("ok", record) or ("error", (message, traceback)). Errors
    are caught here, not in the caller, so that one raising run never takes the pool down."""
    try:
        return "ok", execute(spec)
    except Exception as error:  # noqa: BLE001 - any error of a run is that run's failure
        message = f"{type(error).__name__}: {error}".strip()
        return "error", (" ".join(message.split()), traceback.format_exc())


class FailOn:
    """A test hook: performs runs with ``execute_spec`` except those whose key (TASK/ALGORITHM/
    REPEAT) is listed, which raise RuntimeError, or with ``crash=True`` kill their worker
    process (as a segfault or the out-of-memory killer would). With ``once`` (a file path) the
    failure happens only while that file does not exist, and creates it: a transient failure,
    the same across processes and machines sharing the folder. Picklable, so it reaches Ray
    workers by reference."""

    def __init__(self, keys: Iterable[str], crash: bool = False, once: str | None = None):
        self.keys, self.crash, self.once = frozenset(keys), crash, once

    def __call__(self, spec: RunSpec) -> RunRecord:
        if spec.key in self.keys:
            if self.once is None or _claim(self.once):
                if self.crash:
                    os._exit(3)
                raise RuntimeError(f"injected failure of {spec.key}")
        return execute_spec(spec)


def _claim(path: str) -> bool:
    """True for the first caller only, across processes (O_EXCL creation)."""
    try:
        os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        return True
    except FileExistsError:
        return False


# --- Worker processes ------------------------------------------------------------------------


def pool_context():
    """The multiprocessing context of every worker pool (runs, figures, comparisons): the
    platform's default (fork on Linux, which needs no ``if __name__ == "__main__"`` guard in a
    user's script), except in a process that has loaded gRPC, as Ray does even after
    ``ray.shutdown()``. A fork of such a process can abort in gRPC's fork handlers, at random
    (grpc/grpc doc/fork_support.md; seen here as a worker dying right after a Ray test), so its
    workers come from a fork server instead: a fresh process that never loaded gRPC."""
    import multiprocessing

    if sys.platform.startswith("linux") and any(m in sys.modules for m in ("ray", "grpc")):
        return multiprocessing.get_context("forkserver")
    return None


def init_worker(parent: int | None = None) -> None:
    """The initializer of every worker process (runs and figures); ``parent`` is the pid of
    the process that starts the pool.

    Ctrl-C reaches the whole process group: the workers finish (and store) the run they are on
    while the parent stops handing out new ones. A worker also dies with its parent: without
    that, a parent killed alone (SIGKILL, the out-of-memory killer) would leave its idle
    workers waiting for work forever. And a worker lets go of the parent's lock of the output
    folder, which it inherited (a copy of the descriptor; the parent's lock stays)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent(parent)
    for fd, _count in _HELD_LOCKS.values():
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD_LOCKS.clear()


@contextlib.contextmanager
def _sigint_held():
    """Holds SIGINT back (blocked, not lost) in this thread while the block runs, where that
    is possible (POSIX, the main thread); a Ctrl-C meanwhile arrives when it ends."""
    if not hasattr(signal, "pthread_sigmask") or \
            threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def end_processes(processes, grace: float = 1.0) -> None:
    """Ends worker processes without waiting on them for more than ``grace`` seconds (twice):
    SIGTERM, then SIGKILL for those still there, each reaped if it has gone."""
    processes = [p for p in processes if p.exitcode is None]
    for process in processes:
        with contextlib.suppress(Exception):
            process.terminate()
    deadline = time.monotonic() + grace
    for process in processes:
        process.join(timeout=max(0.0, deadline - time.monotonic()))
    for process in processes:
        if process.exitcode is None:
            with contextlib.suppress(Exception):
                process.kill()
    deadline = time.monotonic() + grace
    for process in processes:
        process.join(timeout=max(0.0, deadline - time.monotonic()))


def end_worker_processes() -> None:
    """Ends every worker process this process started (multiprocessing's children: run and
    figure pools alike), for a command stopped by Ctrl-C that must not wait for them."""
    import multiprocessing

    end_processes(multiprocessing.active_children())


def _die_with_parent(parent: int | None) -> None:
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        return
    # The parent may have died before prctl: then this process is already an orphan. (With
    # the forkserver start method the parent of a worker is the fork server, so the pool's
    # process is asked directly whether it is still there.)
    if parent is not None and os.getppid() != parent:
        try:
            os.kill(parent, 0)
        except ProcessLookupError:
            os._exit(1)
        except OSError:  # alive, but another user's: not ours to judge
            pass


# --- The executors -------------------------------------------------------------------------

# An outcome: (job index, "ok" | "error", record | (message, traceback)).
Outcome = tuple[int, str, Any]


def _exit_statuses(pool) -> str:
    """The exit statuses of a broken pool's workers, e.g. "SIGABRT, SIGTERM" (the pool stops
    the surviving workers with SIGTERM). Reads the pool's private process table and manager
    thread, which every CPython since 3.9 has; "unknown" without them.

    The pool fails the futures first and reaps its workers after, in its manager thread. Reaping
    them from this thread as well would race it: under a fork server both threads read each
    worker's status pipe, and the loser records exit code 255. So wait for that thread to
    finish, then only read the statuses it stored."""
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout=5.0)
        if manager.is_alive():
            return "unknown"
    processes = getattr(pool, "_processes", None) or {}
    statuses = []
    for process in list(processes.values()):
        code = process.exitcode
        if code is not None and code < 0:
            try:
                statuses.append(signal.Signals(-code).name)
            except ValueError:
                statuses.append(f"signal {-code}")
        elif code is not None:
            statuses.append(f"exit code {code}")
    return ", ".join(sorted(statuses)) or "unknown"


class LocalExecutor:
    """Worker processes on this machine (default: one per core)."""

    name = "local"

    def __init__(self, workers: int | None = None):
        self.workers = max(1, workers or os.cpu_count() or 1)
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None
        # Each future with its run's index and the pool it went to (for a dead worker's
        # status: a retry may already be on a new pool when the old one's futures come back).
        self._futures: dict[concurrent.futures.Future, tuple[int, Any]] = {}
        # Futures as they finish, put there by their done-callbacks (see wait()).
        self._finished: queue.SimpleQueue = queue.SimpleQueue()
        self._inline: collections.deque = collections.deque()

    def describe(self) -> str:
        return f"{self.workers} worker process{'es' if self.workers > 1 else ''}"

    def submit(self, index: int, execute: Callable, spec: RunSpec) -> None:
        if self.workers == 1:
            self._inline.append((index, execute, spec))
            return
        if self._pool is None:
            # A pool broken by a dead worker cannot take work again; a new one replaces it.
            # Its workers are forked in its first submit: Ctrl-C is held back meanwhile, since
            # one arriving inside a fork was lost ("Exception ignored in ... _releaseLock:
            # KeyboardInterrupt" from logging's fork handler) and one arriving before the pool
            # is recorded here could leave its workers unknown to stop() and kill().
            with _sigint_held():
                pool = concurrent.futures.ProcessPoolExecutor(
                    max_workers=self.workers, mp_context=pool_context(),
                    initializer=init_worker, initargs=(os.getpid(),))
                self._track(pool.submit(attempt, execute, spec), index, pool)
                self._pool = pool
            return
        self._track(self._pool.submit(attempt, execute, spec), index, self._pool)

    def _track(self, future: concurrent.futures.Future, index: int, pool) -> None:
        self._futures[future] = index, pool
        future.add_done_callback(self._finished.put)

    def busy(self) -> bool:
        return bool(self._inline or self._futures)

    def wait(self) -> list[Outcome]:
        if self._inline:
            index, execute, spec = self._inline.popleft()
            return [(index, *attempt(execute, spec))]
        # Not concurrent.futures.wait: it takes the lock of every future in turn, and a Ctrl-C
        # between two of them left locks held by this thread for ever. The pool's manager
        # thread then blocked on the next result, never stopped the workers (left waiting
        # for work: one reading the call queue's pipe, the other on its lock), and the
        # pool's shutdown, the first Ctrl-C's wait and the interpreter's exit all waited on
        # it (issue 27). A queue filled by done-callbacks holds no lock of a future here.
        done = [self._finished.get()]
        with contextlib.suppress(queue.Empty):
            while True:
                done.append(self._finished.get_nowait())
        return [self._outcome(f) for f in done if f in self._futures]

    def _outcome(self, future: concurrent.futures.Future) -> Outcome:
        index, pool = self._futures.pop(future)
        try:
            return (index, *future.result())
        except concurrent.futures.process.BrokenProcessPool as error:
            # Python's pool cannot tell which run killed the worker: every run in flight
            # fails this attempt, and the pool is rebuilt for the retries. The workers' exit
            # statuses say how (a signal, the out-of-memory killer's SIGKILL, an exit code).
            if self._pool is pool:
                self._pool = None
            statuses = _exit_statuses(pool)
            cause = f"; {str(error.__cause__).strip()}" if error.__cause__ else ""
            return index, "error", (f"worker process died (BrokenProcessPool; worker exit "
                                    f"statuses: {statuses}){cause}", "")
        except Exception as error:  # noqa: BLE001 - e.g. a record that cannot be pickled
            return index, "error", (f"{type(error).__name__}: {error}", "")

    def in_progress(self) -> int:
        """How many runs stop() will wait for: those the workers perform now and those already
        handed to them (Python's pool queues a few beyond its workers, and runs them too)."""
        return sum(f.running() for f in self._futures)

    def stop(self) -> list[Outcome]:
        """After Ctrl-C: hands out nothing more, waits for the runs in progress (the workers
        ignore SIGINT) and returns their outcomes, so that they are stored too."""
        self._inline.clear()
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        finished = [f for f in self._futures if f.done() and not f.cancelled()]
        return [self._outcome(f) for f in finished]

    def kill(self) -> None:
        """After a second Ctrl-C: ends the runs in progress at once (their work is lost).

        Nothing here waits without a bound: the workers get SIGTERM, and SIGKILL if they are
        still there after a second (a run in C++ code, or a worker stuck on a lock of the
        pool's queues); then the pool's manager thread, which notices the dead workers and
        ends, is given a second. (pool.shutdown(wait=True), or joining a worker, could wait
        for ever: the double Ctrl-C of issue 27 hung on a worker blocked reading the pool's
        call queue and another on its lock.)"""
        self._inline.clear()
        pool, self._pool = self._pool, None
        if pool is not None:
            processes = list((getattr(pool, "_processes", None) or {}).values())
            manager = getattr(pool, "_executor_manager_thread", None)
            end_processes(processes)
            with contextlib.suppress(Exception):  # (a pool half shut down by the first Ctrl-C)
                pool.shutdown(wait=False, cancel_futures=True)
            # The manager thread, left to end while the interpreter exits, raced with
            # concurrent.futures' exit handler over its wake-up pipe (CPython 3.11: "OSError:
            # [Errno 9] Bad file descriptor" after the message, seen under load).
            if manager is not None:
                manager.join(timeout=1.0)
        self._futures.clear()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def import_ray():
    try:
        import ray
    except ImportError:
        raise ExperimentError("the ray executor needs Ray: pip install \"pi2kcca[ray]\" (or "
                              "pip install \"ray>=2.9\")") from None
    return ray


class RayExecutor:
    """One Ray task per run. Connects to ``address`` (e.g. "auto" or "ray://host:10001"), or
    uses the Ray instance this process already started, or starts a local one with ``workers``
    CPUs. At most ``workers`` tasks are in flight when given, else Ray's CPU count decides."""

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None):
        ray = self._ray = import_ray()
        self._owns = False
        if not ray.is_initialized():
            # Quiet: Ray's start-up banner would break the one-line status of the CLI.
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                      "logging_level": logging.WARNING}
            if address:
                kwargs["address"] = address
            elif workers:
                kwargs["num_cpus"] = workers
            try:
                ray.init(**kwargs)
            except Exception as error:  # noqa: BLE001 - Ray raises many kinds here
                where = f"at {address}" if address else "locally"
                raise ExperimentError(f"cannot start or reach Ray {where}: "
                                      f"{' '.join(str(error).split())}") from None
            self._owns = True
        # max_retries=0: retries are ours (perform_runs), the same for both executors.
        self._remote = ray.remote(max_retries=0)(attempt)
        self.limit = workers
        self._queue: collections.deque = collections.deque()
        self._refs: dict[Any, int] = {}

    def describe(self) -> str:
        cpus = int(self._ray.cluster_resources().get("CPU", 0))
        return f"Ray ({cpus} CPUs" + (f", at most {self.limit} at once)" if self.limit else ")")

    def submit(self, index: int, execute: Callable, spec: RunSpec) -> None:
        self._queue.append((index, execute, spec))
        self._fill()

    def _fill(self) -> None:
        while self._queue and (not self.limit or len(self._refs) < self.limit):
            index, execute, spec = self._queue.popleft()
            self._refs[self._remote.remote(execute, spec)] = index

    def busy(self) -> bool:
        return bool(self._queue or self._refs)

    def wait(self) -> list[Outcome]:
        ready, _ = self._ray.wait(list(self._refs), num_returns=1)
        out = [self._outcome(ref) for ref in ready]
        self._fill()
        return out

    def _outcome(self, ref) -> Outcome:
        index = self._refs.pop(ref)
        try:
            return (index, *self._ray.get(ref))
        except Exception as error:  # noqa: BLE001 - a dead worker or node: WorkerCrashedError..
            return index, "error", (f"{type(error).__name__}: {' '.join(str(error).split())}",
                                    "")

    def in_progress(self) -> int:
        """Always 0: stop() cancels the runs in progress rather than wait for them."""
        return 0

    def kill(self) -> None:
        self.stop()

    def stop(self) -> list[Outcome]:
        self._queue.clear()
        ready, running = self._ray.wait(list(self._refs), num_returns=len(self._refs),
                                        timeout=0)
        for ref in running:
            self._ray.cancel(ref)
        out = [self._outcome(ref) for ref in ready]
        self._refs.clear()
        return out

    def close(self) -> None:
        if self._owns:
            self._ray.shutdown()
            self._owns = False


def make_executor(name: str = "local", workers: int | None = None,
                  address: str | None = None):
    """An executor by name; ExperimentError (one line) for an unknown name or a missing Ray."""
    if name == "local":
        if address:
            raise ExperimentError("--address is for the ray executor only")
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(workers, address)
    raise ExperimentError(f"unknown executor '{name}'; expected one of {', '.join(EXECUTORS)}")


# --- The one loop both executors share -------------------------------------------------------


def failed_file(spec: RunSpec, runs_dir: Path) -> Path:
    path = spec.file(runs_dir)
    return path.with_name(path.stem + ".failed.json")


def perform_runs(jobs: Sequence[tuple[RunSpec, Path]], executor=None, resume: bool = False,
                 retries: int = 1, execute: Callable[[RunSpec], RunRecord] | None = None,
                 on_start: Callable[[int, int], None] | None = None,
                 on_run: Callable[[RunRecord, int, int, bool], None] | None = None,
                 on_failure: Callable[[dict[str, Any]], None] | None = None,
                 on_interrupt: Callable[[int], None] | None = None,
                 ) -> tuple[list[RunRecord | None], list[dict[str, Any]]]:
    """Performs every job (a RunSpec and the runs/ folder it is stored under) not already
    stored (with ``resume``), and returns (records in job order, None for a failed run; the
    failures). Each finished run is written at once, atomically, by this process; a failed
    attempt is written to ``repeat-NNN.failed.json`` beside it (error and traceback) and the
    run is tried again, up to ``retries`` more times; a later success removes that file.

    on_start(total, already_done) once; on_run(record, done, total, reused) after each run;
    on_failure(failure) after each failed attempt. Ctrl-C raises Interrupted after the runs in
    progress are stored; on_interrupt(n) is called first, with how many runs are in progress
    (to say that they are being waited for), and a second Ctrl-C ends them at once, unstored.
    The executor is closed at the end.
    """
    if retries < 0:
        raise ExperimentError(f"retries must be >= 0, got {retries}")
    execute = execute or execute_spec
    executor = executor or LocalExecutor()
    records: list[RunRecord | None] = [None] * len(jobs)
    pending = []
    for i, (spec, runs_dir) in enumerate(jobs):
        stored = load_stored(spec, runs_dir) if resume else None
        if stored is not None:
            records[i] = stored
            # A process killed between storing a run and removing its failed attempt left both.
            failed_file(spec, runs_dir).unlink(missing_ok=True)
        else:
            pending.append(i)
    total = len(jobs)
    done = total - len(pending)
    if on_start:
        on_start(total, done)
    if on_run:
        for record in records:
            if record is not None:
                on_run(record, done, total, True)
    attempts = dict.fromkeys(pending, 0)
    failures: list[dict[str, Any]] = []

    def handle(index: int, status: str, payload: Any, retry: bool) -> None:
        nonlocal done
        spec, runs_dir = jobs[index]
        attempts[index] += 1
        if status == "ok":
            # Stored and counted together: a Ctrl-C between the two undercounted the runs kept.
            with _sigint_held():
                write_json_atomic(spec.file(runs_dir), payload.to_json())
                failed_file(spec, runs_dir).unlink(missing_ok=True)
                records[index] = payload
                done += 1
            if on_run:
                on_run(payload, done, total, False)
            return
        message, trace = payload
        final = not retry or attempts[index] > retries
        failure = {"format": FAILED_FORMAT, "format_version": runs.FORMAT_VERSION,
                   **spec.settings(), "key": spec.key, "error": message, "traceback": trace,
                   "attempt": attempts[index], "attempts_allowed": retries + 1,
                   "final": final, "executor": executor.name,
                   "file": str(failed_file(spec, runs_dir))}
        write_json_atomic(failed_file(spec, runs_dir), failure, indent=1)
        if on_failure:
            on_failure(failure)
        if final:
            failures.append(failure)
        else:
            executor.submit(index, execute, spec)

    runs_dir = jobs[0][1] if jobs else Path("runs")
    try:
        for index in pending:
            executor.submit(index, execute, jobs[index][0])
        while executor.busy():
            for outcome in executor.wait():
                handle(*outcome, retry=True)
    except KeyboardInterrupt:
        # Everything after the first Ctrl-C, storing the runs that finish included, is inside
        # this try, so that a second one, wherever it lands, ends the workers at once.
        try:
            if on_interrupt:
                on_interrupt(executor.in_progress())
            for outcome in executor.stop():
                if outcome[1] == "ok":
                    handle(*outcome, retry=False)
        except KeyboardInterrupt:  # a second Ctrl-C: the runs in progress are given up
            executor.kill()
            raise Interrupted(done, total, runs_dir, at_once=True) from None
        raise Interrupted(done, total, runs_dir) from None
    finally:
        if sys.exc_info()[0] not in (None, Interrupted):
            # Leaving on anything else (a Ctrl-C at the very start of the handler above, an
            # error of ours): close() would wait for the runs in progress; nothing waits.
            executor.kill()
        executor.close()
    return records, failures
