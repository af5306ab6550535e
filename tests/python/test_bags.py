"""Demonstrations from ROS bags (issue 15, item 4): pi2kcca.load_demonstration_bag and
`pi2kcca fit --bag`. Every bag here is written by rosbags' own writers (ROS 1 .bag, ROS 2
sqlite3 and mcap), with the real sensor_msgs/JointState definitions of ROS 1 Noetic and ROS 2
Humble; nothing is mocked.

What a read must give is computed independently of the reader: the samples the test wrote, in
the order and on the clock it chose, resampled by pi2kcca.resample_demonstration (the reader
must hand it exactly these, so the comparison is exact), and the closed-form minimum-jerk
movement the samples come from (the spline's error at 100 Hz, < 1e-6 rad).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

import pi2kcca

KINDS = ["ros1", "ros2-sqlite3", "ros2-mcap"]
JOINT_STATE = "sensor_msgs/msg/JointState"
TYPESTORES = {"ros1": get_typestore(Stores.ROS1_NOETIC), "ros2": get_typestore(Stores.ROS2_HUMBLE)}
T0 = 1_700_000_000 * 10**9  # header stamps of a real clock (ns): large, as recorded ones are
START, END = np.array([0.0, 0.0, 0.0]), np.array([0.7068, 1.1796, 0.0])  # scara-one-via's
NAMES = ["q1", "q2", "q3"]


def minimum_jerk(t, duration=2.0):
    """The closed form, (len(t), 3): q(s) = q0 + (10 s^3 - 15 s^4 + 6 s^5) (q1 - q0)."""
    s = np.clip(np.asarray(t) / duration, 0.0, 1.0)[:, None]
    return START + (10 * s**3 - 15 * s**4 + 6 * s**5) * (END - START)


def joint_state(store, stamp_ns, names, positions, velocities=()):
    types = store.types
    header = {"stamp": types["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9,
                                                            nanosec=stamp_ns % 10**9),
              "frame_id": ""}
    if "seq" in types["std_msgs/msg/Header"].__dataclass_fields__:  # ROS 1's header
        header["seq"] = 0
    return types[JOINT_STATE](header=types["std_msgs/msg/Header"](**header), name=list(names),
                              position=np.array(positions, dtype=float),
                              velocity=np.array(velocities, dtype=float),
                              effort=np.array([], dtype=float))


def write_bag(folder: Path, kind: str, messages, topic="/joint_states", others=()) -> Path:
    """A bag of `kind` with one JointState topic: messages are (receive ns, header stamp ns,
    names, positions[, velocities]), written in this order; others are (topic, msgtype,
    message) written after them."""
    ros = kind.split("-")[0]
    store = TYPESTORES[ros]
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / ("demo.bag" if ros == "ros1" else f"demo-{kind}")
    if ros == "ros1":
        writer = Writer1(path)
        serialize = store.serialize_ros1
    else:
        plugin = StoragePlugin.MCAP if kind.endswith("mcap") else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
        serialize = store.serialize_cdr
    with writer:
        connection = writer.add_connection(topic, JOINT_STATE, typestore=store)
        for received, stamp, names, positions, *velocities in messages:
            writer.write(connection, received, serialize(
                joint_state(store, stamp, names, positions, *velocities), JOINT_STATE))
        for name, msgtype, message in others:
            other = writer.add_connection(name, msgtype, typestore=store)
            writer.write(other, T0, serialize(message, msgtype))
    return path


def recording(duration=2.0, rate=100.0, jitter=0.0, seed=0):
    """Sample times (s, from 0) of a recording at `rate` Hz, each moved by up to `jitter` of a
    period (a driver's timing), and the minimum-jerk positions at them."""
    n = round(duration * rate)
    t = np.arange(n + 1) / rate
    t[1:-1] += np.random.default_rng(seed).uniform(-jitter, jitter, n - 1) / rate
    return t, minimum_jerk(t, duration)


def messages_of(t, q, names=NAMES, order=None, extra=None, delay_ns=3_000_000):
    """JointState messages of samples (t, q): stamped T0 + t, received delay_ns later; each
    message lists the joints in `order` (names by default) plus the `extra` joints."""
    out = []
    for ti, qi in zip(t, q):
        stamp = T0 + round(ti * 1e9)
        listed = dict(zip(names, qi))
        listed.update(extra or {})
        keys = order or list(listed)
        out.append((stamp + delay_ns, stamp, keys, [listed[k] for k in keys]))
    return out


def expected(t, q, dt=0.01, names=NAMES):
    """The samples (t, q) resampled, with t as the stamps give it: whole ns after the first."""
    ns = np.array([round(x * 1e9) for x in t], dtype=np.int64)
    return pi2kcca.resample_demonstration((ns - ns[0]) * 1e-9, q, dt, names)


def assert_same(demo, reference):
    assert demo.joint_names == reference.joint_names
    assert demo.grid.dt == reference.grid.dt and demo.n_steps == reference.n_steps
    np.testing.assert_array_equal(demo.positions, reference.positions)
    np.testing.assert_array_equal(demo.velocities, reference.velocities)
    np.testing.assert_array_equal(demo.accelerations, reference.accelerations)


# --- what a bag gives ---------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_a_recording_reads_back_in_the_order_of_joint_names(tmp_path, kind):
    # Messages list the joints in another order and carry two joints more (a gripper's).
    t, q = recording(jitter=0.3)
    order = ["finger", "q3", "q1", "wrist", "q2"]
    bag = write_bag(tmp_path, kind, messages_of(t, q, order=order,
                                                extra={"finger": 0.02, "wrist": -1.0}))
    demo = pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01)
    assert_same(demo, expected(t, q))
    assert demo.grid.duration == pytest.approx(2.0) and demo.n_steps == 201
    # And it is the movement that was recorded: the closed form, to the spline's error.
    np.testing.assert_allclose(demo.positions, minimum_jerk(demo.grid.times), rtol=0,
                               atol=1e-6)
    # Another order of joint_names gives the columns in that order.
    swapped = pi2kcca.load_demonstration_bag(bag, "/joint_states", ["q2", "q1"], 0.01)
    assert swapped.joint_names == ["q2", "q1"]
    np.testing.assert_array_equal(swapped.positions, demo.positions[:, [1, 0]])


