"""The ``pi2kcca`` command line (also ``python -m pi2kcca``).

    pi2kcca reproduce   the paper's evaluation: tasks x algorithms x repeats, report and figures
    pi2kcca run TASK    one task with one algorithm, printing the learning curve as it goes
    pi2kcca animate DIR draws the arm of a run following its learned movement (GIF or MP4)
    pi2kcca sweep FILE  a grid or random search over optimiser options, ranked by final cost
    pi2kcca tasks       the preset tasks; `pi2kcca tasks show NAME` prints one's TOML
    pi2kcca report DIR  redraws report.md, the CSVs and the figures from DIR/results.json
    pi2kcca status DIR  which runs of an output folder are finished, missing or failed
    pi2kcca fit         fits a DMP to a demonstration and reports the reproduction error

A user mistake (unknown task, bad option value, unreadable file, unwritable output folder) is
one line on stderr and exit status 2, never a traceback; Ctrl-C is one line and status 130.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shlex
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

import pi2kcca
from pi2kcca.cli_types import (floats as _floats,
                               float_or_none as _float_or_none, folder as _folder, fps as _fps,
                               integer as _int, iterations as _iterations, n_basis as _n_basis,
                               number as _float, positive_int as _positive_int,
                               repeats as _repeats, seconds as _seconds, seed as _seed)

# The paper's SCARA start and end joint angles (Section 5.1): the built-in default movement.
SCARA_START = (0.0, 0.0, 0.0)
SCARA_END = (0.7068, 1.1796, 0.0)


class UserError(Exception):
    """A mistake in the command line or its input: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    # argparse prints the usage block before its error; one line is enough, with a pointer
    # to --help.
    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _plural(n: int, word: str, plural: str | None = None) -> str:
    """'1 task', '3 tasks'."""
    return f"{n} {word if n == 1 else (plural or word + 's')}"


def _list(values: list[str] | None, flag: str) -> list[str] | None:
    """--tasks a b, --tasks a,b and --tasks a --tasks b all mean [a, b]."""
    if values is None:
        return None
    out = [v for item in values for v in item.split(",") if v]
    if not out:  # (an empty list would mean the default: every task or algorithm)
        raise UserError(f"{flag}: expected at least one name, got {' '.join(values)!r}")
    return out


# --- fit --------------------------------------------------------------------------------------


def _fit(args: argparse.Namespace) -> int:
    _check_bag_flags(args)
    if args.bag:
        demo, source = _fit_bag(args)
    elif args.csv:
        # The minimum-jerk movement's flags mean nothing for a recording: say so rather than
        # ignore them.
        stray = [flag for flag, value in (("--start", args.start), ("--end", args.end),
                                          ("--duration", args.duration)) if value is not None]
        if stray:
            raise UserError(f"{', '.join(stray)} describe the minimum-jerk demonstration; "
                            "with --csv the recording gives the movement")
        demo = pi2kcca.load_demonstration_csv(args.csv, args.dt)
        source = f"the recording {args.csv}"
    else:
        args.start = list(SCARA_START) if args.start is None else args.start
        args.end = list(SCARA_END) if args.end is None else args.end
        args.duration = 5.0 if args.duration is None else args.duration
        if len(args.start) != len(args.end):
            raise UserError(
                f"--start has {len(args.start)} joints but --end has {len(args.end)}"
            )
        grid = pi2kcca.TimeGrid(args.duration, args.dt)
        demo = pi2kcca.minimum_jerk(args.start, args.end, grid)
        source = f"a minimum-jerk demonstration of {args.duration:g} s"
    chain = _fit_chain(args)
    notes = _check_against_chain(demo, chain, source) if chain is not None else []
    dmp = pi2kcca.fit_dmp(demo, n_basis=args.n_basis, method=args.method)
    out = dmp.rollout(demo.grid)
    error = out.positions - demo.positions
    print(f"pi2kcca {pi2kcca.__version__}: DMP with M = {dmp.n_basis} basis functions "
          f"({args.method}) fitted to {source}, dt = {args.dt:g} s, N = {demo.n_steps}")
    names = demo.joint_names or [f"joint {d + 1}" for d in range(demo.n_dofs)]
    # The unit of each joint's error: its chain's, where a robot is given; else either.
    types = list(getattr(chain, "joint_types", [])) if chain is not None else []
    for d, name in enumerate(names):
        unit = ("m" if types[d] == "prismatic" else "rad") if d < len(types) else "rad or m"
        rms = float(np.sqrt(np.mean(error[:, d] ** 2)))
        span = float(np.ptp(demo.positions[:, d]))
        share = f" ({100 * rms / span:.3f}% of its range)" if span > 0 else " (still joint)"
        print(f"  {name}: RMS error {rms:.3e} {unit}, max error "
              f"{np.max(np.abs(error[:, d])):.3e} {unit}{share}")
    if chain is not None:
        print(f"checked against {chain.robot_name} ({chain.base_link} to {chain.tip_link}): "
              "joints and position limits match")
        for note in notes:
            print(f"  note: {note}")
    if args.save:
        dmp.save(args.save, demo.joint_names)
        print(f"saved the DMP to {args.save}")
    return 0


def _check_bag_flags(args: argparse.Namespace) -> None:
    """--bag's flags without --bag, or --bag with another demonstration's flags: refused, not
    ignored."""
    bag_only = [flag for flag, value in (("--topic", args.topic), ("--joints", args.joints),
                                         ("--start-time", args.start_time),
                                         ("--end-time", args.end_time),
                                         ("--stamps", args.stamps)) if value is not None]
    if not args.bag:
        if bag_only:
            raise UserError(f"{', '.join(bag_only)} {'needs' if len(bag_only) == 1 else 'need'}"
                            " --bag")
        return
    stray = [flag for flag, value in (("--csv", args.csv), ("--start", args.start),
                                      ("--end", args.end), ("--duration", args.duration))
             if value is not None]
    if stray:
        raise UserError(f"{', '.join(stray)} {'describes' if len(stray) == 1 else 'describe'}"
                        " another demonstration; with --bag the recording gives the movement")
    if args.start_time is not None and args.end_time is not None and \
            args.end_time <= args.start_time:
        raise UserError(f"--end-time {args.end_time:g} must be after --start-time "
                        f"{args.start_time:g}")


def _fit_bag(args: argparse.Namespace):
    """The demonstration of --bag: the joints of --joints, or else of the chain it is checked
    against (--task, --robot), in that order."""
    if args.joints is not None:
        joints = [name.strip() for name in args.joints.split(",")]
        if not all(joints):
            raise UserError(f"--joints expects joint names separated by commas, got "
                            f"'{args.joints}'")
    else:
        chain = _fit_chain(args)
        if chain is None:
            raise UserError("--bag needs the joints to read: --joints NAME,NAME,... or the "
                            "chain of --task or --robot")
        joints = list(chain.joint_names)
    topic = "/joint_states" if args.topic is None else args.topic
    try:
        demo = pi2kcca.load_demonstration_bag(
            args.bag, topic, joints, args.dt, start_time=args.start_time,
            end_time=args.end_time, stamps=args.stamps or "header")
    except ImportError as error:
        raise UserError(f"--bag: {error}") from None
    window = "" if args.start_time is None and args.end_time is None else (
        f" from {args.start_time or 0:g} s to "
        + ("its end" if args.end_time is None else f"{args.end_time:g} s"))
    return demo, f"the bag {args.bag} ({topic}{window})"


