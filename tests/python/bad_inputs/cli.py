"""The command line, run in-process through pi2kcca.cli.main: every subcommand's flags x bad
numbers, names and files; sweep files; the output folders that report and status read."""

from __future__ import annotations

import json
from pathlib import Path

from bad_inputs import (
    CLI_FIT,
    CLI_OTHER,
    CLI_REPRODUCE,
    CLI_RUN,
    CLI_SWEEP,
    Corpus,
    write,
)
from bad_inputs.demonstrations import GOOD_CSV
from bad_inputs.task_files import edit, preset_text, set_key

# Values every numeric flag is tried with (besides each flag's own out-of-range values).
NOT_NUMBERS = ["x", "", "1,5", "0x1g", "--", "1e"]
HUGE_INT = "99999999999999999999999"


# The type of each numeric flag's value, as cli.py parses it.
_FLAG_KINDS = {"--n-rollouts": int, "--n-elites": int, "--kcca-buffer-iterations": int,
               "--kcca-time-stride": int, "--kcca-components": int, "--kcca-degree": int,
               "--n-basis": int}


def _parses(flag: str, value: str) -> bool:
    """Whether argparse takes `value` for `flag` (then the refusal comes later, and names the
    option rather than the flag)."""
    if flag in ("--covariance-samples", "--kcca-kernel", "--kcca-samples"):
        return True  # names, checked by the optimiser
    kind = _FLAG_KINDS.get(flag, float)
    try:
        kind(value)
    except ValueError:
        return flag in ("--control-cost", "--kcca-width") and value.lower() in ("none", "auto")
    return True


def cli_run_cases(corpus: Corpus) -> None:
    cls = CLI_RUN

    def run(name, args, words, task="scara-one-via", **options):
        def argv(folder, args=args):
            return ["run", task, "--iterations", "1", "--no-figures", "--quiet",
                    "--output", str(folder / "out"), *args]
        corpus.cli(cls, f"run-{name}", argv, words,
                   text=f"pi2kcca run {task} --iterations 1 " + " ".join(args), **options)

    for value in NOT_NUMBERS + ["-1", "0", "1.5", "1000001", HUGE_INT, "1e3", "nan"]:
        corpus.cli(cls, f"run-iterations={value!r}",
                   lambda folder, v=value: ["run", "scara-one-via", "--iterations", v,
                                            "--output", str(folder / "o")],
                   ("--iterations",), text=f"pi2kcca run scara-one-via --iterations {value!r}")
    for value in NOT_NUMBERS + ["-1", "18446744073709551616", "1.5", "nan"]:
        run(f"seed={value!r}", ["--seed", value], ("--seed",))
    for value in ["pi3", "PI2", "", "pi2,pi2_cma"]:
        run(f"algorithm={value!r}", ["--algorithm", value], ("--algorithm",))
    # Every optimiser option flag x values it must refuse (kcca_* with the default
    # pi2_cma_kcca algorithm).
    flags = {
        "--n-rollouts": ["x", "1.5", "-1", "0", "1", HUGE_INT, "100000000"],
        "--n-elites": ["x", "-1", "11"],
        "--exploration": ["x", "nan", "inf", "-1", "0", "1e300"],
        "--covariance-learning-rate": ["x", "nan", "inf", "-1", "0", "1.5"],
        "--covariance-floor": ["x", "nan", "inf", "-1", "0", "1e300"],
        "--covariance-ceiling": ["x", "nan", "-1", "0"],
        "--sharpness": ["x", "nan", "inf", "-1", "0"],
        "--control-cost": ["x", "nan", "inf", "-1"],
        "--covariance-samples": ["both", ""],
        "--kcca-t-max": ["x", "nan", "0.001"],
        "--kcca-t-min": ["nan", "1"],
        "--kcca-buffer-iterations": ["0", "-1", "x"],
        "--kcca-time-stride": ["0", "-1", "x"],
        "--kcca-kernel": ["gauss", ""],
        "--kcca-samples": ["all"],
        "--kcca-width": ["x", "-1", "0", "nan", "inf"],
        "--kcca-regularisation": ["x", "nan", "inf", "-1", "0"],
        "--kcca-components": ["-1", "100000", "x", HUGE_INT],
    }
    for flag, values in flags.items():
        option = flag[2:].replace("-", "_").removeprefix("kcca_").replace("control_cost",
                                                                          "control cost")
        for value in values:
            extra = ["--kcca-samples", "buffer"] if flag == "--kcca-buffer-iterations" else []
            # argparse's refusal names the flag; the optimiser's names the option.
            words = (flag,) if not _parses(flag, value) else (option,)
            run(f"{flag[2:]}={value!r}", [flag, value, *extra], words)
    for flag, values in {"--kcca-degree": ["0", "-1", "x"], "--kcca-offset": ["nan", "-1"]}.items():
        for value in values:
            run(f"{flag[2:]}={value!r}", [flag, value, "--kcca-kernel", "polynomial"],
                (flag,) if not _parses(flag, value) else (flag[7:],))
    for value in ["x", "nan", "-1", "0"]:
        run(f"lambda={value!r}", ["--no-normalise-costs", "--lambda", value],
            ("--lambda",) if value == "x" else ("lambda",))
    # A budget of roll-outs: not a whole number >= 1, less than one iteration, or more
    # iterations than supported without --iterations.
    for value in NOT_NUMBERS + ["-1", "0", "1.5", "1e3", "nan"]:
        run(f"max-rollouts={value!r}", ["--max-rollouts", value], ("--max-rollouts",))
    run("max-rollouts-below-one-iteration", ["--max-rollouts", "9"],
        ("--max-rollouts 9", "10 roll-outs"))
    run("max-rollouts-below-one-iteration-of-k", ["--max-rollouts", "5", "--n-rollouts", "6"],
        ("--max-rollouts 5", "6 roll-outs"))
    corpus.cli(cls, "run-max-rollouts-beyond-the-supported-iterations",
               lambda folder: ["run", "scara-one-via", "--max-rollouts", "10000020",
                               "--output", str(folder / "o")],
               ("--max-rollouts 10000020", "1,000,002 iterations", "--iterations"),
               text="pi2kcca run scara-one-via --max-rollouts 10000020")
    for name, args, words in [
        ("until-success-with-a-value", ["--until-success=yes"], ("--until-success",)),
        # The simulator's roll-outs go through ask()/tell(), which take noise constant in time.
        ("time-varying-noise-in-the-simulator", ["--evaluator", "mujoco", "--algorithm", "pi2",
                                                 "--time-varying-noise"],
         ("time_varying_noise", "constant in time")),
        ("unknown-evaluator", ["--evaluator", "gazebo"], ("--evaluator", "gazebo")),
        ("time-varying-noise-with-kcca", ["--time-varying-noise"], ("time_varying_noise",)),
        ("quiet-and-jsonl", ["--jsonl"], ("--jsonl", "--quiet")),
        ("unknown-flag", ["--colour", "red"], ("--colour",)),
        ("normalise-costs-with-a-value", ["--normalise-costs=yes"], ("--normalise-costs",)),
        ("second-task", ["scara-two-via"], ("scara-two-via",)),
        ("iterations-twice", ["--iterations"], ("--iterations",)),
    ]:
        run(name, args, words)
    run("unknown-task", [], ("'scara-three-via'",), task="scara-three-via")
    run("empty-task", [], ("''",), task="")
    for name, make, words in [
        ("task-file-missing", lambda f: str(f / "mine.toml"), ("mine.toml",)),
        ("task-file-a-directory", lambda f: str(f), ("directory",)),
        ("task-file-not-utf8", lambda f: str(write(f, "t.toml", b"\xff\xfe\x00")), ("t.toml",)),
        ("task-file-bad", lambda f: str(write(f, "t.toml", set_key(
            preset_text("scara-one-via"), "movement", "dt", "0"))), ("t.toml", "dt")),
        ("task-file-a-sweep", lambda f: str(write(f, "t.toml", SWEEP)), ("t.toml", "format")),
        ("task-file-empty", lambda f: str(write(f, "t.toml", "")), ("t.toml",)),
    ]:
        corpus.cli(cls, f"run-{name}",
                   lambda folder, m=make: ["run", m(folder), "--iterations", "1", "--no-figures",
                                           "--output", str(folder / "out")],
                   words, text=f"pi2kcca run <{name}> --iterations 1")
    for name, make, words in [
        ("output-a-file", lambda f: str(write(f, "file", "x")), ("file",)),
        ("output-below-a-file", lambda f: str(write(f, "file", "x") / "out"), ("file",)),
        ("output-in-proc", lambda f: "/proc/pi2kcca-census/out", ("/proc",)),
        ("output-empty", lambda f: "", ("output",)),
        # A folder whose run.json is not a run record (issue 27 item 6: never replaced unasked).
        ("output-with-a-foreign-run-json", lambda f: str(write(f, "out/run.json", "{}").parent),
         ("not a readable run record", "--force")),
    ]:
        corpus.cli(cls, f"run-{name}",
                   lambda folder, m=make: ["run", "scara-one-via", "--iterations", "1",
                                           "--no-figures", "--output", m(folder)],
                   words, text=f"pi2kcca run scara-one-via --output <{name}>")
    corpus.cli(cls, "run-no-task", ["run"], ("TASK",))
    for name, args in [("one iteration", ["--iterations", "1"]),
                       ("PI2-CMA, 2 iterations, options",
                        ["--algorithm", "pi2_cma", "--iterations", "2", "--n-rollouts", "6",
                         "--exploration", "100", "--control-cost", "0"]),
                       ("a budget of 25 roll-outs, until success",
                        ["--max-rollouts", "25", "--until-success"])]:
        corpus.cli(cls, f"run-control-{name}",
                   lambda folder, a=args: ["run", "scara-one-via", "--no-figures", "--quiet",
                                           "--output", str(folder / "out"), *a],
                   expect="accept", status=0, text=f"pi2kcca run scara-one-via {' '.join(args)}")


