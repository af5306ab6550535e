"""Sweeps: a grid or random search over optimiser options and tasks, with seeds.

A sweep file (TOML, ``format = "pi2kcca.sweep"``, ``format_version = 1``; docs/experiments.md)
names the tasks, the algorithms, the seeds and the options to search. Each *configuration* is
one set of option values; each is run on every task x algorithm x seed, and the report ranks
the configurations per task and algorithm by the median final cost over the seeds.

Seeds are common random numbers: run (task, algorithm, seed r) gets
``plan.derive_seed(base_seed, task, algorithm, r)`` whatever the configuration, so
configurations are compared on the same noise, exactly as the tuning protocol of
``pi2kcca.comparison`` does (``data/sweeps/tuning-protocol.toml`` is its exploration grid).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import re
from pathlib import Path
from typing import Any, Callable

import numpy as np

from pi2kcca.errors import ExperimentError
from pi2kcca.files import to_jsonable, toml_module, write_json_atomic, write_text_atomic
from pi2kcca.output import (check_output_dir, check_same_experiment, output_lock,
                            remove_temporary_files, write_plan)
from pi2kcca.paper import ALGORITHM_LABELS, ALGORITHMS
from pi2kcca.plan import (MAX_ITERATIONS, RunSpec, check_options, derive_seed,
                          optimizer_option_defaults)
from pi2kcca.runs import versions
from pi2kcca.task_files import TaskSource, default_tasks, resolve_task, task_of

SWEEP_FORMAT = "pi2kcca.sweep"
SWEEP_FORMAT_VERSION = 1
RESULTS_FORMAT = "pi2kcca.sweep-results"
# Not an OptimizerConfig option: multiplies each task's own lambda_init, so that one grid
# fits tasks whose default exploration differs (the tuning protocol's form).
EXPLORATION_SCALE = "exploration_scale"

# At most this many configurations (grid points, or random samples): a 1000 x 1000 grid was
# 1,000,000 configurations, checked and planned for minutes without a word (issue 27). Like
# the bounds of task files, the cap keeps a mistake from becoming an endless wait: checking
# 1,000 configurations on the six presets and four algorithms takes about 40 s.
MAX_CONFIGURATIONS = 1_000
# From this many option checks (configurations x tasks x algorithms, ~1.6 ms each here) a
# sweep's reading takes long enough to say what it is doing (load_sweep's on_check).
LONG_CHECK = 1_000

_TOP_KEYS = {"format", "format_version", "name", "description", "search", "tasks",
             "algorithms", "seeds", "base_seed", "iterations", "samples", "sample_seed",
             "fixed", "grid", "random"}
_RANDOM_KEYS = {"min", "max", "log", "integer", "choices"}


class SweepError(ExperimentError):
    """A mistake in a sweep file (one line, naming the file, the line and the key). ``key``
    and ``table`` ("" for the top level) say where it is, for the line number."""

    def __init__(self, message: str, key: str | None = None, table: str = "",
                 line: int | None = None):
        super().__init__(message)
        self.key, self.table, self.line = key, table, line


_HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_ASSIGNMENT = re.compile(r"^\s*([A-Za-z0-9_.\"' -]+?)\s*=")


def _line_of(text: str, table: str, key: str) -> int | None:
    """The line (from 1) of ``text`` where ``key`` of ``table`` is set (or the table ``key``
    begins, at the top level); None if it is not found. TOML parsers give no positions of
    keys, so this reads the lines: table headers and ``key =`` assignments, dotted or not."""
    want = f"{table}.{key}" if table else key
    current = ""
    for number, line in enumerate(text.splitlines(), 1):
        header = _HEADER.match(line)
        if header:
            current = re.sub(r"[\s\"']", "", header.group(1))
            if current == want:
                return number
            continue
        assignment = _ASSIGNMENT.match(line)
        if assignment:
            name = re.sub(r"[\s\"']", "", assignment.group(1))
            full = f"{current}.{name}" if current else name
            if full == want or full.startswith(want + "."):
                return number
    return None


@dataclasses.dataclass
class Sweep:
    """A parsed, checked sweep file."""

    name: str
    description: str
    search: str
    tasks: list[TaskSource]
    algorithms: list[str]
    seeds: int
    base_seed: int
    iterations: int | None
    configurations: list[dict[str, Any]]  # option values per configuration, in order
    source: str  # where it came from
    definition: dict[str, Any]  # the file's content, for the record

    def config_id(self, index: int) -> str:
        return f"config-{index:03d}"

    def options_for(self, config: dict[str, Any], task) -> dict[str, Any]:
        """A configuration's options on one task: the exploration scale made absolute."""
        out = {k: v for k, v in config.items() if k != EXPLORATION_SCALE}
        if EXPLORATION_SCALE in config:
            out["exploration"] = task.exploration * config[EXPLORATION_SCALE]
        return out

    def jobs(self, output: Path) -> list[tuple[RunSpec, Path, int]]:
        """Every run, (spec, runs/ folder, configuration index), configuration-major."""
        out = []
        for c, config in enumerate(self.configurations):
            runs_dir = output / "runs" / self.config_id(c)
            for source in self.tasks:
                task = task_of(source)
                options = tuple(sorted(self.options_for(config, task).items()))
                iterations = self.iterations or task.iterations
                for algorithm in self.algorithms:
                    for r in range(self.seeds):
                        seed = derive_seed(self.base_seed, source.name, algorithm, r)
                        spec = RunSpec(source, algorithm, r, seed, iterations, options, ())
                        out.append((spec, runs_dir, c))
        return out


