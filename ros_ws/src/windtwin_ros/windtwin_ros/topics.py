"""The live topic table (`windtwin topics`) and the helpers the monitoring tools share.

What `ros2 topic list -t` and `ros2 topic hz` give a ROS user, in one table: every topic of
the graph with its types, publisher and subscriber counts (rclpy graph API) and the rate
measured over a window by a raw subscription that only counts arrivals (no deserialization,
so the monitor costs the twin little CPU).

The helpers here (a tool's `--namespace` by the core's one namespace rule, the twin's topic list from the topic contract in
docs/design.md, message classes by type name, the stamp read straight from CDR bytes, the
QoS a monitor subscribes with) are pure Python; rclpy is imported only by the functions that
talk to a live graph.
"""

from __future__ import annotations

import re
import time
from dataclasses import asdict, dataclass
from typing import Callable, Iterable, Sequence

from windtwin.bag.cdr import header_stamp_ns
from windtwin.cosim.config.fields import ros_namespace
from windtwin.cosim.wiring import (CLOCK, CLOCK_TOPIC, DIAGNOSTIC_ARRAY, DIAGNOSTICS_TOPIC, TWIN_WIRING,
                                   Wiring)
from windtwin.errors import InputError

DEFAULT_NAMESPACE = "/wt1"

def twin_topic_types(wiring: Wiring = TWIN_WIRING) -> tuple[tuple[str, str], ...]:
    """(name relative to the turbine's namespace, a leading "/" meaning absolute; ROS type) of
    every topic of a twin: the wiring table's, /clock and diagnostics."""
    return (*((t.name, t.type) for t in wiring.topics), (CLOCK_TOPIC, CLOCK), (DIAGNOSTICS_TOPIC, DIAGNOSTIC_ARRAY))


TWIN_TOPICS = twin_topic_types()

# The coupling topic whose arrivals give the step rate: one message per lockstep step.
COUPLING_TOPIC = TWIN_WIRING.topic_of("drivetrain").name


def option_namespace(namespace: str | None) -> str:
    """The `--namespace` of a tool, by the one namespace rule (`ros_namespace`); None: /wt1."""
    return ros_namespace(DEFAULT_NAMESPACE if namespace is None else namespace, "--namespace")


def resolve(namespace: str, relative: str) -> str:
    """Absolute topic name of a contract topic in `namespace` (canonical, `/` for the root)."""
    if relative.startswith("/"):
        return relative
    return f"{namespace.rstrip('/')}/{relative}"


def twin_topics(namespace: str) -> dict[str, tuple[str, str]]:
    """Absolute topic name -> (contract name, type) for the twin in `namespace`."""
    return {resolve(namespace, rel): (rel, type_name) for rel, type_name in TWIN_TOPICS}


def message_class(type_name: str):
    """The rclpy message class of `pkg/msg/Type` (windtwin_ros.qos imports it; InputError if
    the type is not installed)."""
    from .qos import message_class as installed_class

    return installed_class(type_name)


def stamp_ns_from_cdr(payload: bytes) -> int | None:
    """The stamp of a twin payload (`windtwin.bag.cdr.header_stamp_ns`), None if it has none."""
    try:
        return header_stamp_ns(payload)
    except InputError:
        return None


