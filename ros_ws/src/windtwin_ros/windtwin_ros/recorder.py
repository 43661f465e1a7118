"""Record ROS topics to a rosbag2-style MCAP file, like `ros2 bag record` (`windtwin record`).

Subscriptions are raw (`raw=True`), so the file holds the CDR payloads exactly as received;
`windtwin.bag.writer.BagWriter` writes the ros2msg schemas, the `offered_qos_profiles` (the
publishers' QoS, as rosbag2 does) and the `topic_type_hash` of every channel, chunks, indexes
and statistics. Each subscription uses the QoS its publishers offer (reliable if they all are,
so a twin topic loses nothing), with the twin's deep queue.

Log time: with `sim_time` (the default for the twin), the message's own stamp for the twin's
stamped topics and /clock, the last simulated time seen for anything else (diagnostics), so a
live recording orders and digests like the offline `windtwin simulate` bag; without it, the
wall-clock receive time. Publish time is always the wall-clock receive time. A start epoch
(`start_epoch_ns`, the run configuration's `outputs.start_epoch`) is added to every simulated
log time; after a reset of the twin (`windtwin_ros.control`) the new run's log times continue
after the old run's (`RunOffsets`), while the header stamps begin again at 0.

Crash safety: chunks are written at least every `flush_wall_s` wall seconds (1 s default), so
a recorder killed with SIGKILL loses at most that much; `windtwin bag-repair` turns the
unfinished file into a finished one. SIGINT and SIGTERM finish the file.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from functools import partial

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy

from windtwin.cosim.wiring import CLOCK
from windtwin.errors import InputError, RecordingError
from windtwin.bag.cdr import header_stamp_ns
from windtwin_ros.control import CONTROL_TOPIC, Command, RunOffsets
from windtwin_ros.guard import ProducerGuard
from windtwin_ros.qos import message_class, qos_to_dict, twin_qos

STAMPED_TYPES = {
    "sensor_msgs/msg/JointState", "geometry_msgs/msg/Vector3Stamped", CLOCK,
}


class Recorder(Node):
    """A node that writes what it receives on its topics into one MCAP file.

    topics: {fully qualified topic: type name} to record from the start; `discover=True`
    also records every topic that appears later (`--all`), `patterns` restricts discovery to
    names given on the command line. `counts` holds messages per topic, `last_stamp` the last
    stamp per stamped topic.
    """

    def __init__(self, path, topics: dict[str, str] | None = None, *, sim_time: bool = True,
                 discover: bool = False, wanted: list[str] | None = None, flush_wall_s: float = 1.0,
                 overwrite: bool = False, qos_depth: int = 1000, context=None, node_name: str = "windtwin_recorder",
                 namespace: str | None = None, producers: dict[str, tuple[str, tuple[str, ...]]] | None = None,
                 log_problems: bool = True, start_epoch_ns: int = 0):
        from windtwin.bag.writer import BagWriter

        super().__init__(node_name, namespace=namespace, context=context)
        self.writer = BagWriter(path, chunk_interval_s=1.0, max_unflushed_wall_s=flush_wall_s, overwrite=overwrite)
        self.path = str(path)
        self.sim_time = sim_time
        self.qos_depth = qos_depth
        self.counts: dict[str, int] = {}
        self.failure = ""  # what stopped the recording (disk full, file-size limit), once it stopped
        self.last_stamp: dict[str, int] = {}
        self.start_epoch_ns = int(start_epoch_ns or 0)
        self.sim_now = self.start_epoch_ns
        self.runs = RunOffsets()
        self.waiting: dict[str, list] = {}  # topic -> messages of a run whose log-time offset is not known yet
        self.subs = {}
        self.wanted = set(wanted or [])
        # twin topics: only their producer's messages are recorded (windtwin_ros.guard)
        self.producers = dict(producers or {})
        self.topic_guards: dict[str, ProducerGuard] = {}
        self.tampered: list[str] = []
        self.log_problems = log_problems  # False under a bring-up: its supervisor reports them
        self.held: dict[str, list[tuple[bytes, int]]] = {}  # twin-topic messages awaiting their writer's name
        for topic, type_name in (topics or {}).items():
            self.add(topic, type_name, twin_qos(qos_depth))
        self._discovery = self.create_timer(0.2, self.discover) if (discover or self.wanted) else None
        self._held_check = self.create_timer(0.1, self._recheck_held) if self.producers else None

    def add(self, topic: str, type_name: str, qos: QoSProfile, offered: list[QoSProfile] | None = None) -> None:
        if topic in self.subs:
            return
        self.writer.add_topic(topic, type_name, [qos_to_dict(q) for q in (offered or [qos])])
        self.counts[topic] = 0
        stamped = type_name in STAMPED_TYPES
        events = None
        if topic in self.producers:
            namespace, names = self.producers[topic]
            guard = self.topic_guards[topic] = ProducerGuard(topic, namespace, names, node=self,
                                                             graph_count=topic.endswith(f"/{CONTROL_TOPIC}"))
            events = SubscriptionEventCallbacks(matched=guard.on_matched)
        self.subs[topic] = self.create_subscription(
            message_class(type_name), topic, partial(self._on_message, topic, stamped), qos, raw=True,
            event_callbacks=events)
        if topic in self.topic_guards:
            self.topic_guards[topic].subscription = self.subs[topic]

    def discover(self) -> None:
        """Subscribe to topics that appeared, with a QoS compatible with their publishers."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or (self.wanted and topic not in self.wanted):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            offered = [info.qos_profile for info in infos]
            reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
            transient = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=self.qos_depth,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
            )
            try:
                self.add(topic, types[0], qos, offered)
            except InputError as exc:
                self.get_logger().warning(f"not recording {topic}: {exc}")

    def _on_message(self, topic: str, stamped: bool, payload: bytes) -> None:
        guard = self.topic_guards.get(topic)
        if guard is not None:
            held = self.held.setdefault(topic, [])
            held.append((payload, time.time_ns()))
            verdict = self._admit(guard)
            if verdict is None:
                return  # held until the graph names the topic's one writer
            self.held[topic] = []
            if verdict:
                for payload, wall in held:
                    self._write(topic, stamped, payload, wall)
            return
        self._write(topic, stamped, payload, time.time_ns())

    def _write(self, topic: str, stamped: bool, payload: bytes, wall: int) -> None:
        if self.sim_time and stamped:
            try:
                stamp = header_stamp_ns(payload)
            except ValueError:
                stamp = None
            if stamp is not None:
                run = self.runs.run_of(topic, stamp)
                if self.waiting.get(topic) or self.runs.offset(topic, run) is None:
                    self.waiting.setdefault(topic, []).append((run, stamp, payload, wall))
                    return
                self._write_at(topic, payload, stamp + self.runs.offset(topic, run) + self.start_epoch_ns, wall,
                               stamp)
                return
        if self.sim_time and RunOffsets.control_namespace(topic) is not None:
            self._note_command(topic, payload)
        self._write_at(topic, payload, self.sim_now if self.sim_time else wall, wall)

    def _note_command(self, topic: str, payload: bytes) -> None:
        """A control command: note its run offsets and write what waited for them."""
        try:
            self.runs.note(topic, Command.from_payload(payload))
        except (InputError, KeyError, ValueError, IndexError):
            return  # not a command of the twin's: recorded, not used
        for name, queue in self.waiting.items():
            while queue and self.runs.offset(name, queue[0][0]) is not None:
                run, stamp, data, wall = queue.pop(0)
                self._write_at(name, data, stamp + self.runs.offset(name, run) + self.start_epoch_ns, wall, stamp)

    def _write_at(self, topic: str, payload: bytes, stamp: int, wall: int, header_stamp: int | None = None) -> None:
        if header_stamp is not None:
            self.last_stamp[topic] = header_stamp
            self.sim_now = max(self.sim_now, stamp)
        if self.failure:
            return
        try:
            self.writer.write(topic, payload, stamp, publish_time_ns=wall)
        except RecordingError as exc:
            self.failure = str(exc)
            if self.log_problems:
                self.get_logger().error(self.failure)
            return
        self.counts[topic] += 1

    def _admit(self, guard: ProducerGuard) -> bool | None:
        """A twin topic's message is recorded only while its producer is its one writer (None: not
        known yet, the graph has not named the writer; the messages are held meanwhile). A message
        can come before the subscription counts its writer as well as before the graph shows it
        (2026-12-25, a clean CI run: "0 publishers on /wt1/aero/loads"): held too; only a second
        writer is refused before the graph names them."""
        if guard.pinned is None and not guard.intrusion:
            if guard.pin() is None:
                return None if guard.subscription.get_publisher_count() <= 1 else self._refuse(guard)
        if guard.admit():
            return True
        return self._refuse(guard)

    def _refuse(self, guard: ProducerGuard) -> bool:
        if not guard.intrusion:
            guard.intrusion = f"{guard.subscription.get_publisher_count()} publishers on {guard.topic}"
        if guard.intrusion not in self.tampered:
            self.tampered.append(guard.intrusion)
            if self.log_problems:
                self.get_logger().error(f"not recording {guard.topic}: {guard.intrusion}")
        return False

    def _recheck_held(self) -> None:
        """Write held messages as soon as the graph names their writer (no new message needed)."""
        for topic, held in list(self.held.items()):
            if held:
                verdict = self._admit(self.topic_guards[topic])
                if verdict is not None:
                    self.held[topic] = []
                    if verdict:
                        stamped = self.writer.topics.get(topic) in STAMPED_TYPES
                        for payload, wall in held:
                            self._write(topic, stamped, payload, wall)

    def release_held(self) -> None:
        """Write (or drop) what is still held for a writer the graph had not named yet."""
        for topic, held in list(self.held.items()):
            if not held:
                continue
            guard = self.topic_guards[topic]
            verdict = self._admit(guard)
            if verdict is None:  # still unnamed at the end: the one writer of a twin topic is its producer
                verdict = guard.subscription.get_publisher_count() <= 1
            self.held[topic] = []
            if verdict:
                stamped = self.writer.topics.get(topic) in STAMPED_TYPES
                for payload, wall in held:
                    self._write(topic, stamped, payload, wall)

    def close(self) -> str:
        """Finish the bag; returns '' or the line that says what happened to it."""
        self.release_held()
        after = self.sim_now  # a reset command never came: those runs go after all that was written
        for name, queue in self.waiting.items():
            for run, stamp, data, wall in queue:
                self._write_at(name, data, stamp + after, wall, stamp)
            queue.clear()
        if self.writer.closed:
            return self.failure
        try:
            self.writer.close()
        except RecordingError as exc:
            self.failure = str(exc)
        return self.failure