SWEEP = """format = "pi2kcca.sweep"
format_version = 1
name = "census"
tasks = ["scara-one-via"]
algorithms = ["pi2"]
seeds = 1
iterations = 1

[grid]
exploration_scale = [1.0]
"""


def cli_reproduce_cases(corpus: Corpus) -> None:
    cls = CLI_REPRODUCE
    base = ["--tasks", "scara-one-via", "--algorithms", "pi2", "--repeats", "1",
            "--iterations", "1", "--workers", "1", "--quiet"]

    def reproduce(name, args, words, **options):
        def argv(folder, args=args):
            given = {a for a in args if a.startswith("--")}
            kept, i = [], 0
            while i < len(base):
                if base[i] in given:
                    i += 1 if base[i] == "--quiet" else 2
                    continue
                kept.append(base[i])
                i += 1
            return ["reproduce", *kept, "--output", str(folder / "out"), *args]
        corpus.cli(cls, f"reproduce-{name}", argv, words,
                   text="pi2kcca reproduce (one task, pi2, 1 x 1) " + " ".join(args), **options)

    for flag, values in {
        "--repeats": NOT_NUMBERS + ["-1", "0", "1.5", "1000001", HUGE_INT],
        "--iterations": ["x", "0", "-5", "2.5", HUGE_INT],
        "--workers": ["x", "0", "-1", "1.5"],
        "--seed": ["x", "-1", "18446744073709551616"],
        "--retries": ["x", "-1", "1.5"],
    }.items():
        for value in values:
            reproduce(f"{flag[2:]}={value!r}", [flag, value], (flag,))
    for name, args, words in [
        ("unknown-task", ["--tasks", "scara-three-via"], ("'scara-three-via'",)),
        ("task-twice", ["--tasks", "scara-one-via", "scara-one-via"],
         ("'scara-one-via'", "more than once")),
        ("task-twice-by-comma", ["--tasks", "scara-one-via,scara-one-via"],
         ("more than once",)),
        ("unknown-algorithm", ["--algorithms", "pi3"], ("'pi3'",)),
        ("algorithm-twice", ["--algorithms", "pi2", "pi2"], ("more than once",)),
        ("algorithm-upper-case", ["--algorithms", "PI2"], ("'PI2'",)),
        ("figure-iteration-text", ["--figure-iteration", "x"], ("--figure-iteration", "'x'")),
        ("figure-iteration-negative", ["--figure-iteration", "-1"], ("figure iteration",)),
        ("figure-iteration-beyond", ["--figure-iteration", "5"], ("figure iteration 5",)),
        ("figure-iteration-unknown-task", ["--figure-iteration", "scara-two-via=1"],
         ("'scara-two-via'",)),
        ("figure-iteration-mixed", ["--figure-iteration", "1", "scara-one-via=1"],
         ("--figure-iteration",)),
        ("figure-iteration-empty-value", ["--figure-iteration", "scara-one-via="],
         ("--figure-iteration",)),
        ("executor-unknown", ["--executor", "slurm"], ("--executor", "'slurm'")),
        ("address-without-ray", ["--address", "auto"], ("--address",)),
        ("quiet-and-jsonl", ["--quiet", "--jsonl"], ("--jsonl",)),
        ("bad-option", ["--exploration", "-1"], ("exploration",)),
        ("unknown-flag", ["--colour", "red"], ("--colour",)),
        ("positional-argument", ["scara-one-via"], ("scara-one-via",)),
        # An empty list (e.g. --tasks "$TASKS" with TASKS unset) must not mean every preset
        # or algorithm. A later mistake (the figure iteration, the output folder) shows whether
        # the list got past the checks, without running every preset.
        ("algorithms-empty", ["--algorithms", ",", "--tasks", "scara-one-via",
                              "--figure-iteration", "7"], ("--algorithms",)),
    ]:
        reproduce(name, args, words)
    corpus.cli(cls, "reproduce-tasks-empty",
               lambda folder: ["reproduce", "--tasks", ",", "--output",
                               str(write(folder, "file", "x"))], ("--tasks",),
               text="pi2kcca reproduce --tasks , --output <a file>")
    for name, make, words in [
        ("output-a-file", lambda f: str(write(f, "file", "x")), ("file",)),
        ("output-in-proc", lambda f: "/proc/pi2kcca-census/out", ("/proc",)),
        ("task-file-bad", None, ("t.toml",)),
    ]:
        if make is None:
            corpus.cli(cls, f"reproduce-{name}",
                       lambda folder: ["reproduce", "--tasks", str(write(
                           folder, "t.toml", set_key(preset_text("scara-one-via"), "learning",
                                                     "repeats", "0"))), "--output",
                           str(folder / "out")], words, text="pi2kcca reproduce --tasks <bad file>")
            continue
        corpus.cli(cls, f"reproduce-{name}",
                   lambda folder, m=make: ["reproduce", *base, "--output", m(folder)], words,
                   text=f"pi2kcca reproduce --output <{name}>")
    # A folder that holds another experiment (issue 27 item 6): refused, never mixed into.
    other = json.dumps({"format": "pi2kcca.plan", "format_version": 1, "kind": "reproduce",
                        "runs": [{"key": "x", "file": "runs/other/pi2/repeat-000.json",
                                  "settings": {}}]})
    for name, plan, words in [("of-another-experiment", other, ("holds another reproduce",
                                                                 "--force")),
                              ("with-a-damaged-plan", "{", ("unreadable plan.json", "--force")),
                              ("of-a-sweep", other.replace('"reproduce"', '"sweep"'),
                               ("holds another sweep",))]:
        corpus.cli(cls, f"reproduce-output-{name}",
                   lambda folder, plan=plan: ["reproduce", *base, "--output",
                                              str(write(folder, "out/plan.json", plan).parent)],
                   words, text=f"pi2kcca reproduce --output <a folder {name}>")
    corpus.cli(cls, "reproduce-control", lambda folder: ["reproduce", *base, "--output",
                                                         str(folder / "out")],
               expect="accept", status=0,
               text="pi2kcca reproduce --tasks scara-one-via --algorithms pi2 --repeats 1 "
                    "--iterations 1")