def _fit_chain(args: argparse.Namespace):
    """The kinematic chain a demonstration is checked against: a task's (--task) or the one
    from --base-link to --tip-link of --robot; None without either."""
    if args.task and args.robot:
        raise UserError("give --task or --robot, not both (a task names its robot)")
    chain_flags = args.base_link or args.tip_link or args.fixed_joint
    if args.task:
        if chain_flags:
            raise UserError("--base-link, --tip-link and --fixed-joint are for --robot; the "
                            "task names its chain")
        return pi2kcca.load_task(args.task).chain
    if not args.robot:
        if chain_flags:
            raise UserError("--base-link, --tip-link and --fixed-joint need --robot")
        return None
    fixed = {}
    for item in args.fixed_joint or []:
        name, sep, value = item.partition("=")
        try:
            fixed[name] = float(value) if sep and name else float("nan")
        except ValueError:
            fixed[name] = float("nan")
        if not math.isfinite(fixed[name]):
            raise UserError(f"--fixed-joint expects NAME=VALUE with a finite value in rad or "
                            f"m, got '{item}'")
    robot = (pi2kcca.RobotModel.builtin(args.robot)
             if args.robot in pi2kcca.builtin_robot_names()
             else pi2kcca.RobotModel.from_urdf_file(args.robot))
    if not args.tip_link:
        raise UserError(f"--robot needs --tip-link, the link the chain ends at; {robot.name} "
                        f"has the links {', '.join(robot.link_names)}")
    return pi2kcca.KinematicChain(robot, args.base_link or "", args.tip_link, fixed)


def _check_against_chain(demo, chain, source: str) -> list[str]:
    """UserError if the demonstration cannot be a movement of the chain: another number of
    joints, other joint names (a CSV header names them) or a position outside the URDF's
    limits. Returns notes on what the robot could still not follow: speeds above the URDF's
    velocity limits (a recording's finite differences are noisy, so this is not an error)."""
    where = f"{chain.robot_name} from {chain.base_link} to {chain.tip_link}"
    if demo.n_dofs != chain.n_joints:
        raise UserError(f"{source} has {demo.n_dofs} joint columns, but {where} has "
                        f"{chain.n_joints} moving joints ({', '.join(chain.joint_names)})")
    if demo.joint_names and list(demo.joint_names) != list(chain.joint_names):
        raise UserError(f"{source} names the joints {', '.join(demo.joint_names)}, but {where} "
                        f"has {', '.join(chain.joint_names)} (in this order)")
    names = demo.joint_names or chain.joint_names
    times = demo.grid.times
    q = demo.positions
    for d, (low, high) in enumerate(zip(chain.lower_limits, chain.upper_limits)):
        outside = np.flatnonzero((q[:, d] < low) | (q[:, d] > high))
        if outside.size:
            n = int(outside[0])
            raise UserError(f"{source}: joint {names[d]} is at {q[n, d]:.6g} at t = "
                            f"{times[n]:.6g} s, outside its limits [{low:.6g}, {high:.6g}] "
                            f"({outside.size} of {demo.n_steps} samples are outside)")
    notes = []
    for d, limit in enumerate(chain.velocity_limits):
        speed = np.abs(demo.velocities[:, d])
        if limit > 0 and np.max(speed) > limit:
            n = int(np.argmax(speed))
            notes.append(f"joint {names[d]} moves at {speed[n]:.6g} at t = {times[n]:.6g} s, "
                         f"above its velocity limit {limit:.6g}")
    return notes


# --- optimiser options as flags -----------------------------------------------------------

# Options whose value is not a scalar get a scalar form on the command line, or none.
_SPECIAL_OPTIONS = {
    "control_cost": (_float_or_none, "R of Eq. (3) as r I_M: a number r >= 0 (default: R = 0)"),
    "initial_covariances": None,  # (D, M, M) arrays: Python API only; --exploration scales I
}


def _flag(name: str) -> str:
    return "--" + name.rstrip("_").replace("_", "-")


def _add_optimizer_options(parser: argparse.ArgumentParser) -> list[str]:
    """One flag per option of pi2kcca.OptimizerConfig (read from the bindings, so options added
    to the core get a flag without a change here). Returns the option names."""
    from pi2kcca.plan import optimizer_option_defaults, option_help

    group = parser.add_argument_group(
        "optimiser options", "every option of pi2kcca.OptimizerConfig; unset ones keep the "
        "core's default (shown), --exploration the task's lambda_init")
    names = []
    for name, default in optimizer_option_defaults().items():
        special = _SPECIAL_OPTIONS.get(name, ())
        if special is None:
            continue
        dest = f"opt_{name}"
        help_text = option_help(name) or name
        if special:
            kind, help_text = special
            group.add_argument(_flag(name), dest=dest, type=kind, default=None, metavar="R",
                               help=help_text)
        elif isinstance(default, bool):
            group.add_argument(_flag(name), dest=dest, action=argparse.BooleanOptionalAction,
                               default=None, help=f"{help_text} (default: {default})")
        elif isinstance(default, int):
            group.add_argument(_flag(name), dest=dest, type=_int, default=None, metavar="N",
                               help=f"{help_text} (default: {default})")
        elif isinstance(default, float):
            shown = "the task's" if name == "exploration" else f"{default:g}"
            group.add_argument(_flag(name), dest=dest, type=_float, default=None, metavar="X",
                               help=f"{help_text} (default: {shown})")
        elif isinstance(default, str):
            group.add_argument(_flag(name), dest=dest, default=None, metavar="NAME",
                               help=f"{help_text} (default: {default})")
        elif default is None:
            group.add_argument(_flag(name), dest=dest, type=_float_or_none, default=None,
                               metavar="X", help=f"{help_text} (default: none)")
        else:
            continue
        names.append(name)
    group.add_argument("--paper-reading", action="store_true", help="the KCCA outer loop and "
                       "Eq. (4) as the paper writes them (the first release, bit for bit): "
                       "pi2kcca.kcca_paper_reading(); options given by name override them")
    group.add_argument("--paper-update", dest="opt_mean_acceptance", action="store_const",
                       const="always", help="Eq. (4) for every mean, as the paper writes it "
                       "(the default before elitist acceptance): --mean-acceptance always")
    return names


def _options_of(args: argparse.Namespace, names: list[str]) -> dict[str, Any]:
    given = {n: getattr(args, f"opt_{n}") for n in names if getattr(args, f"opt_{n}") is not None}
    if getattr(args, "paper_reading", False):
        import pi2kcca
        return {**pi2kcca.kcca_paper_reading(), **given}
    return given


# --- output modes ---------------------------------------------------------------------------


class _Output:
    """Normal (progress bar on stderr, text on stdout), quiet (only errors and the final
    location) or JSON lines (one object per event on stdout, nothing else)."""

    def __init__(self, args: argparse.Namespace):
        self.quiet = getattr(args, "quiet", False)
        self.jsonl = getattr(args, "jsonl", False)

    def text(self, line: str = "") -> None:
        if not self.quiet and not self.jsonl:
            print(line, flush=True)

    def note(self, line: str) -> None:
        # Status lines go to stderr, next to the progress bar, so stdout stays the results.
        if not self.quiet and not self.jsonl:
            print(line, file=sys.stderr, flush=True)

    def event(self, kind: str, **fields: Any) -> None:
        if self.jsonl:
            from pi2kcca.files import to_jsonable

            print(json.dumps(to_jsonable({"event": kind, **fields}), allow_nan=False),
                  flush=True)


def _progress(total: int, initial: int, enabled: bool, unit: str, desc: str):
    from tqdm import tqdm

    # No monitor thread: worker processes are forked while the bar is alive.
    tqdm.monitor_interval = 0
    return tqdm(total=total, initial=initial, unit=unit, desc=desc, disable=not enabled,
                file=sys.stderr, dynamic_ncols=True, smoothing=0.1)


