"""The QoS of the twin's topics, message classes by type name, and rosbag2's QoS entries.

Twin topics are RELIABLE, KEEP_LAST with a deep queue (1000 by default) and VOLATILE. Nothing
is lost: reliable delivery, and the lockstep bounds how far a producer runs ahead of its
consumers to a step or two; the depth only matters for a subscriber outside the lockstep (a
recorder or monitor), which may lag by up to `depth` steps (10 s at 100 Hz) before losing
messages. VOLATILE means a subscriber that joins late sees only new messages, so every node
holds its first publication until the whole graph has matched (the start barrier in
`windtwin_ros.node`); the ros2-on-pypi notes measured that messages published before
discovery are lost otherwise. `offered_qos_profiles` follows rosbag2 (Jazzy) field names:
`qos_to_dict` writes one profile, `qos_from_dict` reads one back, `qos_from_profile` turns the
core's `QosProfile` (which `windtwin.bag.playback` reads from a bag) into rclpy's.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import TYPE_CHECKING, Mapping

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from windtwin.errors import InputError

if TYPE_CHECKING:  # the nodes import this module; only a replayer needs the bag package
    from windtwin.bag.writer import QosProfile as BagQosProfile


def twin_qos(depth: int = 1000) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=int(depth),
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def message_class(type_name: str):
    """The rclpy message class of 'pkg/msg/Type' (or 'pkg/Type')."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise InputError("message type", type_name, "a ROS type name like sensor_msgs/msg/JointState")
    try:
        module = importlib.import_module(f"{parts[0]}.{parts[1]}")
        return getattr(module, parts[2])
    except (ImportError, AttributeError):
        raise InputError("message type", type_name, "a message type installed here (common_interfaces)") from None


_DURATION_INFINITE = {"sec": 9223372036, "nsec": 854775807}  # as rosbag2 (Jazzy) writes it


def _duration(d) -> dict:
    ns = d.nanoseconds
    if ns <= 0 or ns >= 9223372036854775807:
        return dict(_DURATION_INFINITE)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(qos: QoSProfile) -> dict:
    """rosbag2's representation of one QoS profile (history, depth, reliability, ...)."""
    return {
        "history": qos.history.name.lower(),
        "depth": int(qos.depth),
        "reliability": qos.reliability.name.lower(),
        "durability": qos.durability.name.lower(),
        "deadline": _duration(qos.deadline),
        "lifespan": _duration(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": _duration(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


_POLICIES = {
    "history": HistoryPolicy,
    "reliability": ReliabilityPolicy,
    "durability": DurabilityPolicy,
    "liveliness": LivelinessPolicy,
}


def qos_from_dict(entry: Mapping) -> QoSProfile:
    """A QoSProfile from rosbag2's dictionary (names or the integers older bags carry), the
    inverse of `qos_to_dict`; durations as {sec, nsec} or (sec, nsec), infinite ones unset."""
    kwargs: dict = {"depth": int(entry.get("depth", 10) or 10)}
    for key, enum in _POLICIES.items():
        value = entry.get(key)
        if value is None:
            continue
        try:
            member = enum(int(value)) if isinstance(value, int) else enum[str(value).upper()]
        except (KeyError, ValueError):
            raise InputError(f"offered_qos_profiles.{key}", value, f"one of {[m.name.lower() for m in enum]}") from None
        if member.name in ("SYSTEM_DEFAULT", "UNKNOWN", "BEST_AVAILABLE"):
            continue
        kwargs[key] = member
    for key in ("deadline", "lifespan", "liveliness_lease_duration"):
        duration = _rclpy_duration(key, entry.get(key))
        if duration is not None:
            kwargs[key] = duration
    if kwargs.get("history") == HistoryPolicy.KEEP_ALL:
        kwargs["depth"] = max(kwargs["depth"], 1)
    return QoSProfile(**kwargs)


def _rclpy_duration(key: str, value) -> Duration | None:
    """rosbag2's {sec, nsec} (or a (sec, nsec) pair) as an rclpy Duration; None when unset
    (absent, zero or RMW's infinite)."""
    if value is None:
        return None
    try:
        sec, nsec = (value["sec"], value["nsec"]) if isinstance(value, Mapping) else value
        sec, nsec = int(sec), int(nsec)
    except (KeyError, TypeError, ValueError):
        raise InputError(f"offered_qos_profiles.{key}", value, "{sec: S, nsec: NS}") from None
    if (sec, nsec) in ((0, 0), (_DURATION_INFINITE["sec"], _DURATION_INFINITE["nsec"])):
        return None
    return Duration(seconds=sec, nanoseconds=nsec)


def qos_from_profile(profile: BagQosProfile, depth: int | None = None) -> QoSProfile:
    """The rclpy profile of a core `windtwin.bag.writer.QosProfile` (what
    `windtwin.bag.playback.recorded_qos` gives), with `depth` in place of its own if given."""
    entry = dataclasses.asdict(profile)
    if depth is not None:
        entry["depth"] = int(depth)
    return qos_from_dict(entry)