def cli_sweep_cases(corpus: Corpus) -> None:
    cls = CLI_SWEEP

    def sweep(name, text, words, **options):
        corpus.cli(cls, f"sweep-{name}",
                   lambda folder, t=text: ["sweep", str(write(folder, "s.toml", t)), "--quiet",
                                           "--output", str(folder / "out")],
                   words, text=f"pi2kcca sweep <{name}>", **options)

    edits = {
        "syntax-error": ("iterations = 1", "iterations = = 1", ("s.toml",)),
        "a-task-file": (SWEEP, preset_text("scara-one-via"), ("task file",)),
        "unknown-key": ("seeds = 1", "seeds = 1\ncolour = 1", ("'colour'",)),
        "format-wrong": ('"pi2kcca.sweep"', '"pi2kcca.swept"', ("format",)),
        "format-missing": ('format = "pi2kcca.sweep"\n', "", ("format",)),
        "version-2": ("format_version = 1", "format_version = 2", ("format_version",)),
        "version-text": ("format_version = 1", 'format_version = "1"', ("format_version",)),
        "search-unknown": ('name = "census"', 'name = "census"\nsearch = "bayes"', ("search",)),
        # A 1000 x 1000 grid was silent for minutes (issue 27): over the cap, refused at once.
        "grid-1000-by-1000": ("exploration_scale = [1.0]", "exploration_scale = [" + ", ".join(
            f"{1 + i / 1000:.3f}" for i in range(1000)) + "]\nsharpness = [" + ", ".join(
            f"{1 + i / 100:.2f}" for i in range(1000)) + "]", ("1,000,000 points", "1,000")),
        "random-samples-over-the-cap": (
            "[grid]\nexploration_scale = [1.0]", 'search = "random"\nsamples = 1001\n[random]\n'
            "exploration_scale = { min = 0.5, max = 2.0 }", ("'samples'", "1,001")),
        "random-table-with-grid": ("[grid]", "[random]\nx = 1\n[grid]", ("[random]",)),
        "samples-with-grid": ("seeds = 1", "seeds = 1\nsamples = 3", ("'samples'",)),
        "tasks-empty": ('tasks = ["scara-one-via"]', "tasks = []", ("'tasks'",)),
        "tasks-a-string": ('tasks = ["scara-one-via"]', 'tasks = "scara-one-via"', ("'tasks'",)),
        "tasks-of-numbers": ('tasks = ["scara-one-via"]', "tasks = [1]", ("'tasks'",)),
        "task-unknown": ('tasks = ["scara-one-via"]', 'tasks = ["scara-three-via"]',
                         ("'scara-three-via'",)),
        "task-twice": ('tasks = ["scara-one-via"]', 'tasks = ["scara-one-via", "scara-one-via"]',
                       ("more than once",)),
        "algorithm-unknown": ('algorithms = ["pi2"]', 'algorithms = ["pi3"]', ("'pi3'",)),
        "algorithms-empty": ('algorithms = ["pi2"]', "algorithms = []", ("'algorithms'",)),
        "algorithm-twice": ('algorithms = ["pi2"]', 'algorithms = ["pi2", "pi2"]',
                            ("'algorithms'",)),
        "algorithms-a-string": ('algorithms = ["pi2"]', 'algorithms = "pi2"', ("'algorithms'",)),
        "seeds-0": ("seeds = 1", "seeds = 0", ("'seeds'",)),
        "seeds-text": ("seeds = 1", 'seeds = "1"', ("'seeds'",)),
        "seeds-true": ("seeds = 1", "seeds = true", ("'seeds'",)),
        "seeds-float": ("seeds = 1", "seeds = 1.5", ("'seeds'",)),
        "base_seed-negative": ("seeds = 1", "seeds = 1\nbase_seed = -1", ("'base_seed'",)),
        "iterations-0": ("iterations = 1", "iterations = 0", ("'iterations'",)),
        "iterations-text": ("iterations = 1", 'iterations = "1"', ("'iterations'",)),
        "grid-unknown-option": ("exploration_scale = [1.0]", "exploraton_scale = [1.0]",
                                ("'exploraton_scale'",)),
        "grid-value-not-a-list": ("exploration_scale = [1.0]", "exploration_scale = 1.0",
                                  ("exploration_scale",)),
        "grid-empty-list": ("exploration_scale = [1.0]", "exploration_scale = []",
                            ("exploration_scale",)),
        "grid-bad-option-value": ("exploration_scale = [1.0]", "n_rollouts = [1]",
                                  ("n_rollouts",)),
        "grid-option-of-wrong-type": ("exploration_scale = [1.0]", 'n_rollouts = ["ten"]',
                                      ("n_rollouts",)),
        "grid-not-a-table": ("[grid]\nexploration_scale = [1.0]", "grid = 5", ("'grid'",)),
        "exploration-scale-negative": ("exploration_scale = [1.0]", "exploration_scale = [-1.0]",
                                       ("exploration_scale",)),
        "exploration-scale-text": ("exploration_scale = [1.0]", 'exploration_scale = ["big"]',
                                   ("exploration_scale",)),
        "exploration-scale-zero": ("exploration_scale = [1.0]", "exploration_scale = [0]",
                                   ("exploration_scale",)),
        "exploration-and-scale": ("exploration_scale = [1.0]",
                                  "exploration_scale = [1.0]\nexploration = [10.0]",
                                  ("exploration",)),
        "fixed-and-grid": ("[grid]", "[fixed]\nexploration_scale = 2.0\n[grid]",
                           ("exploration_scale", "both")),
        "fixed-bad-value": ("[grid]", "[fixed]\nn_rollouts = 1\n[grid]", ("n_rollouts",)),
        "fixed-unknown-option": ("[grid]", "[fixed]\nexplorations = 1.0\n[grid]",
                                 ("'explorations'",)),
        "fixed-not-a-table": ("[grid]", "fixed = 3\n[grid]", ("'fixed'",)),
    }
    for name, (old, new, words) in edits.items():
        sweep(name, edit(SWEEP, old, new) if old != SWEEP else new, words)
    random = SWEEP.replace('algorithms = ["pi2"]', 'algorithms = ["pi2"]\nsearch = "random"\n'
                           "samples = 2").replace("[grid]\nexploration_scale = [1.0]\n",
                                                  "[random]\nexploration_scale = {min = 0.5, "
                                                  "max = 2.0}\n")
    for name, (old, new, words) in {
        "random-min-above-max": ("{min = 0.5, max = 2.0}", "{min = 3.0, max = 2.0}",
                                 ("exploration_scale", "min <= max")),
        "random-max-missing": ("{min = 0.5, max = 2.0}", "{min = 0.5}", ("exploration_scale",)),
        "random-min-text": ("{min = 0.5, max = 2.0}", '{min = "a", max = 2.0}',
                            ("exploration_scale",)),
        "random-log-from-0": ("{min = 0.5, max = 2.0}", "{min = 0.0, max = 2.0, log = true}",
                              ("exploration_scale",)),
        "random-unknown-key": ("{min = 0.5, max = 2.0}", "{min = 0.5, max = 2.0, step = 1}",
                               ("'step'",)),
        "random-choices-empty": ("{min = 0.5, max = 2.0}", "{choices = []}",
                                 ("exploration_scale", "choices")),
        "random-choices-and-min": ("{min = 0.5, max = 2.0}", "{choices = [1.0], min = 0.5}",
                                   ("exploration_scale", "choices")),
        "random-not-a-table": ("{min = 0.5, max = 2.0}", "[0.5, 2.0]", ("exploration_scale",)),
        "random-samples-0": ("samples = 2", "samples = 0", ("'samples'",)),
        "random-samples-text": ("samples = 2", 'samples = "2"', ("'samples'",)),
        "random-sample_seed-negative": ("samples = 2", "samples = 2\nsample_seed = -3",
                                        ("'sample_seed'",)),
        "random-values-out-of-range": ("exploration_scale = {min = 0.5, max = 2.0}",
                                       "n_elites = {min = 50, max = 60, integer = true}",
                                       ("n_elites",)),
        "random-grid-table": ("[random]", "[grid]\nx = [1]\n[random]", ("[grid]",)),
    }.items():
        sweep(name, edit(random, old, new), words)
    for name, make, words in [
        ("file-missing", lambda f: str(f / "none.toml"), ("none.toml",)),
        ("file-a-directory", lambda f: str(f), ("sweep file",)),
        ("file-not-utf8", lambda f: str(write(f, "s.toml", b"\xff\xfe")), ("s.toml", "UTF-8")),
        ("file-empty", lambda f: str(write(f, "s.toml", "")), ("s.toml", "format")),
        ("shipped-name-misspelt", lambda f: "tuning-protocl", ("tuning-protocl",)),
    ]:
        corpus.cli(cls, f"sweep-{name}",
                   lambda folder, m=make: ["sweep", m(folder), "--output", str(folder / "out")],
                   words, text=f"pi2kcca sweep <{name}>")
    for name, args, words in [
        ("workers-0", ["--workers", "0"], ("--workers",)),
        ("retries-negative", ["--retries", "-2"], ("--retries",)),
        ("executor-unknown", ["--executor", "mpi"], ("--executor",)),
        ("quiet-and-jsonl", ["--jsonl"], ("--jsonl",)),
    ]:
        corpus.cli(cls, f"sweep-{name}",
                   lambda folder, a=args: ["sweep", str(write(folder, "s.toml", SWEEP)), "--quiet",
                                           "--output", str(folder / "out"), *a],
                   words, text=f"pi2kcca sweep <good file> {' '.join(args)}")
    # Task files and the command line allow at most 1,000,000 iterations; the output folder
    # (a file) refuses the sweep if the iterations pass, before a single one is run.
    corpus.cli(cls, "sweep-iterations-huge",
               lambda folder: ["sweep", str(write(folder, "s.toml", edit(
                   SWEEP, "iterations = 1", "iterations = 100000000000"))), "--output",
                   str(write(folder, "file", "x"))], ("iterations",),
               text="pi2kcca sweep <iterations = 100000000000> --output <a file>")
    corpus.cli(cls, "sweep-output-a-file",
               lambda folder: ["sweep", str(write(folder, "s.toml", SWEEP)), "--output",
                               str(write(folder, "file", "x"))], ("file",),
               text="pi2kcca sweep <good file> --output <a file>")
    corpus.cli(cls, "sweep-no-file", ["sweep"], ("SWEEP",))
    for name, text in [("grid", SWEEP), ("random", random)]:
        corpus.cli(cls, f"sweep-control-{name}",
                   lambda folder, t=text: ["sweep", str(write(folder, "s.toml", t)), "--quiet",
                                           "--workers", "1", "--output", str(folder / "out")],
                   expect="accept", status=0, text=f"pi2kcca sweep <a good {name} sweep>")


