"""URDF files (RobotModel.from_urdf_string and from_urdf_file, KinematicChain): bad numbers of a
joint, malformed XML, structures urdfdom or the chain refuse, files."""

from __future__ import annotations

from typing import Any, Callable

from bad_inputs import FILE_ERRORS, INF, NAN, URDF, Corpus, write
from bad_inputs.task_files import edit, preset_text

# A two-joint arm: a -(j1, revolute about z)-> b -(j2, prismatic along x)-> c.
ARM = """<robot name="arm">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.5" velocity="0.5" effort="2"/></joint>
</robot>"""

# Links a, b, c and the joints given, for the structural cases.
def _robot(joints: str, links: str = '<link name="a"/><link name="b"/><link name="c"/>',
           name: str = "r") -> str:
    return f'<robot name="{name}">{links}{joints}</robot>'


def _joint(name: str, kind: str, parent: str, child: str, extra: str = "") -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/>{extra}</joint>')


LIMIT = '<limit lower="-1" upper="1" velocity="1" effort="1"/>'


def chain_of(urdf: str, base: str = "a", tip: str = "c", fixed=None):
    """The chain of a URDF document, and a forward-kinematics call on it: a robot is only
    accepted if it can be used."""
    import pi2kcca

    chain = pi2kcca.KinematicChain(pi2kcca.RobotModel.from_urdf_string(urdf), base, tip,
                                   fixed or {})
    solver = pi2kcca.KinematicsSolver(chain)
    return solver.position([0.1] * chain.n_joints)


def _nested(depth: int) -> str:
    return '<robot name="r"><link name="a">' + "<x>" * depth + "</x>" * depth + "</link></robot>"


def in_thread(call: Callable[[], Any], stack: int) -> Any:
    """call() in a thread with a stack of `stack` bytes; its result, or what it raised."""
    import threading

    out: dict[str, Any] = {}

    def run():
        try:
            out["result"] = call()
        except BaseException as error:  # noqa: BLE001 - handed back to the caller
            out["error"] = error

    previous = threading.stack_size(stack)
    try:
        thread = threading.Thread(target=run)
        thread.start()
    finally:
        threading.stack_size(previous)
    thread.join()
    if "error" in out:
        raise out["error"]
    return out["result"]


