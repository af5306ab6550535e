"""The Python API: TimeGrid, Dmp, DmpRollout, fit_dmp and minimum_jerk; the costs; the Optimizer
and ask/tell; Task methods and the KinematicsSolver; Kcca. Each scalar argument x NaN, inf, -1,
0, 1e300, the wrong type and None; each array argument x the wrong shape, NaN, inf, text and
complex numbers."""

from __future__ import annotations

import math
import re
from typing import Any, Callable

from bad_inputs import (
    API_COST,
    API_DMP,
    API_KCCA,
    API_OPT,
    API_TASK,
    FILE_ERRORS,
    INF,
    NAN,
    Corpus,
    is_number,
    write,
)
from bad_inputs.task_files import preset_text

# (shown, value) of the values every scalar argument is tried with.
SCALARS = [("nan", NAN), ("inf", INF), ("-inf", -INF), ("-1", -1), ("0", 0), ("1e300", 1e300),
           ("'1'", "1"), ("None", None), ("[1.0]", [1.0]), ("2**64", 2**64)]


def scalar_family(corpus: Corpus, cls: str, prefix: str, make: Callable[[Any], Any],
                  words: tuple[str, ...], integer: bool = False,
                  accepted: Callable[[Any], bool] = lambda v: False,
                  optional: bool = False) -> None:
    """make(value) for every value of SCALARS: refused unless `accepted(value)` (a number of the
    argument's kind: float, or int if `integer`; None too if `optional`)."""
    for shown, value in SCALARS:
        number = is_number(value) and (not integer or isinstance(value, int)) and (
            not isinstance(value, int) or abs(value) < 2**63 or not integer)
        ok = (value is None and optional) or (number and math.isfinite(value) and accepted(value))
        name = f"{prefix}={shown}"
        if ok:
            corpus.control(cls, name, lambda folder, v=value: make(v), f"{prefix} = {shown}")
        else:
            corpus.api(cls, name, lambda folder, v=value: make(v), f"{prefix} = {shown}", words)


# Arrays every vector argument is tried with: (shown, value, words the message must add).
def _bad_vectors(n: int = 2):
    """For an argument of n entries."""
    import numpy as np

    zeros = [0.0] * (n - 1)
    return [("[]", [], ()), ("[nan, ...]", [NAN, *zeros], ("finite",)),
            ("[inf, ...]", [INF, *zeros], ("finite",)), ("[[...]]", [[0.0] * n], ("shape",)),
            ("'ab'", "ab", ()), ("None", None, ()), ("complex", np.array([1 + 2j, *zeros]), ()),
            ("['1', ...]", ["1"] * n, ()), ("ragged", [[1.0], [1.0, 2.0]], ()),
            ("a dict", {"a": 1}, ()), ("n + 1 entries", [0.0] * (n + 1), ("shape",))]


class _Fixtures:
    """Objects the cases share, made once per worker."""

    def __getattr__(self, name):
        import numpy as np
        import pi2kcca

        makers = {
            "task": lambda: pi2kcca.load_task("scara-two-via"),
            "task_space": lambda: pi2kcca.load_task("scara-one-via-task"),
            "grid": lambda: pi2kcca.TimeGrid(1.0, 0.01),
            "dmp": lambda: pi2kcca.Dmp([0.0, 0.0], [1.0, 1.0], 1.0),
            "demo": lambda: pi2kcca.minimum_jerk([0.0, 0.0], [1.0, 1.0], self.grid),
            "chain": lambda: self.task.chain,
            "solver": lambda: pi2kcca.KinematicsSolver(self.task.chain),
            "basis": lambda: self.dmp.basis_matrix(self.grid),
            "xy": lambda: (np.random.default_rng(1).normal(size=(12, 3)),
                           np.random.default_rng(2).normal(size=(12, 2))),
        }
        value = makers[name]()
        setattr(self, name, value)
        return value


FX = _Fixtures()