# --- Reading ----------------------------------------------------------------------------------


def packaged_sweeps() -> list[str]:
    folder = Path(__file__).with_name("data") / "sweeps"
    return sorted(p.stem for p in folder.glob("*.toml"))


def sweep_path(name_or_path: str) -> Path:
    """A sweep file, or the name of one shipped in pi2kcca/data/sweeps/."""
    path = Path(name_or_path)
    if path.exists() or name_or_path not in packaged_sweeps():
        return path
    return Path(__file__).with_name("data") / "sweeps" / f"{name_or_path}.toml"


def load_sweep(name_or_path: str, on_check: Callable[[int, int, int], None] | None = None
               ) -> Sweep:
    """A sweep file or a shipped sweep's name, parsed and checked (``parse_sweep``)."""
    path = sweep_path(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        shipped = ", ".join(packaged_sweeps())
        raise SweepError(f"cannot read the sweep file {path}: {error.strerror or error} "
                         f"(shipped sweeps: {shipped})") from None
    except UnicodeDecodeError:
        raise SweepError(f"cannot read the sweep file {path}: not UTF-8 text") from None
    return parse_sweep(text, str(path), path.resolve().parent, on_check)


def _toml_loads(text: str) -> dict[str, Any]:
    tomllib = toml_module()
    if tomllib is None:  # Python < 3.11 without tomli
        raise SweepError("reading a sweep file needs Python >= 3.11 or the tomli package")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        line = re.search(r"at line (\d+)", str(error))
        raise SweepError(f"not valid TOML: {error}",
                         line=int(line.group(1)) if line else None) from None


def parse_sweep(text: str, origin: str = "<sweep>", base_dir: Path | None = None,
                on_check: Callable[[int, int, int], None] | None = None) -> Sweep:
    """A Sweep from TOML text; SweepError (one line, prefixed by ``origin``) for any mistake.
    Task file paths are relative to ``base_dir`` (the sweep file's folder). on_check(
    configurations, tasks, algorithms) is called before every configuration is checked on
    every task and algorithm (the long part of a large sweep)."""
    try:
        return _parse(text, origin, base_dir or Path.cwd(), on_check)
    except SweepError as error:
        line = error.line or (_line_of(text, error.table, error.key) if error.key else None)
        where = f"{origin}:{line}" if line else origin
        raise SweepError(f"{where}: {error}", error.key, error.table, line) from None
    except ExperimentError as error:  # anything else from the experiment's checks
        raise SweepError(f"{origin}: {error}") from None


def _kind(value: Any, kind, key: str, what: str):
    if (isinstance(value, bool) and kind is not bool) or not isinstance(value, kind):
        raise SweepError(f"'{key}' must be {what}, got {value!r}", key)
    return value


def _parse(text: str, origin: str, base_dir: Path, on_check=None) -> Sweep:
    data = _toml_loads(text)
    if data.get("format") == "pi2kcca.task":
        # The keys of a task would be "unknown" here; the file's kind is what is wrong.
        raise SweepError("this is a task file (format = \"pi2kcca.task\"), not a sweep file "
                         f"(format = \"{SWEEP_FORMAT}\"): run it with `pi2kcca run FILE`, or "
                         "name it in a sweep file's tasks = [...]", "format")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise SweepError(f"unknown key '{unknown[0]}'; expected some of "
                         f"{', '.join(sorted(_TOP_KEYS))}", unknown[0])
    if data.get("format") != SWEEP_FORMAT:
        raise SweepError(f"format must be \"{SWEEP_FORMAT}\", got {data.get('format')!r}",
                         "format")
    if data.get("format_version") != SWEEP_FORMAT_VERSION:
        raise SweepError(f"format_version {data.get('format_version')!r} is not supported "
                         f"(this pi2kcca reads {SWEEP_FORMAT_VERSION})", "format_version")
    search = data.get("search", "grid")
    if search not in ("grid", "random"):
        raise SweepError(f"search must be \"grid\" or \"random\", got {search!r}", "search")
    other = "random" if search == "grid" else "grid"
    if other in data:
        raise SweepError(f"[{other}] is given but search = \"{search}\"", other)
    for key in ("samples", "sample_seed"):
        if key in data and search != "random":
            raise SweepError(f"'{key}' is for search = \"random\" only", key)

    names = _kind(data.get("tasks", default_tasks()), list, "tasks",
                  "a list of task names or files")
    if not names:
        raise SweepError("'tasks' is empty", "tasks")
    sources = []
    for name in names:
        _kind(name, str, "tasks", "a list of task names or files")
        local = base_dir / name
        try:
            sources.append(resolve_task(str(local) if local.exists() else name))
        except ExperimentError as error:
            raise SweepError(str(error), "tasks") from None
    task_names = [s.name for s in sources]
    if len(set(task_names)) != len(task_names):
        raise SweepError("a task is given more than once", "tasks")
    algorithms = _kind(data.get("algorithms", list(ALGORITHMS)), list,
                       "algorithms", "a list of algorithm names")
    for a in algorithms:
        if a not in ALGORITHMS:
            raise SweepError(f"unknown algorithm {a!r}; expected some of "
                             f"{', '.join(ALGORITHMS)}", "algorithms")
    if not algorithms or len(set(algorithms)) != len(algorithms):
        raise SweepError("'algorithms' must be a non-empty list without repeats", "algorithms")
    seeds = _kind(data.get("seeds", 5), int, "seeds", "a whole number >= 1")
    base_seed = _kind(data.get("base_seed", 0), int, "base_seed", "a whole number >= 0")
    iterations = data.get("iterations")
    if iterations is not None:
        _kind(iterations, int, "iterations", "a whole number >= 1")
    for key, value, low in (("seeds", seeds, 1), ("base_seed", base_seed, 0),
                            ("iterations", iterations, 1)):
        if value is not None and value < low:
            raise SweepError(f"'{key}' must be >= {low}, got {value}", key)
    for key, value in (("seeds", seeds), ("iterations", iterations)):
        if value is not None and value > MAX_ITERATIONS:
            raise SweepError(f"'{key}' must be at most {MAX_ITERATIONS:,} (as task files allow "
                             f"for iterations), got {value}", key)

    allowed = set(optimizer_option_defaults()) | {"exploration", EXPLORATION_SCALE}

    def check_name(name: str, where: str) -> None:
        if name not in allowed:
            raise SweepError(f"unknown optimiser option '{name}' in [{where}]; expected an "
                             "option of pi2kcca.OptimizerConfig or exploration_scale", name,
                             where)

    fixed = _kind(data.get("fixed", {}), dict, "fixed", "a table of option = value")
    for name in fixed:
        check_name(name, "fixed")
    if search == "grid":
        axes = _grid_axes(_kind(data.get("grid", {}), dict, "grid",
                                "a table of option = [values]"), check_name)
        points = math.prod(len(values) for values in axes.values())
        if points > MAX_CONFIGURATIONS:
            sizes = " x ".join(f"{len(v)} {name}" for name, v in axes.items())
            raise SweepError(f"[grid] has {points:,} points ({sizes}), more than the "
                             f"{MAX_CONFIGURATIONS:,} configurations a sweep may have; "
                             "use fewer values, or search = \"random\" with samples",
                             next(iter(axes)), "grid")
        configs = [dict(zip(axes, values)) for values in itertools.product(*axes.values())]
    else:
        configs = _random_configs(_kind(data.get("random", {}), dict, "random",
                                        "a table of option = {min, max} or {choices}"),
                                  data, check_name)
    configurations = []
    for config in configs:
        clash = sorted(set(config) & set(fixed))
        if clash:
            raise SweepError(f"option '{clash[0]}' is both fixed and searched", clash[0],
                             "fixed")
        configurations.append({**fixed, **config})
    for config in configurations:
        if "exploration" in config and EXPLORATION_SCALE in config:
            raise SweepError("give exploration or exploration_scale, not both",
                             *_option_place(data, "exploration"))
        scale = config.get(EXPLORATION_SCALE)
        if scale is not None and (isinstance(scale, bool) or not isinstance(scale, (int, float))
                                  or not scale > 0):
            raise SweepError(f"exploration_scale must be a number > 0, got {scale!r}",
                             *_option_place(data, EXPLORATION_SCALE))
    sweep = Sweep(str(data.get("name", Path(origin).stem)), str(data.get("description", "")),
                  search, sources, list(algorithms), seeds, base_seed, iterations,
                  configurations, origin, data)
    # Every configuration is checked once here, in the parent: a bad value is one clear
    # error before anything runs, not a failure of every run that uses it.
    if on_check:
        on_check(len(configurations), len(sources), len(algorithms))
    for config in configurations:
        for source in sources:
            task = task_of(source)
            for a in algorithms:
                try:
                    check_options(task, a, sweep.options_for(config, task))
                except ExperimentError as error:
                    # The option the message names, where the file sets it.
                    named = [k for k in config if re.search(rf"\b{re.escape(k)}\b", str(error))]
                    raise SweepError(str(error), *(_option_place(data, named[0]) if named
                                                   else (None,))) from None
    return sweep


def _option_place(data: dict[str, Any], name: str) -> tuple[str | None, str]:
    """(key, table) of the optimiser option ``name`` in the sweep file: the first of [fixed],
    [grid] and [random] that sets it."""
    for table in ("fixed", "grid", "random"):
        if isinstance(data.get(table), dict) and name in data[table]:
            return name, table
    return None, ""


def _grid_axes(grid: dict[str, Any], check_name) -> dict[str, list[Any]]:
    axes = {}
    for name, values in grid.items():
        check_name(name, "grid")
        if not isinstance(values, list) or not values:
            raise SweepError(f"[grid] {name} must be a non-empty list of values, got {values!r}",
                             name, "grid")
        axes[name] = values
    return axes


def _random_configs(spaces: dict[str, Any], data: dict[str, Any], check_name):
    samples = _kind(data.get("samples", 10), int, "samples", "a whole number >= 1")
    if not 1 <= samples <= MAX_CONFIGURATIONS:
        raise SweepError(f"'samples' must be in [1, {MAX_CONFIGURATIONS:,}] (the "
                         f"configurations a sweep may have), got {samples:,}", "samples")
    sample_seed = _kind(data.get("sample_seed", 0), int, "sample_seed", "a whole number >= 0")
    if sample_seed < 0:
        raise SweepError(f"'sample_seed' must be >= 0, got {sample_seed}", "sample_seed")
    for name, space in spaces.items():
        check_name(name, "random")
        if not isinstance(space, dict):
            raise SweepError(f"[random] {name} must be {{min = .., max = ..}} or "
                             f"{{choices = [..]}}, got {space!r}", name, "random")
        unknown = sorted(set(space) - _RANDOM_KEYS)
        if unknown:
            raise SweepError(f"[random] {name}: unknown key '{unknown[0]}'; expected some of "
                             f"{', '.join(sorted(_RANDOM_KEYS))}", name, "random")
        if "choices" in space:
            if set(space) != {"choices"} or not isinstance(space["choices"], list) \
                    or not space["choices"]:
                raise SweepError(f"[random] {name}: choices must be a non-empty list, alone",
                                 name, "random")
            continue
        low, high = space.get("min"), space.get("max")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (low, high)):
            raise SweepError(f"[random] {name}: min and max must be numbers", name, "random")
        if not low <= high or (space.get("log") and not low > 0):
            raise SweepError(f"[random] {name}: need min <= max (and min > 0 with log)", name,
                             "random")
    # One generator, sampling the options in the file's order: the same file gives the same
    # configurations on every machine.
    rng = np.random.default_rng(sample_seed)
    out = []
    for _ in range(samples):
        config = {}
        for name, space in spaces.items():
            if "choices" in space:
                config[name] = space["choices"][int(rng.integers(len(space["choices"])))]
                continue
            low, high = float(space["min"]), float(space["max"])
            if space.get("log"):
                value = math.exp(rng.uniform(math.log(low), math.log(high)))
            else:
                value = rng.uniform(low, high)
            config[name] = int(round(value)) if space.get("integer") else float(value)
        out.append(config)
    return out


