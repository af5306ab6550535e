"""Demonstrations from ROS bags: the sensor_msgs/JointState messages of one topic of a ROS 1 bag
(.bag) or a ROS 2 bag (a folder with metadata.yaml, or its .db3 or .mcap file), read with the
rosbags package (pure Python, no ROS install), then resampled to dt by the core's
``resample_demonstration``, as a CSV recording is. docs/demonstrations.md states the choices
(joint order, time stamps, duplicates, the window, velocities).

rosbags is an optional dependency (``pip install 'pi2kcca[ros]'``): it is imported when a bag is
read, so that ``import pi2kcca`` works without it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pi2kcca._core import Demonstration, resample_demonstration

JOINT_STATE = "sensor_msgs/msg/JointState"  # rosbags' name for it, in ROS 1 bags too
INSTALL = "pip install 'pi2kcca[ros]' (or: pip install rosbags)"
STAMPS = ("header", "receive")

# Stamps this close (in seconds) to a window's edge count as on it: a window typed in seconds
# with a few decimals should take the message stamped at that time, whatever its last bits.
_EDGE = 1e-9


class _Refusal(ValueError):
    """A bag's content refused here (rather than an error of rosbags' while reading it)."""


def load_demonstration_bag(
    path: str | os.PathLike[str],
    topic: str,
    joint_names: Sequence[str],
    dt: float,
    *,
    start_time: float | None = None,
    end_time: float | None = None,
    stamps: str = "header",
) -> Demonstration:
    """The joint positions of `topic`'s sensor_msgs/JointState messages as a Demonstration
    resampled to `dt` s, with one column per name of `joint_names`, in that order.

    Times are seconds after the first message on the topic that names the joints, by the
    messages' header stamps (`stamps="header"`, when the joints were measured) or by the time
    the bag recorded them (`stamps="receive"`). `start_time` and `end_time` (s, on that clock)
    cut the movement out of a longer recording: the messages stamped inside [start, end].

    Raises ImportError naming the package to install without rosbags, FileNotFoundError for a
    missing path, and ValueError naming the bad value for everything else.
    """
    names = _check_arguments(topic, joint_names, start_time, end_time, stamps)
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as error:
        raise ImportError(f"reading ROS bags needs the rosbags package: {INSTALL}") from error

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no ROS bag at '{path}': no such file or folder")
    where = f"{path} topic {topic}"
    # A ROS 2 bag may come without message definitions (older sqlite3 bags); JointState is the
    # same in every distribution, so Humble's definitions read it. ROS 1 bags carry their own.
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([path], default_typestore=typestore)
        reader.open()
    except Exception as error:  # noqa: BLE001 - whatever rosbags finds wrong in the file
        raise ValueError(f"'{path}' cannot be read as a ROS bag (expected a ROS 1 .bag file, "
                         "or a ROS 2 bag folder with metadata.yaml, or its .db3 or .mcap file): "
                         f"{_reason(error)}") from None
    try:
        _check_topic(reader.topics, topic, path)
        connections = [c for c in reader.connections if c.topic == topic]
        times, positions = _read(reader, connections, names, stamps, where)
    except _Refusal:
        raise
    except Exception as error:  # noqa: BLE001 - a damaged chunk or message, found by rosbags
        raise ValueError(f"{where}: rosbags cannot read the bag's messages "
                         f"({_reason(error)})") from None
    finally:
        reader.close()

    times, positions = _sorted_without_duplicates(times, positions, names, where)
    # Differences of integer ns first: a stamp of today's clock (1.7e18 ns) as a double in s
    # would keep only about 0.2 us.
    first, last = _window((times - times[0]) * 1e-9, start_time, end_time, where)
    times, positions = times[first:last], positions[first:last]
    seconds = (times - times[0]) * 1e-9 if len(times) else times * 1e-9
    if len(seconds) < 2:
        raise ValueError(f"{where}: a demonstration needs at least 2 messages, got "
                         f"{len(seconds)}" + ("" if start_time is None and end_time is None
                                              else " in the window"))
    bad = np.argwhere(~np.isfinite(positions))
    if bad.size:
        n, d = bad[0]
        raise ValueError(f"{where}: joint {names[d]} has the position {positions[n, d]} at "
                         f"t = {seconds[n]:.6g} s; expected finite positions ({len(bad)} "
                         "are not)")
    try:
        return resample_demonstration(seconds, positions, dt, names)
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from None


def _reason(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text[:200]}" if text else type(error).__name__


def _check_arguments(topic, joint_names, start_time, end_time, stamps) -> list[str]:
    if not isinstance(topic, str) or not topic:
        raise ValueError(f"topic must be a topic's name such as '/joint_states', got {topic!r}")
    if isinstance(joint_names, str):  # one string is not a list of names (its letters)
        raise TypeError(f"joint_names must be a list of joint names, got the string "
                         f"{joint_names!r}")
    names = list(joint_names)
    if not names or not all(isinstance(n, str) and n for n in names):
        raise ValueError(f"joint_names must be one or more joint names, got {names!r}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"the joints {', '.join(twice)} are asked for more than once "
                         f"(joint names {', '.join(names)})")
    if stamps not in STAMPS:
        raise ValueError(f"stamps must be 'header' or 'receive', got {stamps!r}")
    for name, value in (("start_time", start_time), ("end_time", end_time)):
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ValueError(f"{name} must be a finite number of seconds or None, got {value!r}")
    if start_time is not None and start_time < 0:
        raise ValueError(f"start_time must be >= 0 s (seconds after the first message), got "
                         f"{start_time:g}")
    if start_time is not None and end_time is not None and end_time <= start_time:
        raise ValueError(f"end_time {end_time:g} s must be after start_time {start_time:g} s")
    return names


def _check_topic(topics, topic: str, path: Path) -> None:
    if topic not in topics:
        have = ", ".join(f"{name} ({info.msgtype}, {info.msgcount} messages)"
                         for name, info in topics.items())
        raise _Refusal(f"{path} has no topic '{topic}'; "
                         + (f"its topics: {have}" if have else "it has no topics"))
    msgtype = topics[topic].msgtype
    if msgtype != JOINT_STATE:
        raise _Refusal(f"{path} topic {topic} carries {msgtype or 'messages of several types'}"
                         f", expected {JOINT_STATE}")


def _read(reader, connections, names: list[str], stamps: str, where: str):
    """(stamps in ns (S,), positions (S, D)) of the messages that name the joints, in bag order.
    A message that names none of them is skipped (another publisher on the topic, such as a
    gripper's); one that names some of them only is an error."""
    times: list[int] = []
    rows: list[np.ndarray] = []
    # The columns of `names` in a message's list of joints, worked out once per list: a
    # publisher sends the same list every time, and rosbags' decoding is slow enough already.
    columns: dict[tuple[str, ...], np.ndarray | None] = {}
    count = 0
    for count, (connection, received, raw) in enumerate(
            reader.messages(connections=connections), start=1):
        message = reader.deserialize(raw, connection.msgtype)
        listed = tuple(message.name)
        if listed not in columns:
            columns[listed] = _columns(listed, names, f"{where}, message {count}")
        where_in = columns[listed]
        if where_in is None:
            continue
        if len(message.position) != len(listed):
            raise _Refusal(f"{where}, message {count} names {len(listed)} joints but carries "
                           f"{len(message.position)} positions; expected one per joint")
        if stamps == "header":
            stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
            if stamp == 0:
                raise _Refusal(f"{where}, message {count} has the header stamp 0 (never set by "
                               "its publisher); use the time the bag received it "
                               "(stamps='receive', --stamps receive)")
        else:
            stamp = received
        times.append(stamp)
        rows.append(np.asarray(message.position, dtype=float)[where_in])
    if not rows:
        if count == 0:
            raise _Refusal(f"{where} has no messages; a demonstration needs at least 2")
        seen = dict.fromkeys(name for listed in columns for name in listed)  # in order met
        raise _Refusal(f"{where}: no message names the joints {', '.join(names)}; its "
                       f"messages name {', '.join(seen) or 'no joints'}")
    return np.array(times, dtype=np.int64), np.array(rows, dtype=float).reshape(-1, len(names))


def _columns(listed: tuple[str, ...], names: list[str], here: str) -> np.ndarray | None:
    """Where each of `names` is in a message's list of joints; None if it names none of them."""
    index = {name: i for i, name in enumerate(listed)}
    if not any(name in index for name in names):
        return None
    missing = [name for name in names if name not in index]
    if missing:
        raise _Refusal(f"{here} lacks the joints {', '.join(missing)} (it names "
                       f"{', '.join(listed)})")
    if len(index) != len(listed):
        twice = sorted({n for n in listed if listed.count(n) > 1})
        raise _Refusal(f"{here} names the joints {', '.join(twice)} more than once")
    return np.array([index[name] for name in names])


def _sorted_without_duplicates(times, positions, names: list[str], where: str):
    """In time order (a header stamp is when the joints were measured; publishers and the bag
    may deliver out of that order). A message stamped like the one before it with the same
    positions is a repeat and dropped; with other positions the movement is ambiguous."""
    order = np.argsort(times, kind="stable")
    times, positions = times[order], positions[order]
    keep = np.ones(len(times), dtype=bool)
    for i in np.flatnonzero(times[1:] == times[:-1]) + 1:
        same = np.array_equal(positions[i], positions[i - 1], equal_nan=True)
        if not same:
            d = int(np.flatnonzero(positions[i] != positions[i - 1])[0])
            raise ValueError(
                f"{where}: two messages have the same stamp {times[i] // 10**9}."
                f"{times[i] % 10**9:09d} s but joint "
                f"{names[d]} at {positions[i - 1, d]:.6g} and {positions[i, d]:.6g}; expected "
                "one position per instant")
        keep[i] = False
    return times[keep], positions[keep]


def _window(seconds, start_time, end_time, where: str) -> tuple[int, int]:
    """The slice [first, last) of the samples inside [start_time, end_time]."""
    length = float(seconds[-1])
    span = (f"its joint states span 0 to {length:.6g} s (seconds after the first one, "
            f"{len(seconds)} messages)")
    if start_time is not None and start_time > length:
        raise ValueError(f"{where}: the window starts at {start_time:g} s, after the "
                         f"recording's end; {span}")
    if end_time is not None and end_time > length + _EDGE:
        raise ValueError(f"{where}: the window ends at {end_time:g} s, after the recording's "
                         f"end; {span}")
    first = 0 if start_time is None else int(np.searchsorted(seconds, start_time - _EDGE))
    last = len(seconds) if end_time is None else int(
        np.searchsorted(seconds, end_time + _EDGE, side="right"))
    return first, last
