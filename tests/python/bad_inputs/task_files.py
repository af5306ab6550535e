"""Task files (Task.from_toml, Task.from_file, load_task): every numeric key and point of the
presets x bad values, syntax, format, structure, robots, points, demonstrations; and the helpers
that edit a preset's text."""

from __future__ import annotations

import math
import re
from pathlib import Path

from bad_inputs import FILE_ERRORS, INF, NAN, TASK, Corpus, is_number, write

# --- Editing task files -------------------------------------------------------------------


def preset_text(name: str) -> str:
    import pi2kcca

    return pi2kcca.preset_toml(name)


def edit(text: str, old: str, new: str) -> str:
    """The text with its one occurrence of old replaced by new."""
    if text.count(old) != 1:
        raise AssertionError(f"{old!r} occurs {text.count(old)} times")
    return text.replace(old, new)


def set_key(text: str, table: str, key: str, value: str) -> str:
    """The task file with `key` of `table` ("" for the top level; "via" is the first [[via]])
    set to `value` (TOML text), the key added at the table's start if absent."""
    lines = text.split("\n")
    headers = [i for i, line in enumerate(lines) if line.startswith("[")]
    if table:
        begin = next(i for i in headers
                     if re.match(rf"^\[\[?{re.escape(table)}\]\]?(\s|#|$)", lines[i]))
        end = next((i for i in headers if i > begin), len(lines))
        begin += 1
    else:
        begin, end = 0, headers[0]
    for i in range(begin, end):
        if re.match(rf"^{re.escape(key)}\s*=", lines[i]):
            lines[i] = f"{key} = {value}"
            return "\n".join(lines)
    lines.insert(begin, f"{key} = {value}")
    return "\n".join(lines)


def drop_lines(text: str, pattern: str) -> str:
    """The text without the lines matching the regular expression (at least one)."""
    kept = [line for line in text.split("\n") if not re.match(pattern, line)]
    if len(kept) == len(text.split("\n")):
        raise AssertionError(f"no line matches {pattern!r}")
    return "\n".join(kept)


def drop_table(text: str, table: str) -> str:
    """The text without the (first) table `table`, its header and keys."""
    lines = text.split("\n")
    begin = next(i for i, line in enumerate(lines)
                 if re.match(rf"^\[\[?{re.escape(table)}\]\]?(\s|#|$)", line))
    end = next((i for i in range(begin + 1, len(lines)) if lines[i].startswith("[")), len(lines))
    return "\n".join(lines[:begin] + lines[end:])


SOURCE = "bad.toml"


def from_toml(text: str, folder: Path):
    import pi2kcca

    return pi2kcca.Task.from_toml(text, str(folder), SOURCE)


# --- Task files -----------------------------------------------------------------------------

# (TOML text, Python value) of the values every numeric key is tried with.
VALUES = [("nan", NAN), ("inf", INF), ("-inf", -INF), ("-1", -1), ("0", 0), ("1e300", 1e300),
          ('"text"', "text"), ("[]", []), ("true", True), ("1979-05-27", "date")]