# --- Running and ranking ----------------------------------------------------------------------


def run_sweep(sweep: Sweep, output: str | os.PathLike, executor=None, resume: bool = False,
              retries: int = 1, execute: Callable | None = None,
              on_start=None, on_run=None, on_failure=None,
              command: str | None = None, on_interrupt=None,
              force: bool = False) -> dict[str, Any]:
    """Performs the sweep's runs (each stored under OUTPUT/runs/config-NNN/ as it finishes,
    with ``executors.perform_runs``) and returns the content of sweep.json. Failed runs are
    listed in it, and the configurations they belong to are ranked on the runs that finished.
    Like ``experiment.run_experiment``, it locks the folder, removes temporary files of killed
    writers and writes OUTPUT/plan.json first (``output.output_status`` reads it); a folder of
    another experiment is refused, or with ``force`` cleared (``output.check_same_experiment``)."""
    from pi2kcca import executors

    output = Path(output)
    check_output_dir(output)
    jobs = sweep.jobs(output)
    pairs = [(spec, runs_dir) for spec, runs_dir, _ in jobs]
    with output_lock(output):
        remove_temporary_files(output)
        check_same_experiment(output, "sweep", pairs, force, resume)
        write_plan(output, "sweep", pairs, {"name": sweep.name, "definition": sweep.definition},
                   command, [sweep.config_id(c) for _, _, c in jobs])
        records, failures = executors.perform_runs(
            pairs, executor, resume=resume, retries=retries, execute=execute,
            on_start=on_start, on_run=on_run, on_failure=on_failure,
            on_interrupt=on_interrupt)
    return summarise_sweep(sweep, jobs, records, failures)