def dmp_api_cases(corpus: Corpus) -> None:
    import numpy as np
    import pi2kcca

    cls = API_DMP
    scalar_family(corpus, cls, "TimeGrid(duration)", lambda v: pi2kcca.TimeGrid(v, 0.01),
                  ("duration",))
    scalar_family(corpus, cls, "TimeGrid(dt)", lambda v: pi2kcca.TimeGrid(1.0, v), ("dt",))
    scalar_family(corpus, cls, "TimeGrid.index_of(t)", lambda v: FX.grid.index_of(v), ("t",),
                  accepted=lambda v: v == 0)
    for name, call, words in [
        ("TimeGrid-not-whole-steps", lambda: pi2kcca.TimeGrid(1.0, 0.003), ("whole number",)),
        ("TimeGrid-too-many-steps", lambda: pi2kcca.TimeGrid(1e8, 1.0), ("steps",)),
        ("TimeGrid-shorter-than-dt", lambda: pi2kcca.TimeGrid(0.005, 0.01), ("duration",)),
        ("index_of-off-the-grid", lambda: FX.grid.index_of(0.005), ("not on the time grid",)),
        ("index_of-after-the-end", lambda: FX.grid.index_of(1.01), ("outside",)),
    ]:
        corpus.api(cls, name, lambda folder, c=call: c(), name.replace("-", " "), words)

    y0, goal = [0.0, 0.0], [1.0, 1.0]
    scalar_family(corpus, cls, "Dmp(tau)", lambda v: pi2kcca.Dmp(y0, goal, v), ("tau",),
                  accepted=lambda v: v > 0)
    scalar_family(corpus, cls, "Dmp(n_basis)", lambda v: pi2kcca.Dmp(y0, goal, 1.0, n_basis=v),
                  ("n_basis",), integer=True)
    scalar_family(corpus, cls, "Dmp(alpha_y)", lambda v: pi2kcca.Dmp(y0, goal, 1.0, alpha_y=v),
                  ("alpha_y",), accepted=lambda v: 0 < v <= 1e6)
    scalar_family(corpus, cls, "Dmp(beta_y)", lambda v: pi2kcca.Dmp(y0, goal, 1.0, beta_y=v),
                  ("beta_y",), accepted=lambda v: 0 < v <= 1e6, optional=True)
    # (A phase decaying so fast that the basis widths underflow to 0 is refused too.)
    scalar_family(corpus, cls, "Dmp(alpha_x)", lambda v: pi2kcca.Dmp(y0, goal, 1.0, alpha_x=v),
                  ("alpha_x",), accepted=lambda v: 0 < v <= 100)
    scalar_family(corpus, cls, "Dmp(basis_overlap)",
                  lambda v: pi2kcca.Dmp(y0, goal, 1.0, basis_overlap=v), ("basis_overlap",),
                  accepted=lambda v: 0 < v < 1)
    for shown, value, extra in _bad_vectors():
        if shown in ("[]", "n + 1 entries"):
            continue  # "Dmp(no joints)" below; 3 entries against a goal of 2: goal's case
        corpus.api(cls, f"Dmp(y0={shown})", lambda folder, v=value: pi2kcca.Dmp(v, goal, 1.0),
                   f"Dmp(y0 = {shown})", ("y0", *extra))
        corpus.api(cls, f"Dmp(goal={shown})", lambda folder, v=value: pi2kcca.Dmp(y0, v, 1.0),
                   f"Dmp(goal = {shown})", ("goal", *extra))
        corpus.api(cls, f"minimum_jerk(goal={shown})",
                   lambda folder, v=value: pi2kcca.minimum_jerk(y0, v, FX.grid),
                   f"minimum_jerk(goal = {shown})", ("goal", *extra))
    dmp = FX.dmp
    for name, call, words in [
        # Huge sizes: refused before allocating, as DmpRollout and Optimizer do.
        ("Dmp(n_basis=2**31-1)", lambda: pi2kcca.Dmp(y0, goal, 1.0, n_basis=2**31 - 1),
         ("n_basis",)),
        ("Dmp(a million joints x 10,000 basis functions)",
         lambda: pi2kcca.Dmp(np.zeros(10**6), np.ones(10**6), 1.0, n_basis=10**4),
         ("n_basis",)),
        ("Dmp(n_basis=1)", lambda: pi2kcca.Dmp(y0, goal, 1.0, n_basis=1), ("n_basis",)),
        ("Dmp(no joints)", lambda: pi2kcca.Dmp([], [], 1.0), ("y0",)),
        ("Dmp(weights=wrong shape)", lambda: setattr(pi2kcca.Dmp(y0, goal, 1.0), "weights",
                                                     np.zeros((1, 10))), ("weights", "shape")),
        ("Dmp(weights=nan)", lambda: setattr(pi2kcca.Dmp(y0, goal, 1.0), "weights",
                                             np.full((2, 10), NAN)), ("weights", "finite")),
        ("Dmp(weights=text)", lambda: setattr(pi2kcca.Dmp(y0, goal, 1.0), "weights", "w"),
         ("weights",)),
        ("Dmp.rollout(grid=None)", lambda: dmp.rollout(None), ("rollout",)),
        ("Dmp.rollout(weights of 3 joints)", lambda: dmp.rollout(FX.grid, np.zeros((3, 10))),
         ("weights", "shape")),
        ("Dmp.rollout(weights=inf)", lambda: dmp.rollout(FX.grid, np.full((2, 10), INF)),
         ("weights", "finite")),
        # Stiffness far beyond what the integration step can follow: the message should name
        # alpha_y, not the weights (which are 0).
        ("Dmp(alpha_y=1e100).rollout", lambda: pi2kcca.Dmp(y0, goal, 1.0,
                                                           alpha_y=1e100).rollout(FX.grid),
         ("alpha_y",)),
        ("Dmp.basis_matrix(None)", lambda: dmp.basis_matrix(None), ("basis_matrix",)),
        ("Dmp.to_json(3 names for 2 joints)", lambda: dmp.to_json(["a", "b", "c"]),
         ("joint_names",)),
        ("Dmp.from_json('')", lambda: pi2kcca.Dmp.from_json(""), ("JSON",)),
        ("Dmp.from_json('[]')", lambda: pi2kcca.Dmp.from_json("[]"), ("object",)),
        ("Dmp.from_json('{}')", lambda: pi2kcca.Dmp.from_json("{}"), ("format",)),
        ("Dmp.from_json(null)", lambda: pi2kcca.Dmp.from_json("null"), ("object",)),
        ("Dmp.from_json(truncated)", lambda: pi2kcca.Dmp.from_json(dmp.to_json()[:100]),
         ("JSON",)),
        ("Dmp.from_json(wrong format)", lambda: pi2kcca.Dmp.from_json(
            dmp.to_json().replace("pi2kcca.dmp", "pi2kcca.task")), ("format",)),
        ("Dmp.from_json(format_version 99)", lambda: pi2kcca.Dmp.from_json(
            re.sub(r'"format_version": \d+', '"format_version": 99', dmp.to_json())),
         ("format_version",)),
        ("Dmp.from_json(tau text)", lambda: pi2kcca.Dmp.from_json(
            re.sub(r'"tau": [^,]+', '"tau": "x"', dmp.to_json())), ("tau",)),
        ("Dmp.from_json(tau -1)", lambda: pi2kcca.Dmp.from_json(
            re.sub(r'"tau": [^,]+', '"tau": -1', dmp.to_json())), ("tau",)),
        ("Dmp.from_json(n_basis 2**40)", lambda: pi2kcca.Dmp.from_json(
            re.sub(r'"n_basis": \d+', '"n_basis": 1099511627776', dmp.to_json())),
         ("n_basis",)),
        ("Dmp.from_json(a number beyond a double)", lambda: pi2kcca.Dmp.from_json(
            re.sub(r'"tau": [^,]+', '"tau": 1e999', dmp.to_json())), ("1e999",)),
        ("Dmp.from_json(goal of 3 joints)", lambda: pi2kcca.Dmp.from_json(
            re.sub(r'"goal": \[[^\]]*\]', '"goal": [1, 1, 1]', dmp.to_json())), ("goal",)),
        # nlohmann::json writes the offending value into the message, recursively.
        ("Dmp.from_json(format = 20,000 nested arrays)", lambda: pi2kcca.Dmp.from_json(
            '{"format": ' + "[" * 20000 + "]" * 20000 + "}"), ("format",)),
        ("Dmp.from_json(format = 100,000 nested arrays)", lambda: pi2kcca.Dmp.from_json(
            '{"format": ' + "[" * 100000 + "]" * 100000 + "}"), ("format",)),
        ("Dmp.from_json(None)", lambda: pi2kcca.Dmp.from_json(None), ("from_json",)),
        ("DmpRollout(batch_size=0)", lambda: pi2kcca.DmpRollout(dmp, FX.grid, 0),
         ("batch_size",)),
        ("DmpRollout(batch_size=-1)", lambda: pi2kcca.DmpRollout(dmp, FX.grid, -1),
         ("batch_size",)),
        ("DmpRollout(batch_size=10**9)", lambda: pi2kcca.DmpRollout(dmp, FX.grid, 10**9),
         ("batch_size",)),
        ("DmpRollout(batch_size=2**31)", lambda: pi2kcca.DmpRollout(dmp, FX.grid, 2**31),
         ("batch_size",)),
        ("DmpRollout(batch_size=2.5)", lambda: pi2kcca.DmpRollout(dmp, FX.grid, 2.5),
         ("batch_size",)),
        ("DmpRollout(dmp=None)", lambda: pi2kcca.DmpRollout(None, FX.grid, 2), ("dmp",)),
        ("DmpRollout.run(wrong shape)", lambda: pi2kcca.DmpRollout(dmp, FX.grid, 4).run(
            np.zeros((4, 10, 2))), ("weights", "shape")),
        ("DmpRollout.run(nan)", lambda: pi2kcca.DmpRollout(dmp, FX.grid, 4).run(
            np.full((4, 2, 10), NAN)), ("weights", "finite")),
        ("DmpRollout.run(None)", lambda: pi2kcca.DmpRollout(dmp, FX.grid, 4).run(None),
         ("weights",)),
        ("DmpRollout.run(text)", lambda: pi2kcca.DmpRollout(dmp, FX.grid, 4).run("w"),
         ("weights",)),
        ("minimum_jerk(no joints)", lambda: pi2kcca.minimum_jerk([], [], FX.grid), ("start",)),
        ("minimum_jerk(start nan)", lambda: pi2kcca.minimum_jerk([NAN, 0], goal, FX.grid),
         ("start",)),
        ("minimum_jerk(overflowing)", lambda: pi2kcca.minimum_jerk([-1e308], [1e308], FX.grid),
         ("overflow",)),
        ("minimum_jerk(grid None)", lambda: pi2kcca.minimum_jerk(y0, goal, None), ("grid",)),
        ("fit_dmp(n_basis=0)", lambda: pi2kcca.fit_dmp(FX.demo, n_basis=0), ("n_basis",)),
        ("fit_dmp(n_basis=1)", lambda: pi2kcca.fit_dmp(FX.demo, n_basis=1), ("n_basis",)),
        ("fit_dmp(n_basis=10**6)", lambda: pi2kcca.fit_dmp(FX.demo, n_basis=10**6),
         ("basis functions",)),
        ("fit_dmp(n_basis=2**31)", lambda: pi2kcca.fit_dmp(FX.demo, n_basis=2**31),
         ("n_basis",)),
        ("fit_dmp(method=spline)", lambda: pi2kcca.fit_dmp(FX.demo, method="spline"),
         ("method", "spline")),
        ("fit_dmp(alpha_y=-1)", lambda: pi2kcca.fit_dmp(FX.demo, alpha_y=-1.0), ("alpha_y",)),
        ("fit_dmp(alpha_y=1e300)", lambda: pi2kcca.fit_dmp(FX.demo, alpha_y=1e300),
         ("alpha_y",)),
        ("fit_dmp(basis_overlap=1)", lambda: pi2kcca.fit_dmp(FX.demo, basis_overlap=1.0),
         ("basis_overlap",)),
        ("fit_dmp(None)", lambda: pi2kcca.fit_dmp(None), ("demonstration",)),
        ("fit_dmp(a Dmp)", lambda: pi2kcca.fit_dmp(dmp), ("demonstration",)),
    ]:
        corpus.api(cls, name, lambda folder, c=call: c(), name, words)
    # Issue 27: a roll-out's buffers before any run held zeros, which read like a movement.
    for attribute in ("positions", "velocities", "accelerations", "forcing"):
        corpus.api(cls, f"DmpRollout.{attribute} before run()",
                   lambda folder, a=attribute: getattr(pi2kcca.DmpRollout(dmp, FX.grid, 4), a),
                   f"DmpRollout(...).{attribute} before run()",
                   (f"DmpRollout.{attribute} before any roll-out", "run(weights)"),
                   errors=(RuntimeError,))
    for name, make, words in [
        ("Dmp.load(missing)", lambda f: pi2kcca.Dmp.load(f / "missing.json"), ("missing.json",)),
        ("Dmp.load(directory)", lambda f: pi2kcca.Dmp.load(f), ("directory",)),
        ("Dmp.load(empty file)", lambda f: pi2kcca.Dmp.load(write(f, "d.json", "")),
         ("d.json",)),
        ("Dmp.load(a task file)", lambda f: pi2kcca.Dmp.load(write(
            f, "d.json", preset_text("scara-one-via"))), ("d.json",)),
        ("Dmp.load(not UTF-8)", lambda f: pi2kcca.Dmp.load(write(
            f, "d.json", dmp.to_json().encode().replace(b'"format"', b'"\xff"'))), ("d.json",)),
        ("Dmp.save(3 names for 2 joints)", lambda f: dmp.save(f / "d.json", ["a", "b", "c"]),
         ("joint_names",)),
        ("load_dmp_joint_names(missing)", lambda f: pi2kcca.load_dmp_joint_names(f / "x.json"),
         ("x.json",)),
    ]:
        corpus.api(cls, name, lambda folder, m=make: m(folder), name, words,
                   errors=FILE_ERRORS)
    # Writing files fails with RuntimeError by design (the core's write_file_atomically throws
    # std::runtime_error), not OSError: a clean refusal here, noted in the census's report.
    for name, make in [
        ("Dmp.save(into a missing folder)", lambda f: dmp.save(f / "no" / "d.json")),
        ("Dmp.save(onto a directory)", lambda f: dmp.save(f)),
    ]:
        corpus.api(cls, name, lambda folder, m=make: m(folder), name, ("cannot",),
                   errors=FILE_ERRORS + (RuntimeError,))
    for name, call in [
        ("Dmp of 2 joints, rolled out", lambda f: pi2kcca.Dmp(y0, goal, 2.0).rollout(FX.grid)),
        ("fit_dmp of a minimum-jerk movement", lambda f: pi2kcca.fit_dmp(FX.demo, method="lwr")),
        ("DmpRollout of 4", lambda f: pi2kcca.DmpRollout(dmp, FX.grid, 4).run(
            np.zeros((4, 2, 10)))),
        ("Dmp saved and loaded", lambda f: pi2kcca.Dmp.load(dmp.save(f / "d.json") or
                                                            f / "d.json")),
        ("Dmp weights from a list", lambda f: setattr(pi2kcca.Dmp(y0, goal, 1.0), "weights",
                                                      [[0.0] * 10, [1.0] * 10])),
    ]:
        corpus.control(cls, f"control-{name}", call, name)