def test_a_ros2_bag_reads_from_its_folder_or_its_storage_file(tmp_path):
    t, q = recording()
    for kind, suffix in [("ros2-sqlite3", ".db3"), ("ros2-mcap", ".mcap")]:
        folder = write_bag(tmp_path, kind, messages_of(t, q))
        (storage,) = folder.glob(f"*{suffix}")
        assert_same(pi2kcca.load_demonstration_bag(storage, "/joint_states", NAMES, 0.01),
                    pi2kcca.load_demonstration_bag(folder, "/joint_states", NAMES, 0.01))


@pytest.mark.parametrize("kind", ["ros1", "ros2-mcap"])
def test_header_stamps_are_the_clock_unless_receive_is_asked_for(tmp_path, kind):
    # Measured on a regular 100 Hz clock, delivered with a varying delay: the header stamps
    # are when the joints were where the message says.
    t, q = recording()
    delays = np.random.default_rng(1).uniform(1e6, 8e6, len(t)).astype(np.int64)
    messages = [(stamp + int(delay), stamp, names, positions)
                for (_, stamp, names, positions), delay in zip(messages_of(t, q), delays)]
    bag = write_bag(tmp_path, kind, messages)
    assert_same(pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01),
                expected(t, q))
    received = np.array([m[0] for m in messages])
    assert_same(pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01,
                                               stamps="receive"),
                expected((received - received[0]) * 1e-9, q))