def summarise_sweep(sweep: Sweep, jobs, records, failures) -> dict[str, Any]:
    runs = []
    for (spec, _, c), record in zip(jobs, records):
        runs.append({"configuration": sweep.config_id(c), "task": spec.task.name,
                     "algorithm": spec.algorithm, "repeat": spec.repeat, "seed": spec.seed,
                     "final_cost": None if record is None else record.final_cost,
                     "decline_rate": None if record is None else record.decline_rate})
    ranking: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for source in sweep.tasks:
        task = task_of(source)
        ranking[source.name] = {}
        for a in sweep.algorithms:
            rows = []
            for c, config in enumerate(sweep.configurations):
                cid = sweep.config_id(c)
                mine = [r for r in runs if r["configuration"] == cid
                        and r["task"] == source.name and r["algorithm"] == a]
                finals = [r["final_cost"] for r in mine if r["final_cost"] is not None]
                row = {"configuration": cid, "options": sweep.options_for(config, task),
                       "searched": config, "runs": len(finals),
                       "failed": len(mine) - len(finals)}
                if finals:
                    q1, median, q3 = (float(v) for v in np.percentile(finals, [25, 50, 75]))
                    row.update(median=median, q1=q1, q3=q3, best=float(min(finals)))
                rows.append(row)
            # By median final cost; configurations without a finished run last; ties by order.
            rows.sort(key=lambda r: (r.get("median") is None, r.get("median") or 0.0,
                                     r["configuration"]))
            for rank, row in enumerate(rows, 1):
                row["rank"] = rank
            ranking[source.name][a] = rows
    return to_jsonable({
        "format": RESULTS_FORMAT, "format_version": SWEEP_FORMAT_VERSION,
        "versions": versions(),
        "sweep": {"name": sweep.name, "description": sweep.description, "search": sweep.search,
                  "source": sweep.source, "definition": sweep.definition,
                  "tasks": [s.name for s in sweep.tasks], "algorithms": sweep.algorithms,
                  "seeds": sweep.seeds, "base_seed": sweep.base_seed,
                  "iterations": {s.name: sweep.iterations or task_of(s).iterations
                                 for s in sweep.tasks}},
        "configurations": {sweep.config_id(c): config
                           for c, config in enumerate(sweep.configurations)},
        "ranking": ranking,
        "failed_runs": [{k: f[k] for k in ("key", "seed", "error", "attempt", "file")}
                        | {"configuration": Path(f["file"]).parents[2].name}
                        for f in failures],
        "runs": runs,
    })