# --- reproduce ----------------------------------------------------------------------------


def _figure_iterations(values: list[str] | None) -> dict[str, int] | int | None:
    if not values:
        return None
    out: dict[str, int] = {}
    single = None
    for item in _list(values, "--figure-iteration"):
        task, sep, number = item.rpartition("=")
        try:
            p = int(number)
        except ValueError:
            raise UserError(f"--figure-iteration: expected N or TASK=N, got '{item}'")
        if sep:
            out[task] = p
        else:
            single = p
    if single is not None and out:
        raise UserError("--figure-iteration: give either one N or TASK=N pairs, not both")
    return single if single is not None else out


def _executor(args: argparse.Namespace, runs: int):
    """The executor the flags ask for (local processes unless --executor ray)."""
    from pi2kcca import executors

    if args.executor == "local":
        workers = max(1, min(args.workers or os.cpu_count() or 1, runs or 1))
        return executors.make_executor("local", workers, args.address)
    return executors.make_executor("ray", args.workers, args.address)


def _interrupted(out, bar, stop, runs_dir) -> int:
    """Ctrl-C during reproduce or sweep: one line, the finished runs kept, exit status 130
    (and after a second Ctrl-C, the program exits at once: see ``entry``)."""
    if bar is not None:
        bar.close()
    out.event("interrupted", finished=stop.finished, total=stop.total, at_once=stop.at_once)
    given_up = " (the runs under way were stopped)" if stop.at_once else ""
    print(f"pi2kcca: interrupted: {stop.finished} of {stop.total} runs finished and kept in "
          f"{runs_dir}{given_up}; add --resume to continue", file=sys.stderr, flush=True)
    return 130


def _on_interrupt(out: _Output, bar, in_progress: int) -> None:
    """The first Ctrl-C of reproduce or sweep: say that the runs in progress are finishing,
    so that the wait is not taken for a hang (and a second Ctrl-C thrown in unknowingly)."""
    out.event("stopping", in_progress=in_progress)
    if in_progress == 0 or out.jsonl:
        return
    line = (f"pi2kcca: Ctrl-C: waiting for the {in_progress} run"
            f"{'s' if in_progress > 1 else ''} under way to finish and be stored; Ctrl-C "
            "again stops at once, without them")
    if bar is not None:
        bar.write(line, file=sys.stderr)
    else:
        print(line, file=sys.stderr)


def _on_failure(out: _Output, bar, failure: dict[str, Any]) -> None:
    what = ("failed for good" if failure["final"] else
            f"failed (attempt {failure['attempt']} of {failure['attempts_allowed']}), retrying")
    line = f"pi2kcca: run {failure['key']} (seed {failure['seed']}) {what}: {failure['error']}"
    out.event("failure", **{k: failure[k] for k in ("key", "seed", "error", "attempt", "final",
                                                    "file")})
    if out.quiet or out.jsonl:
        return
    if bar is not None:
        bar.write(line, file=sys.stderr)
    else:
        print(line, file=sys.stderr)


def _report_failures(out: _Output, failures: list[dict[str, Any]], total: int,
                     output: Path, report: str | None = None) -> int:
    """Lists the runs that failed after their retries; exit status 1."""
    out.event("failed", failed=len(failures), total=total,
              runs=[{k: f[k] for k in ("key", "seed", "error", "file")} for f in failures])
    written = f"{report} lists them" if report else "no report was written"
    print(f"pi2kcca: {len(failures)} of {total} runs failed after their retries; every other "
          f"run is stored under {output / 'runs'}; {written}:", file=sys.stderr)
    for f in failures:
        print(f"  {f['key']} (seed {f['seed']}): {f['error']}  [{f['file']}]", file=sys.stderr)
    print("pi2kcca: fix the cause and add --resume to redo only the failed runs",
          file=sys.stderr)
    return 1


def _reproduce(args: argparse.Namespace, argv: list[str]) -> int:
    from pi2kcca.output import check_output_dir, output_lock
    from pi2kcca.plan import make_plan

    out = _Output(args)
    options = _options_of(args, args.option_names)
    baselines = None
    if getattr(args, "baselines", False):
        from pi2kcca.optimizers import BASELINES, import_cma

        import_cma()  # before any run: a missing pycma is one clear line, not 2 x N failures
        baselines = list(BASELINES)
    plan = make_plan(tasks=_list(args.tasks, "--tasks"),
                     algorithms=_list(args.algorithms, "--algorithms"),
                     repeats=args.repeats, iterations=args.iterations, seed=args.seed,
                     options=options, figure_iterations=_figure_iterations(args.figure_iteration),
                     baselines=baselines, start=args.warm_start)
    output = Path(args.output)
    check_output_dir(output)
    # Held over the whole command, the report included: one writer per folder.
    with output_lock(output):
        return _reproduce_into(args, argv, out, plan, output)


def _reproduce_into(args: argparse.Namespace, argv: list[str], out: _Output, plan,
                    output: Path) -> int:
    from pi2kcca import executors, experiment, report
    from pi2kcca.errors import Interrupted
    from pi2kcca.plan import rollouts_per_iteration
    from pi2kcca.runs import large_task_note
    from pi2kcca.task_files import task_of

    if getattr(args, "simulate", False):
        _simulator_module()  # before the runs: say now if MuJoCo is missing
    workers = args.workers or os.cpu_count() or 1
    command = "pi2kcca " + " ".join(shlex.quote(a) for a in argv)
    executor = _executor(args, len(plan.runs()))
    n_rollouts = rollouts_per_iteration(plan.options)
    for source in plan.tasks:
        big = large_task_note(task_of(source), n_rollouts,
                              len(plan.algorithms) + len(plan.baselines))
        if big:
            print(f"pi2kcca: note: {big}", file=sys.stderr)
    own = sorted(set(plan.options) - set(plan.baseline_options()))
    if plan.baselines and own:
        # E.g. --kcca-components or --paper-reading: options of the four algorithms, which a
        # pycma run has no use for (plan.BASELINE_OPTIONS).
        out.note("pi2kcca: note: the baselines take only --exploration and --n-rollouts of the "
                 f"optimiser options; {', '.join(_flag(n) for n in own)} apply to the four "
                 "algorithms only")
    started = time.perf_counter()
    bar = None

    def on_start(total: int, reused: int) -> None:
        nonlocal bar
        n_tasks, n_alg = len(plan.tasks), len(plan.algorithms)
        baselines = (f" + {_plural(len(plan.baselines), 'baseline')}" if plan.baselines
                     else "")
        where = (_plural(min(workers, max(total - reused, 1)), "worker process",
                         "worker processes")
                 if executor.name == "local" else executor.describe())
        repeats = sorted(set(plan.repeats.values()))
        per_task = (_plural(repeats[0], "repeat") if len(repeats) == 1
                    else "repeats " + "/".join(str(r) for r in repeats))
        out.note(f"pi2kcca reproduce: {_plural(total, 'run')} ({_plural(n_tasks, 'task')} x "
                 f"{_plural(n_alg, 'algorithm')}{baselines} x {per_task}), "
                 + (f"{reused} already done, " if reused else "") + f"{where} -> {output}")
        out.event("start", total=total, reused=reused, workers=workers, output=str(output),
                  plan=plan.describe())
        bar = _progress(total, reused, not (out.quiet or out.jsonl), "run", "runs")

    def on_run(record, done: int, total: int, reused: bool) -> None:
        out.event("run", done=done, total=total, reused=reused,
                  **{k: getattr(record, k) for k in ("task", "algorithm", "repeat", "seed",
                                                     "iterations", "final_cost", "decline_rate",
                                                     "via_errors_mm", "end_error_mm")})
        if not reused and bar is not None:
            bar.set_postfix_str(f"{record.task} {record.algorithm}", refresh=False)
            bar.update(1)

    try:
        results = experiment.run_experiment(plan, output, workers=workers, resume=args.resume,
                                            force=args.force, on_run=on_run, on_start=on_start,
                                            executor=executor, retries=args.retries,
                                            on_failure=lambda f: _on_failure(out, bar, f),
                                            command=command,
                                            on_interrupt=lambda n: _on_interrupt(out, bar, n))
    except Interrupted as stop:
        return _interrupted(out, bar, stop, stop.runs_dir)
    except executors.RunsFailed as failed:
        if bar is not None:
            bar.close()
        return _report_failures(out, failed.failures, failed.total, output)
    finally:
        if bar is not None:
            bar.close()
    runs_time = time.perf_counter() - started
    out.note("writing results.json, the CSV files, the learned policies, the figures and "
             "report.md")
    results["execution"] = {"executor": executor.name, "workers": workers,
                            "resumed": bool(args.resume),
                            "runs_wall_time_s": runs_time, "command": command}
    if getattr(args, "simulate", False):
        out.note("simulating the learned movements in MuJoCo")
        results["simulation"] = report.simulate_learned(results)
    # report.md and results.json record the time until they are written, figures included.
    report.write_all(results, output, command, workers, started=started)
    wall = results["execution"]["wall_time_s"]
    out.text(report.console_summary(results))
    out.text()
    out.text(f"report: {output / 'report.md'}   figures: {output / 'figures'}/   "
             f"all numbers: {output / 'results.json'}   ({wall:.1f} s)")
    if out.quiet:
        print(output / "report.md")
    out.event("done", wall_time_s=wall, results=str(output / "results.json"),
              report=str(output / "report.md"), figures=str(output / "figures"),
              summary={t: {a: {k: s[k] for k in ("best", "median", "q1", "q3",
                                                  "average_decline_rate")}
                           for a, s in v["algorithms"].items()}
                       for t, v in results["summary"].items()})
    return 0