def test_out_of_order_stamps_are_put_in_time_order(tmp_path):
    # Two publishers' messages reach the bag out of their stamps' order.
    t, q = recording()
    messages = messages_of(t, q)
    for i in range(1, len(messages) - 1, 7):
        messages[i], messages[i + 1] = messages[i + 1], messages[i]
    messages = [(T0 + 10**6 * n, stamp, names, pos)  # received in the order written
                for n, (_, stamp, names, pos) in enumerate(messages)]
    bag = write_bag(tmp_path, "ros2-sqlite3", messages)
    assert_same(pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01),
                expected(t, q))


def test_a_repeated_message_is_dropped_and_a_contradicting_one_refused(tmp_path):
    t, q = recording()
    messages = messages_of(t, q)
    repeated = messages[:50] + [messages[49]] + messages[50:]
    bag = write_bag(tmp_path / "a", "ros1", repeated)
    assert_same(pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01),
                expected(t, q))
    received, stamp, names, positions = messages[49]
    other = (received, stamp, names, [positions[0], positions[1] + 0.1, positions[2]])
    bag = write_bag(tmp_path / "b", "ros1", messages[:50] + [other] + messages[50:])
    with pytest.raises(ValueError, match=r"same stamp 1700000000\.490000000 s but joint q2"):
        pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01)


@pytest.mark.parametrize("kind", KINDS)
def test_a_window_cuts_the_movement_out_of_a_longer_recording(tmp_path, kind):
    # 1 s still at the start, the 2 s movement, 1.5 s still at the end.
    t, q = recording()
    t_all = np.concatenate([np.arange(100) / 100, 1 + t, 3 + np.arange(1, 151) / 100])
    q_all = np.vstack([np.repeat(q[:1], 100, 0), q, np.repeat(q[-1:], 150, 0)])
    bag = write_bag(tmp_path, kind, messages_of(t_all, q_all))
    whole = pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01)
    assert whole.grid.duration == pytest.approx(4.5)
    demo = pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01, start_time=1.0,
                                          end_time=3.0)
    assert_same(demo, expected(t, q))
    # Only a start, or only an end.
    assert pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01,
                                          start_time=1.0).grid.duration == pytest.approx(3.5)
    assert pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01,
                                          end_time=3.0).grid.duration == pytest.approx(3.0)


def test_velocities_in_the_messages_are_not_used(tmp_path):
    # Missing (the usual for position-controlled arms), or wrong: the demonstration's
    # velocities are the spline's through the positions either way, as for a CSV.
    t, q = recording()
    with_none = messages_of(t, q)
    wrong = [(*m, [99.0, -99.0, 1e6]) for m in with_none]
    one = pi2kcca.load_demonstration_bag(write_bag(tmp_path / "a", "ros1", with_none),
                                         "/joint_states", NAMES, 0.01)
    other = pi2kcca.load_demonstration_bag(write_bag(tmp_path / "b", "ros1", wrong),
                                           "/joint_states", NAMES, 0.01)
    assert_same(one, other)
    # Halfway, the closed form's speed is 1.875 (q1 - q0) / duration.
    np.testing.assert_allclose(one.velocities[100], 1.875 / 2.0 * (END - START), atol=1e-5)


def test_messages_of_other_joints_on_the_topic_are_skipped(tmp_path):
    # A gripper driver publishing its own JointState on /joint_states between the arm's.
    t, q = recording()
    messages = []
    for m in messages_of(t, q):
        messages += [m, (m[0] + 1000, m[1] + 1000, ["finger_left", "finger_right"], [0.0, 0.0])]
    bag = write_bag(tmp_path, "ros2-mcap", messages)
    assert_same(pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01),
                expected(t, q))


def test_the_fitted_dmp_is_the_one_of_the_same_samples(tmp_path):
    # Fitting stays the core's: the same DMP as from the recording's samples directly.
    t, q = recording(jitter=0.2)
    demo = pi2kcca.load_demonstration_bag(write_bag(tmp_path, "ros1", messages_of(t, q)),
                                          "/joint_states", NAMES, 0.01)
    np.testing.assert_array_equal(pi2kcca.fit_dmp(demo, n_basis=15).weights,
                                  pi2kcca.fit_dmp(expected(t, q), n_basis=15).weights)


