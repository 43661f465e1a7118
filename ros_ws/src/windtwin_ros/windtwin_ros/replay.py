"""Replay a bag like `ros2 bag play` (`windtwin replay`), or drive a live twin from one.

Play (`play`): `windtwin.bag.playback.Player` decides which messages go out when (log time
divided by `rate`, from `start_offset` seconds after the bag's start, optionally looping, a
topic selection); this module only supplies its publishers: one raw rclpy publisher per
topic, offering the QoS recorded in its `offered_qos_profiles` (`recorded_qos`), sending the
CDR payloads as stored, and with `--clock HZ` (as `ros2 bag play --clock`) a /clock at HZ
carrying the playback's present time, the bag's own /clock left out. `--delay` waits before
playing, `--wait-for-subscribers N` until every played topic has N subscribers (what a
publisher sends before a subscriber matches is lost to that subscriber).

Drive (`--drive wind` or `--drive controller`): the bag's `wind/inflow` or `control/command`
replace the twin's own wind or controller node. `BagStepper` is the lockstep stepper of that
node: the replayer waits, like the node it replaces, for stamp t_k of the topics that node
waits for, then publishes the recorded message of stamp t_{k+1}; the rest of the twin
computes the loads no sensor measures.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from typing import Mapping

from windtwin.bag import open_bag, read_messages
from windtwin.bag.cdr import header_stamp_ns
from windtwin.cosim.codec import clock_payload
from windtwin.cosim.wiring import CLOCK, CLOCK_TOPIC
from windtwin.errors import InputError, SimulationError
from windtwin_ros.qos import message_class, qos_from_profile, twin_qos


class BagStepper:
    """Lockstep stepper that plays node `role`'s topic from a bag, indexed by stamp."""

    def __init__(self, twin, role: str, path: str, namespace: str):
        self.role, self.step_ns = role, int(twin.step_ns)
        topic = twin.wiring.topic_of(role)
        rel, want_type = topic.name, topic.type
        with open_bag(path) as bag:
            types = bag.topics
        candidates = [t for t in types if t == f"{namespace.rstrip('/')}/{rel}"] or \
                     [t for t in types if t.endswith("/" + rel)]
        if not candidates:
            raise InputError("--drive", role, f"a bag with a {rel} topic ({path} has {sorted(types)})")
        self.topic = candidates[0]
        if types[self.topic] != want_type:
            raise InputError(f"{self.topic} type", types[self.topic], want_type)
        self.payloads: dict[int, bytes] = {}
        for msg in read_messages(path, [self.topic]):
            self.payloads[header_stamp_ns(msg.payload)] = msg.payload
        self.rel = rel

    def _at(self, stamp: int) -> dict[str, bytes]:
        payload = self.payloads.get(stamp)
        if payload is None:
            raise SimulationError(self.role, self.rel, stamp, f"the bag has no {self.topic} message for this stamp")
        return {self.rel: payload}

    def initial(self) -> dict[str, bytes]:
        return self._at(0)

    def step(self, k: int, payloads: Mapping[str, bytes]) -> dict[str, bytes]:
        return self._at((k + 1) * self.step_ns)

    def final(self, k: int, payloads: Mapping[str, bytes]) -> None:
        return None


def drive_duration(drive: dict[str, str], duration: float | None = None) -> float | None:
    """The simulated seconds of a driven run: by default as long as every driving bag has its
    role's topic (the last stamp they all reach); a longer `duration` is refused, since the run
    would stop at the bag's end. Live sources set no length (None: the configuration's)."""
    from windtwin.cosim.wiring import TWIN_WIRING
    from windtwin_ros.bringup import drive_sources

    bags, _ = drive_sources(drive)
    ends = {}
    for role, path in bags.items():
        rel = TWIN_WIRING.topic_of(role).name
        with open_bag(path) as bag:
            topics = [t for t in bag.topics if t.endswith("/" + rel)]
        if not topics:
            raise InputError("--drive", role, f"a bag with a {rel} topic ({path} has none)")
        ends[role] = max(header_stamp_ns(m.payload) for m in read_messages(path, topics[:1]))
    if not ends:
        return duration
    length = min(ends.values()) / 1e9
    if duration is None:
        return length
    if not duration <= length + 1e-9:
        raise InputError("--duration", duration, f"at most {length:g} s, the length of the driving bag")
    return duration