# --- sweep ------------------------------------------------------------------------------


def _sweep(args: argparse.Namespace, argv: list[str]) -> int:
    from pi2kcca import sweep as sweeps
    from pi2kcca.output import check_output_dir, output_lock

    out = _Output(args)

    def on_check(configurations: int, tasks: int, algorithms: int) -> None:
        # A large sweep says what it does from the start (a 1000 x 1000 grid was silent).
        if configurations * tasks * algorithms >= sweeps.LONG_CHECK:
            out.note(f"pi2kcca sweep: checking {_plural(configurations, 'configuration')} "
                     f"on {_plural(tasks, 'task')} x {_plural(algorithms, 'algorithm')} "
                     f"(about {configurations * tasks * algorithms * 0.002:.0f} s)")

    sweep = sweeps.load_sweep(args.sweep, on_check)
    output = Path(args.output or f"results/sweep-{sweep.name}")
    check_output_dir(output)
    with output_lock(output):
        return _sweep_into(args, argv, out, sweep, output)


def _sweep_into(args: argparse.Namespace, argv: list[str], out: _Output, sweep,
                output: Path) -> int:
    from pi2kcca import sweep as sweeps
    from pi2kcca.errors import Interrupted
    from pi2kcca.paper import ALGORITHM_LABELS

    command = "pi2kcca " + " ".join(shlex.quote(a) for a in argv)
    n_runs = len(sweep.configurations) * len(sweep.tasks) * len(sweep.algorithms) * sweep.seeds
    if n_runs >= sweeps.LONG_CHECK:
        out.note(f"pi2kcca sweep {sweep.name}: planning {_plural(n_runs, 'run')} -> {output}")
    executor = _executor(args, n_runs)
    started = time.perf_counter()
    bar = None

    def on_start(total: int, reused: int) -> None:
        nonlocal bar
        where = (executor.describe() if executor.name == "ray" else
                 _plural(min(executor.workers, max(total - reused, 1)), "worker process",
                         "worker processes"))
        out.note(f"pi2kcca sweep {sweep.name}: {_plural(total, 'run')} "
                 f"({_plural(len(sweep.configurations), 'configuration')} x "
                 f"{_plural(len(sweep.tasks), 'task')} x "
                 f"{_plural(len(sweep.algorithms), 'algorithm')} x "
                 f"{_plural(sweep.seeds, 'seed')}), "
                 + (f"{reused} already done, " if reused else "") + f"{where} -> {output}")
        out.event("start", total=total, reused=reused, output=str(output))
        bar = _progress(total, reused, not (out.quiet or out.jsonl), "run", "runs")

    def on_run(record, done: int, total: int, reused: bool) -> None:
        out.event("run", done=done, total=total, reused=reused,
                  **{k: getattr(record, k) for k in ("task", "algorithm", "repeat", "seed",
                                                     "option_overrides", "final_cost")})
        if not reused and bar is not None:
            bar.update(1)

    try:
        results = sweeps.run_sweep(sweep, output, executor, resume=args.resume,
                                   force=args.force,
                                   retries=args.retries, on_start=on_start, on_run=on_run,
                                   on_failure=lambda f: _on_failure(out, bar, f),
                                   command=command,
                                   on_interrupt=lambda n: _on_interrupt(out, bar, n))
    except Interrupted as stop:
        return _interrupted(out, bar, stop, output / "runs")
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - started
    json_path, md_path = sweeps.write_sweep(results, output, command)
    for task, per_algorithm in results["ranking"].items():
        for algorithm, rows in per_algorithm.items():
            top = rows[0]
            options = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                                for k, v in top["options"].items()) or "defaults"
            out.text(f"{task} {ALGORITHM_LABELS[algorithm]}: best "
                     f"{top['configuration']} ({options}), median final cost "
                     f"{top['median']:.4g}" if "median" in top else
                     f"{task} {algorithm}: no run finished")
    out.text(f"report: {md_path}   all numbers: {json_path}   ({wall:.1f} s)")
    if out.quiet:
        print(md_path)
    out.event("done", wall_time_s=wall, report=str(md_path), results=str(json_path),
              failed=len(results["failed_runs"]))
    if results["failed_runs"]:
        return _report_failures(out, results["failed_runs"], len(results["runs"]), output,
                                str(md_path))
    return 0


# --- run ------------------------------------------------------------------------------------


class _StopOnCtrlC:
    """While active (in the main thread, with SIGINT at its default): the first Ctrl-C asks the
    run to stop after the iteration in progress, so that what it learned is written; a second
    one interrupts at once. Elsewhere Ctrl-C keeps its usual effect."""

    def __init__(self, out: "_Output"):
        self.out = out
        self.asked = False
        self._previous = None

    def requested(self) -> bool:
        return self.asked

    def _handle(self, signum, frame) -> None:
        if self.asked:
            raise KeyboardInterrupt
        self.asked = True
        self.out.event("stopping")
        if not self.out.jsonl:
            print("pi2kcca: Ctrl-C: stopping after this iteration and writing the run so far; "
                  "Ctrl-C again stops at once, without it", file=sys.stderr, flush=True)

    def __enter__(self) -> "_StopOnCtrlC":
        import signal
        import threading

        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