# --- what a bag is refused for ------------------------------------------------------------


def refused(bag, match, topic="/joint_states", names=NAMES, dt=0.01, **options):
    with pytest.raises(ValueError, match=match):
        pi2kcca.load_demonstration_bag(bag, topic, names, dt, **options)


@pytest.fixture
def bags(tmp_path):
    """A good bag of each kind (with a String topic beside the joint states)."""
    t, q = recording()
    store = TYPESTORES
    out = {}
    for kind in KINDS:
        string = store[kind.split("-")[0]].types["std_msgs/msg/String"](data="hello")
        out[kind] = write_bag(tmp_path / kind, kind, messages_of(t, q),
                              others=[("/chatter", "std_msgs/msg/String", string)])
    return out


@pytest.mark.parametrize("kind", KINDS)
def test_a_wrong_topic_lists_the_topics_the_bag_has(bags, kind):
    refused(bags[kind], r"has no topic '/joint_state'; its topics: /chatter "
            r"\(std_msgs/msg/String, 1 messages\), /joint_states "
            r"\(sensor_msgs/msg/JointState, 201 messages\)$", topic="/joint_state")


@pytest.mark.parametrize("kind", KINDS)
def test_a_topic_of_another_type_is_refused(bags, kind):
    refused(bags[kind], r"topic /chatter carries std_msgs/msg/String, expected "
            r"sensor_msgs/msg/JointState", topic="/chatter")


@pytest.mark.parametrize("kind", KINDS)
def test_missing_joints_are_named(bags, kind):
    refused(bags[kind], r"no message names the joints elbow, wrist; its messages name q1, q2, "
            r"q3$", names=["elbow", "wrist"])
    refused(bags[kind], r"message 1 lacks the joints q4 \(it names q1, q2, q3\)",
            names=["q1", "q4"])


def test_fewer_than_two_messages_are_refused(tmp_path):
    t, q = recording()
    refused(write_bag(tmp_path / "a", "ros1", messages_of(t, q)[:1]),
            r"at least 2 messages, got 1$")
    refused(write_bag(tmp_path / "b", "ros2-sqlite3", []), r"has no messages")
    bag = write_bag(tmp_path / "c", "ros2-mcap", messages_of(t, q))
    refused(bag, r"at least 2 messages, got 1 in the window", start_time=2.0)
    refused(bag, r"at least 2 messages, got 1 in the window", start_time=0.5, end_time=0.505)


@pytest.mark.parametrize("kind", KINDS)
def test_a_window_the_bag_does_not_cover_is_refused(bags, kind):
    span = r"its joint states span 0 to 2 s \(seconds after the first one, 201 messages\)"
    refused(bags[kind], r"the window ends at 2\.5 s, after the recording's end; " + span,
            end_time=2.5)
    refused(bags[kind], r"the window starts at 3 s, after the recording's end", start_time=3)
    with pytest.raises(ValueError, match=r"start_time must be >= 0 s"):
        pi2kcca.load_demonstration_bag(bags[kind], "/joint_states", NAMES, 0.01,
                                       start_time=-1)
    with pytest.raises(ValueError, match=r"end_time 1 s must be after start_time 1.5 s"):
        pi2kcca.load_demonstration_bag(bags[kind], "/joint_states", NAMES, 0.01,
                                       start_time=1.5, end_time=1)


@pytest.mark.parametrize("kind", KINDS)
def test_non_finite_positions_are_refused(tmp_path, kind):
    t, q = recording()
    q[120, 1] = np.nan
    q[150, 2] = np.inf
    bag = write_bag(tmp_path, kind, messages_of(t, q))
    refused(bag, r"joint q2 has the position nan at t = 1\.2 s; expected finite positions "
            r"\(2 are not\)")
    # Outside the window they do not matter.
    assert pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01,
                                          end_time=1.1).n_steps == 111


