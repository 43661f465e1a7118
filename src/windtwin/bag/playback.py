"""The ROS-free half of replay: which messages, when, and with which QoS.

`Player` walks a bag in log-time order and calls `publish(topic, type_name, payload,
log_time_ns)` for each message when it is due, the way `ros2 bag play` paces a bag: log time
scaled by `rate` (`--rate`), from `start_offset_s` seconds after the bag's start
(`--start-offset`), measured from the moment `play` starts; `loop` starts over at the end
(`--loop`), `topics` selects what is played (`--topics`, default all) and `exclude` leaves
topics out (`--exclude-topics`); `delay_s` waits before each pass (`--delay`) and, with
`clock_hz`, `on_clock(bag_time_ns)` is called at that wall-clock rate with the playback's
present time (`--clock HZ`: a /clock like `ros2 bag play --clock`, not one per message). The replay node
(`windtwin_ros.replay`) only supplies `publish` (rclpy publishers taking the raw CDR bytes)
and the QoS of each publisher, which `recorded_qos` reads back from the channel metadata the
way rosbag2 does (if all recorded publishers of a topic offered the same profile, that one;
otherwise the default). Time is injected (`clock`, `sleep`) so that tests need not wait, and
`should_stop` is asked at least every `POLL_S` seconds while waiting for a message.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator

from windtwin.bag.reader import BagMessage, open_bag
from windtwin.bag.writer import QosProfile
from windtwin.errors import InputError
from windtwin.yamlio import loads_yaml

POLL_S = 0.05  # longest sleep between two looks at should_stop, s


@dataclass
class PlaybackReport:
    """Messages published, wall seconds taken, the most a message went out after its due
    time, and whether `should_stop` ended the playback."""

    published: int
    wall_time_s: float
    worst_lateness_s: float
    stopped: bool = False


def replay_profile(offered_qos_profiles: str) -> QosProfile:
    """The QoS to offer on replay for one topic's recorded `offered_qos_profiles` text.

    rosbag2's adapt_offer_to_recorded_offers rule: when every recorded publisher offered the
    same reliability, durability, deadline and liveliness, those policies (history reset to
    keep_last 10); otherwise, or when the metadata cannot be read, the default profile.
    """
    try:
        profiles = [QosProfile.from_dict(p) for p in (loads_yaml(offered_qos_profiles, "offered_qos_profiles") or [])]
    except (TypeError, KeyError, AttributeError, InputError):
        profiles = []
    compatible = {(p.reliability, p.durability, p.deadline, p.liveliness, p.liveliness_lease_duration)
                  for p in profiles}
    if len(compatible) != 1:
        return QosProfile()
    first = profiles[0]
    return QosProfile(
        history="keep_last", depth=10, reliability=first.reliability, durability=first.durability,
        deadline=first.deadline, lifespan=first.lifespan, liveliness=first.liveliness,
        liveliness_lease_duration=first.liveliness_lease_duration,
        avoid_ros_namespace_conventions=first.avoid_ros_namespace_conventions)


def recorded_qos(path: str | os.PathLike) -> dict[str, QosProfile]:
    """Topic -> QoS to offer on replay (`replay_profile` of each channel's metadata)."""
    with open_bag(path) as bag:
        return {info.topic: replay_profile(info.offered_qos_profiles) for info in bag.info().topics}


class Player:
    """Replays the messages of one bag; see the module docstring."""

    def __init__(self, path: str | os.PathLike, topics: Iterable[str] | None = None,
                 rate: float = 1.0, start_offset_s: float = 0.0, loop: bool = False,
                 exclude: Iterable[str] = ()):
        if not rate > 0:
            raise InputError("rate", rate, "a playback rate > 0")
        if not start_offset_s >= 0:
            raise InputError("start_offset_s", start_offset_s, "a time >= 0 s from the bag start")
        self.path = path
        self.rate = rate
        self.start_offset_ns = int(round(start_offset_s * 1e9))
        self.loop = loop
        with open_bag(path) as bag:
            self.info = bag.info()
            self.types = bag.topics  # topic -> type name of every channel
            wanted = bag._check_topics(topics) or list(self.types)
        excluded = set(exclude)
        self.topics = [t for t in wanted if t not in excluded]  # what is played

    def schedule(self) -> Iterator[tuple[float, BagMessage]]:
        """(seconds after playback start when due, message), in log-time order."""
        first = self.info.start_ns + self.start_offset_ns
        with open_bag(self.path) as bag:
            for message in bag.messages(self.topics):
                if message.log_time_ns < first:
                    continue
                yield (message.log_time_ns - first) / 1e9 / self.rate, message

    def play(self, publish: Callable[[str, str, bytes, int], None],
             clock: Callable[[], float] = time.monotonic,
             sleep: Callable[[float], None] = time.sleep,
             should_stop: Callable[[], bool] = lambda: False, delay_s: float = 0.0,
             clock_hz: float = 0.0, on_clock: Callable[[int], None] | None = None,
             on_message: Callable[[int, int], None] | None = None) -> PlaybackReport:
        """Publish every due message (over and over with `loop`) until done or `should_stop()`.

        on_message(published, log_time_ns) follows each message (a progress line)."""
        if not delay_s >= 0:
            raise InputError("delay", delay_s, "a time >= 0 s")
        if not clock_hz >= 0:
            raise InputError("clock", clock_hz, "a /clock rate > 0 Hz")
        begin = clock()
        published, worst = 0, 0.0
        first = self.info.start_ns + self.start_offset_ns
        while True:
            if delay_s > 0 and _wait_until(clock() + delay_s, clock, sleep, should_stop) is None:
                return PlaybackReport(published, clock() - begin, worst, stopped=True)
            start, in_pass = clock(), 0
            ticks = _Ticks(on_clock, clock_hz, start, first, self.rate) if on_clock and clock_hz > 0 else None
            for due, message in self.schedule():
                lateness = _wait_until(start + due, clock, sleep, should_stop, ticks)
                if lateness is None:
                    return PlaybackReport(published, clock() - begin, worst, stopped=True)
                worst = max(worst, lateness)
                publish(message.topic, message.type_name, message.payload, message.log_time_ns)
                published += 1
                in_pass += 1
                if on_message is not None:
                    on_message(published, message.log_time_ns)
            if not (self.loop and in_pass):
                return PlaybackReport(published, clock() - begin, worst)


class _Ticks:
    """The playback's present time, `on_clock(ns)` at `hz` wall-clock ticks from `start`."""

    def __init__(self, on_clock, hz: float, start: float, first_ns: int, rate: float):
        self.on_clock, self.period, self.start, self.first_ns, self.rate = on_clock, 1.0 / hz, start, first_ns, rate
        self.count = 0

    def due(self) -> float:
        return self.start + self.count * self.period

    def fire(self, now: float) -> None:
        while self.due() <= now:
            self.on_clock(self.first_ns + int(round(self.count * self.period * self.rate * 1e9)))
            self.count += 1


def _wait_until(deadline: float, clock, sleep, should_stop, ticks: _Ticks | None = None) -> float | None:
    """Sleep until `deadline` in slices of at most POLL_S (and no later than the next clock tick,
    firing the ticks that fall due); seconds late, or None if stopped."""
    while True:
        if should_stop():
            return None
        now = clock()
        if ticks is not None:
            ticks.fire(now)
        left = deadline - now
        if left <= 0:
            return -left
        wait = min(left, POLL_S, (ticks.due() - now) if ticks is not None else POLL_S)
        if wait < left:
            sleep(max(wait, 0.0))
            continue
        sleep(left)
        if ticks is not None:
            ticks.fire(clock())
        return None if should_stop() else 0.0