# key -> (preset, table, key in the file, integer?, accepted(value), words of its errors)
NUMERIC_KEYS = {
    "movement.duration": ("scara-one-via", "movement", "duration", False,
                          lambda v: False, ("[movement]", "duration")),
    "movement.dt": ("scara-one-via", "movement", "dt", False, lambda v: False,
                    ("[movement]", "dt")),
    "cost.acceleration": ("scara-one-via", "cost", "acceleration", False, lambda v: v >= 0,
                          ("[cost] acceleration",)),
    "cost.forcing": ("scara-one-via", "cost", "forcing", False, lambda v: v >= 0,
                     ("[cost] forcing",)),
    "cost.via": ("scara-one-via", "cost", "via", False, lambda v: v >= 0, ("[cost] via",)),
    "cost.end": ("scara-one-via", "cost", "end", False, lambda v: v >= 0, ("[cost] end",)),
    "cost.end_velocity": ("scara-two-via-task", "cost", "end_velocity", False,
                          lambda v: v >= 0, ("[cost] end_velocity",)),
    "cost.joint_limits": ("scara-two-via-task", "cost", "joint_limits", False,
                          lambda v: v >= 0, ("[cost] joint_limits",)),
    "cost.velocity_limits": ("scara-two-via-task", "cost", "velocity_limits", False,
                             lambda v: v >= 0, ("[cost] velocity_limits",)),
    "cost.orientation": ("scara-two-via-task", "cost", "orientation", False,
                         lambda v: v >= 0, ("[cost] orientation",)),
    "success.via_mm": ("scara-one-via-task", "success", "via_mm", False, lambda v: v > 0,
                       ("[success] via_mm",)),
    "success.end_mm": ("scara-one-via-task", "success", "end_mm", False, lambda v: v > 0,
                       ("[success] end_mm",)),
    "success.orientation_deg": ("scara-one-via-task", "success", "orientation_deg", False,
                                lambda v: v > 0, ("[success] orientation_deg",)),
    "dmp.n_basis": ("scara-one-via", "dmp", "n_basis", True, lambda v: 2 <= v <= 1000,
                    ("[dmp] n_basis",)),
    "dmp.alpha_y": ("scara-one-via", "dmp", "alpha_y", False, lambda v: 0 < v < 1e300,
                    ("[dmp] alpha_y",)),
    "dmp.beta_y": ("scara-one-via", "dmp", "beta_y", False, lambda v: 0 < v < 1e300,
                   ("[dmp] beta_y",)),
    "dmp.alpha_x": ("scara-one-via", "dmp", "alpha_x", False, lambda v: 0 < v < 1e300,
                    ("[dmp] alpha_x",)),
    "dmp.basis_overlap": ("scara-one-via", "dmp", "basis_overlap", False,
                          lambda v: 0 < v < 1, ("[dmp] basis_overlap",)),
    "learning.iterations": ("scara-one-via", "learning", "iterations", True,
                            lambda v: 1 <= v <= 10**6, ("[learning] iterations",)),
    "learning.repeats": ("scara-one-via", "learning", "repeats", True,
                         lambda v: 1 <= v <= 10**6, ("[learning] repeats",)),
    "learning.exploration": ("scara-one-via", "learning", "exploration", False,
                             lambda v: 0 < v <= 1e12, ("[learning] exploration",)),
    "via.time": ("scara-one-via", "via", "time", False, lambda v: 0 <= v <= 5,
                 ("[[via]] 1", "time")),
    "robot.fixed_joints.q4": ("scara-one-via", "robot", "fixed_joints", False,
                              lambda v: -0.1 <= v <= 0.1, ("q4",)),
}

# Array keys: key -> (preset, table, key, entries, words)
ARRAY_KEYS = {
    "start.q": ("scara-one-via", "start", "q", ("[start] q",)),
    "end.q": ("scara-one-via", "end", "q", ("[end] q",)),
    "via.position_cm": ("scara-one-via", "via", "position_cm", ("[[via]] 1", "position")),
    "start.reference": ("sawyer-one-via-task", "start", "reference", ("[start] reference",)),
    "via.rpy": ("scara-two-via-task", "via", "rpy", ("[[via]] 1 rpy",)),
}
# (TOML text, why it is bad; None: a valid value)
ARRAY_VALUES = [
    ("[]", "empty"), ("[nan, 0.0, 0.0]", "NaN"), ("[0.0, inf, 0.0]", "inf"),
    ('["a", 0.0, 0.0]', "text entry"), ("[[0.0], [0.0], [0.0]]", "nested"),
    ("[0.0, 0.0]", "2 entries"), ("[0.0, 0.0, 0.0, 0.0]", "4 entries"),
    ('"0, 0, 0"', "a string"), ("5", "a number"), ("[true, 0.0, 0.0]", "boolean entry"),
    ("[1e300, 0.0, 0.0]", "1e300"),
]