def _run(args: argparse.Namespace, argv: list[str]) -> int:
    from pi2kcca import evaluators
    from pi2kcca.optimizers import optimizer_info
    from pi2kcca.output import check_output_dir, output_lock
    from pi2kcca.plan import RunSpec, budgeted_iterations, check_options, rollouts_per_iteration
    from pi2kcca.run_folder import check_run_folder, write_run_folder
    from pi2kcca.runs import large_task_note, run, tolerances_of
    from pi2kcca.task_files import preset_differences, resolve_task, task_of

    out = _Output(args)
    source = resolve_task(args.task)
    task = task_of(source)
    options = _options_of(args, args.option_names)
    check_options(task, args.algorithm, options)
    k = rollouts_per_iteration(options, args.algorithm)  # K, the roll-outs per iteration
    iterations = budgeted_iterations(args.iterations or (None if args.max_rollouts else
                                                         task.iterations), args.max_rollouts, k)
    simulated = args.evaluator == "mujoco"
    if simulated:
        _simulator_module()  # before anything else: say now if MuJoCo is missing
    differences = preset_differences(source)
    # An edited copy of a preset that kept its name gets a folder of its own, not the preset's.
    folder_name = source.name + ("-edited" if differences else "")
    output = Path(args.output or f"results/run-{folder_name}-{args.algorithm}"
                  + ("-mujoco" if simulated else ""))
    check_output_dir(output)
    big = large_task_note(task, k)
    if big:
        print(f"pi2kcca: note: {big}", file=sys.stderr)
    if differences:
        print(f"pi2kcca: note: {source.origin} is named '{source.name}' like the preset but "
              f"differs from it in {', '.join(differences)}: it is a task of its own, not the "
              "paper's; give it a name of its own to say so", file=sys.stderr)
    spec = RunSpec(source, args.algorithm, 0, args.seed, iterations,
                   tuple(sorted(options.items())), (), args.warm_start)
    label = optimizer_info(args.algorithm).label
    exploration = options.get("exploration", task.exploration)
    where = ", each roll-out simulated in MuJoCo" if simulated else ""
    start = spec.resolved_start()
    if start != "demonstration":
        where += f", from the {start} warm start"
    if task.has_actual_robot:  # simulated or not
        where += (f", every roll-out on the task's actual robot (its errors drawn from seed "
                  f"{spec.resolved_robot_seed()}; docs/tasks.md)")
    described = f" ({task.description})" if task.description else ""
    out.text(f"pi2kcca run: {source.name}{described} with {label}, {iterations} "
             f"iterations, seed {args.seed}, lambda_init {exploration:g}{where}")
    out.event("start", task=source.name, algorithm=args.algorithm, iterations=iterations,
              seed=args.seed, exploration=exploration, output=str(output),
              max_rollouts=args.max_rollouts, until_success=args.until_success,
              cost_space=task.cost_space, start=start,
              evaluator="mujoco" if simulated else ("robot" if task.has_actual_robot
                                                    else "model"),
              tolerances=tolerances_of(task))
    measured = " (simulated)" if simulated else ""

    def on_iteration(p: int, cost: float, details: dict[str, Any]) -> None:
        # J of the mean after p updates; details: the roll-outs around it (none for the last).
        best, mode = details.get("best_cost"), details.get("mode")
        extra = (f"  best roll-out {best:.4e}" if best is not None else "") + (
            f"  mode {mode}" if mode is not None else "")
        out.text(f"  iteration {p:>4}  J{measured} = {cost:.6e}{extra}")
        out.event("iteration", iteration=p, cost=cost, best_rollout_cost=best, mode=mode)

    started = time.perf_counter()
    with output_lock(output):
        check_run_folder(output, spec, args.force)
        # The default: the task's actual robot where its file describes one, else the model.
        robot_seed = spec.resolved_robot_seed() if task.has_actual_robot else None
        evaluator = (evaluators.MujocoEvaluator(task, robot_seed=robot_seed) if simulated
                     else evaluators.default_evaluator(task, spec.resolved_robot_seed()))
        with _StopOnCtrlC(out) as stop:
            record = run(spec, evaluator, on_iteration=on_iteration, should_stop=stop.requested,
                         until_success=args.until_success, task=task)
        record.command = "pi2kcca " + " ".join(shlex.quote(a) for a in argv)
        record.wall_time_s = time.perf_counter() - started
        stopped, succeeded = record.interrupted_after_iteration, record.stopped_at_success
        if succeeded is not None:
            out.text(f"stopped after iteration {succeeded} of {spec.iterations}: the mean meets "
                     "the task's tolerances (--until-success)")
        files = write_run_folder(record, output, task, figures=not args.no_figures,
                                 animate=args.animate)
    if simulated:
        out.text(evaluator.last_simulation.summary())
    via = ", ".join(f"{e:.3f}" for e in record.via_errors_mm) or "none"
    limits = record.joint_limit_violations + record.velocity_limit_violations
    decline = ("n/a (J_0 = 0)" if record.decline_rate is None
               else f"{100 * record.decline_rate:.1f}%")
    out.text(f"final cost J{measured} = {record.final_cost:.6e}, decline rate {decline}; "
             f"via-point errors {via} mm, end error {record.end_error_mm:.3f} mm; limit "
             f"violations: {limits or 'none'}")
    success = record.success
    tol = success.tolerances
    reached = (f"first met at iteration {success.first_iteration}, after "
               f"{success.rollouts_to_success} roll-outs" if success.reached else "never met")
    out.text(f"success (via <= {tol['via_mm']:g} mm, end <= {tol['end_mm']:g} mm): {reached}; "
             f"{'met' if success.at_end else 'not met'} at the end")
    out.text(f"wrote {', '.join(files)} to {output}/")
    if out.quiet:
        print(f"{record.final_cost:.6e} {output}")
    if stopped is not None:
        out.event("interrupted", iteration=stopped, of=spec.iterations, output=str(output),
                  files=files)
        print(f"pi2kcca: interrupted after iteration {stopped} of {spec.iterations}: the files "
              f"in {output}/ hold the run so far (run.json: interrupted_after_iteration)",
              file=sys.stderr)
        return 130
    out.event("done", final_cost=record.final_cost, decline_rate=record.decline_rate,
              via_errors_mm=record.via_errors_mm, end_error_mm=record.end_error_mm,
              within_tolerances=success.at_end,
              first_success_iteration=success.first_iteration,
              stopped_at_success=succeeded,
              rollouts_to_success=success.rollouts_to_success,
              output=str(output), files=files)
    return 0


def _animate(args: argparse.Namespace, argv: list[str]) -> int:
    from pi2kcca.animation import animate_run

    drawn = animate_run(args.directory, args.output, task=args.task, fps=args.fps,
                        view=args.view)
    print(f"wrote {drawn.path}: {drawn.frames} frames at {drawn.fps:g} fps, {drawn.width} x "
          f"{drawn.height} pixels, {'from above' if drawn.view == 'top' else 'in 3-D'}")
    return 0


# --- simulate (MuJoCo, docs/simulation.md) ---------------------------------------------------


def _simulator_module():
    try:
        from pi2kcca import simulation
        simulation._mujoco()
    except ImportError as error:
        raise UserError(str(error)) from None
    return simulation