def cost_api_cases(corpus: Corpus) -> None:
    import numpy as np
    import pi2kcca

    cls = API_COST
    grid = lambda: FX.grid
    via = lambda v: pi2kcca.ViaPointCost(grid(), [1.0, 1.0], v)
    for shown, value, extra in _bad_vectors():
        if shown == "n + 1 entries":
            continue  # a goal of 3 joints: valid
        corpus.api(cls, f"ViaPointCost(goal={shown})",
                   lambda folder, v=value: pi2kcca.ViaPointCost(grid(), v), f"goal = {shown}",
                   ("goal", *extra))
        corpus.api(cls, f"ViaPointCost(via position={shown})",
                   lambda folder, v=value: via([(0.5, v)]), f"via point 1 position = {shown}",
                   ("via point 1", *extra))
    scalar_family(corpus, cls, "ViaPointCost(via time)", lambda v: via([(v, [0.5, 0.5])]),
                  ("via point 1",), accepted=lambda v: v == 0)
    for field in ["acceleration", "forcing", "via", "end"]:
        for shown, value in [("-1", -1.0), ("nan", NAN), ("inf", INF)]:
            corpus.api(cls, f"CostWeights({field}={shown})",
                       lambda folder, f=field, v=value: pi2kcca.ViaPointCost(
                           grid(), [1.0, 1.0], [], pi2kcca.CostWeights(**{f: v})),
                       f"a ViaPointCost with CostWeights({field} = {shown})", (field,))
    for name, call, words in [
        ("via point not a pair", lambda: via([5.0]), ("via point 1",)),
        ("via point a triple", lambda: via([(0.5, [0.5, 0.5], 1)]), ("via point 1",)),
        ("via point a string", lambda: via(["ab"]), ("via point 1",)),
        ("via point a dict", lambda: via([{"time": 0.5}]), ("via point 1",)),
        ("via points not a list", lambda: via(5), ("via_points",)),
        ("via points None", lambda: via(None), ("via_points",)),
        ("second via point bad", lambda: via([(0.5, [0.5, 0.5]), (0.7, [0.5])]),
         ("via point 2",)),
        ("via time off the grid", lambda: via([(0.505, [0.5, 0.5])]), ("not on the time grid",)),
        ("ViaPoint(time=None)", lambda: pi2kcca.ViaPoint(None, [0.5]), ("time",)),
        ("ViaPointCost(grid=None)", lambda: pi2kcca.ViaPointCost(None, [1.0, 1.0]), ("grid",)),
        ("ViaPointCost(weights=dict)", lambda: pi2kcca.ViaPointCost(
            grid(), [1.0, 1.0], [], {"via": 1.0}), ("weights",)),
        ("CostWeights(via='1')", lambda: pi2kcca.CostWeights(via="1"), ("via",)),
        ("Cost.evaluate(None)", lambda: FX.task.cost.evaluate(None), ("evaluate",)),
        ("Cost.evaluate(a roll-out of 2 joints)",
         lambda: FX.task.cost.evaluate(FX.dmp.rollout(FX.grid)), ("shape",)),
        ("Cost.breakdown(a roll-out of 2 joints)",
         lambda: FX.task.cost.breakdown(FX.dmp.rollout(FX.grid)), ("shape",)),
        ("Cost.evaluate_batch(a batch of 2 joints)",
         lambda: FX.task.cost.evaluate_batch(_rollouts(FX.dmp, FX.grid)), ("joints",)),
        ("Cost.evaluate_batch(a batch on another grid)",
         lambda: FX.task.cost.evaluate_batch(_rollouts(FX.task.dmp, FX.grid)), ("steps",)),
        ("Cost.evaluate_batch(weights)", lambda: FX.task.cost.evaluate_batch(np.zeros((2, 3))),
         ("rollouts",)),
    ]:
        corpus.api(cls, name, lambda folder, c=call: c(), name, words)

    tool = lambda v, end=(0.1, 0.1, 0.0), w=None: pi2kcca.TaskSpaceCost(
        FX.task.chain, grid(), end, v, w or pi2kcca.TaskSpaceWeights())
    for shown, value, extra in _bad_vectors(3):
        corpus.api(cls, f"TaskSpaceCost(end_position={shown})",
                   lambda folder, v=value: tool([], end=v), f"end_position = {shown}",
                   ("end", "position"))
        corpus.api(cls, f"TaskSpaceCost(via position={shown})",
                   lambda folder, v=value: tool([(0.5, v)]), f"tool via point position = {shown}",
                   ("via point 1",))
    for field in ["acceleration", "forcing", "via", "orientation", "end", "end_velocity",
                  "joint_limits", "velocity_limits"]:
        for shown, value in [("-1", -1.0), ("nan", NAN)]:
            corpus.api(cls, f"TaskSpaceWeights({field}={shown})",
                       lambda folder, f=field, v=value: tool(
                           [], w=pi2kcca.TaskSpaceWeights(**{f: v})),
                       f"a TaskSpaceCost with TaskSpaceWeights({field} = {shown})", (field,))
    rotation = np.eye(3)
    for name, call, words in [
        ("tool via time text", lambda: tool([("a", [0.1, 0.1, 0.0])]), ("via point 1",)),
        ("tool via time None", lambda: tool([(None, [0.1, 0.1, 0.0])]), ("via point 1",)),
        ("tool via time nan", lambda: tool([(NAN, [0.1, 0.1, 0.0])]), ("via point 1",)),
        ("tool via time after the end", lambda: tool([(2.0, [0.1, 0.1, 0.0])]),
         ("via point 1",)),
        ("tool via of 4 entries", lambda: tool([(0.5, [0.1, 0.1, 0.0], rotation, 1)]),
         ("via point 1",)),
        ("tool via of 1 entry", lambda: tool([(0.5,)]), ("via point 1",)),
        ("tool via a string", lambda: tool(["abc"]), ("via point 1",)),
        ("tool via rotation 2x2", lambda: tool([(0.5, [0.1, 0.1, 0.0], np.eye(2))]),
         ("rotation",)),
        ("tool via rotation not orthonormal", lambda: tool([(0.5, [0.1, 0.1, 0.0],
                                                             2 * rotation)]), ("rotation",)),
        ("tool via rotation a reflection", lambda: tool([(0.5, [0.1, 0.1, 0.0],
                                                          np.diag([1.0, 1.0, -1.0]))]),
         ("rotation",)),
        ("tool via rotation nan", lambda: tool([(0.5, [0.1, 0.1, 0.0],
                                                 np.full((3, 3), NAN))]), ("rotation",)),
        ("TaskSpaceViaPoint(rotation=text)", lambda: pi2kcca.TaskSpaceViaPoint(
            0.5, [0.1, 0.1, 0.0], "xyz"), ("rotation",)),
        ("TaskSpaceCost(chain=None)", lambda: pi2kcca.TaskSpaceCost(None, grid(),
                                                                    [0.1, 0.1, 0.0]),
         ("chain",)),
        ("TaskSpaceCost(grid=a task)", lambda: pi2kcca.TaskSpaceCost(FX.task.chain, FX.task,
                                                                     [0.1, 0.1, 0.0]),
         ("grid",)),
        ("TaskSpaceWeights(via=text)", lambda: pi2kcca.TaskSpaceWeights(via="x"), ("via",)),
    ]:
        corpus.api(cls, name, lambda folder, c=call: c(), name, words)
    for name, call in [
        ("a ViaPointCost", lambda f: via([(0.5, [0.5, 0.5]), pi2kcca.ViaPoint(0.7, [0.6, 0.6])])),
        ("a TaskSpaceCost", lambda f: tool([(0.5, [0.15, 0.05, 0.0], rotation),
                                            (0.7, np.array([0.15, 0.06, 0.0]))])),
        ("zero weights", lambda f: pi2kcca.ViaPointCost(grid(), [1.0, 1.0], [],
                                                        pi2kcca.CostWeights(via=0.0))),
        ("a cost evaluated", lambda f: FX.task.cost.total(FX.task.dmp.rollout(FX.task.grid))),
    ]:
        corpus.control(cls, f"control-{name}", call, name)