def record(topics: list[str], output: str, *, all_topics: bool = False, sim_time: bool = True,
           duration_s: float = 0.0, overwrite: bool = False, domain_id: int | None = None,
           stop=None, progress=None) -> dict[str, int]:
    """Record until SIGINT/SIGTERM (or `duration_s` wall seconds, or stop() true); returns counts.
    progress: a `windtwin.terminal.Progress` told the messages written."""
    if not topics and not all_topics:
        raise InputError("topics", topics, "topic names or --all")
    bad = [t for t in topics if not t.startswith("/")]
    if bad:
        raise InputError("topics", bad, "fully qualified names such as /wt1/aero/loads")
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stopping = []
    old = {}
    if threading.current_thread() is threading.main_thread():
        old = {s: signal.signal(s, lambda *_: stopping.append(1)) for s in (signal.SIGINT, signal.SIGTERM)}
    recorder = None
    try:
        from windtwin_ros.node import make_executor, spin_for

        recorder = Recorder(output, sim_time=sim_time, discover=all_topics, wanted=topics, overwrite=overwrite,
                            context=context)
        executor = make_executor(context)
        executor.add_node(recorder)
        t0 = time.monotonic()
        while not stopping and not (stop and stop()):
            spin_for(executor, 0.05)
            if progress is not None:
                progress.update(sum(recorder.counts.values()), f"on {len(recorder.counts)} topics")
            if duration_s and time.monotonic() - t0 > duration_s:
                break
        drain(executor, recorder)
        return dict(recorder.counts)
    finally:
        if recorder is not None:
            recorder.close()
            recorder.destroy_node()
        rclpy.try_shutdown(context=context)
        for s, handler in old.items():
            signal.signal(s, handler)


def drain(executor, recorder: Recorder, idle_s: float = 0.2, limit_s: float = 2.0) -> None:
    """Take what is still queued: spin until nothing came for idle_s (at most limit_s)."""
    t0 = time.monotonic()
    last_total, last_change = -1, time.monotonic()
    while time.monotonic() - t0 < limit_s:
        executor.spin_once(timeout_sec=0.02)
        total = sum(recorder.counts.values())
        if total != last_total:
            last_total, last_change = total, time.monotonic()
        elif time.monotonic() - last_change > idle_s:
            return


def main(argv: list[str] | None = None) -> int:
    """`windtwin_record [options of windtwin record] [--ros-args ...]` (console script)."""
    from windtwin_ros.commands import RECORD_DESCRIPTION, add_record_arguments, run_record, script_main

    return script_main("windtwin_record", RECORD_DESCRIPTION, add_record_arguments, run_record, argv)


if __name__ == "__main__":
    sys.exit(main())