def cli_fit_cases(corpus: Corpus) -> None:
    cls = CLI_FIT

    def fit(name, args, words, **options):
        corpus.cli(cls, f"fit-{name}", ["fit", *args], words, **options)

    for flag, values in {
        "--dt": NOT_NUMBERS + ["0", "-0.01", "nan", "inf", "1e300", "7"],
        "--duration": NOT_NUMBERS + ["0", "-5", "nan", "inf", "1e300", "0.005"],
        "--n-basis": NOT_NUMBERS + ["0", "1", "-3", "2.5", "100000", HUGE_INT],
    }.items():
        for value in values:
            word = {"--dt": "dt", "--duration": "duration"}.get(flag)
            # --n-basis is bounded by argparse (2 to 1000, as task files), which names the flag.
            fit(f"{flag[2:]}={value!r}", [flag, value],
                (flag,) if word is None or not _parses(flag, value) else (word,))
    for flag in ["--start", "--end"]:
        for value in ["a,b,c", "", "1,,2", "nan,0,0", "inf,0,0", "1e309,0,0", "0;0;0"]:
            fit(f"{flag[2:]}={value!r}", [flag, value], (flag[2:],))
    for name, args, words in [
        ("start-and-end-of-other-lengths", ["--start", "0,0", "--end", "1,1,1"],
         ("--start", "--end")),
        ("method-unknown", ["--method", "spline"], ("--method",)),
        ("task-and-robot", ["--task", "scara-one-via", "--robot", "scara"],
         ("--task", "--robot")),
        ("base-link-without-robot", ["--base-link", "base"], ("--robot",)),
        ("tip-link-with-task", ["--task", "scara-one-via", "--tip-link", "tool"],
         ("--tip-link",)),
        ("robot-without-tip-link", ["--robot", "scara"], ("--tip-link",)),
        ("robot-unknown", ["--robot", "puma", "--tip-link", "tool"], ("puma",)),
        ("tip-link-unknown", ["--robot", "scara", "--tip-link", "flange"], ("'flange'",)),
        ("fixed-joint-without-value", ["--robot", "scara", "--tip-link", "tool",
                                       "--fixed-joint", "q4"], ("--fixed-joint", "q4")),
        ("fixed-joint-text", ["--robot", "scara", "--tip-link", "tool", "--fixed-joint",
                              "q4=low"], ("--fixed-joint", "q4=low")),
        ("fixed-joint-nan", ["--robot", "scara", "--tip-link", "tool", "--fixed-joint",
                             "q4=nan"], ("--fixed-joint",)),
        ("fixed-joint-no-name", ["--robot", "scara", "--tip-link", "tool", "--fixed-joint",
                                 "=0"], ("--fixed-joint",)),
        ("fixed-joint-unknown", ["--robot", "scara", "--tip-link", "tool", "--fixed-joint",
                                 "q9=0"], ("'q9'",)),
        ("fixed-joint-outside-limits", ["--robot", "scara", "--tip-link", "tool",
                                        "--fixed-joint", "q4=1"], ("q4",)),
        ("joints-of-another-robot", ["--robot", "scara", "--tip-link", "tool"], ("4",)),
        ("demonstration-outside-limits", ["--robot", "scara", "--tip-link", "tool",
                                          "--fixed-joint", "q4=0", "--end", "3,1,0"], ("q1",)),
        ("task-unknown", ["--task", "scara-three-via"], ("'scara-three-via'",)),
        ("task-of-other-joints", ["--task", "sawyer-one-via"], ("sawyer",)),
        ("unknown-flag", ["--basis", "10"], ("--basis",)),
    ]:
        fit(name, args, words)
    for name, make, words in [
        ("csv-missing", lambda f: ["--csv", str(f / "none.csv")], ("none.csv",)),
        ("csv-a-directory", lambda f: ["--csv", str(f)], ("directory",)),
        ("csv-binary", lambda f: ["--csv", str(write(f, "d.csv", bytes(range(256))))],
         ("d.csv",)),
        ("csv-and-start", lambda f: ["--csv", str(write(f, "d.csv", GOOD_CSV)), "--start",
                                     "0,0"], ("--start",)),
        ("csv-and-duration", lambda f: ["--csv", str(write(f, "d.csv", GOOD_CSV)),
                                        "--duration", "2"], ("--duration",)),
        ("csv-of-other-joints", lambda f: ["--csv", str(write(f, "d.csv", GOOD_CSV)),
                                           "--task", "scara-one-via"], ("2",)),
        ("csv-other-joint-names", lambda f: ["--csv", str(write(
            f, "d.csv", GOOD_CSV.replace("q1,q2", "a,b"))), "--robot", "scara", "--tip-link",
            "link2"], ("a, b",)),
        ("robot-a-bad-urdf", lambda f: ["--robot", str(write(f, "r.urdf", "<robot")),
                                        "--tip-link", "tool"], ("r.urdf",)),
        ("robot-a-directory", lambda f: ["--robot", str(f), "--tip-link", "tool"],
         ("directory",)),
        ("task-a-bad-file", lambda f: ["--task", str(write(f, "t.toml", "x = 1"))], ("t.toml",)),
        ("save-into-a-missing-folder", lambda f: ["--save", str(f / "no" / "dmp.json")],
         ("dmp.json",)),
        ("save-onto-a-directory", lambda f: ["--save", str(f)], ("case-",)),
    ]:
        corpus.cli(cls, f"fit-{name}", lambda folder, m=make: ["fit", *m(folder)], words,
                   text=f"pi2kcca fit <{name}>")
    for name, make in [
        ("the default movement", lambda f: []),
        ("a recording, lwr", lambda f: ["--csv", str(write(f, "d.csv", GOOD_CSV)), "--method",
                                        "lwr"]),
        ("checked against the SCARA", lambda f: ["--robot", "scara", "--tip-link", "tool",
                                                 "--fixed-joint", "q4=0", "--save",
                                                 str(f / "dmp.json")]),
        ("checked against a task", lambda f: ["--task", "scara-one-via", "--n-basis", "20"]),
    ]:
        corpus.cli(cls, f"fit-control-{name}", lambda folder, m=make: ["fit", *m(folder)],
                   expect="accept", status=0, text=f"pi2kcca fit: {name}")
    cli_fit_bag_cases(corpus)