def _rollouts(dmp, grid):
    import numpy as np
    import pi2kcca

    batch = pi2kcca.DmpRollout(dmp, grid, 3)
    batch.run(np.zeros((3, dmp.n_dofs, dmp.n_basis)))
    return batch


# Optimiser options x values that must be refused: (option, shown, value, extra options).
def _bad_options():
    import numpy as np

    kcca = {"algorithm": "pi2_cma_kcca"}
    out = []
    for shown, value in [("0", 0), ("1", 1), ("-1", -1), ("2**31", 2**31), ("10**7", 10**7),
                         ("'10'", "10"), ("2.5", 2.5), ("None", None)]:
        out.append(("n_rollouts", shown, value, {}))
    for shown, value in [("-1", -1), ("11", 11), ("'x'", "x")]:
        out.append(("n_elites", shown, value, {}))
    for name, values in [
        ("exploration", [("0", 0.0), ("-1", -1.0), ("nan", NAN), ("inf", INF), ("1e13", 1e13),
                         ("'1'", "1")]),
        ("covariance_learning_rate", [("0", 0.0), ("-0.1", -0.1), ("1.5", 1.5), ("nan", NAN)]),
        ("covariance_floor", [("0", 0.0), ("-1", -1.0), ("nan", NAN), ("inf", INF)]),
        ("covariance_ceiling", [("1e-5", 1e-5), ("nan", NAN), ("-1", -1.0)]),
        ("sharpness", [("0", 0.0), ("-1", -1.0), ("nan", NAN), ("inf", INF)]),
        ("covariance_samples", [("'both'", "both"), ("1", 1)]),
        ("algorithm", [("'pi3'", "pi3"), ("''", ""), ("None", None)]),
        ("seed", [("-1", -1), ("2**64", 2**64), ("'1'", "1"), ("1.5", 1.5)]),
        ("time_varying_noise", [("'yes'", "yes")]),
        ("control_cost", [("3x3", np.eye(3)), ("-I", -np.eye(10)), ("nan", np.full((10, 10), NAN)),
                          ("'x'", "x"), ("not symmetric", np.triu(np.ones((10, 10))))]),
        ("initial_covariances", [("one for 3 joints", [np.eye(10)]),
                                 ("3x3", [np.eye(3)] * 3), ("nan", [np.full((10, 10), NAN)] * 3),
                                 ("not symmetric", [np.triu(np.ones((10, 10)))] * 3),
                                 ("not positive definite", [-np.eye(10)] * 3),
                                 ("huge variance", [1e13 * np.eye(10)] * 3)]),
    ]:
        out += [(name, shown, value, {}) for shown, value in values]
    out.append(("lambda_", "0", 0.0, {"normalise_costs": False}))
    out.append(("lambda_", "nan", NAN, {"normalise_costs": False}))
    out.append(("lambda_", "-1", -1.0, {"normalise_costs": False}))
    for name, values in [
        ("kcca_t_max", [("nan", NAN), ("0.001 < t_min", 0.001)]),
        ("kcca_t_min", [("nan", NAN), ("1 > t_max", 1.0)]),
        ("kcca_buffer_iterations", [("0", 0)]),
        ("kcca_time_stride", [("0", 0), ("-1", -1)]),
        ("kcca_kernel", [("'gauss'", "gauss")]),
        ("kcca_samples", [("'all'", "all")]),
        ("kcca_width", [("-1", -1.0), ("0", 0.0), ("nan", NAN)]),
        ("kcca_regularisation", [("0", 0.0), ("-1", -1.0), ("nan", NAN)]),
        ("kcca_components", [("-1", -1), ("10**6", 10**6)]),
    ]:
        out += [(name, shown, value, kcca) for shown, value in values]
    out.append(("kcca_offset", "nan", NAN, {**kcca, "kcca_kernel": "polynomial"}))
    out.append(("kcca_degree", "0", 0, {**kcca, "kcca_kernel": "polynomial"}))
    out.append(("kcca_degree", "-1", -1, {**kcca, "kcca_kernel": "polynomial"}))
    out.append(("time_varying_noise", "True with KCCA", True, kcca))
    # Options that the chosen algorithm does not use are still options with a bad value.
    out.append(("kcca_width", "-1 with pi2", -1.0, {"algorithm": "pi2"}))
    out.append(("lambda_", "nan with normalise_costs", NAN, {}))
    return out


