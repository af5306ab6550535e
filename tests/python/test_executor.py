"""The executors (pi2kcca.executors): local processes and Ray give identical results, whatever
the number of workers; a run that raises, or whose worker dies, is recorded as failed in its
own file and retried, and every other run finishes and is stored.

The plan is small (1 task x 2 algorithms x 2 repeats x 3 iterations); comparisons are exact
(==), since a run depends only on its RunSpec. The Ray tests start a local Ray instance with
two CPUs (``ray.init(num_cpus=2)``) once for the module and shut it down after.
"""

import json
import subprocess
import sys
import threading
import time

import pytest
from pi2kcca import executors, experiment
from pi2kcca.errors import ExperimentError
from pi2kcca.executors import pool_context
from pi2kcca.plan import derive_seed, make_plan

PLAN = dict(tasks=["scara-one-via"], algorithms=["pi2", "pi2_cma_kcca"], repeats=2,
            iterations=3)
KEYS = [f"scara-one-via/{a}/{r}" for a in PLAN["algorithms"] for r in range(2)]


def stored_runs(output):
    """Every file under runs/, by relative path, as bytes."""
    runs = output / "runs"
    return {str(p.relative_to(runs)): p.read_bytes() for p in sorted(runs.rglob("*.json"))}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The plan run in this process (one local worker)."""
    output = tmp_path_factory.mktemp("reference")
    results = experiment.run_experiment(make_plan(**PLAN), output, workers=1)
    return output, results


@pytest.fixture(scope="module")
def ray_instance():
    ray = pytest.importorskip("ray", reason="Ray is not installed: pip install \"pi2kcca[ray]\" "
                              "(scripts/setup.sh --with-tests installs it)")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_two_local_workers_match_one(reference, tmp_path):
    results = experiment.run_experiment(make_plan(**PLAN), tmp_path,
                                        executor=executors.LocalExecutor(2))
    assert results == reference[1]
    assert stored_runs(tmp_path) == stored_runs(reference[0])


def test_ray_matches_local(reference, ray_instance, tmp_path):
    executor = executors.make_executor("ray")
    results = experiment.run_experiment(make_plan(**PLAN), tmp_path,
                                        executor=executor)
    assert results == reference[1]
    assert stored_runs(tmp_path) == stored_runs(reference[0])
    # The test's Ray instance was reused, not shut down by the executor.
    assert ray_instance.is_initialized()


def test_ray_with_one_task_at_a_time_matches_local(reference, ray_instance, tmp_path):
    results = experiment.run_experiment(make_plan(**PLAN), tmp_path,
                                        executor=executors.RayExecutor(workers=1))
    assert results == reference[1]


def _executor(name):
    return executors.make_executor(name, workers=2)


def test_a_process_that_loaded_grpc_starts_its_workers_from_a_fork_server(
        reference, tmp_path, monkeypatch):
    # A fork of a process with gRPC loaded (Ray loads it) can abort at random: such a process
    # takes its workers from a fork server, and they compute the same runs.
    for module in ("ray", "grpc"):
        monkeypatch.delitem(sys.modules, module, raising=False)
    assert pool_context() is None
    monkeypatch.setitem(sys.modules, "grpc", type(sys)("grpc"))
    assert pool_context().get_start_method() == "forkserver"
    results = experiment.run_experiment(make_plan(**PLAN), tmp_path,
                                        executor=executors.LocalExecutor(2))
    assert results == reference[1]
    assert stored_runs(tmp_path) == stored_runs(reference[0])


@pytest.mark.parametrize("name", ["local", "ray"])
def test_a_raising_run_is_recorded_as_failed_and_the_others_finish(name, reference, tmp_path,
                                                                   request):
    if name == "ray":
        request.getfixturevalue("ray_instance")
    bad = KEYS[1]
    attempts = []
    with pytest.raises(executors.RunsFailed) as caught:
        experiment.run_experiment(make_plan(**PLAN), tmp_path,
                                  executor=_executor(name), retries=2,
                                  execute=executors.FailOn([bad]), on_failure=attempts.append)
    # Tried 1 + 2 times, every attempt reported; the last one is final.
    assert [(f["key"], f["attempt"], f["final"]) for f in attempts] == [
        (bad, 1, False), (bad, 2, False), (bad, 3, True)]
    (failure,) = caught.value.failures
    assert "injected failure of " + bad in failure["error"] and failure["executor"] == name
    assert "RuntimeError" in failure["traceback"]
    assert str(caught.value).count("\n") == 0 and "1 of 4 runs failed" in str(caught.value)
    # The failure has its own file beside where the run would be; the others are stored as
    # the reference stored them.
    failed = tmp_path / "runs" / "scara-one-via" / "pi2" / "repeat-001.failed.json"
    record = json.loads(failed.read_text())
    assert record["key"] == bad and record["attempt"] == 3 and record["final"]
    assert record["seed"] == derive_seed(0, "scara-one-via", "pi2", 1)
    ours, theirs = stored_runs(tmp_path), stored_runs(reference[0])
    assert set(ours) == set(theirs) - {"scara-one-via/pi2/repeat-001.json"} | {
        "scara-one-via/pi2/repeat-001.failed.json"}
    assert all(ours[k] == theirs[k] for k in ours if not k.endswith(".failed.json"))
    # Resume redoes only the failed run, removes its failure file and completes the plan.
    done = []
    results = experiment.run_experiment(make_plan(**PLAN), tmp_path,
                                        executor=_executor(name), resume=True,
                                        on_run=lambda r, d, t, reused: done.append(reused))
    assert done.count(False) == 1 and done.count(True) == 3
    assert not failed.exists()
    assert results == reference[1]


@pytest.mark.parametrize("name", ["local", "local-forkserver", "ray"])
def test_a_dead_worker_is_retried(name, reference, tmp_path, request, monkeypatch):
    if name == "ray":
        request.getfixturevalue("ray_instance")
    if name == "local-forkserver":
        # What a process that loaded Ray gets (see pool_context); the workers' exit statuses
        # then come through the fork server's pipes, which only one thread may read.
        monkeypatch.setitem(sys.modules, "grpc", type(sys)("grpc"))
        name = "local"
    marker = tmp_path / "crashed-once"
    attempts = []
    results = experiment.run_experiment(
        make_plan(**PLAN), tmp_path / "out", executor=_executor(name), retries=1,
        execute=executors.FailOn([KEYS[0]], crash=True, once=str(marker)),
        on_failure=attempts.append)
    assert marker.exists(), "the injected crash did not happen"
    # The crash failed the run's first attempt (on the local pool, possibly also that of the
    # run in flight beside it: Python's pool cannot tell them apart); the retries succeeded.
    assert KEYS[0] in [f["key"] for f in attempts]
    assert not any(f["final"] for f in attempts)
    if name == "local":
        # The record says how the worker died: FailOn(crash=True) exits with status 3.
        (crashed,) = [f for f in attempts if f["key"] == KEYS[0]]
        assert "worker process died" in crashed["error"] and "exit code 3" in crashed["error"]
        assert "exit code 255" not in crashed["error"]  # the sign of two threads reaping
    assert results == reference[1]
    assert not list((tmp_path / "out").rglob("*.failed.json"))


def test_exit_statuses_are_read_after_the_pool_has_reaped_its_workers():
    # The pool fails its futures before its manager thread reaps the workers; reading the
    # statuses meanwhile would race that thread. A stand-in pool whose manager thread stores
    # the statuses a moment late: they must be what is reported.
    class Worker:
        exitcode = None

    class Pool:
        def __init__(self):
            self._processes = {1: Worker(), 2: Worker()}
            self._executor_manager_thread = threading.Thread(target=self._reap)
            self._executor_manager_thread.start()

        def _reap(self):
            time.sleep(0.3)
            self._processes[1].exitcode, self._processes[2].exitcode = 3, -15

    assert executors._exit_statuses(Pool()) == "SIGTERM, exit code 3"


def test_retries_and_executor_names_are_checked():
    with pytest.raises(ExperimentError, match="unknown executor 'dask'"):
        executors.make_executor("dask")
    with pytest.raises(ExperimentError, match="--address is for the ray executor"):
        executors.make_executor("local", address="auto")
    with pytest.raises(ExperimentError, match="retries must be >= 0"):
        executors.perform_runs([], retries=-1)


def test_a_missing_ray_is_one_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` raise ImportError
    with pytest.raises(ExperimentError) as caught:
        executors.make_executor("ray")
    assert str(caught.value) == ('the ray executor needs Ray: pip install "pi2kcca[ray]" (or '
                                 'pip install "ray>=2.9")')


def test_cli_reproduce_on_ray_matches_local(tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed: pip install \"pi2kcca[ray]\" "
                        "(scripts/setup.sh --with-tests installs it)")
    args = ["--tasks", "scara-one-via", "--algorithms", "pi2,pi2_cma", "--repeats", "2",
            "--iterations", "3", "--workers", "2", "-q"]
    outputs = {}
    for name in ("local", "ray"):
        out = subprocess.run([sys.executable, "-m", "pi2kcca", "reproduce", *args, "--executor",
                              name, "--output", str(tmp_path / name)],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        results = json.loads((tmp_path / name / "results.json").read_text())
        assert results.pop("execution")["executor"] == name
        outputs[name] = results
    assert outputs["ray"] == outputs["local"]


def test_cli_lists_the_failed_runs(monkeypatch, tmp_path, capsys):
    from pi2kcca import cli, runs

    original = runs.run

    def failing(spec, *rest):
        if spec.key == KEYS[2]:
            raise ValueError("bad luck")
        return original(spec, *rest)

    # With one worker the runs are performed in this process, so the patch applies.
    monkeypatch.setattr(runs, "run", failing)
    status = cli.main(["reproduce", "--tasks", "scara-one-via", "--algorithms", "pi2,pi2_cma_kcca",
                       "--repeats", "2", "--iterations", "3", "--workers", "1", "--retries", "0",
                       "-o", str(tmp_path)])
    err = capsys.readouterr().err
    assert status == 1
    assert f"run {KEYS[2]} (seed " in err and "failed for good: ValueError: bad luck" in err
    assert "1 of 4 runs failed after their retries" in err and "--resume" in err
    assert "Traceback" not in err and not (tmp_path / "results.json").exists()
    assert len(list((tmp_path / "runs").rglob("repeat-*[0-9].json"))) == 3


def _interrupt_at(opcode: int, call, watched=("executors.py", "concurrent/futures/")):
    """Runs ``call()`` with a KeyboardInterrupt raised at its ``opcode``-th bytecode, counting
    only the code of ``watched`` files (where a Ctrl-C's KeyboardInterrupt can surface, between
    two bytecodes); True if ``call`` ran to its end first."""
    count = 0

    def local(frame, event, arg):
        nonlocal count
        if event == "opcode":
            count += 1
            if count == opcode:
                raise KeyboardInterrupt
        return local

    def tracer(frame, event, arg):
        if any(part in frame.f_code.co_filename.replace("\\", "/") for part in watched):
            frame.f_trace_opcodes = True
            return local
        return None

    sys.settrace(tracer)
    try:
        call()
        return True
    except KeyboardInterrupt:
        return False
    finally:
        sys.settrace(None)


def _is_held(lock) -> bool:
    """Whether some thread holds ``lock``, tried from a new thread (the thread that holds an
    RLock may take it again)."""
    free = []

    def probe():
        free.append(lock.acquire(blocking=False))
        if free[0]:
            lock.release()

    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    return not free[0]


def test_a_ctrl_c_anywhere_in_wait_leaves_no_future_locked():
    # concurrent.futures.wait takes the lock of every future in turn: a Ctrl-C between two
    # left locks held by the main thread for ever, the pool's manager thread blocked on the
    # next result, and the first Ctrl-C's wait, the second's and the exit all hung on it
    # (issue 27). LocalExecutor.wait is interrupted here at every bytecode in turn, with two
    # runs in progress and one finished, and no future's lock may stay held.
    executor = executors.LocalExecutor(3)  # two workers busy, one for the quick runs
    try:
        for index in range(2):
            executor.submit(index, time.sleep, 120)  # in progress throughout
        finished = 0
        for opcode in range(1, 400):
            executor.submit(100 + opcode, repr, opcode)  # finishes at once
            # (White-box: the executor's futures, to wait for the quick one without wait().)
            quick = list(executor._futures)[-1]
            deadline = time.monotonic() + 60
            while not quick.done():
                assert time.monotonic() < deadline
                time.sleep(0.001)
            if _interrupt_at(opcode, executor.wait):
                finished += 1
                if finished == 3:  # wait() ran to its end: every bytecode has been tried
                    break
            locked = [index for future, (index, _) in executor._futures.items()
                      if _is_held(future._condition)]
            assert not locked, f"a Ctrl-C at bytecode {opcode} of wait() left runs {locked} " \
                               "locked"
        assert finished == 3, "wait() never ran to its end"
    finally:
        executor.kill()


def test_a_second_ctrl_c_while_the_finished_runs_are_stored_stops_at_once(tmp_path):
    # The first Ctrl-C (here raised where the first run is stored) waits for the runs under
    # way and stores them; a second one while they are stored escaped as a bare
    # KeyboardInterrupt, and leaving perform_runs then waited for the pool (issue 27). Now it
    # is Interrupted(at_once=True), with no worker left.
    import multiprocessing

    from pi2kcca.errors import Interrupted

    plan = make_plan(tasks=["scara-one-via"], algorithms=["pi2"], repeats=6, iterations=2)
    jobs = [(spec, tmp_path / "runs") for spec in plan.runs()]
    calls = []

    def on_run(record, done, total, reused):
        calls.append(record.repeat)
        if len([c for c in calls if isinstance(c, int)]) <= 2:  # the first stored run, then
            raise KeyboardInterrupt                             # the first stored by stop()

    with pytest.raises(Interrupted) as stop:
        executors.perform_runs(jobs, executors.LocalExecutor(2), on_run=on_run,
                               on_interrupt=lambda n: calls.append(f"{n} under way"))
    assert stop.value.at_once, calls
    assert calls[1].endswith("under way") and len(calls) == 3, calls
    assert not multiprocessing.active_children()