def _simulate(args: argparse.Namespace, argv: list[str]) -> int:
    """`simulate RUN_DIR`: the learned movement of a run, tracked in MuJoCo."""
    from pi2kcca.files import write_json_atomic
    from pi2kcca.runs import task_of_run_folder

    simulation = _simulator_module()
    folder = Path(args.directory)
    for name in ("run.json", "dmp.json"):
        if not (folder / name).is_file():
            raise UserError(f"{folder} is not a run folder: it has no {name} (write one with "
                            "`pi2kcca run TASK --output DIR`)")
    try:
        task_name = json.loads((folder / "run.json").read_text())["task"]
    except (ValueError, KeyError, TypeError) as error:
        raise UserError(f"{folder / 'run.json'} is not a run record: {error}") from None
    # The same lookup as `animate`: an edited copy of a preset that kept its name is not
    # simulated as the preset.
    task = task_of_run_folder(folder, task_name, args.task)
    controller = simulation.Controller(frequency_hz=args.frequency, saturate=args.saturate)
    result = simulation.simulate_run_folder(folder, task, controller, contacts=args.contacts,
                                            package_paths=args.package_path)
    write_json_atomic(folder / "simulation.json", result.to_dict())
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        print(result.summary())
        print(f"wrote {folder / 'simulation.json'}")
    return 0


# --- tasks and report ---------------------------------------------------------------------


def _tasks(args: argparse.Namespace, argv: list[str]) -> int:
    if args.action == "list" and args.name:
        raise UserError(f"tasks list takes no name (got '{args.name}'); to print one task: "
                        f"pi2kcca tasks show {args.name}")
    if args.action == "show":
        if not args.name:
            raise UserError("tasks show: which task? one of " + ", ".join(pi2kcca.task_names()))
        sys.stdout.write(pi2kcca.preset_toml(args.name))
        return 0
    names = list(pi2kcca.task_names())
    width = max(len(n) for n in names)
    print(f"{'task':<{width}}  {'cost':<5}  description")
    gap = []
    for name in names:
        task = pi2kcca.load_task(name)
        print(f"{name:<{width}}  {task.cost_space:<5}  {task.description}")
        if task.has_actual_robot:
            gap.append(name)
    print("\ncost: 'joint' is the paper's Eq. (17) on joint-space via points; 'task' puts the via "
          "and end points on the tool\n(forward kinematics), so the arm chooses how to reach "
          "them (docs/tasks.md).")
    if gap:
        print(f"{', '.join(gap)}: executed by a robot that differs from its model "
              "([robot.actual], docs/tasks.md \"A robot beside the model\"); `reproduce` runs "
              "them only with --tasks.")
    print("`pi2kcca tasks show NAME` prints a task's TOML; save it, edit it, and pass the "
          "file to `pi2kcca run` or `pi2kcca reproduce --tasks`.")
    return 0


def _status(args: argparse.Namespace, argv: list[str]) -> int:
    """Which runs of an output folder are finished and which are missing; exit status 0 if
    everything is written, 1 if not (so a script can test it)."""
    from pi2kcca.output import describe_status, is_finished, output_status

    status = output_status(args.directory)
    if args.json:
        print(json.dumps(status, indent=1))
    else:
        print(describe_status(status))
    return 0 if is_finished(status) else 1


def _incomplete(directory: str) -> int | None:
    """`pi2kcca report` of a folder whose results.json is not written (yet): what is missing,
    and exit status 1; None if there is no plan.json either (the usual error then)."""
    from pi2kcca.errors import ExperimentError
    from pi2kcca.output import describe_status, output_status

    try:
        status = output_status(directory)
    except ExperimentError:
        return None
    print(f"pi2kcca: {status['final_file']} is not written: the {status['kind']} was "
          "interrupted, or is still running", file=sys.stderr)
    print(describe_status(status), file=sys.stderr)
    return 1


def _report(args: argparse.Namespace, argv: list[str]) -> int:
    from pi2kcca import report
    from pi2kcca import sweep as sweeps
    from pi2kcca.output import PLAN_FILE, check_output_dir, output_lock
    from pi2kcca.results import load_results, validate_results

    folder = Path(args.directory)
    if folder.is_dir() and not (folder / "results.json").exists():
        if (folder / "sweep.json").exists():
            # A sweep's report is sweep.md, drawn from sweep.json alone.
            results = sweeps.load_sweep_results(folder / "sweep.json")
            try:
                command = json.loads((folder / PLAN_FILE).read_text())["command"]
            except (OSError, ValueError, KeyError, TypeError):
                command = None
            with output_lock(folder):  # not while a sweep writes there
                _, md = sweeps.write_sweep(results, folder, command)
            print(md)
            return 0
        incomplete = _incomplete(args.directory)
        if incomplete is not None:
            return incomplete
    results = load_results(args.directory)
    try:
        validate_results(results)
    except ValueError as error:
        raise UserError(f"{args.directory}: not a valid results.json: {error}")
    output = Path(args.directory)
    output = output if output.is_dir() else output.parent
    check_output_dir(output)
    command = results.get("execution", {}).get("command")
    with output_lock(output):  # not while `reproduce` writes there
        with report.drawing_figures(results, output, os.cpu_count() or 1) as figures:
            report.write_csv(results, output)
            report.write_learned(results, output)
            figures()
        print(report.write_report(results, output, command))
    return 0


# --- the parser ---------------------------------------------------------------------------


def _add_output_mode(parser: argparse.ArgumentParser) -> None:
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--quiet", "-q", action="store_true",
                      help="no progress or tables; print only where the results are")
    mode.add_argument("--jsonl", action="store_true",
                      help="one JSON object per line on stdout (start, each run or iteration, "
                      "done), for scripts")


def _retries(text: str) -> int:
    value = _int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value}")
    return value


def _add_executor_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--executor", choices=["local", "ray"], default="local",
                        help="where the runs are performed: local worker processes (default) "
                        "or Ray, one task per run (pip install \"pi2kcca[ray]\")")
    parser.add_argument("--address", metavar="ADDRESS",
                        help="with --executor ray: the cluster to join (e.g. auto, "
                        "ray://HOST:10001); default: start a local Ray instance")
    parser.add_argument("--retries", type=_retries, default=1, metavar="N",
                        help="how many more times a run that raises, or whose worker dies, is "
                        "tried before it is recorded as failed (default: 1)")