def play(path: str, *, rate: float = 1.0, loop: bool = False, topics: list[str] | None = None,
         start_offset: float = 0.0, clock_hz: float = 0.0, domain_id: int | None = None,
         wait_for_subscribers: int = 0, wait_for_subscribers_s: float = 0.0, delay_s: float = 0.0,
         progress=None, stop=None) -> int:
    """Play the bag with `windtwin.bag.playback.Player` on raw rclpy publishers offering the
    recorded QoS; returns the number of messages published (not counting /clock).

    clock_hz: publish /clock at this rate (0: none); wait_for_subscribers: wait (until stopped)
    for that many subscribers on every played topic; wait_for_subscribers_s: wait at most that
    long for one on each; delay_s: seconds before each pass; progress: a Progress of messages."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.signals import SignalHandlerOptions

    from windtwin.bag.playback import Player, recorded_qos

    player = Player(path, topics=topics, rate=rate, start_offset_s=start_offset, loop=loop,
                    exclude=[CLOCK_TOPIC] if clock_hz else [])
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    stopping: list[int] = []
    old = {}
    if threading.current_thread() is threading.main_thread():
        old = {s: signal.signal(s, lambda *_: stopping.append(1)) for s in (signal.SIGINT, signal.SIGTERM)}
    node = rclpy.create_node("windtwin_player", context=context)
    try:
        pubs = _publishers(node, player, recorded_qos(path))
        clock_pub = node.create_publisher(message_class(CLOCK), CLOCK_TOPIC, twin_qos()) if clock_hz else None
        every = [*pubs.values(), *([clock_pub] if clock_pub else [])]
        should_stop = lambda: bool(stopping) or bool(stop and stop())  # noqa: E731
        if progress is not None:
            played = set(player.topics)
            progress.total = None if loop else sum(t.message_count for t in player.info.topics if t.topic in played)
        if wait_for_subscribers:
            _wait_for_count(every, wait_for_subscribers, should_stop, progress)
        _wait_for_subscribers(every, wait_for_subscribers_s)

        def publish(topic: str, type_name: str, payload: bytes, log_time_ns: int) -> None:
            pubs[topic].publish(payload)

        def on_message(count: int, log_time_ns: int) -> None:
            if progress is not None:
                progress.update(count, f"t = {(log_time_ns - player.info.start_ns) / 1e9:.2f} s")

        report = player.play(publish, should_stop=should_stop, delay_s=delay_s, clock_hz=clock_hz,
                             on_clock=(lambda t: clock_pub.publish(clock_payload(t))) if clock_pub else None,
                             on_message=on_message)
        if not report.stopped:
            for pub in every:
                pub.wait_for_all_acked(Duration(seconds=2.0))
        return report.published
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        for s, handler in old.items():
            signal.signal(s, handler)


def _publishers(node, player, offered) -> dict:
    """A raw publisher per played topic, of the bag's type, offering the recorded QoS.

    The depth is the twin's deep queue, not rosbag2's 10: at `--rate 20` a bag of the twin
    comes out in bursts, and a reliable subscriber outside the lockstep (a recorder) must not
    lose any of them. A topic the live graph already carries with another type is refused."""
    live = dict(node.get_topic_names_and_types())
    pubs = {}
    for topic in player.topics:
        type_name = player.types[topic]
        if live.get(topic) and type_name not in live[topic]:
            raise InputError(f"{topic} type", type_name, f"the type the live graph uses ({live[topic][0]})")
        qos = qos_from_profile(offered[topic], depth=twin_qos().depth)
        pubs[topic] = node.create_publisher(message_class(type_name), topic, qos)
    return pubs


def _wait_for_count(pubs, count: int, should_stop, progress=None) -> None:
    """Wait until every publisher has `count` subscribers (or a stop)."""
    while not should_stop() and min(p.get_subscription_count() for p in pubs) < count:
        if progress is not None:
            progress.update(0, f"waiting for {count} subscriber(s) on each of {len(pubs)} topics")
        time.sleep(0.01)


def _wait_for_subscribers(pubs, timeout_s: float) -> None:
    """Wait up to timeout_s for every publisher to be matched (messages sent before are lost)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not all(p.get_subscription_count() for p in pubs):
        time.sleep(0.01)


def main(argv: list[str] | None = None) -> int:
    """`windtwin_replay [options of windtwin replay's play mode] [--ros-args ...]` (console script)."""
    from windtwin_ros.commands import PLAY_DESCRIPTION, add_play_arguments, run_play, script_main

    return script_main("windtwin_replay", PLAY_DESCRIPTION, add_play_arguments, run_play, argv)


if __name__ == "__main__":
    sys.exit(main())