def _twice(obj, method: str, *args):
    getattr(obj, method)(*args)
    return getattr(obj, method)(*args)


def _going_back(tracker, weights):
    tracker.observe(3, weights)
    return tracker.observe(1, weights)


def optimizer_api_cases(corpus: Corpus) -> None:
    import numpy as np
    import pi2kcca

    cls = API_OPT
    for option, shown, value, extra in _bad_options():
        words = {"lambda_": ("lambda",), "control_cost": ("control",),
                 "initial_covariances": ("initial",)}.get(
            option, (option.removeprefix("kcca_"),))
        corpus.api(cls, f"Optimizer({option}={shown})",
                   lambda folder, o=option, v=value, e=extra: pi2kcca.Optimizer(
                       FX.task.dmp, FX.task.cost, **{**e, o: v}),
                   f"Optimizer(task's dmp and cost, {option} = {shown}"
                   + (f", {extra})" if extra else ")"), words)

    def external(**options):
        # The paper's update, whose tell() needs no J of the mean (the elitist default's
        # refusal without it is tests/python/test_acceptance.py's).
        return pi2kcca.Optimizer.external(np.zeros((2, 10)), FX.basis, n_rollouts=4,
                                          **{**pi2kcca.paper_update(), **options})

    def asked(**options):
        optimizer = external(**options)
        optimizer.ask()
        return optimizer

    for name, call, words in [
        ("unknown option", lambda: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost, n_rollout=5),
         ("n_rollout",)),
        ("private option", lambda: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost, _pybind11=1),
         ("_pybind11",)),
        ("config a string", lambda: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost, config="x"),
         ("config",)),
        ("config a dict", lambda: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost,
                                                    config={"n_rollouts": 5}), ("config",)),
        ("dmp and cost of other joints", lambda: pi2kcca.Optimizer(FX.dmp, FX.task.cost),
         ("joints",)),
        ("dmp None", lambda: pi2kcca.Optimizer(None, FX.task.cost), ("dmp",)),
        ("cost a function", lambda: pi2kcca.Optimizer(FX.task.dmp, len), ("cost",)),
        ("run(-1)", lambda: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost).run(-1),
         ("iterations",)),
        ("run('3')", lambda: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost).run("3"),
         ("iterations",)),
        ("run(2**31)", lambda: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost).run(2**31),
         ("iterations",)),
        ("run(callback=5)", lambda: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost).run(
            1, callback=5), ("callback",)),
        ("external(basis 1-D)", lambda: pi2kcca.Optimizer.external(np.zeros((2, 10)),
                                                                  np.zeros(10)), ("basis",)),
        ("external(basis of 1 column)", lambda: pi2kcca.Optimizer.external(
            np.zeros((2, 1)), np.ones((100, 1))), ("basis",)),
        ("external(basis nan)", lambda: pi2kcca.Optimizer.external(
            np.zeros((2, 10)), np.full((101, 10), NAN)), ("basis",)),
        ("external(basis empty)", lambda: pi2kcca.Optimizer.external(
            np.zeros((0, 0)), np.zeros((0, 0))), ("basis",)),
        ("external(weights of other columns)", lambda: pi2kcca.Optimizer.external(
            np.zeros((2, 9)), FX.basis), ("initial_weights",)),
        ("external(weights nan)", lambda: pi2kcca.Optimizer.external(
            np.full((2, 10), NAN), FX.basis), ("initial weights",)),
        ("external(weights 1-D)", lambda: pi2kcca.Optimizer.external(np.zeros(10), FX.basis),
         ("initial_weights",)),
        ("external(no joints)", lambda: pi2kcca.Optimizer.external(np.zeros((0, 10)),
                                                                  FX.basis), ("n_dofs",)),
        ("external(weights text)", lambda: pi2kcca.Optimizer.external("w", FX.basis),
         ("initial_weights",)),
        ("tell before ask", lambda: external().tell(np.zeros(4)), ("ask",)),
        # Issue 27: these changed a copy and nothing else, without a word.
        ("mean[0, 0] = 1e9", lambda: external().mean.__setitem__((0, 0), 1e9), ("read-only",)),
        ("covariances[0] = 0", lambda: external().covariances.__setitem__(0, 0.0),
         ("read-only",)),
        ("tell twice", lambda: _twice(asked(), "tell", np.zeros(4)), ("ask",)),
        ("tell(3 costs for 4 roll-outs)", lambda: asked().tell(np.zeros(3)), ("costs",)),
        ("tell(costs of 100 steps)", lambda: asked().tell(np.zeros((4, 100))), ("costs",)),
        ("tell(costs 3-D)", lambda: asked().tell(np.zeros((4, 101, 1))), ("costs",)),
        ("tell(nan costs)", lambda: asked().tell(np.full(4, NAN)), ("costs", "finite")),
        ("tell(inf costs)", lambda: asked().tell(np.full(4, INF)), ("costs", "finite")),
        ("tell(text)", lambda: asked().tell("cheap"), ("costs",)),
        ("tell(None)", lambda: asked().tell(None), ("costs",)),
        ("tell(a scalar)", lambda: asked().tell(3.0), ("costs",)),
        ("tell(noise_free_cost=inf)", lambda: asked().tell(np.zeros(4), INF),
         ("noise_free_cost",)),
        ("tell(noise_free_cost='1')", lambda: asked().tell(np.zeros(4), "1"),
         ("noise_free_cost",)),
        ("KCCA tell without a noise-free cost",
         lambda: asked(algorithm="pi2_kcca").tell(np.arange(4.0)), ("noise-free cost",)),
        ("step() of an external optimiser", lambda: external().step(), ("step",)),
        ("evaluate_mean() of an external optimiser", lambda: external().evaluate_mean(),
         ("evaluate_mean",)),
        ("floor_eigenvalues(not square)", lambda: pi2kcca.floor_eigenvalues(np.zeros((2, 3)), 1.0),
         ("square",)),
        ("floor_eigenvalues(nan)", lambda: pi2kcca.floor_eigenvalues(np.full((2, 2), NAN), 1.0),
         ("finite",)),
        ("floor_eigenvalues(floor nan)", lambda: pi2kcca.floor_eigenvalues(np.eye(2), NAN),
         ("floor",)),
        ("floor_eigenvalues(floor -1)", lambda: pi2kcca.floor_eigenvalues(np.eye(2), -1.0),
         ("floor",)),
        ("floor_eigenvalues(1-D)", lambda: pi2kcca.floor_eigenvalues(np.ones(2), 1.0),
         ("matrix",)),
        # Only one triangle is read: the answer is that of another matrix, silently.
        ("floor_eigenvalues(not symmetric)", lambda: pi2kcca.floor_eigenvalues(
            np.array([[1.0, 2.0], [0.0, 1.0]]), 0.5), ("symmetric",)),
    ]:
        corpus.api(cls, name, lambda folder, c=call: c(), name, words)
    for name, call in [
        ("a PI2-CMA-KCCA optimiser, 2 iterations", lambda f: pi2kcca.Optimizer(
            FX.task.dmp, FX.task.cost, algorithm="pi2_cma_kcca", n_rollouts=6).run(2)),
        ("ask/tell with totals", lambda f: asked().tell(np.arange(4.0), 1.0)),
        ("ask/tell with per-step costs", lambda f: asked().tell(np.zeros((4, 101)))),
        ("covariance_ceiling inf", lambda f: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost,
                                                               covariance_ceiling=INF)),
        ("control_cost I", lambda f: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost,
                                                       control_cost=np.eye(10))),
        ("a config object", lambda f: pi2kcca.Optimizer(FX.task.dmp, FX.task.cost,
                                                        pi2kcca.OptimizerConfig(), seed=3)),
    ]:
        corpus.control(cls, f"control-{name}", call, name)