def task_file_cases(corpus: Corpus) -> None:
    def bad(name, text_of, words, what, **options):
        corpus.api(TASK, name, lambda folder: from_toml(text_of(folder), folder), what,
                   words, **options)

    def good(name, text_of, what):
        corpus.control(TASK, name, lambda folder: from_toml(text_of(folder), folder), what)

    # Every numeric key x every value.
    for label, (preset, table, key, integer, accepted, words) in NUMERIC_KEYS.items():
        for toml_value, value in VALUES:
            if key == "fixed_joints":
                toml_value = f"{{ q4 = {toml_value} }}"
            text = set_key(preset_text(preset), table, key, toml_value)
            what = f"{preset} with {label} = {toml_value}"
            name = f"task-{label}={toml_value}"
            if is_number(value) and not (integer and isinstance(value, float)) and (
                    math.isfinite(value) and accepted(value)):
                good(name, lambda folder, text=text: text, what)
            else:
                bad(name, lambda folder, text=text: text, (SOURCE, *words), what)

    # Every point array x bad arrays.
    for label, (preset, table, key, words) in ARRAY_KEYS.items():
        for toml_value, why in ARRAY_VALUES:
            if key == "rpy" and why == "1e300":
                continue  # any angle is an orientation: not a bad input
            if key == "reference" and why in ("NaN", "inf", "text entry", "boolean entry",
                                              "1e300"):
                toml_value = toml_value.replace(", 0.0, 0.0]", ", 0.0, 0.0, 0.0, 0.0, 0.0]")
            text = set_key(preset_text(preset), table, key, toml_value)
            if key == "reference" and why == "1e300":
                # A far-away IK reference is only a bad starting guess: the IK still answers.
                good(f"task-{label}={toml_value}", lambda folder, text=text: text,
                     f"{preset} with {label} = {toml_value}")
                continue
            bad(f"task-{label}={toml_value}", lambda folder, text=text: text,
                (SOURCE, *words), f"{preset} with {label} = {toml_value} ({why})")

    one, two_task = preset_text("scara-one-via"), preset_text("scara-two-via-task")

    # Syntax.
    syntax = {
        "unclosed-array": edit(one, "q = [0.0, 0.0, 0.0]", "q = [0.0, 0.0, 0.0"),
        "unclosed-string": edit(one, '"minimum_jerk"', '"minimum_jerk'),
        "unclosed-table": edit(one, "[movement]", "[movement"),
        "duplicate-key": edit(one, "dt = 0.01", "dt = 0.01\ndt = 0.02"),
        "duplicate-table": one + "\n[movement]\nduration = 1.0\n",
        "missing-value": edit(one, "dt = 0.01", "dt ="),
        "double-equals": edit(one, "dt = 0.01", "dt = = 0.01"),
        "bad-escape": edit(one, 'name = "scara-one-via"', 'name = "scara\\qone"'),
        "bare-word-value": edit(one, "dt = 0.01", "dt = fast"),
        "nul-byte": edit(one, "dt = 0.01", "dt = 0.01\x00"),
        "control-character": edit(one, 'name = "scara-one-via"', 'name = "sca\x01ra"'),
        "number-with-two-dots": edit(one, "dt = 0.01", "dt = 0.0.1"),
        "leading-zero": edit(one, "repeats = 20", "repeats = 020"),
        "json-document": '{"format": "pi2kcca.task", "format_version": 1}',
        "urdf-document": "<robot name='r'><link name='a'/></robot>",
        "deep-nesting": "format = " + "[" * 100000 + "]" * 100000 + "\n",
        "deep-inline-tables": "a = " + "{b = " * 20000 + "1" + "}" * 20000 + "\n",
        "binary-junk": "\x7f\x1b[31m\x08\x0c" * 20,
    }
    for name, text in syntax.items():
        bad(f"task-syntax-{name}", lambda folder, text=text: text, (SOURCE,),
            f"scara-one-via with a TOML syntax error: {name}")

    # The format and version.
    for toml_value, words in [('"pi2kcca.sweep"', ("format",)), ('""', ("format",)),
                              ("1", ("format", "an integer")), ('"PI2KCCA.TASK"', ("format",)),
                              ("[]", ("format",))]:
        bad(f"task-format={toml_value}",
            lambda folder, v=toml_value: set_key(one, "", "format", v), (SOURCE, *words),
            f"scara-one-via with format = {toml_value}")
    for toml_value in ["0", "2", "-1", '"1"', "1.0", "9223372036854775807", "[1]", "true"]:
        bad(f"task-format_version={toml_value}",
            lambda folder, v=toml_value: set_key(one, "", "format_version", v),
            (SOURCE, "format_version"), f"scara-one-via with format_version = {toml_value}")
    bad("task-no-format", lambda folder: drop_lines(one, r"^format ="), (SOURCE, "format"),
        "scara-one-via without its format key")
    bad("task-no-format_version", lambda folder: drop_lines(one, r"^format_version ="),
        (SOURCE, "format_version"), "scara-one-via without format_version")
    bad("task-empty", lambda folder: "", (SOURCE, "format"), "an empty task text")
    bad("task-only-comments", lambda folder: "# nothing\n# here\n", (SOURCE, "format"),
        "a task text of comments only")

    # Missing sections and keys.
    for table in ["robot", "movement", "start", "end", "learning"]:
        bad(f"task-no-[{table}]", lambda folder, t=table: drop_table(one, t),
            (SOURCE, f"[{table}]"), f"scara-one-via without its [{table}] table")
    for table, key, words in [("robot", "base_link", ("[robot]", "base_link")),
                              ("robot", "tip_link", ("[robot]", "tip_link")),
                              ("movement", "duration", ("[movement]", "duration")),
                              ("movement", "dt", ("[movement]", "dt")),
                              ("learning", "exploration", ("[learning]", "exploration")),
                              ("start", "q", ("[start]", "q")), ("end", "q", ("[end]", "q")),
                              ("via", "time", ("[[via]] 1", "time")),
                              ("via", "position_cm", ("[[via]] 1", "position"))]:
        bad(f"task-no-{table}.{key}",
            lambda folder, t=table, k=key: _drop_key(one, t, k), (SOURCE, *words),
            f"scara-one-via without {table}.{key}")

    # Unknown keys, in every table, and misspelt ones.
    for table in ["", "robot", "movement", "start", "end", "via", "cost", "demonstration",
                  "dmp", "learning"]:
        bad(f"task-unknown-key-in-[{table}]",
            lambda folder, t=table: set_key(one, t, "colour", '"red"'),
            (SOURCE, "unknown key 'colour'"), f"scara-one-via with colour = \"red\" in "
            f"[{table or 'top level'}]")
    for table, wrong, right in [("movement", "duraton", "duration"), ("robot", "tip_lnk",
                                                                       "tip_link"),
                                ("learning", "iteration", "iterations"),
                                ("cost", "accelaration", "acceleration"),
                                ("", "descripton", "description")]:
        bad(f"task-misspelt-{wrong}",
            lambda folder, t=table, w=wrong: set_key(one, t, w, "1"),
            (SOURCE, f"'{wrong}'", f"did you mean '{right}'"),
            f"scara-one-via with the misspelt key {wrong}")
    bad("task-unknown-table", lambda folder: one + "\n[extras]\nx = 1\n",
        (SOURCE, "unknown key 'extras'"), "scara-one-via with an [extras] table")
    bad("task-subtable-of-movement", lambda folder: edit(one, "dt = 0.01",
                                                         "dt = 0.01\n[movement.extra]"),
        (SOURCE, "'extra'"), "scara-one-via with a [movement.extra] table")

    # Tables of the wrong kind.
    for name, text, words in [
        ("robot-is-a-string", edit(one, '[robot]\nbuiltin = "scara"',
                                   'robot = "scara"\n[robotx]\nbuiltin = "scara"'),
         ("robot",)),
        ("movement-is-a-number", drop_table(one, "movement").replace(
            'description = "', 'movement = 5\ndescription = "', 1), ("movement",)),
        ("via-is-a-table", edit(one, "[[via]]", "[via]"), ("via",)),
        ("via-is-a-list-of-numbers", drop_table(one, "via").replace(
            'description = "', "via = [1, 2]\ndescription = \"", 1), ("via",)),
        ("fixed_joints-is-a-list", set_key(one, "robot", "fixed_joints", "[0.0]"),
         ("fixed_joints",)),
        ("cost-is-an-array", drop_table(one, "cost").replace(
            'description = "', 'cost = [1e7]\ndescription = "', 1), ("cost",)),
    ]:
        bad(f"task-{name}", lambda folder, text=text: text, (SOURCE, *words),
            f"scara-one-via with {name.replace('-', ' ')}")

    # The robot.
    for name, text, words in [
        ("unknown-builtin", set_key(one, "robot", "builtin", '"puma"'), ("'puma'",)),
        ("empty-builtin", set_key(one, "robot", "builtin", '""'), ("builtin",)),
        ("builtin-and-urdf", set_key(one, "robot", "urdf", '"arm.urdf"'),
         ("builtin", "urdf", "both")),
        ("no-robot-given", drop_lines(one, r"^builtin ="), ("builtin", "urdf", "neither")),
        ("unknown-tip", set_key(one, "robot", "tip_link", '"gripper"'), ("'gripper'",)),
        ("unknown-base", set_key(one, "robot", "base_link", '"world"'), ("'world'",)),
        ("tip-above-base", set_key(set_key(one, "robot", "base_link", '"tool"'), "robot",
                                   "tip_link", '"base_link"'), ("'base_link'", "'tool'")),
        ("tip-is-base", set_key(one, "robot", "tip_link", '"base_link"'), ("base_link",)),
        ("unknown-fixed-joint", set_key(one, "robot", "fixed_joints", "{ q9 = 0.0 }"),
         ("'q9'",)),
        ("every-joint-fixed", set_key(set_key(one, "robot", "fixed_joints",
                                              "{ q1 = 0.0, q2 = 0.0, q3 = 0.0, q4 = 0.0 }"),
                                      "start", "q", "[]"), ("[start] q",)),
        ("three-joints-fixed", set_key(one, "robot", "fixed_joints",
                                       "{ q1 = 0.0, q2 = 0.0, q4 = 0.0 }"), ("q",)),
        ("no-fixed-joint", drop_lines(one, r"^fixed_joints ="), ("[start] q", "4")),
        ("base-link-is-a-number", set_key(one, "robot", "base_link", "3"),
         ("[robot] base_link", "must be a string")),
    ]:
        bad(f"task-robot-{name}", lambda folder, text=text: text, (SOURCE, *words),
            f"scara-one-via with robot {name.replace('-', ' ')}")

    def with_urdf(content, tip="tool"):
        def text_of(folder):
            if content is not None:
                write(folder, "arm.urdf", content)
            text = drop_lines(one, r"^builtin =")
            return set_key(set_key(text, "robot", "urdf", '"arm.urdf"'), "robot", "tip_link",
                           f'"{tip}"')
        return text_of

    import pi2kcca

    scara = _builtin_urdf("scara")
    for name, content, words, *avoid in [
        ("missing-urdf", None, ("arm.urdf",)),
        ("empty-urdf", "", ("arm.urdf", "empty")),
        ("urdf-not-xml", "this is not xml", ("arm.urdf",), ("empty",)),
        ("urdf-is-a-task-file", preset_text("scara-one-via"), ("arm.urdf",), ("empty",)),
        ("urdf-not-utf8", b"<robot name='r\xff'/>", ("arm.urdf", "UTF-8")),
        ("urdf-without-the-tip", scara.replace('name="tool"', 'name="flange"').replace(
            'link="tool"', 'link="flange"'), ("'tool'",)),
        ("urdf-with-bad-limits", scara.replace('lower="-2.5" upper="2.5"',
                                               'lower="2.5" upper="-2.5"', 1), ("q1",)),
    ]:
        bad(f"task-{name}", with_urdf(content), (SOURCE, *words),
            f"scara-one-via with robot urdf = arm.urdf: {name.replace('-', ' ')}",
            errors=FILE_ERRORS, avoid=avoid[0] if avoid else ())
    bad("task-urdf-is-a-directory",
        lambda folder: (folder / "arm.urdf").mkdir() or with_urdf(None)(folder),
        (SOURCE, "directory"), "scara-one-via with robot urdf = a directory", errors=FILE_ERRORS)
    good("task-urdf-the-builtin-scara", with_urdf(scara),
         "scara-one-via with robot urdf = a copy of the built-in SCARA's URDF")

    # Points.
    for name, text, words in [
        ("start-q-and-position", set_key(one, "start", "position", "[0.2, 0.0, 0.0]"),
         ("[start]", "both q and position")),
        ("start-nothing", _drop_key(one, "start", "q"), ("[start]", "none of them")),
        ("end-position-and-mm", set_key(set_key(_drop_key(one, "end", "q"), "end", "position",
                                                "[0.045, 0.16, 0.0]"), "end", "position_mm",
                                        "[45.0, 160.0, 0.0]"), ("[end]", "both")),
        ("reference-of-a-joint-point", set_key(one, "start", "reference", "[0.0, 0.0, 0.0]"),
         ("[start] reference", "joint space")),
        ("rpy-in-joint-space", set_key(one, "via", "rpy", "[0.0, 0.0, 0.0]"),
         ("[[via]] 1 rpy", "task")),
        ("rpy-of-a-joint-via", set_key(_drop_key(set_key(two_task, "via", "q",
                                                         "[0.3, 0.2, 0.0]"), "via",
                                                 "position_cm"), "via", "rpy",
                                       "[0.0, 0.0, 0.0]"), ("[[via]] 1 rpy", "q")),
        ("start-outside-limits", set_key(one, "start", "q", "[3.0, 0.0, 0.0]"),
         ("[start]", "q1")),
        ("end-outside-limits", set_key(one, "end", "q", "[0.7, 1.1, 4.0]"), ("[end]", "q3")),
        ("via-out-of-reach", set_key(one, "via", "position_cm", "[30.0, 0.0, 0.0]"),
         ("[[via]] 1", "out of reach")),
        ("via-above-the-arm", set_key(one, "via", "position_cm", "[18.2, 8.1, 50.0]"),
         ("[[via]] 1", "out of reach")),
        ("via-at-the-base", set_key(one, "via", "position_cm", "[0.0, 0.0, 0.0]"),
         ("[[via]] 1",)),
        ("end-out-of-reach", set_key(_drop_key(two_task, "end", "q"), "end", "position_mm",
                                     "[900.0, 0.0, 0.0]"), ("[end]", "out of reach")),
        ("via-after-the-end", set_key(one, "via", "time", "5.5"), ("[[via]] 1 time", "5.5")),
        ("via-before-the-start", set_key(one, "via", "time", "-0.5"),
         ("[[via]] 1 time", "-0.5")),
        ("via-off-the-grid", set_key(one, "via", "time", "1.805"),
         ("[[via]] 1 time", "not on the time grid")),
        ("vias-out-of-order", _swap_via_times(preset_text("scara-two-via")),
         ("[[via]] 2", "time order")),
        ("vias-at-one-time", set_key(preset_text("scara-two-via"), "via", "time", "3.6"),
         ("[[via]] 2", "time order")),
        ("description-two-lines", set_key(one, "", "description", '"one\\ntwo"'),
         ("description", "one line")),
        ("name-is-a-number", set_key(one, "", "name", "5"), ("name", "must be a string")),
        # Names that would leave or nest the result folders (issue 27), or are not folder names.
        ("name-escapes", set_key(one, "", "name", '"../../../../escape-test"'),
         ("../../../../escape-test", "not a valid task name", "1 to 100 characters")),
        ("name-nests", set_key(one, "", "name", '"a/b"'), ('"a/b"', "not a valid task name")),
        ("name-dot-dot", set_key(one, "", "name", '".."'), ('".."', "not starting with '.'")),
        ("name-hidden", set_key(one, "", "name", '".scara"'), ('".scara"', "not a valid")),
        ("name-empty", set_key(one, "", "name", '""'), ('""', "1 to 100 characters")),
        ("name-with-a-space", set_key(one, "", "name", '"my task"'), ('"my task"', "not a valid")),
        ("name-backslash", set_key(one, "", "name", "'a\\b'"), ("not a valid task name",)),
        ("name-101-characters", set_key(one, "", "name", '"' + "a" * 101 + '"'),
         ("a" * 101, "1 to 100 characters")),
        ("cost-space-unknown", set_key(one, "cost", "space", '"cartesian"'),
         ("[cost] space", "cartesian")),
        ("task-weight-in-joint-space", set_key(one, "cost", "end_velocity", "1.0"),
         ("[cost] end_velocity", "task")),
        ("dmp-fit-unknown", set_key(one, "dmp", "fit", '"spline"'), ("[dmp] fit", "spline")),
        ("dmp-fit-too-big", set_key(set_key(one, "movement", "dt", "0.0001"), "dmp", "n_basis",
                                    "1000"), ("[dmp] n_basis", "too much")),
        ("too-many-steps", set_key(one, "movement", "dt", "0.000001"),
         ("[movement]", "steps")),
        ("duration-not-whole-steps", set_key(one, "movement", "dt", "0.03"),
         ("[movement]", "whole number")),
        ("duration-shorter-than-via", set_key(one, "movement", "duration", "1.0"),
         ("[[via]] 1 time", "outside")),
        # Damping so strong that the DMP's integration is unstable: the demonstration's
        # roll-out has a NaN cost.
        ("dmp-alpha_y-1e100", set_key(one, "dmp", "alpha_y", "1e100"), ("[dmp] alpha_y",)),
        ("exploration-above-the-cap", set_key(one, "learning", "exploration", "1e13"),
         ("[learning] exploration",)),
    ]:
        bad(f"task-{name}", lambda folder, text=text: text, (SOURCE, *words),
            f"a task with {name.replace('-', ' ')}")
    good("task-name-of-every-allowed-kind",
         lambda folder: set_key(one, "", "name", '"My-task_2.v1"'),
         "scara-one-via named My-task_2.v1 (letters, a digit, '-', '_', '.')")

    # The demonstration.
    def with_demo(lines: str, csv: str | bytes | None = None):
        def text_of(folder):
            if csv is not None:
                write(folder, "demo.csv", csv)
            return edit(one, 'type = "minimum_jerk"', lines)
        return text_of

    recording = "time,q1,q2,q3\n" + "".join(
        f"{t / 10:g},{0.07 * t:g},{0.11 * t:g},0\n" for t in range(51))
    for name, text_of, words in [
        ("type-unknown", with_demo('type = "spline"'), ("[demonstration] type", "spline")),
        ("type-missing", with_demo('path = "demo.csv"'), ("[demonstration]", "type")),
        ("csv-without-path", with_demo('type = "csv"'), ("[demonstration]", "path")),
        ("path-with-minimum-jerk", with_demo('type = "minimum_jerk"\npath = "demo.csv"'),
         ("[demonstration] path",)),
        ("csv-missing", with_demo('type = "csv"\npath = "demo.csv"'), ("demo.csv",)),
        ("csv-two-joints", with_demo('type = "csv"\npath = "demo.csv"',
                                     "time,q1,q2\n0,0,0\n5,1,1\n"), ("demo.csv", "2")),
        ("csv-too-short", with_demo('type = "csv"\npath = "demo.csv"',
                                    "time,q1,q2,q3\n0,0,0,0\n2,0.7,1.1,0\n"),
         ("demo.csv", "duration")),
        ("csv-wrong-joint-names", with_demo('type = "csv"\npath = "demo.csv"',
                                            recording.replace("q1,q2,q3", "a,b,c")),
         ("[demonstration]", "a, b, c")),
        ("csv-not-utf8", with_demo('type = "csv"\npath = "demo.csv"',
                                   b"time,q1,q2,q3\n0,0,0,\xff\n"), ("demo.csv",)),
        ("path-is-a-number", with_demo('type = "csv"\npath = 5'),
         ("[demonstration] path", "must be a string")),
    ]:
        bad(f"task-demonstration-{name}", text_of, (SOURCE, *words),
            f"scara-one-via with demonstration {name.replace('-', ' ')}", errors=FILE_ERRORS)
    bad("task-demonstration-csv-is-a-directory",
        lambda folder: (folder / "demo.csv").mkdir() or with_demo(
            'type = "csv"\npath = "demo.csv"')(folder), (SOURCE, "directory"),
        "scara-one-via with demonstration path = a directory", errors=FILE_ERRORS)
    good("task-demonstration-csv", with_demo('type = "csv"\npath = "demo.csv"', recording),
         "scara-one-via with a recorded demonstration of its joints, 0 to 5 s")

    # Task files by path, through load_task and Task.from_file.

    file_cases = [
        ("load-missing-file", lambda f: pi2kcca.load_task(str(f / "missing.toml")),
         ("missing.toml",)),
        ("load-directory", lambda f: pi2kcca.load_task(str(f)), (str(Path("case-")),)),
        ("load-empty-name", lambda f: pi2kcca.load_task(""), ("unknown task ''",)),
        ("load-unknown-preset", lambda f: pi2kcca.load_task("scara-three-via"),
         ("'scara-three-via'",)),
        ("load-preset-with-suffix", lambda f: pi2kcca.load_task("scara-one-via.toml"),
         ("scara-one-via.toml",)),
        ("load-none", lambda f: pi2kcca.load_task(None), ("load_task",)),
        ("load-number", lambda f: pi2kcca.load_task(3), ("load_task",)),
        ("load-not-utf8", lambda f: pi2kcca.load_task(str(write(
            f, "t.toml", preset_text("scara-one-via").encode() + b"\n# \xff\xfe\n"))), ("t.toml",)),
        ("load-empty-file", lambda f: pi2kcca.load_task(str(write(f, "t.toml", ""))),
         ("t.toml",)),
        ("from-file-directory", lambda f: pi2kcca.Task.from_file(f), ("directory",)),
        ("from-file-missing", lambda f: pi2kcca.Task.from_file(f / "none.toml"),
         ("none.toml",)),
        ("from-toml-bytes", lambda f: pi2kcca.Task.from_toml(b"format = 1"), ("format",)),
        ("from-toml-none", lambda f: pi2kcca.Task.from_toml(None), ("from_toml",)),
    ]
    for name, call, words in file_cases:
        corpus.api(TASK, f"task-{name}", call, f"a task file: {name.replace('-', ' ')}",
                   words, errors=FILE_ERRORS)
    for preset in ["scara-one-via", "scara-two-via-task", "sawyer-one-via"]:
        corpus.control(TASK, f"task-preset-{preset}",
                       lambda folder, p=preset: from_toml(preset_text(p), folder),
                       f"the preset {preset} as shipped")
    corpus.control(TASK, "task-load-a-copy", lambda folder: pi2kcca.load_task(str(write(
        folder, "copy.toml", preset_text("scara-two-via")))), "a copy of scara-two-via by path")
    good("task-via-at-time-0", lambda f: set_key(one, "via", "time", "0.0"),
         "scara-one-via with its via point at 0 s")
    good("task-crlf", lambda f: one.replace("\n", "\r\n"),
         "scara-one-via with Windows line ends")


def _drop_key(text: str, table: str, key: str) -> str:
    lines = text.split("\n")
    headers = [i for i, line in enumerate(lines) if line.startswith("[")]
    begin = next(i for i in headers if re.match(rf"^\[\[?{re.escape(table)}\]\]?(\s|#|$)",
                                                lines[i]))
    end = next((i for i in headers if i > begin), len(lines))
    for i in range(begin + 1, end):
        if re.match(rf"^{re.escape(key)}\s*=", lines[i]):
            return "\n".join(lines[:i] + lines[i + 1:])
    raise AssertionError(f"no {key} in [{table}]")


def _swap_via_times(text: str) -> str:
    return text.replace("time = 1.8", "time = @").replace("time = 3.6", "time = 1.8").replace(
        "time = @", "time = 3.6")


def _builtin_urdf(name: str) -> str:
    import pi2kcca

    return pi2kcca.builtin_robot_urdf(name)