# --- fit --bag: ROS bags written by rosbags' own writers (issue 15, item 4) ------------------

_BAG_KINDS = ("ros1", "ros2-sqlite3", "ros2-mcap")


def _joint_states(n=51, duration=2.0):
    """(received ns, header stamp ns, names, positions) of a minimum-jerk movement of the
    SCARA's q1, q2, q3 (inside its limits) with a gripper joint, at 25 Hz (few messages: a
    bag is written for each case)."""
    out = []
    for i in range(n):
        s = min(i / (n - 1), 1.0)
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        stamp = 1_700_000_000 * 10**9 + round(i * duration / (n - 1) * 1e9)
        out.append((stamp + 3_000_000, stamp, ["finger", "q1", "q2", "q3"],
                    [0.01, 0.7 * p, 1.1 * p, 0.0]))
    return out


def _bag(folder: Path, kind: str = "ros1", messages=None, topic: str = "/joint_states",
         chatter: bool = True) -> Path:
    """A bag of `kind` (and a std_msgs/String topic /chatter) holding `messages` on `topic`."""
    import numpy as np
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    ros1 = kind == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    types, state = store.types, "sensor_msgs/msg/JointState"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / ("demo.bag" if ros1 else "demo")
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    writer = Writer1(path) if ros1 else Writer2(path, version=9, storage_plugin=(
        StoragePlugin.MCAP if kind.endswith("mcap") else StoragePlugin.SQLITE3))
    with writer:
        joints = writer.add_connection(topic, state, typestore=store)
        for received, stamp, names, positions in (_joint_states() if messages is None
                                                  else messages):
            header = {"stamp": types["builtin_interfaces/msg/Time"](
                sec=stamp // 10**9, nanosec=stamp % 10**9), "frame_id": ""}
            if ros1:
                header["seq"] = 0
            message = types[state](header=types["std_msgs/msg/Header"](**header),
                                   name=names, position=np.array(positions, dtype=float),
                                   velocity=np.zeros(0), effort=np.zeros(0))
            writer.write(joints, received, serialize(message, state))
        if chatter:
            other = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
            writer.write(other, 1_700_000_000 * 10**9, serialize(
                types["std_msgs/msg/String"](data="hello"), "std_msgs/msg/String"))
    return path


def _damaged(folder: Path, kind: str, keep: float) -> Path:
    """A good bag of `kind` whose storage file is cut to `keep` of its bytes."""
    path = _bag(folder, kind)
    storage = path if kind == "ros1" else next(p for p in path.iterdir()
                                               if p.suffix in (".db3", ".mcap"))
    data = storage.read_bytes()
    storage.write_bytes(data[:int(len(data) * keep)])
    return path


def _with(messages, index, **change):
    """The messages with message `index` changed: received, stamp, names or positions."""
    out = list(messages)
    received, stamp, names, positions = out[index]
    fields = {"received": received, "stamp": stamp, "names": names, "positions": positions,
              **change}
    out[index] = (fields["received"], fields["stamp"], fields["names"], fields["positions"])
    return out


def cli_fit_bag_cases(corpus: Corpus) -> None:
    cls = CLI_FIT
    good = _joint_states()
    nan = float("nan")

    def fit(name, make, args, words, kind="ros1", **options):
        def argv(folder, make=make, args=args, kind=kind):
            return ["fit", "--bag", str(make(folder, kind)), *args]
        corpus.cli(cls, f"fit-bag-{kind}-{name}", argv, words,
                   text=f"pi2kcca fit --bag <{kind}: {name}> {' '.join(args)}", **options)

    def bag(messages=None, **options):
        return lambda folder, kind: _bag(folder, kind, messages, **options)

    joints = ["--joints", "q1,q2,q3"]
    for kind in _BAG_KINDS:
        for name, make, args, words in [
            ("wrong-topic", bag(), ["--topic", "/joint_state", *joints],
             ("'/joint_state'", "/joint_states (sensor_msgs/msg/JointState", "/chatter")),
            ("topic-of-strings", bag(), ["--topic", "/chatter", *joints],
             ("/chatter", "std_msgs/msg/String", "sensor_msgs/msg/JointState")),
            ("other-topic-only", bag(topic="/arm/joint_states"), joints,
             ("'/joint_states'", "/arm/joint_states")),
            ("joints-missing", bag(), ["--joints", "elbow,wrist"],
             ("elbow, wrist", "finger, q1, q2, q3")),
            ("a-joint-missing", bag(), ["--joints", "q1,q4"], ("q4", "finger, q1, q2, q3")),
            ("no-messages", bag([]), joints, ("no messages", "2")),
            ("one-message", bag(good[:1]), joints, ("at least 2 messages, got 1",)),
            ("window-past-the-end", bag(), [*joints, "--end-time", "2.5"],
             ("2.5 s", "0 to 2 s")),
            ("window-starts-after-the-end", bag(), [*joints, "--start-time", "3"],
             ("3 s", "0 to 2 s")),
            ("window-of-one-message", bag(), [*joints, "--start-time", "1", "--end-time",
                                              "1.02"], ("got 1 in the window",)),
            ("nan-position", bag(_with(good, 30, positions=[0.0, nan, 0.5, 0.0])), joints,
             ("q1", "nan", "1.2 s")),
            ("inf-position", bag(_with(good, 7, positions=[0.0, 0.0, 0.0, float("inf")])),
             joints, ("q3", "inf")),
            ("unset-header-stamps", bag([(r, 0, n, p) for r, _, n, p in good]), joints,
             ("header stamp 0", "--stamps receive")),
            ("no-positions", bag(_with(good, 3, positions=[])), joints,
             ("message 4", "0 positions")),
            ("joint-twice", bag(_with(good, 0, names=["q1", "q1", "q2", "q3"])), joints,
             ("message 1", "q1 more than once")),
            ("contradicting-stamps", bag(_with(good, 13, stamp=good[12][1])), joints,
             ("same stamp", "1700000000.480000000")),
            ("outside-the-scara-limits", bag(_with(good, 15, positions=[0, 3.0, 0, 0])),
             ["--task", "scara-one-via"], ("q1", "3", "limits")),
            ("joints-in-another-order-than-the-task", bag(),
             ["--joints", "q2,q1,q3", "--task", "scara-one-via"], ("q2, q1, q3", "q1, q2, q3")),
            ("dt-longer-than-the-window", bag(), [*joints, "--dt", "3"], ("dt", "3")),
            ("damaged-at-half", lambda f, k: _damaged(f, k, 0.5), joints, ("demo",)),
            ("damaged-at-the-end", lambda f, k: _damaged(f, k, 0.98), joints, ("demo",)),
        ]:
            fit(name, make, args, words, kind=kind)
    for name, make, words in [
        ("bag-missing", lambda f: f / "none.bag", ("none.bag", "no such file")),
        ("bag-a-text-file", lambda f: write(f, "notes.bag", "not a bag\n"),
         ("notes.bag", "ROS bag")),
        ("bag-binary", lambda f: write(f, "d.bag", bytes(range(256))), ("d.bag", "ROS bag")),
        ("bag-a-csv", lambda f: write(f, "d.csv", GOOD_CSV), ("d.csv", "ROS bag")),
        ("bag-an-empty-folder", lambda f: f, ("metadata.yaml",)),
        ("bag-folder-bad-metadata", lambda f: write(f, "b/metadata.yaml", "x: [") .parent,
         ("metadata.yaml",)),
        ("bag-an-empty-db3", lambda f: write(f, "d.db3", b""), ("d.db3",)),
        ("bag-an-empty-mcap", lambda f: write(f, "d.mcap", b""), ("d.mcap",)),
    ]:
        corpus.cli(cls, f"fit-{name}",
                   lambda folder, m=make: ["fit", "--bag", str(m(folder)), *joints], words,
                   text=f"pi2kcca fit --bag <{name}> --joints q1,q2,q3")
    for name, args, words in [
        ("start-time-nan", ["--start-time", "nan"], ("--start-time",)),
        ("start-time-negative", ["--start-time", "-1"], ("--start-time", ">= 0")),
        ("end-time-inf", ["--end-time", "inf"], ("--end-time",)),
        ("end-time-text", ["--end-time", "x"], ("--end-time",)),
        ("end-before-start", ["--start-time", "1.5", "--end-time", "1"],
         ("--end-time 1", "--start-time 1.5")),
        ("stamps-unknown", ["--stamps", "bag"], ("--stamps",)),
        ("joints-empty-name", ["--joints", "q1,,q2"], ("--joints", "q1,,q2")),
        ("joints-twice", ["--joints", "q1,q1"], ("q1", "more than once")),
        ("bag-and-csv", ["--csv", "d.csv"], ("--csv", "--bag")),
        ("bag-and-start", ["--start", "0,0,0"], ("--start", "--bag")),
        ("bag-and-duration", ["--duration", "2"], ("--duration", "--bag")),
    ]:
        corpus.cli(cls, f"fit-bag-{name}",
                   lambda folder, a=args: ["fit", "--bag", str(_bag(folder)), *joints, *a],
                   words, text=f"pi2kcca fit --bag <ros1> --joints q1,q2,q3 {' '.join(args)}")
    corpus.cli(cls, "fit-bag-no-joints", lambda folder: ["fit", "--bag", str(_bag(folder))],
               ("--joints", "--task"), text="pi2kcca fit --bag <ros1>")
    for flag, value in [("--topic", "/joint_states"), ("--joints", "q1"),
                        ("--start-time", "1"), ("--end-time", "1"), ("--stamps", "header")]:
        corpus.cli(cls, f"fit-{flag[2:]}-without-bag", ["fit", flag, value],
                   (flag, "--bag"), text=f"pi2kcca fit {flag} {value}")
    for kind, args in [
        ("ros1", ["--task", "scara-one-via", "--n-basis", "20"]),
        ("ros2-sqlite3", ["--joints", "q2,q1", "--start-time", "0.5", "--end-time", "1.5",
                          "--stamps", "receive"]),
        ("ros2-mcap", ["--robot", "scara", "--tip-link", "tool", "--fixed-joint", "q4=0",
                       "--topic", "/joint_states"]),
    ]:
        corpus.cli(cls, f"fit-bag-control-{kind}",
                   lambda folder, k=kind, a=args: ["fit", "--bag", str(_bag(folder, k)), *a],
                   expect="accept", status=0, text=f"pi2kcca fit --bag <{kind}> {' '.join(args)}")


def cli_other_cases(corpus: Corpus) -> None:
    cls = CLI_OTHER
    for name, argv, words in [
        ("no-command", [], ("COMMAND",)),
        ("unknown-command", ["repro"], ("'repro'",)),
        ("unknown-top-level-flag", ["--verbose", "tasks"], ("--verbose",)),
        ("tasks-unknown-action", ["tasks", "edit"], ("'edit'",)),
        ("tasks-show-without-a-name", ["tasks", "show"], ("show",)),
        ("tasks-show-unknown", ["tasks", "show", "scara-three-via"], ("'scara-three-via'",)),
        ("tasks-show-a-file", ["tasks", "show", "scara-one-via.toml"], ("scara-one-via.toml",)),
        ("tasks-list-with-a-name", ["tasks", "list", "scara-one-via"], ("scara-one-via",)),
        ("tasks-three-arguments", ["tasks", "show", "a", "b"], ("b",)),
        ("status-json-with-a-value", ["status", "--json=yes"], ("--json",)),
        # A GIF's frame delay is 16 bits of 1/100 s: these raised OverflowError (issue 27).
        ("animate-fps-0.001", ["animate", "run", "--fps", "0.001"], ("--fps", "[0.01, 50]")),
        ("animate-fps-1e-9", ["animate", "run", "--fps", "1e-9"], ("--fps", "'1e-9'")),
    ]:
        corpus.cli(cls, f"cli-{name}", argv, words)

    def folder_case(name, files, command, words, status=2, max_lines=1):
        def argv(folder, files=files):
            out = folder / "out"
            out.mkdir()
            for path, content in files.items():
                write(out, path, content)
            return [*command, str(out)]
        corpus.cli(cls, f"cli-{command[0]}-{name}", argv, words, status=status,
                   max_lines=max_lines, text=f"pi2kcca {' '.join(command)} <{name}>")

    results_head = ('{"format": "pi2kcca.results", "format_version": 1, "versions": '
                    '{"pi2kcca": "0", "numpy": "0", "python": "0", "platform": "x"}, ')
    for name, content, words in [
        ("results-not-json", "{", ("results.json",)),
        ("results-empty", "", ("results.json",)),
        ("results-a-list", "[]", ("results.json",)),
        ("results-null", "null", ("results.json",)),
        ("results-a-string", '"results"', ("results.json",)),
        ("results-another-format", '{"format": "pi2kcca.plan"}', ("format",)),
        ("results-no-version", '{"format": "pi2kcca.results"}', ("format_version",)),
        ("results-plan-a-list", results_head + '"plan": []}', ("plan",)),
        ("results-plan-without-repeats", results_head + '"plan": {"tasks": ["t"], "algorithms":'
         ' ["pi2"], "seed": 0}, "runs": []}', ("repeats",)),
        ("results-runs-not-records", results_head + '"plan": {"tasks": ["t"], "algorithms": '
         '["pi2"], "seed": 0, "repeats": {"t": 1}}, "runs": [5]}', ("runs[0]",)),
        ("results-not-utf8", b'{"format": "\xff"}', ("results.json",)),
    ]:
        folder_case(name, {"results.json": content}, ["report"], words)
    for name, content, words in [
        ("sweep-not-json", "{", ("sweep.json",)),
        ("sweep-a-list", "[]", ("sweep.json",)),
        ("sweep-without-ranking", '{"format": "pi2kcca.sweep-results"}', ("sweep.json",)),
    ]:
        folder_case(name, {"sweep.json": content}, ["report"], words)
    folder_case("no-results", {}, ["report"], ("results.json",))
    corpus.cli(cls, "cli-report-missing-folder",
               lambda folder: ["report", str(folder / "none")], ("none",),
               text="pi2kcca report <a missing folder>")
    corpus.cli(cls, "cli-report-a-text-file",
               lambda folder: ["report", str(write(folder, "notes.txt", "hello"))],
               ("notes.txt",), text="pi2kcca report <a text file>")
    plan = '{"format": "pi2kcca.plan", "format_version": 1, "kind": "reproduce", '
    for name, content, words in [
        ("plan-not-json", "{", ("plan.json",)),
        ("plan-a-list", "[]", ("plan.json",)),
        ("plan-another-format", '{"format": "pi2kcca.results"}', ("plan.json",)),
        ("plan-without-runs", plan + '"pi2kcca_version": "0"}', ("plan.json", "runs")),
        ("plan-runs-a-number", plan + '"pi2kcca_version": "0", "runs": 5}', ("plan.json",)),
        ("plan-run-without-settings", plan + '"pi2kcca_version": "0", "runs": [{"key": "a", '
         '"file": "runs/a.json"}]}', ("plan.json",)),
        ("plan-not-utf8", b'{"format": "\xff"}', ("plan.json",)),
    ]:
        folder_case(name, {"plan.json": content}, ["status"], words)
        folder_case(name + "-json", {"plan.json": content}, ["status", "--json"], words)
    corpus.cli(cls, "cli-status-missing-folder",
               lambda folder: ["status", str(folder / "none")], ("none",),
               text="pi2kcca status <a missing folder>")
    corpus.cli(cls, "cli-status-a-file", lambda folder: ["status", str(write(folder, "f", "x"))],
               ("plan.json",), text="pi2kcca status <a file>")
    corpus.cli(cls, "cli-status-empty-folder", lambda folder: ["status", str(folder)],
               ("plan.json",), text="pi2kcca status <an empty folder>")
    for name, argv in [("version", ["--version"]), ("help", ["--help"]),
                       ("tasks", ["tasks"]), ("tasks show", ["tasks", "show", "scara-two-via"]),
                       ("run help", ["run", "--help"])]:
        corpus.cli(cls, f"cli-control-{name}", argv, expect="accept", status=0,
                   text=f"pi2kcca {' '.join(argv)}")