def test_malformed_messages_are_refused(tmp_path):
    t, q = recording()
    messages = messages_of(t, q)
    received, stamp, names, positions = messages[3]
    refused(write_bag(tmp_path / "a", "ros1", messages[:3] + [(received, stamp, names, [])]),
            r"message 4 names 3 joints but carries 0 positions; expected one per joint")
    first = (messages[0][0] - 1000, 0, names, positions)  # recorded first, its stamp unset
    refused(write_bag(tmp_path / "b", "ros1", [first] + messages),
            r"message 1 has the header stamp 0 \(never set by its publisher\); use the time "
            r"the bag received it")
    twice = (messages[0][0] - 1000, stamp, [*names, "q1"], [*positions, 0.0])
    refused(write_bag(tmp_path / "c", "ros1", [twice] + messages),
            r"message 1 names the joints q1 more than once")
    # An unset header stamp is no problem on the bag's clock.
    unset = [(r, 0, n, p) for r, _, n, p in messages]
    bag = write_bag(tmp_path / "d", "ros2-sqlite3", unset)
    assert_same(pi2kcca.load_demonstration_bag(bag, "/joint_states", NAMES, 0.01,
                                               stamps="receive"), expected(t, q))


def test_a_path_that_is_not_a_bag_is_refused(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a bag\n")
    fake = tmp_path / "fake.bag"
    fake.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)))
    empty = tmp_path / "empty"
    empty.mkdir()
    csv = tmp_path / "demo.db3"
    csv.write_text("t,q1\n0,0\n1,1\n")
    for path in [text, fake, empty, csv]:
        with pytest.raises(ValueError, match=rf"'{path}' cannot be read as a ROS bag "
                           r"\(expected a ROS 1 \.bag file, or a ROS 2 bag folder"):
            pi2kcca.load_demonstration_bag(path, "/joint_states", NAMES, 0.01)
    with pytest.raises(FileNotFoundError, match=r"no ROS bag at '.*none\.bag': no such file"):
        pi2kcca.load_demonstration_bag(tmp_path / "none.bag", "/joint_states", NAMES, 0.01)


def test_bad_arguments_are_refused_before_the_bag_is_opened(tmp_path):
    bag = tmp_path / "never-read.bag"
    for kwargs, match in [
        ({"topic": ""}, r"topic must be a topic's name"),
        ({"joint_names": []}, r"joint_names must be one or more joint names, got \[\]"),
        ({"joint_names": ["q1", ""]}, r"joint_names must be one or more joint names"),
        ({"joint_names": ["q1", "q1"]},
         r"the joints q1 are asked for more than once \(joint names q1, q1\)"),
        ({"stamps": "bag"}, r"stamps must be 'header' or 'receive', got 'bag'"),
        ({"start_time": float("nan")}, r"start_time must be a finite number of seconds"),
        ({"end_time": float("inf")}, r"end_time must be a finite number of seconds"),
    ]:
        arguments = {"topic": "/joint_states", "joint_names": NAMES, **kwargs}
        with pytest.raises(ValueError, match=match):
            pi2kcca.load_demonstration_bag(bag, arguments.pop("topic"),
                                           arguments.pop("joint_names"), 0.01, **arguments)
    with pytest.raises(TypeError, match=r"got the string 'q1,q2'"):
        pi2kcca.load_demonstration_bag(bag, "/joint_states", "q1,q2", 0.01)


def test_a_bad_dt_names_the_bag(bags):
    refused(bags["ros1"], r"demo\.bag topic /joint_states: dt must be > 0 s, got 0", dt=0)
    refused(bags["ros1"], r"demo\.bag topic /joint_states: .*lasts 2 s, shorter than dt = 3 s",
            dt=3.0)


# --- the command line ---------------------------------------------------------------------