def build_parser() -> argparse.ArgumentParser:
    from pi2kcca.optimizers import optimizer_names
    from pi2kcca.paper import ALGORITHMS

    # The package docstring without its reStructuredText markup (``x`` reads as x in a terminal).
    parser = _Parser(prog="pi2kcca", description=pi2kcca.__doc__.replace("``", ""))
    parser.add_argument("--version", action="version", version=pi2kcca.__version__)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    reproduce = commands.add_parser(
        "reproduce", help="the paper's evaluation: every task x algorithm x repeat, with "
        "report.md, CSV files and figures",
        description="Runs the paper's evaluation (Section 5): by default every preset (the "
        "paper's three tasks and their task-space twins) x the four algorithms x 20 repeats x "
        "80 iterations, spread over worker "
        "processes, and writes results.json, report.md (Tables 2-5 beside the paper's values), "
        "CSV summaries, figures and the learned policies to the output folder. Each finished "
        "run is stored at once under OUTPUT/runs/: after Ctrl-C, --resume continues.")
    reproduce.add_argument("--tasks", nargs="+", metavar="TASK",
                           help="preset names or task files (default: every preset)")
    reproduce.add_argument("--algorithms", nargs="+", metavar="ALGORITHM",
                           help=f"some of {', '.join(ALGORITHMS)} (default: all four)")
    reproduce.add_argument("--repeats", type=_repeats, metavar="N",
                           help="independent runs per task and algorithm (default: the task's, "
                           "20 for the presets)")
    reproduce.add_argument("--iterations", type=_iterations, metavar="N",
                           help="updates per run (default: the task's, 80 for the presets)")
    reproduce.add_argument("--seed", type=_seed, default=0, metavar="S",
                           help="base seed; each run's seed is derived from it and the run's "
                           "task, algorithm and repeat (default: 0)")
    reproduce.add_argument("--workers", type=_positive_int, metavar="W",
                           help=f"worker processes (default: all cores, {os.cpu_count()})")
    reproduce.add_argument("--output", "-o", type=_folder, default="results", metavar="DIR",
                           help="output folder (default: ./results)")
    reproduce.add_argument("--simulate", action="store_true",
                           help="also execute each best learned movement in MuJoCo and add "
                           "its via errors, torques and limit violations to report.md "
                           "(docs/simulation.md; needs pi2kcca[simulation])")
    reproduce.add_argument("--resume", action="store_true",
                           help="keep the runs already stored in OUTPUT/runs/ and do the rest")
    reproduce.add_argument("--force", action="store_true",
                           help="OUTPUT holds another experiment: replace it (default: refuse, "
                           "so that two experiments never mix in one folder)")
    reproduce.add_argument("--baselines", action="store_true",
                           help="also run pycma's CMA-ES and separable CMA-ES on every task and "
                           "repeat (the same iterations, roll-outs per iteration K as popsize, "
                           "seed derivation and the task's exploration as sigma0^2; of the "
                           "optimiser options only --exploration and --n-rollouts reach them) "
                           "and put them beside the four algorithms in the report, not in the "
                           "paper's ordering (needs pip install 'pi2kcca[baselines]')")
    reproduce.add_argument("--figure-iteration", nargs="+", metavar="N|TASK=N",
                           help="the iteration whose policies the joint-trajectory figure "
                           "shows (default: the paper's 35, 50 and 60; the last iteration for "
                           "other tasks)")
    _add_executor_options(reproduce)
    _add_output_mode(reproduce)
    reproduce.add_argument("--warm-start", choices=["demonstration", "model", "kinematic"],
                        default=None, help="where learning starts: the demonstration's DMP, the "
                        "task's cost minimised on the planning model, or the kinematic path "
                        "through the via points (default: the task file's [learning] "
                        "warm_start, the demonstration for the paper's presets; docs/tasks.md)")
    reproduce.set_defaults(handler=_reproduce,
                           option_names=_add_optimizer_options(reproduce))

    sweep = commands.add_parser(
        "sweep", help="a grid or random search over optimiser options and tasks, ranked by "
        "median final cost",
        description="Runs every configuration of a sweep file (TOML, format pi2kcca.sweep, "
        "see docs/experiments.md) on its tasks x algorithms x seeds, and writes sweep.md and "
        "sweep.json ranking the configurations per task and algorithm by median final cost. "
        "Each finished run is stored at once under OUTPUT/runs/config-NNN/: after Ctrl-C, "
        "--resume continues.")
    sweep.add_argument("sweep", metavar="SWEEP", help="a sweep file, or the name of a shipped "
                       "one (tuning-protocol: the comparison's exploration grid)")
    sweep.add_argument("--workers", type=_positive_int, metavar="W",
                       help=f"worker processes (default: all cores, {os.cpu_count()}); with "
                       "--executor ray, at most W runs at once")
    sweep.add_argument("--output", "-o", type=_folder, metavar="DIR",
                       help="output folder (default: ./results/sweep-NAME)")
    sweep.add_argument("--resume", action="store_true",
                       help="keep the runs already stored in OUTPUT/runs/ and do the rest")
    sweep.add_argument("--force", action="store_true",
                       help="OUTPUT holds another experiment: replace it (default: refuse)")
    _add_executor_options(sweep)
    _add_output_mode(sweep)
    sweep.set_defaults(handler=_sweep)

    run = commands.add_parser(
        "run", help="one task with one algorithm: learning curve, learned DMP, trajectory, "
        "figures",
        description="Learns one task (a preset name or a TOML task file) with one algorithm, "
        "printing the noise-free cost after every iteration, and writes run.json, the learned "
        "DMP (dmp.json), its movement (trajectory.csv, trajectory.json) and three figures.")
    run.add_argument("task", metavar="TASK", help="a preset name (see `pi2kcca tasks`) or a "
                     "task file")
    run.add_argument("--algorithm", "-a", choices=optimizer_names(), default="pi2_cma_kcca",
                     help="one of the paper's four algorithms or a baseline (pycma: "
                     "cma_es, sep_cma_es); default: pi2_cma_kcca")
    run.add_argument("--iterations", type=_iterations, metavar="N",
                     help="updates (default: the task's, 80 for the presets)")
    run.add_argument("--seed", type=_seed, default=0, metavar="S", help="the optimiser's seed (default: 0)")
    run.add_argument("--output", "-o", type=_folder, metavar="DIR",
                     help="output folder (default: ./results/run-TASK-ALGORITHM)")
    run.add_argument("--max-rollouts", type=_positive_int, metavar="N",
                     help="a budget of roll-outs: at most N // K iterations of K perturbed "
                          "roll-outs (fewer if --iterations says so; the noise-free "
                          "evaluations of the mean are not counted)")
    run.add_argument("--until-success", action="store_true",
                     help="stop after the first iteration whose noise-free mean meets the "
                          "task's tolerances (mm, `pi2kcca tasks show TASK`)")
    run.add_argument("--force", action="store_true",
                     help="OUTPUT holds another run (other settings): replace it (default: "
                     "refuse, so that a long run is not overwritten by accident)")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--evaluator", choices=["builtin", "model", "mujoco"], default="model",
                     help="model (or its old name builtin): the task's cost of each DMP "
                     "roll-out on the planning model (default); mujoco: of its motion "
                     "simulated and tracked in MuJoCo, on the task's actual robot if it has "
                     "one (docs/simulation.md)")
    _add_output_mode(run)
    run.add_argument("--animate", action="store_true", help="also draw the arm following the "
                     "learned movement, animation.gif (MP4 and options: pi2kcca animate)")
    run.add_argument("--warm-start", choices=["demonstration", "model", "kinematic"],
                        default=None, help="where learning starts: the demonstration's DMP, the "
                        "task's cost minimised on the planning model, or the kinematic path "
                        "through the via points (default: the task file's [learning] "
                        "warm_start, the demonstration for the paper's presets; docs/tasks.md)")
    run.set_defaults(handler=_run, option_names=_add_optimizer_options(run))

    animate = commands.add_parser(
        "animate", help="draw the arm of a run following its learned movement, as GIF or MP4",
        description="Draws the robot of a run following the movement of its trajectory.json: "
        "the links from the forward kinematics (from above for a planar task such as the "
        "SCARA's, else in 3-D), the demonstration as a grey ghost, the via points, the tool's "
        "trail and the time; one frame every 1/FPS s of the movement, so that it plays in real "
        "time. RUN_DIR: the output folder of `pi2kcca run`, or learned/TASK/ALGORITHM/ of "
        "`pi2kcca reproduce`. MP4 needs ffmpeg: pip install 'pi2kcca[animation]' (imageio-"
        "ffmpeg) or apt install ffmpeg. docs/animation.md")
    animate.add_argument("directory", metavar="RUN_DIR", help="a folder with a trajectory.json")
    animate.add_argument("--output", "-o", metavar="FILE",
                         help="a .gif or .mp4 file (default: RUN_DIR/animation.gif)")
    animate.add_argument("--fps", type=_fps, default=20.0, metavar="FPS",
                         help="frames per second of the movement, up to 50 (default: 20)")
    animate.add_argument("--task", metavar="TASK", help="the run's task (a preset name or task "
                         "file), when the folder does not identify it (default: the task of "
                         "run.json, or of reproduce's results.json)")
    animate.add_argument("--view", choices=["auto", "top", "3d"], default="auto",
                         help="from above, in 3-D, or auto: from above when every link stays "
                         "in one horizontal plane (default)")
    animate.set_defaults(handler=_animate)

    simulate = commands.add_parser(
        "simulate", help="a run's learned movement executed in MuJoCo: via and end errors, "
        "torques, velocity limits",
        description="Tracks the learned movement of RUN_DIR (from `pi2kcca run`) on the "
        "robot's rigid-body dynamics in MuJoCo with a computed-torque controller at 1 kHz, "
        "prints the tool's error at each via point and at the end, the peak torque per joint "
        "against its effort limit and the limit violations, and writes RUN_DIR/simulation.json "
        "(docs/simulation.md). Needs pip install 'pi2kcca[simulation]'.")
    simulate.add_argument("directory", metavar="RUN_DIR", help="a folder written by run")
    simulate.add_argument("--frequency", type=float, default=10.0, metavar="HZ",
                          help="the PD loop's natural frequency (default: 10)")
    simulate.add_argument("--saturate", action="store_true",
                          help="clamp each joint's torque to its effort limit")
    simulate.add_argument("--task", metavar="TASK", help="the run's task (a preset name or "
                          "task file), when the folder does not identify it (default: the task "
                          "of run.json)")
    simulate.add_argument("--json", action="store_true", help="print the report as JSON")
    simulate.add_argument("--contacts", action="store_true", help="contacts between the "
                          "links, neighbours excluded (default: none; docs/simulation.md)")
    simulate.add_argument("--package-path", action="append", default=[], metavar="DIR",
                          help="a folder of the URDF's package:// packages (repeatable)")
    simulate.set_defaults(handler=_simulate)

    tasks = commands.add_parser("tasks", help="the preset tasks; `tasks show NAME` prints one",
                                description="Lists the preset tasks with a one-line "
                                "description, or prints one's TOML (`pi2kcca tasks show NAME`), "
                                "ready to copy and edit.")
    tasks.add_argument("action", nargs="?", choices=["list", "show"], default="list")
    tasks.add_argument("name", nargs="?", help="the preset to show")
    tasks.set_defaults(handler=_tasks)

    rep = commands.add_parser("report", help="redraw report.md, CSVs and figures from a "
                              "results.json", description="Rewrites report.md, the CSV files, "
                              "the learned policies and the figures from DIR/results.json, "
                              "without redoing any run.")
    rep.add_argument("directory", nargs="?", default="results", metavar="DIR",
                     help="the output folder of `pi2kcca reproduce` (default: ./results)")
    rep.set_defaults(handler=_report)

    status = commands.add_parser(
        "status", help="which runs of an output folder are finished and which are missing",
        description="Reads the output folder of `pi2kcca reproduce` or `pi2kcca sweep`, "
        "however it ended (finished, interrupted, killed), and lists its runs that are "
        "missing, failed or unreadable, the temporary files of interrupted writes (never read) "
        "and the command that finishes it. Exit status 0 if everything is written, else 1.")
    status.add_argument("directory", nargs="?", default="results", metavar="DIR",
                        help="the output folder (default: ./results)")
    status.add_argument("--json", action="store_true", help="the status as one JSON object")
    status.set_defaults(handler=_status)

    fit = commands.add_parser(
        "fit",
        help="fit a DMP to a demonstration and report how well it reproduces it",
        description="Fit a DMP (Eq. (2)) to a minimum-jerk demonstration (by default the "
        "paper's SCARA movement), to a recorded CSV or to the joint states of a ROS bag, and "
        "print the reproduction error.",
    )
    fit.add_argument("--csv", help="recorded demonstration: time column, one column per joint")
    fit.add_argument("--start", type=_floats, help="q1,q2,... (default: the paper's SCARA "
                     "start; not with --csv)")
    fit.add_argument("--end", type=_floats, help="q1,q2,... (default: the paper's SCARA end; "
                     "not with --csv)")
    fit.add_argument("--duration", type=float, help="seconds (default 5; not with --csv)")
    bag = fit.add_argument_group(
        "a recording in a ROS bag", "sensor_msgs/JointState messages of a ROS 1 or ROS 2 bag "
        "(needs rosbags: pip install 'pi2kcca[ros]'); docs/demonstrations.md")
    bag.add_argument("--bag", help="a ROS 1 .bag file, or a ROS 2 bag folder or its .db3/.mcap")
    bag.add_argument("--topic", help="the JointState topic (default /joint_states)")
    bag.add_argument("--joints", help="NAME,NAME,...: the joints to read, in this order "
                     "(default: the chain of --task or --robot)")
    bag.add_argument("--start-time", type=_seconds, help="seconds after the first joint "
                     "state: where the movement starts (default: the first)")
    bag.add_argument("--end-time", type=_seconds, help="seconds after the first joint "
                     "state: where the movement ends (default: the last)")
    bag.add_argument("--stamps", choices=["header", "receive"], help="time of a message: its "
                     "header stamp (default) or when the bag received it")
    fit.add_argument("--dt", type=float, default=0.01, help="time step in seconds (default 0.01)")
    fit.add_argument("--n-basis", type=_n_basis, default=10,
                     help="basis functions M, 2 to 1000 (default 10)")
    fit.add_argument("--method", choices=["least_squares", "lwr"], default="least_squares")
    fit.add_argument("--save", help="write the learned DMP as JSON to this path")
    check = fit.add_argument_group(
        "checking against a robot", "refuse a demonstration that the robot's chain cannot "
        "move: another number of joints, other joint names, positions outside the limits")
    check.add_argument("--task", help="a preset's name or a task file: its robot and chain")
    check.add_argument("--robot", help="a built-in robot's name or a URDF file")
    check.add_argument("--base-link", help="with --robot: where the chain starts (default: "
                       "the root link)")
    check.add_argument("--tip-link", help="with --robot: where the chain ends")
    check.add_argument("--fixed-joint", action="append", metavar="NAME=VALUE",
                       help="with --robot: a joint of the chain locked at VALUE (rad or m), "
                       "not in the recording; repeat for more")
    fit.set_defaults(handler=lambda args, argv: _fit(args))
    return parser