def urdf_cases(corpus: Corpus) -> None:
    import pi2kcca

    def bad(name, document, words, what, **options):
        corpus.api(URDF, f"urdf-{name}",
                   lambda folder, d=document: pi2kcca.RobotModel.from_urdf_string(d), what, words,
                   **options)

    # Every number of the first joint x bad numbers.
    attributes = {
        "origin-xyz": ('xyz="0 0 0.1"', "xyz", 3, ("j1", "origin")),
        "origin-rpy": ('rpy="0 0 0"', "rpy", 3, ("j1", "origin")),
        "axis": ('<axis xyz="0 0 1"/>', "axis", 3, ("j1", "axis")),
        "lower": ('lower="-1"', "lower", 1, ("j1", "lower")),
        "upper": ('upper="1"', "upper", 1, ("j1", "upper")),
        "velocity": ('velocity="1"', "velocity", 1, ("j1", "velocity")),
        "effort": ('effort="1"', "effort", 1, ("j1", "effort")),
    }
    numbers = ["nan", "inf", "-inf", "1e999", "abc", "", "0x", "1,5"]
    for label, (old, attribute, entries, words) in attributes.items():
        for number in numbers + (["0 0", "0 0 0 0"] if entries == 3 else ["1 2"]):
            value = " ".join([number] + ["0"] * (entries - 1)) if number and entries == 3 and (
                " " not in number) else number
            if attribute == "axis":
                new = f'<axis xyz="{value}"/>'
            else:
                new = f'{attribute}="{value}"'
            bad(f"{label}={value!r}", edit(ARM, old, new), words,
                f"the two-joint arm with j1 {label} = {value!r}")
    for label, old, new, words in [
        ("zero-axis", '<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', ("j1", "zero axis")),
        ("tiny-axis", '<axis xyz="0 0 1"/>', '<axis xyz="1e-300 0 0"/>', ("j1", "zero axis")),
        ("lower-above-upper", 'lower="-1" upper="1"', 'lower="1" upper="-1"', ("j1", "limits")),
        ("negative-velocity", 'velocity="1"', 'velocity="-1"', ("j1", "velocity")),
        ("revolute-without-limit", LIMIT, "", ("j1", "limit")),
        ("prismatic-without-limit", '<limit lower="0" upper="0.5" velocity="0.5" effort="2"/>',
         "", ("j2", "limit")),
        ("unknown-joint-type", 'type="revolute"', 'type="ball"', ("j1", "ball")),
        ("no-joint-type", ' type="revolute"', "", ("j1", "type")),
        ("joint-without-name", 'joint name="j1"', "joint", ("joint", "name")),
        ("joint-without-parent", '<parent link="a"/><child link="b"/>', '<child link="b"/>',
         ("j1", "parent")),
        ("joint-without-child", '<parent link="a"/><child link="b"/>', '<parent link="a"/>',
         ("j1", "child")),
        ("unknown-parent-link", '<parent link="a"/>', '<parent link="z"/>', ("j1", "z")),
        ("unknown-child-link", '<child link="b"/>', '<child link="z"/>', ("j1", "z")),
        ("duplicate-joint-names", 'joint name="j2"', 'joint name="j1"', ("j1",)),
        ("duplicate-link-names", '<link name="c"/>', '<link name="c"/><link name="c"/>',
         ("'c'",)),
        ("robot-without-name", '<robot name="arm">', "<robot>", ("name",)),
        ("mismatched-tags", "</robot>", "</model>", ("could not parse URDF",)),
        ("unclosed-robot", "</robot>", "", ("could not parse URDF",)),
        ("unclosed-joint", "</joint>\n</robot>", "\n</robot>", ("could not parse URDF",)),
        ("link-without-name", '<link name="c"/>', "<link/>", ("link", "name")),
        ("second-robot-element", "</robot>",
         '</robot><robot name="other"><link name="x"/></robot>', ("robot",)),
    ]:
        bad(label, edit(ARM, old, new), words, f"the two-joint arm with {label.replace('-', ' ')}")

    for label, document, words, *options in [
        ("empty", "", ("empty",)), ("whitespace", " \n\t ", ("empty",)),
        ("no-robot-element", ARM.replace("robot", "model"), ("'robot'",)),
        ("not-xml", "this is not a robot", ("could not parse URDF",), {"avoid": ("empty",)}),
        ("json", '{"robot": {"name": "r"}}', ("could not parse URDF",), {"avoid": ("empty",)}),
        ("toml", 'format = "pi2kcca.task"\n', ("could not parse URDF",), {"avoid": ("empty",)}),
        ("truncated", ARM[: len(ARM) // 2], ("could not parse URDF",)),
        ("only-a-declaration", '<?xml version="1.0"?>', ("could not parse URDF",)),
        ("only-a-comment", "<!-- a robot -->", ("could not parse URDF",)),
        ("no-links", '<robot name="r"></robot>', ("link",)),
        ("nul-byte", edit(ARM, '<link name="a"/>', '<link name="a"/>\x00'),
         ("could not parse URDF",)),
        ("not-utf8", ARM.encode().replace(b'name="a"', b'name="\xff"'), ("UTF-8",)),
        ("latin1-declared", b'<?xml version="1.0" encoding="ISO-8859-1"?>'
         + ARM.encode().replace(b'name="a"', b'name="\xe9"'), ("UTF-8",)),
        ("two-roots", _robot(_joint("j", "fixed", "a", "b")), ("root",)),
        ("cycle", _robot(_joint("j", "fixed", "a", "b") + _joint("k", "fixed", "b", "c")
                         + _joint("m", "fixed", "c", "b")), ("b",)),
        ("cycle-off-the-root", _robot(_joint("k", "fixed", "b", "c")
                                      + _joint("m", "fixed", "c", "b")), ("b, c",)),
        ("self-loop", _robot(_joint("j", "fixed", "a", "b") + _joint("k", "fixed", "c", "c")),
         ("c",)),
        ("link-with-two-parents", _robot(_joint("j", "fixed", "a", "c")
                                         + _joint("k", "fixed", "b", "c")), ("c",)),
        ("mimic-of-an-unknown-joint",
         _robot(_joint("j", "continuous", "a", "b", '<mimic joint="zz"/>')
                + _joint("k", "fixed", "b", "c")), ("zz",)),
        ("entity-expansion",
         ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;'
          '&a;&a;&a;&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]>'
          '<robot name="&c;"><link name="a"/></robot>'), ("could not parse URDF",)),
        ("external-entity",
         ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
          '<robot name="&x;"><link name="a"/></robot>'), ("could not parse URDF",)),
        ("binary", bytes(range(256)) * 4, ("could not parse URDF",)),
    ]:
        bad(label, document, words, f"a URDF document: {label.replace('-', ' ')}",
            **(options[0] if options else {}))
    # TinyXML parses nested elements recursively, in time that grows faster than the square of
    # the depth (by hand: 10,000 levels 4 s, 30,000 levels 84 s; 40,000 levels overflow the
    # main thread's 8 MiB stack, SIGSEGV after 60 s). A 220 kB document is given 5 s here.
    bad("deeply-nested-elements", _nested(20000), ("could not parse URDF",),
        "a URDF whose link holds 20,000 nested elements (220 kB), given 5 s", timeout=5.0)
    # The same recursion in a thread with a 1 MiB stack (macOS gives threads 512 kiB, musl
    # 128 kiB): 5,000 levels, 55 kB.
    corpus.api(URDF, "urdf-nested-elements-in-a-thread",
               lambda folder: in_thread(lambda: pi2kcca.RobotModel.from_urdf_string(
                   _nested(5000)), stack=1 << 20),
               "a URDF whose link holds 5,000 nested elements (55 kB), parsed in a thread "
               "with a 1 MiB stack", ("could not parse URDF",))
    bad("none", None, ("from_urdf_string",), "from_urdf_string(None)")
    bad("number", 5, ("from_urdf_string",), "from_urdf_string(5)")

    # Chains of the arm, and of robots with joints a chain cannot hold.
    arm = lambda: pi2kcca.RobotModel.from_urdf_string(ARM)
    scara = lambda: pi2kcca.RobotModel.builtin("scara")
    for label, call, words in [
        ("unknown-tip", lambda: pi2kcca.KinematicChain(arm(), "a", "gripper"), ("'gripper'",)),
        ("unknown-base", lambda: pi2kcca.KinematicChain(arm(), "world", "c"), ("'world'",)),
        ("tip-above-base", lambda: pi2kcca.KinematicChain(arm(), "c", "a"), ("'a'", "'c'")),
        ("base-is-tip", lambda: pi2kcca.KinematicChain(arm(), "b", "b"), ("no joint",)),
        ("empty-tip", lambda: pi2kcca.KinematicChain(arm(), "a", ""), ("tip link ''",)),
        ("tip-none", lambda: pi2kcca.KinematicChain(arm(), "a", None), ("tip_link",)),
        ("robot-none", lambda: pi2kcca.KinematicChain(None, "a", "c"), ("robot",)),
        ("robot-is-a-string", lambda: pi2kcca.KinematicChain(ARM, "a", "c"), ("robot",)),
        ("fixed-unknown-joint", lambda: pi2kcca.KinematicChain(arm(), "a", "c", {"j9": 0.0}),
         ("'j9'",)),
        ("fixed-joint-off-the-chain",
         lambda: pi2kcca.KinematicChain(arm(), "a", "b", {"j2": 0.0}), ("'j2'",)),
        ("fixed-nan", lambda: pi2kcca.KinematicChain(arm(), "a", "c", {"j1": NAN}), ("j1",)),
        ("fixed-inf", lambda: pi2kcca.KinematicChain(arm(), "a", "c", {"j1": INF}), ("j1",)),
        ("fixed-outside-limits", lambda: pi2kcca.KinematicChain(arm(), "a", "c", {"j1": 2.0}),
         ("j1", "limits")),
        ("fixed-text", lambda: pi2kcca.KinematicChain(arm(), "a", "c", {"j1": "0"}),
         ("fixed_joints",)),
        ("fixed-a-list", lambda: pi2kcca.KinematicChain(arm(), "a", "c", [("j1", 0.0)]),
         ("fixed_joints",)),
        ("every-joint-fixed",
         lambda: pi2kcca.KinematicChain(arm(), "a", "c", {"j1": 0.0, "j2": 0.0}), ("no joint",)),
        ("scara-fixed-outside-limits",
         lambda: pi2kcca.KinematicChain(scara(), "base_link", "tool", {"q4": 0.5}), ("q4",)),
        ("floating-joint-on-the-chain",
         lambda: chain_of(_robot(_joint("j", "floating", "a", "b")
                                 + _joint("k", "continuous", "b", "c"))), ("'j'", "floating")),
        ("planar-joint-on-the-chain",
         lambda: chain_of(_robot(_joint("j", "planar", "a", "b", LIMIT)
                                 + _joint("k", "continuous", "b", "c"))), ("'j'", "planar")),
        ("mimic-joint-on-the-chain",
         lambda: chain_of(_robot(_joint("j", "continuous", "a", "b")
                                 + _joint("k", "continuous", "b", "c", '<mimic joint="j"/>'))),
         ("'k'", "mimic")),
        ("only-fixed-joints",
         lambda: chain_of(_robot(_joint("j", "fixed", "a", "b")
                                 + _joint("k", "fixed", "b", "c"))), ("no joint",)),
        ("unknown-builtin", lambda: pi2kcca.RobotModel.builtin("puma"), ("'puma'",)),
        ("empty-builtin", lambda: pi2kcca.RobotModel.builtin(""), ("''",)),
        ("builtin-none", lambda: pi2kcca.RobotModel.builtin(None), ("builtin",)),
        ("builtin-urdf-unknown", lambda: pi2kcca.builtin_robot_urdf("puma"), ("'puma'",)),
        ("joint-unknown", lambda: arm().joint("j9"), ("'j9'",)),
        ("joint-to-unknown-link", lambda: arm().joint_to("z"), ("'z'",)),
        ("joint-to-the-root", lambda: arm().joint_to("a"), ("'a'", "root")),
        ("parent-of-unknown-link", lambda: arm().parent_link("z"), ("'z'",)),
    ]:
        corpus.api(URDF, f"urdf-{label}", lambda folder, c=call: c(), f"a chain: {label}", words)

    # Files.
    for label, make, words, *avoid in [
        ("missing", lambda f: f / "missing.urdf", ("missing.urdf",)),
        ("directory", lambda f: f, ("directory",)),
        ("empty", lambda f: write(f, "r.urdf", ""), ("r.urdf", "empty")),
        ("not-utf8", lambda f: write(f, "r.urdf", ARM.encode().replace(b"arm", b"\xff\xfe")),
         ("r.urdf", "UTF-8")),
        ("a-task-file", lambda f: write(f, "r.urdf", preset_text("scara-one-via")), ("r.urdf",),
         ("empty",)),
        ("nul-in-path", lambda f: str(f / "r\x00.urdf"), ("r",)),
        ("path-through-a-file", lambda f: write(f, "r.urdf", ARM) / "r.urdf", ("r.urdf",)),
    ]:
        corpus.api(URDF, f"urdf-file-{label}",
                   lambda folder, m=make: pi2kcca.RobotModel.from_urdf_file(m(folder)),
                   f"from_urdf_file: {label}", words, errors=FILE_ERRORS,
                   avoid=avoid[0] if avoid else ())

    # Controls.
    for label, call in [
        ("the-arm", lambda f: chain_of(ARM)),
        ("the-arm-from-a-file", lambda f: pi2kcca.RobotModel.from_urdf_file(
            write(f, "arm.urdf", ARM))),
        ("the-arm-as-bytes", lambda f: pi2kcca.RobotModel.from_urdf_string(ARM.encode())),
        ("continuous-joints", lambda f: chain_of(_robot(_joint("j", "continuous", "a", "b")
                                                        + _joint("k", "continuous", "b", "c")))),
        ("one-joint-fixed", lambda f: chain_of(ARM, fixed={"j1": 0.5})),
        ("a-utf8-name", lambda f: pi2kcca.RobotModel.from_urdf_string(
            edit(ARM, 'name="arm"', 'name="bras-\u00e9"'))),
        ("the-builtin-sawyer", lambda f: pi2kcca.KinematicChain(
            pi2kcca.RobotModel.builtin("sawyer"), "base", "right_hand")),
        ("a-byte-order-mark", lambda f: pi2kcca.RobotModel.from_urdf_string("\ufeff" + ARM)),
    ]:
        corpus.control(URDF, f"urdf-control-{label}", call, f"a valid URDF: {label}")