def task_api_cases(corpus: Corpus) -> None:
    import numpy as np
    import pi2kcca

    cls = API_TASK
    task = lambda: FX.task
    steps = 501
    good = lambda: task().dmp.rollout(task().grid)

    def trajectory(**changes):
        t = good()
        fields = {k: getattr(t, k) for k in ("positions", "velocities", "accelerations",
                                             "forcing")}
        fields.update(changes)
        return fields

    for name, call, words in [
        ("evaluate(None)", lambda: task().evaluate(None), ("trajectory",)),
        ("evaluate(a number)", lambda: task().evaluate(3), ("trajectory",)),
        ("evaluate(dict without forcing)", lambda: task().evaluate(
            {k: v for k, v in trajectory().items() if k != "forcing"}), ("forcing",)),
        ("evaluate(positions of 2 joints)", lambda: task().evaluate(
            trajectory(positions=np.zeros((steps, 2)))), ("positions", "shape")),
        ("evaluate(100 steps)", lambda: task().evaluate(
            trajectory(velocities=np.zeros((100, 3)))), ("velocities", "shape")),
        ("evaluate(nan positions)", lambda: task().evaluate(
            trajectory(positions=np.full((steps, 3), NAN))), ("positions",)),
        ("evaluate(inf accelerations)", lambda: task().evaluate(
            trajectory(accelerations=np.full((steps, 3), INF))), ("accelerations",)),
        # Finite, but its cost overflows: the report's cost is NaN.
        ("evaluate(accelerations of 1e200)", lambda: task().evaluate(
            trajectory(accelerations=np.full((steps, 3), 1e200))), ("accelerations",)),
        ("evaluate(text forcing)", lambda: task().evaluate(trajectory(forcing="f")),
         ("forcing",)),
        ("evaluate(a roll-out of another DMP)", lambda: task().evaluate(
            FX.dmp.rollout(FX.grid)), ("shape",)),
        ("tip_errors(weights of 2 joints)", lambda: task().tip_errors(np.zeros((2, 10))),
         ("weights", "shape")),
        ("tip_errors(nan weights)", lambda: task().tip_errors(np.full((3, 10), NAN)),
         ("weights",)),
        ("tip_errors(None)", lambda: task().tip_errors(None), ("weights",)),
        ("end_effector_path(2 columns)", lambda: task().end_effector_path(np.zeros((5, 2))),
         ("joint positions",)),
        ("end_effector_path(nan)", lambda: task().end_effector_path(np.full((5, 3), NAN)),
         ("joint positions",)),
        ("end_effector_path(1-D)", lambda: task().end_effector_path(np.zeros(3)),
         ("joint positions",)),
        ("SuccessTracker(n_rollouts=0)", lambda: pi2kcca.SuccessTracker(task(), 0),
         ("n_rollouts",)),
        ("SuccessTracker(n_rollouts=-5)", lambda: pi2kcca.SuccessTracker(task(), -5),
         ("n_rollouts",)),
        ("SuccessTracker(task=None)", lambda: pi2kcca.SuccessTracker(None, 10), ("task",)),
        ("SuccessTracker.observe(weights of 2 joints)", lambda: pi2kcca.SuccessTracker(
            task(), 10).observe(0, np.zeros((2, 10))), ("weights",)),
        ("SuccessTracker.observe(nan)", lambda: pi2kcca.SuccessTracker(task(), 10).observe(
            0, np.full((3, 10), NAN)), ("weights",)),
        ("SuccessTracker.observe(iteration going back)", lambda: _going_back(
            pi2kcca.SuccessTracker(task(), 10), task().dmp.weights), ("1",)),
        ("model_warm_start(task=None)", lambda: pi2kcca.model_warm_start(None), ("task",)),
        ("model_warm_start(max_iterations=0)", lambda: pi2kcca.model_warm_start(
            task(), max_iterations=0), ("max_iterations",)),
        ("model_warm_start(max_iterations=100001)", lambda: pi2kcca.model_warm_start(
            task(), max_iterations=100001), ("max_iterations",)),
        ("model_warm_start(function_tolerance=nan)", lambda: pi2kcca.model_warm_start(
            task(), function_tolerance=NAN), ("function_tolerance",)),
        ("model_warm_start(parameter_tolerance=-1)", lambda: pi2kcca.model_warm_start(
            task(), parameter_tolerance=-1.0), ("parameter_tolerance",)),
        ("model_warm_start(gradient_tolerance=inf)", lambda: pi2kcca.model_warm_start(
            task(), gradient_tolerance=INF), ("gradient_tolerance",)),
        ("kinematic_warm_start(task=None)", lambda: pi2kcca.kinematic_warm_start(None),
         ("task",)),
        ("CostResiduals.residuals(weights of 2 joints)", lambda: pi2kcca.CostResiduals(
            task()).residuals(np.zeros((2, 10))), ("weights", "shape")),
        ("CostResiduals.jacobian(nan weights)", lambda: pi2kcca.CostResiduals(
            task()).jacobian(np.full((3, 10), NAN)), ("weights",)),
    ]:
        corpus.api(cls, name, lambda folder, c=call: c(), f"Task.{name}", words)

    solver = lambda: FX.solver
    q = [0.1, 0.2, 0.0]
    for method in ["forward_kinematics", "position", "jacobian"]:
        for shown, value, extra in _bad_vectors(3):
            corpus.api(cls, f"{method}(q={shown})",
                       lambda folder, m=method, v=value: getattr(solver(), m)(v),
                       f"KinematicsSolver.{method}(q = {shown})", ("q",))
        corpus.api(cls, f"{method}(link=unknown)",
                   lambda folder, m=method: getattr(solver(), m)(q, "flange"),
                   f"KinematicsSolver.{method}(q, link = 'flange')", ("'flange'",))
    ik_args = {"position": [0.15, 0.05, 0.0], "reference": q}
    for option, shown, value in [
        ("position", "2 entries", [0.1, 0.1]), ("position", "nan", [NAN, 0.0, 0.0]),
        ("position", "text", "here"), ("reference", "2 entries", [0.0, 0.0]),
        ("reference", "inf", [INF, 0.0, 0.0]), ("rotation", "2x2", np.eye(2)),
        ("rotation", "not orthonormal", 2 * np.eye(3)),
        ("rotation", "nan", np.full((3, 3), NAN)), ("n_seeds", "-1", -1),
        ("n_seeds", "10001", 10001), ("seed", "-1", -1), ("seed", "2**64", 2**64),
        ("position_tolerance", "0", 0.0), ("position_tolerance", "-1", -1.0),
        ("position_tolerance", "nan", NAN), ("orientation_tolerance", "-1", -1.0),
        ("max_iterations", "0", 0), ("max_iterations", "2**31", 2**31),
        ("rotation_weight", "-1", -1.0), ("rotation_weight", "nan", NAN),
    ]:
        for method in ["solve_ik", "inverse_kinematics"]:
            corpus.api(cls, f"{method}({option}={shown})",
                       lambda folder, m=method, o=option, v=value: getattr(solver(), m)(
                           **{**ik_args, o: v}),
                       f"KinematicsSolver.{method}({option} = {shown})",
                       (option.removesuffix("_tolerance"),))
    for name, call, words in [
        ("inverse_kinematics(out of reach)", lambda: solver().inverse_kinematics(
            [1.0, 0.0, 0.0], q), ("out of reach",)),
        ("positions(2 columns)", lambda: solver().positions(np.zeros((4, 2))), ("trajectory",)),
        ("positions(nan)", lambda: solver().positions(np.full((4, 3), NAN)), ("trajectory",)),
        ("within_limits(tolerance nan)", lambda: FX.chain.within_limits(q, NAN),
         ("tolerance",)),
        ("within_limits(q of 4)", lambda: FX.chain.within_limits([0.0] * 4), ("q",)),
        ("link_index(unknown)", lambda: FX.chain.link_index("flange"), ("'flange'",)),
        ("KinematicsSolver(None)", lambda: pi2kcca.KinematicsSolver(None), ("chain",)),
    ]:
        corpus.api(cls, name, lambda folder, c=call: c(), name, words)
    for name, call in [
        ("evaluate a roll-out", lambda f: task().evaluate(good())),
        ("evaluate a dict", lambda f: task().evaluate(trajectory())),
        ("tip errors of the weights", lambda f: task().tip_errors(task().dmp.weights)),
        ("IK of a reachable point", lambda f: solver().inverse_kinematics([0.15, 0.05, 0.0], q)),
        ("IK from a far reference", lambda f: solver().solve_ik([0.15, 0.05, 0.0],
                                                                [1e17, 0.0, 0.0])),
        ("a success tracker", lambda f: pi2kcca.SuccessTracker(task(), 10).observe(
            0, task().dmp.weights)),
        ("a task pickled", lambda f: __import__("pickle").loads(
            __import__("pickle").dumps(task()))),
        ("a model warm start", lambda f: pi2kcca.model_warm_start(task())),
        ("a kinematic warm start", lambda f: pi2kcca.kinematic_warm_start(task())),
    ]:
        corpus.control(cls, f"control-{name}", call, name)