def _number(x: Any) -> str:
    return "-" if x is None else f"{x:.4g}"


def sweep_markdown(results: dict[str, Any], command: str | None = None) -> str:
    info = results["sweep"]
    lines = [f"# Sweep {info['name']}", ""]
    if info["description"]:
        lines += [info["description"], ""]
    n_configs = len(results["configurations"])
    lines += [f"{info['search'].capitalize()} search: {n_configs} configurations x "
              f"{len(info['tasks'])} tasks x {len(info['algorithms'])} algorithms x "
              f"{info['seeds']} seeds (base seed {info['base_seed']}) = {len(results['runs'])} "
              f"runs, pi2kcca {results['versions']['pi2kcca']}."
              + (f" Produced by `{command}`." if command else ""), "",
              "Configurations are ranked per task and algorithm by the median final cost "
              "(noise-free J after the last update) over the seeds; every configuration "
              "uses the same seeds.", ""]
    if results["failed_runs"]:
        lines += [f"## Failed runs ({len(results['failed_runs'])})", "",
                  "| configuration | run | seed | error | file |", "|---|---|---|---|---|"]
        for f in results["failed_runs"]:
            error = f["error"].replace("|", "\\|")
            lines.append(f"| {f['configuration']} | {f['key']} | {f['seed']} | {error} | "
                         f"{f['file']} |")
        lines.append("")
    for task, per_algorithm in results["ranking"].items():
        for algorithm, rows in per_algorithm.items():
            label = ALGORITHM_LABELS[algorithm]
            lines += [f"## {task}, {label}", "",
                      "| rank | configuration | options | median [q1, q3] | best | runs |",
                      "|---|---|---|---|---|---|"]
            for row in rows:
                options = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                                    for k, v in row["options"].items()) or "defaults"
                runs = str(row["runs"]) + (f" ({row['failed']} failed)" if row["failed"] else "")
                lines.append(f"| {row['rank']} | {row['configuration']} | {options} | "
                             f"{_number(row.get('median'))} [{_number(row.get('q1'))}, "
                             f"{_number(row.get('q3'))}] | {_number(row.get('best'))} | "
                             f"{runs} |")
            lines.append("")
    return "\n".join(lines)