def _one_line(error: BaseException) -> str:
    text = str(error) or type(error).__name__
    return "; ".join(line.strip() for line in text.splitlines() if line.strip())


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args, argv)
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `pi2kcca run ... | head`): not an error of ours.
        # Python would complain again when it flushes stdout at exit; point stdout elsewhere.
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except (UserError, ValueError, OSError, RuntimeError) as error:
        print(f"pi2kcca: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # A Ctrl-C outside the places that handle it (or a second one while they do): the
        # worker processes of any pool still running are ended, not waited for.
        import signal

        from pi2kcca.executors import end_worker_processes

        # (Another Ctrl-C meanwhile would only interrupt the ending.)
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) \
            if threading.current_thread() is threading.main_thread() else None
        try:
            print("pi2kcca: interrupted", file=sys.stderr, flush=True)
            end_worker_processes()
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        return 130


def entry() -> None:
    """The program ``pi2kcca`` (its console script, and ``python -m pi2kcca``): ``main``, then
    exit with its status. A command stopped by Ctrl-C (status 130) exits at once, without the
    interpreter's exit handlers, which join the worker pools' threads and processes and could
    wait for ever (a double Ctrl-C of `reproduce` hung there, issue 27); its files are written
    atomically and its output is flushed first, and its workers, which die with their parent
    (``executors.init_worker``), have been ended already."""
    import signal

    try:
        code = main()
    except KeyboardInterrupt:  # (a Ctrl-C while main handled the previous one)
        code = 130
    if code == 130:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # stopping already: nothing to interrupt
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(130)
    raise SystemExit(code)