def test_fit_bag_fits_the_recording_checked_against_a_task(bags, cli):
    status, out, err = cli(["fit", "--bag", str(bags["ros2-mcap"]), "--task",
                                "scara-one-via", "--n-basis", "20"])
    assert (status, err) == (0, "")
    assert f"fitted to the bag {bags['ros2-mcap']} (/joint_states), dt = 0.01 s, N = 201" in out
    assert "q1: RMS error" in out and "joints and position limits match" in out


def test_fit_bag_with_joints_a_window_and_receive_stamps(tmp_path, cli):
    t, q = recording()
    t_all = np.concatenate([t, 2 + np.arange(1, 101) / 100])
    q_all = np.vstack([q, np.repeat(q[-1:], 100, 0)])
    bag = write_bag(tmp_path, "ros1", messages_of(t_all, q_all, extra={"finger": 0.0}),
                    topic="/arm/joint_states")
    save = tmp_path / "dmp.json"
    status, out, err = cli(["fit", "--bag", str(bag), "--topic", "/arm/joint_states",
                                "--joints", "q1,q2", "--end-time", "2", "--stamps", "receive",
                                "--save", str(save)])
    assert (status, err) == (0, "")
    assert "(/arm/joint_states from 0 s to 2 s), dt = 0.01 s, N = 201" in out
    assert pi2kcca.load_dmp_joint_names(str(save)) == ["q1", "q2"]


@pytest.mark.parametrize("argv, words", [
    (["--joints", "q1", "--topic", "/x"], "'/x'; its topics: /chatter"),
    (["--joints", "q1", "--topic", "/chatter"], "carries std_msgs/msg/String"),
    (["--joints", "a,b"], "no message names the joints a, b"),
    (["--joints", "q1,,q2"], "--joints expects joint names separated by commas"),
    (["--joints", "q2,q1,q3", "--task", "scara-one-via"], "names the joints q2, q1, q3, but"),
    ([], "--bag needs the joints to read"),
    (["--joints", "q1", "--end-time", "9"], "the window ends at 9 s"),
    (["--joints", "q1", "--start-time", "nan"], "--start-time: expected a finite number"),
    (["--joints", "q1", "--start-time", "x"], "--start-time: expected a number"),
    (["--joints", "q1", "--stamps", "bag"], "--stamps: invalid choice"),
    (["--joints", "q1", "--start", "0"], "--start describes another demonstration"),
    (["--joints", "q1", "--csv", "d.csv"], "--csv describes another demonstration"),
])
def test_fit_bag_refusals_are_one_line(bags, cli, argv, words):
    status, out, err = cli(["fit", "--bag", str(bags["ros1"]), *argv])
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and words in err and "Traceback" not in err, err


@pytest.mark.parametrize("flag", [["--topic", "/js"], ["--joints", "q1"],
                                  ["--start-time", "1"], ["--end-time", "1"],
                                  ["--stamps", "header"]])
def test_bag_flags_without_bag_are_refused(cli, flag):
    status, out, err = cli(["fit", *flag])
    assert status == 2 and f"{flag[0]} needs --bag" in err and err.count("\n") == 1


def test_fit_bag_without_rosbags_says_what_to_install(bags):
    # A fresh interpreter in which `import rosbags` fails, as where it is not installed. It
    # inherits this one's environment, so that it imports the same pi2kcca (in CI the
    # installed one: the source tree has no compiled module there).
    code = ("import sys; sys.modules['rosbags'] = None\n"
            "from pi2kcca.cli import main\n"
            f"sys.exit(main(['fit', '--bag', {str(bags['ros1'])!r}, '--joints', 'q1']))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == ("pi2kcca: error: --bag: reading ROS bags needs the rosbags package: "
                           "pip install 'pi2kcca[ros]' (or: pip install rosbags)\n")
    # ... and the rest of the package works without it.
    code = ("import sys; sys.modules['rosbags'] = None\nimport pi2kcca\n"
            "print(pi2kcca.fit_dmp(pi2kcca.minimum_jerk([0], [1], pi2kcca.TimeGrid(1, 0.01)))"
            ".n_basis)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert (done.returncode, done.stdout) == (0, "10\n"), done.stderr