def load_sweep_results(path: str | os.PathLike) -> dict[str, Any]:
    """A sweep.json as ``pi2kcca report`` redraws sweep.md from it; ExperimentError naming the
    file and what is wrong if it is not one (not JSON, another format, keys missing)."""
    path = Path(path)
    try:
        results = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise ExperimentError(f"cannot read {path}: {error}") from None
    if not isinstance(results, dict) or results.get("format") != RESULTS_FORMAT:
        raise ExperimentError(f"{path} is not a pi2kcca sweep result (format "
                              f"{RESULTS_FORMAT!r})")
    for key, kind in (("sweep", dict), ("configurations", list), ("runs", list),
                      ("failed_runs", list), ("ranking", dict), ("versions", dict)):
        if not isinstance(results.get(key), kind):
            raise ExperimentError(f"{path} is not a complete sweep result: expected '{key}' "
                                  f"({kind.__name__}), got {results.get(key)!r:.60}")
    try:  # the deeper layout is what sweep_markdown reads
        sweep_markdown(results)
    except (KeyError, TypeError, AttributeError, ValueError) as error:
        raise ExperimentError(f"{path} is not a complete sweep result: "
                              f"{type(error).__name__} {error}") from None
    return results


def write_sweep(results: dict[str, Any], output: str | os.PathLike,
                command: str | None = None) -> tuple[Path, Path]:
    output = Path(output)
    # sweep.json first: a failure never leaves sweep.md without the numbers it shows (as
    # report.write_all); `pi2kcca report DIR` redraws sweep.md from it.
    write_json_atomic(output / "sweep.json", results, indent=1)
    write_text_atomic(output / "sweep.md", sweep_markdown(results, command))
    return output / "sweep.json", output / "sweep.md"