def kcca_api_cases(corpus: Corpus) -> None:
    import numpy as np
    import pi2kcca

    cls = API_KCCA
    for option, shown, value in [
        ("kernel", "'gauss'", "gauss"), ("kernel", "None", None), ("width", "0", 0.0),
        ("width", "-1", -1.0), ("width", "nan", NAN), ("width", "inf", INF),
        ("width", "'1'", "1"), ("degree", "0", 0), ("degree", "-2", -2),
        ("offset", "nan", NAN), ("regularisation", "0", 0.0), ("regularisation", "-1", -1.0),
        ("regularisation", "nan", NAN), ("regularisation", "inf", INF),
        ("n_components", "0", 0), ("n_components", "-1", -1),
        ("prediction_regularisation", "0", 0.0), ("prediction_regularisation", "-1", -1.0),
        ("prediction_regularisation", "nan", NAN),
    ]:
        kernel = {"kernel": "polynomial"} if option in ("degree", "offset") else {}
        corpus.api(cls, f"Kcca({option}={shown})",
                   lambda folder, o=option, v=value, k=kernel: pi2kcca.Kcca(**k, **{o: v}).fit(
                       *FX.xy), f"Kcca({option} = {shown}) fitted", (option,))
    x, y = lambda: FX.xy[0], lambda: FX.xy[1]
    fitted = lambda: pi2kcca.Kcca().fit(x(), y())
    for name, call, words, *errors in [
        ("fit(rows mismatch)", lambda: pi2kcca.Kcca().fit(x(), y()[:5]), ("rows",)),
        ("fit(1 sample)", lambda: pi2kcca.Kcca().fit(x()[:1], y()[:1]), ("sample",)),
        ("fit(no samples)", lambda: pi2kcca.Kcca().fit(np.zeros((0, 3)), np.zeros((0, 2))),
         ("sample",)),
        ("fit(X nan)", lambda: pi2kcca.Kcca().fit(np.full((12, 3), NAN), y()), ("X",)),
        ("fit(Y inf)", lambda: pi2kcca.Kcca().fit(x(), np.full((12, 2), INF)), ("Y",)),
        ("fit(X 1-D)", lambda: pi2kcca.Kcca().fit(x()[:, 0], y()), ("X",)),
        ("fit(X text)", lambda: pi2kcca.Kcca().fit("X", y()), ("X",)),
        ("fit(X None)", lambda: pi2kcca.Kcca().fit(None, y()), ("X",)),
        ("fit(X constant)", lambda: pi2kcca.Kcca().fit(np.ones((12, 3)), y()), ("X",)),
        ("fit(n_components beyond the samples)",
         lambda: pi2kcca.Kcca(n_components=50).fit(x(), y()), ("n_components",)),
        ("fit(X 1e308)", lambda: pi2kcca.Kcca().fit(1e308 * x(), y()), ("X",),
         (ValueError, TypeError, pi2kcca.NumericalError)),
        # Using a model before fitting it is a RuntimeError by design (Kcca::predict's
        # "call fit(X, Y) first"): an order mistake, not a bad value.
        ("predict before fit", lambda: pi2kcca.Kcca().predict(x()), ("fit",),
         (ValueError, RuntimeError)),
        ("transform before fit", lambda: pi2kcca.Kcca().transform(x()), ("fit",),
         (ValueError, RuntimeError)),
        ("predict(other columns)", lambda: fitted().predict(np.zeros((2, 5))), ("X",)),
        ("predict(one sample of other length)", lambda: fitted().predict(np.zeros(5)), ("X",)),
        ("predict(nan)", lambda: fitted().predict(np.full((2, 3), NAN)), ("X",)),
        ("predict(3-D)", lambda: fitted().predict(np.zeros((2, 3, 1))), ("X",)),
        ("transform(other columns)", lambda: fitted().transform(np.zeros((2, 5))), ("X",)),
        ("transform(Y of other columns)", lambda: fitted().transform(x(), np.zeros((12, 5))),
         ("Y",)),
        ("transform_y(other columns)", lambda: fitted().transform_y(np.zeros((2, 3))), ("Y",)),
        ("predict(text)", lambda: fitted().predict("x"), ("X",)),
    ]:
        corpus.api(cls, name, lambda folder, c=call: c(), f"Kcca.{name}", words,
                   **({"errors": errors[0]} if errors else {}))
    for name, call in [
        ("an RBF fit and prediction", lambda f: fitted().predict(x()[:2])),
        ("a polynomial fit", lambda f: pi2kcca.Kcca(kernel="polynomial", degree=3).fit(x(), y())),
        ("a linear fit, one sample predicted", lambda f: pi2kcca.Kcca(kernel="linear").fit(
            x(), y()).predict(x()[0])),
        ("a fixed width", lambda f: pi2kcca.Kcca(width=2.0, n_components=2).fit(x(), y())),
    ]:
        corpus.control(cls, f"control-{name}", call, name)
