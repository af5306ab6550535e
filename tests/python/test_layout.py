"""The layout of the Python package: no two of its modules import each other, directly or
through others (issue 16, item 24: one module per concern, so that each can be read, tested
and changed without the rest).

Every import between the package's modules counts, at module level and inside functions
(a lazy import only hides a cycle): ``import pi2kcca.x``, ``from pi2kcca import x``,
``from pi2kcca.x import y``, ``from . import x`` and ``from .x import y``. The package itself
(``import pi2kcca``, its ``__init__``) and the compiled core ``pi2kcca._core`` are not modules
of this graph: every module may use them.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "python" / "pi2kcca"
NOT_NODES = {"__init__", "_core"}


def modules() -> dict[str, list[Path]]:
    """The package's modules and subpackages (one node each: a subpackage's files together),
    with their files."""
    out = {p.stem: [p] for p in sorted(PACKAGE.glob("*.py")) if p.stem not in NOT_NODES}
    for init in sorted(PACKAGE.glob("*/__init__.py")):
        out[init.parent.name] = sorted(init.parent.glob("*.py"))
    return out


def imported_modules(path: Path, known: set[str]) -> set[str]:
    """The package's modules that the file at ``path`` imports, anywhere in it."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "pi2kcca" and len(parts) > 1:
                    out.add(parts[1])
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                parts = (node.module or "").split(".")
                if parts[0] != "pi2kcca":
                    continue
            elif node.level == 1:
                parts = ["pi2kcca"] + (node.module.split(".") if node.module else [])
            else:
                continue  # above the package: not one of its modules
            if len(parts) > 1:
                out.add(parts[1])  # from pi2kcca.x import y
            else:
                # from pi2kcca import x (or from . import x): x may be a module, or a name of
                # the package itself (e.g. OptimizerConfig), which is no edge.
                out.update(alias.name for alias in node.names if alias.name in known)
    return out & known


def import_graph() -> dict[str, set[str]]:
    found = modules()
    known = set(found)
    return {name: set().union(*(imported_modules(p, known) for p in paths)) - {name}
            for name, paths in found.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as [a, b, ..., a], or None (depth-first search)."""
    state: dict[str, str] = {}  # "open" while on the path, "done" after
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = "open"
        path.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == "open":
                return path[path.index(target):] + [target]
            if target not in state:
                cycle = visit(target)
                if cycle:
                    return cycle
        path.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def test_the_graph_is_read_from_the_sources():
    # The parse finds the package's modules and their imports (a changed layout would
    # otherwise test nothing).
    graph = import_graph()
    assert {"cli", "experiment", "executors", "sweep", "report", "optimizers"} <= set(graph)
    assert "optimizers" in graph["plan"]
    assert "experiment" in graph["cli"] and "executors" in graph["experiment"]


def test_find_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": set(), "b": {"b"}}) == ["b", "b"]


def test_no_module_of_the_package_imports_itself_back():
    graph = import_graph()
    cycle = find_cycle(graph)
    assert cycle is None, ("the package's modules import each other in a cycle: "
                           + " -> ".join(cycle) + " (every edge: "
                           + "; ".join(f"{m} -> {', '.join(sorted(graph[m]))}"
                                       for m in cycle[:-1]) + ")")


def test_only_the_command_line_imports_the_runner():
    # The runner sits on top: the modules it is made of never import it back.
    graph = import_graph()
    assert {m for m, targets in graph.items() if "experiment" in targets} <= {"cli", "comparison"}


def test_the_runner_keeps_the_names_of_the_documented_workflow():
    # Scripts of the previous release use these through pi2kcca.experiment (README.md,
    # docs/experiments.md): they are the owning modules' own objects, re-exported.
    from pi2kcca import errors, experiment, output, paper, plan, results, runs

    owners = {"make_plan": plan, "ExperimentPlan": plan, "RunSpec": plan, "derive_seed": plan,
              "run_experiment": experiment, "load_results": results,
              "validate_results": results, "execute_run": runs, "ALGORITHMS": paper,
              "ALGORITHM_LABELS": paper, "ExperimentError": errors, "Interrupted": errors,
              "output_status": output, "describe_status": output}
    assert sorted(experiment.__all__) == sorted(owners)
    for name, module in owners.items():
        assert getattr(experiment, name) is getattr(module, name), name


# Issue 24's goal is no module over 600 lines. cli.py (1,300 lines on 2026-12-21, its argument
# types moved to cli_types.py) and report.py (about 890) are over it until they are split (a cli/ package, report by concern: issue 24
# item 6); they may not grow past these figures, and every other module keeps to the limit.
LINE_LIMIT = 600
GRANDFATHERED = {"cli": 1300, "report": 900}


def test_no_module_grows_past_its_limit():
    for name, paths in modules().items():
        for path in paths:
            lines = len(path.read_text(encoding="utf-8").splitlines())
            limit = GRANDFATHERED.get(path.stem if len(paths) == 1 else "", LINE_LIMIT)
            assert lines <= limit, f"{path.name} has {lines} lines (at most {limit})"