def monitor_qos(depth: int = 1000):
    """QoS a monitor subscribes with: BEST_EFFORT and VOLATILE match every publisher
    (reliable or not, transient-local or not), so a monitor never changes how the twin's
    own reliable links behave; a deep KEEP_LAST queue keeps loopback drops rare."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def drain(spin_once: Callable[[], None], callbacks: Callable[[], int]) -> None:
    """Run every callback that is ready now. rclpy's executor alternates: a call that runs a
    callback, then one that only rebuilds its wait set; so stop after two calls in a row that
    run nothing (`callbacks()` counts the callbacks run so far)."""
    idle = 0
    while idle < 2:
        before = callbacks()
        spin_once()
        idle = idle + 1 if callbacks() == before else 0


def rate_from_arrivals(arrivals: Sequence[float]) -> float | None:
    """Messages per second from wall arrival times: (n - 1) / (t_last - t_first), the mean
    rate `ros2 topic hz` prints; None with fewer than two arrivals."""
    if len(arrivals) < 2:
        return None
    span = arrivals[-1] - arrivals[0]
    return (len(arrivals) - 1) / span if span > 0 else None


@dataclass
class TopicRow:
    """One line of the topic table."""

    name: str
    types: list[str]
    publishers: int
    subscribers: int
    messages: int
    rate_hz: float | None

    def as_dict(self) -> dict:
        return asdict(self)


def format_table(rows: Iterable[TopicRow], duration_s: float) -> list[str]:
    """The table as text lines (name, type, pubs, subs, rate)."""
    rows = list(rows)
    header = ("topic", "type", "pub", "sub", f"msgs/{duration_s:g}s", "rate Hz")
    body = []
    for row in rows:
        rate = f"{row.rate_hz:.1f}" if row.rate_hz is not None else "-"
        body.append((row.name, ",".join(row.types), str(row.publishers), str(row.subscribers),
                     str(row.messages), rate))
    widths = [max(len(r[i]) for r in [header, *body]) for i in range(len(header))]
    lines = []
    for r in [header, *body]:
        lines.append("  ".join(cell.ljust(w) if i < 2 else cell.rjust(w)
                               for i, (cell, w) in enumerate(zip(r, widths))).rstrip())
    return lines


def topic_table(node, duration_s: float, namespace: str | None = None,
                spin=None) -> list[TopicRow]:
    """Measure every topic of the graph (or only those under `namespace`) for `duration_s`.

    `node` is a live rclpy Node. The graph is read for up to 1 s first (DDS discovery is
    asynchronous), then again every 0.25 s of the window, so a topic that shows up late is
    still listed and counted from then on; one raw subscription per topic records arrival
    times (the middleware's reception timestamps); publisher/subscriber counts are read at the
    end (our own counting subscription is taken off the subscriber count).
    """
    import rclpy

    if duration_s <= 0:
        raise InputError("--duration", duration_s, "a positive number of seconds")
    prefix = namespace.rstrip("/") + "/" if namespace else None
    spin = spin or (lambda timeout: rclpy.spin_once(node, timeout_sec=timeout))
    types_of: dict[str, list[str]] = {}
    arrivals: dict[str, list[float]] = {}
    subscriptions = []

    def on_message(times, _payload, info) -> None:
        received_ns = info.get("received_timestamp") if isinstance(info, dict) else None
        times.append(received_ns / 1e9 if received_ns else time.time())

    def read_graph() -> None:
        for name, types in node.get_topic_names_and_types():
            if name in types_of or not (prefix is None or name.startswith(prefix) or name == "/clock"):
                continue
            types_of[name] = list(types)
            times = arrivals[name] = []
            try:
                cls = message_class(types[0])
            except InputError:
                continue  # a type this environment cannot import: listed without a rate
            subscriptions.append(node.create_subscription(
                cls, name, lambda payload, info, times=times: on_message(times, payload, info),
                monitor_qos(), raw=True))

    deadline = time.monotonic() + min(1.0, duration_s)
    while time.monotonic() < deadline:
        spin(0.05)
    read_graph()
    end = time.monotonic() + duration_s
    next_read = time.monotonic() + 0.25
    while time.monotonic() < end:
        spin(min(0.05, max(0.0, end - time.monotonic())))
        if time.monotonic() >= next_read:
            read_graph()
            next_read = time.monotonic() + 0.25

    counted = {sub.topic_name for sub in subscriptions}
    rows = []
    for name in sorted(types_of):
        subscribers = node.count_subscribers(name) - (1 if name in counted else 0)
        rows.append(TopicRow(name=name, types=types_of[name],
                             publishers=node.count_publishers(name),
                             subscribers=max(0, subscribers),
                             messages=len(arrivals[name]),
                             rate_hz=rate_from_arrivals(arrivals[name])))
    for sub in subscriptions:
        node.destroy_subscription(sub)
    return rows
