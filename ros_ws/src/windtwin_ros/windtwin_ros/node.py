"""`LockstepNode`: one twin subsystem as an rclpy node, exchanging CDR bytes in lockstep.

Run by hand like any ROS node:

    python -m windtwin_ros.node --ros-args -r __node:=aero -r __ns:=/wt1 --params-file aero.yaml

(or the console scripts `windtwin_aero`, `windtwin_wind`, ...). The node's name picks the
subsystem unless the `role` parameter says otherwise. The node builds its unit from the plan
file the bring-up wrote (`plan_file`, `windtwin.cosim.plan`); started by hand without one, it
plans the run itself from the `config.*` parameters (`windtwin_ros.params`), the embedded
default when there are none. Its publishers, subscriptions, the graph its start barrier waits
for and the bonds it audits all come from the wiring table (`windtwin.cosim.wiring`).

Life of a node: wait until every topic it publishes has its subscribers and every topic it
waits for has its publisher (the start barrier), publish stamp 0, then at each step compute
from the payloads of stamp t_k and publish t_{k+1} (`windtwin_ros.lockstep`). The turbine's
pacer serves the control services (pause, resume, step, reset) and the others follow its
commands (`windtwin_ros.control`); a node's runtime settings (`windtwin.cosim.runtime`) are
ROS parameters applied at its next step. It stops after
the last stamp, when an input is not finite (diagnostics ERROR naming topic and entry, exit
status 3), or when an input has not come for `timeout_s` wall seconds (diagnostics STALE
naming the topic and the node that should publish it, exit status 4). Its start barrier also
waits for the plan digests of its turbine's other nodes and refuses to start when they differ
(`windtwin_ros.consensus`, exit status 2).
"""

from __future__ import annotations

import signal
import sys

from windtwin import collector

# Run as a process, note SIGINT and SIGTERM from the first line on: a stop while rclpy and numpy
# still import must end the node quietly, not with a KeyboardInterrupt traceback. main() reads it.
# The collector is held from here to the start barrier (windtwin.collector), imports included.
STOP_SIGNALS: list[int] = []
if __name__ == "__main__":
    for _sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_sig, lambda s, _f: STOP_SIGNALS.append(s))
    collector.hold()
import time
from functools import partial
from typing import NoReturn

import numpy as np
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from windtwin_ros import control, scheduling
from windtwin.cosim.codec import clock_payload
from windtwin.cosim.diagnostics import ERROR, OK, STALE, WARN, diagnostics_payload, status
from windtwin.cosim.wiring import CLOCK, DIAGNOSTIC_ARRAY, DIAGNOSTICS_TOPIC
from windtwin.errors import InputError, SimulationError
from windtwin_ros.guard import ProducerGuard
from windtwin_ros.lockstep import Lockstep, parse_pace, sleep_until
from windtwin_ros.params import NODE_DEFAULTS, PLAN_ON_STDIN, TEARDOWN_SIGNAL, unflatten
from windtwin_ros.qos import message_class, twin_qos

EXIT_OK, EXIT_REFUSED, EXIT_FAULT, EXIT_STALL, EXIT_TAMPERED, EXIT_INTERRUPTED = 0, 2, 3, 4, 5, 130


def make_executor(context=None):
    """rclpy's EventsExecutor (1.5-3x faster here, ros2-on-pypi.md), else SingleThreaded."""
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)


def spin_for(executor, seconds: float, until: Future | None = None) -> None:
    """Run the executor's callbacks for `seconds` in one call (less if `until` completes first).

    A spin_once per callback returns to Python for each of them: in one process of six nodes
    that is 17 callbacks a step, about 10 us each of the loop's own Python and the executor's
    re-entry (2026-12-24). One spin_until_future_complete does not keep its timeout while
    callbacks keep coming, though (rclpy 7.1.6's EventsExecutor): under a stream of them a
    timeout of 0.01 s returned after 1.2-2 s, and `up --layout single` ran a whole 300 s run
    before its loop saw a SIGINT (2026-12-25). So a timer of a node the executor holds ends
    the slice (`_Slicer`): under the same stream the call returned after 10-11 ms."""
    if until is not None and until.done():
        return
    nodes = executor.get_nodes()
    if not nodes:
        executor.spin_until_future_complete(until if until is not None else Future(), timeout_sec=seconds)
        return
    slicer = getattr(nodes[0], "_windtwin_slicer", None)
    if slicer is None:
        slicer = nodes[0]._windtwin_slicer = _Slicer(nodes[0])
    executor.spin_until_future_complete(slicer.arm(seconds, until), timeout_sec=seconds)
    slicer.armed = None


class _Slicer:
    """The end of `spin_for`'s slices in one executor: a timer of one of its nodes that every
    SLICE_TICK_S completes the armed slice's future once its time is up or `until` is done.
    One timer kept for the node's life (one made and destroyed per slice cost `up --layout
    single` about 4 % of its steps)."""

    def __init__(self, node):
        self.armed: tuple[Future, float, Future | None] | None = None
        node.create_timer(SLICE_TICK_S, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def arm(self, seconds: float, until: Future | None) -> Future:
        sliced = Future()
        self.armed = (sliced, time.perf_counter() + seconds, until)
        return sliced

    def _tick(self) -> None:
        if self.armed is None:
            return
        sliced, end, until = self.armed
        if not sliced.done() and (time.perf_counter() >= end or (until is not None and until.done())):
            sliced.set_result(None)


SLICE_TICK_S = 0.01  # how often a `spin_for` slice looks at its end and at `until`


class LockstepNode(Node):
    """A twin node: subsystem `role` of `twin` (built from the parameters when not given).

    stepper: what computes the steps (default: the subsystem through the topic codec,
    `windtwin_ros.twin_io.TwinStepper`); a replayer passes one that plays a bag instead.
    `future` completes when the node is done; `exit_code` says how it ended.
    intra: the process's `windtwin_ros.intra.IntraProcess` when it holds other nodes of the
    turbine: the inputs they produce are read from it, not through DDS subscriptions.
    """

    def __init__(self, node_name: str = "twin_node", *, namespace: str | None = None,
                 parameters: dict | None = None, twin=None, stepper=None, context=None,
                 cli_args: list[str] | None = None, intra=None):
        overrides = [Parameter(k, value=v) for k, v in (parameters or {}).items()]
        super().__init__(node_name, namespace=namespace, context=context, cli_args=cli_args,
                         parameter_overrides=overrides, allow_undeclared_parameters=True,
                         automatically_declare_parameters_from_overrides=True)
        for name, default in NODE_DEFAULTS.items():
            if not self.has_parameter(name):
                self.declare_parameter(name, default)
        p = {name: self.get_parameter(name).value for name in NODE_DEFAULTS}
        self.role = p["role"] or self.get_name()
        self.pace = parse_pace(p["pace"])
        self.timeout_s = float(p["timeout_s"])
        self.startup_timeout_s = float(p["startup_timeout_s"])
        self.ns = self.get_namespace()
        digest = str(p["plan_digest"])
        if twin is None:
            plan = plan_from_parameters(self, p)
            self._check_role(plan.wiring_table())
            twin = plan.twin(nodes=[self.role])
            digest = plan.digest()
        self._check_role(twin.wiring)
        self.twin = twin
        wiring = twin.wiring
        if stepper is None:
            from windtwin_ros.twin_io import TwinStepper

            stepper = TwinStepper(twin, self.role)
        self.stepper = stepper
        own = wiring.topic_of(self.role)
        self.waits = list(wiring.waits(self.role))
        self.wait_types = {t: wiring.topic(t).type for t in self.waits}
        self.lockstep = Lockstep(stepper, self.waits, twin.step_ns, twin.n_steps, self.pace)
        self.producers = {t.name: t.producer for t in wiring.topics}
        self.n_nodes = len(wiring.nodes)
        self.intra = intra
        # the twin readers of this node's topic: those of other processes match over DDS, those
        # of this one read it from `intra`
        readers = wiring.readers(own.name)
        here = [r for r in readers if self._in_process(r)]
        self.consumers = {own.name: [r for r in readers if r not in here]}
        self.supervised = bool(p["supervised"])
        extra = int(p["extra_subscribers"])
        side = extra + (1 if p["supervised"] else 0)
        qos = twin_qos(int(p["qos_depth"]))

        # DDS readers of each topic `_publish` writes: a payload goes to DDS only when someone
        # reads it there (in-process readers take it from `intra`, as with rclcpp's intra-process
        # publisher; /clock often has no reader at all)
        self._dds_readers: dict[str, int] = {}
        self.pubs = {own.name: self._twin_publisher(message_class(own.type), own.name, qos)}
        # the readers of this node's topic in this process: the twin nodes, and the bring-up's
        # supervisor when it reads the pacing topic here (`IntraProcess.expect_reader`)
        self._own_full = self._full(own.name)
        others_here = intra.others.get(self._own_full, 0) if intra is not None else 0
        self._in_process_readers = len(here) + others_here
        supervisor_dds = p["supervised"] and p["pacer"] and not others_here
        self.expected = {own.name: len(self.consumers[own.name]) + extra + (1 if supervisor_dds else 0)}
        self.input_guards: dict[str, ProducerGuard] = {}
        self.subs = []
        self._local_readers = []  # this node's callbacks on `intra`
        for topic, type_name in self.wait_types.items():
            producer = self.producers[topic]
            if self._in_process(producer):
                reader = partial(self._on_local_payload, topic)
                intra.subscribe(self._full(topic), reader)
                self._local_readers.append(reader)
                continue
            guard = ProducerGuard(self._full(topic), self.ns, (producer, f"{producer}_drive"), node=self)
            events = SubscriptionEventCallbacks(matched=partial(self._on_matched, guard))
            guard.subscription = self.create_subscription(message_class(type_name), topic,
                                                          partial(self._on_payload, topic), qos, raw=True,
                                                          event_callbacks=events)
            self.input_guards[topic] = guard
            self.subs.append(guard.subscription)
        self.clock_pub = None
        self._clock_topic = p["clock_topic"]
        if p["clock_topic"]:
            self.clock_pub = self._twin_publisher(message_class(CLOCK), p["clock_topic"], qos)
            self.expected[p["clock_topic"]] = extra
        self.diag_pub = self.create_publisher(message_class(DIAGNOSTIC_ARRAY), DIAGNOSTICS_TOPIC, qos)
        self.expected[DIAGNOSTICS_TOPIC] = side
        self._all_pubs = dict(self.pubs, **{DIAGNOSTICS_TOPIC: self.diag_pub})
        if self.clock_pub is not None:
            self._all_pubs[p["clock_topic"]] = self.clock_pub
        self.consensus = None
        self._refused_at = None
        if digest:  # a twin handed over without its plan's digest takes no part
            from windtwin_ros.consensus import PlanConsensus

            self.consensus = PlanConsensus(self, digest, wiring.node_names)
        self._setup_source()
        self._setup_control(wiring, p, qos, extra)
        self._setup_settings()
        self.wanted_nodes = [name.strip() for name in str(p["wait_for_nodes"]).split(",") if name.strip()]
        for topic in self.expected:
            self.expected[topic] += len(self.wanted_nodes)
        self.diag_every = max(1, round(float(p["diagnostics_period_s"]) * 1e9 / twin.step_ns))

        self.future = Future()
        self.intruders: list[str] = []
        self._naming = None
        self.exit_code = EXIT_OK
        self.problem = ""
        self.level = OK
        self.created = time.perf_counter()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._complete_since = None     # when graph_missing() last became empty
        self._barrier_timer = self.create_timer(0.005, self._check_barrier, clock=steady)
        self._watchdog = self.create_timer(0.1, self._check_stall, clock=steady)

    def _twin_publisher(self, msg_type, topic: str, qos):
        """A publisher of what `_publish` writes. It keeps the count of its DDS readers from its
        matched events (`_dds_readers`), so that a payload nobody reads through DDS is not
        written there (3.6-6.4 us a write on this machine, more with Fast DDS's history)."""
        events = PublisherEventCallbacks(matched=partial(self._on_reader_matched, topic))
        publisher = self.create_publisher(msg_type, topic, qos, event_callbacks=events)
        self._dds_readers[topic] = publisher.get_subscription_count()
        return publisher

    def _on_reader_matched(self, topic: str, info) -> None:
        self._dds_readers[topic] = info.current_count

    def _count_dds_readers(self) -> None:
        """The DDS readers of every topic `_publish` writes, read from the publishers: at the
        start barrier (a reader the barrier waited for gets stamp 0 even when its matched event
        is not handled yet) and with each diagnostics message (should an event be missed)."""
        readers, pubs = self._dds_readers, self._all_pubs
        for topic in readers:
            readers[topic] = pubs[topic].get_subscription_count()

    def _in_process(self, role: str) -> bool:
        """The node of `role` (or its replayer) is in this process, on `intra`."""
        return self.intra is not None and self.intra.holds(self.ns, (role, f"{role}_drive"))

    def destroy_node(self):
        if self.intra is not None:
            self.intra.unsubscribe(self._local_readers)
        return super().destroy_node()

    def _check_role(self, wiring) -> None:
        if self.role not in wiring.node_names:
            raise InputError("role", self.role, f"one of {', '.join(wiring.node_names)}",
                             self.get_fully_qualified_name())

    # -- start barrier ----------------------------------------------------------------------
    def graph_missing(self) -> list[str]:
        """What the start barrier still waits for (empty when the graph is complete).

        Twin consumers are recognised by node name, so an outside tool that subscribes while
        the twin starts (a monitor, `ros2 topic echo`, Foxglove) never stands in for a twin
        node that has not matched yet; the other readers the bring-up asked for (recorder,
        supervisor) are counted among the remaining subscriptions, so an outside tool can
        still stand in for one of those (the recorder would then miss the first messages).
        """
        missing = []
        for topic, pub in self._all_pubs.items():
            consumers = self.consumers.get(topic, ())
            twin_seen, side_seen = 0, 0
            infos = self.get_subscriptions_info_by_topic(pub.topic_name)
            for info in infos:
                role = info.node_name.removesuffix("_drive")  # a replayer driving in place of a node
                if role in consumers and info.node_namespace == self.ns:
                    twin_seen += 1
                else:
                    side_seen += 1
            side_wanted = self.expected[topic] - len(consumers)
            matched = pub.get_subscription_count()  # graph info can precede the match itself
            if twin_seen < len(consumers) or side_seen < side_wanted or matched < self.expected[topic]:
                missing.append(
                    f"{pub.topic_name} has {twin_seen}/{len(consumers)} twin and {side_seen}/{side_wanted} other subscribers"
                )
            names = {(info.node_namespace, info.node_name) for info in infos}
            absent = [want for want in self.wanted_nodes if not _named(want, names)]
            if absent:
                missing.append(f"{pub.topic_name} has no subscriber named {', '.join(absent)}")
        for sub in self.subs:
            if sub.get_publisher_count() < 1:
                missing.append(f"{sub.topic_name} has no publisher")
        if self._short_in_process():
            missing.append(f"{self._own_full} has {self.intra.readers_of(self._own_full)}/{self._in_process_readers} "
                           f"readers in this process")
        if self.source_sub is not None and not self.stepper.available(0):
            missing.append(f"no sample on {self.source_sub.topic_name} yet")
        if self.consensus is not None and self.consensus.missing():
            missing.append(f"no configuration digest from {', '.join(self.consensus.missing())} yet")
        return missing

    def _short_of_matches(self) -> bool:
        """The matched counts alone say the graph is incomplete. They are read without a graph
        query: `graph_missing` builds an object per endpoint of every topic it looks at, 0.1 ms
        or more a call, and six nodes polling it every 5 ms while the others still import took
        about 0.75 s of CPU from their start-up (2026-12-24)."""
        return (any(pub.get_subscription_count() < self.expected[topic] for topic, pub in self._all_pubs.items())
                or any(sub.get_publisher_count() < 1 for sub in self.subs) or self._short_in_process())

    def _short_in_process(self) -> bool:
        return self.intra is not None and self.intra.readers_of(self._own_full) < self._in_process_readers

    def _check_barrier(self) -> None:
        if self.consensus is not None and self._disagreeing():
            return
        waited = time.perf_counter() - self.created
        timed_out = 0 < self.startup_timeout_s < waited
        short = self._short_of_matches()
        missing = self.graph_missing() if timed_out or not short else []
        if short or missing:
            self._complete_since = None
            if timed_out:
                self._fail(ERROR, EXIT_STALL, f"graph incomplete after {waited:.1f} s: " + "; ".join(missing))
            return
        now = time.perf_counter()
        if self._complete_since is None:
            self._complete_since = now
        if now - self._complete_since < GRAPH_SETTLE_S:
            return
        pins = {topic: guard.pin() for topic, guard in self.input_guards.items()}
        if None in pins.values():
            return  # a writer's node name not known yet: look again at the next barrier check
        self._barrier_timer.cancel()
        for topic, pinned in pins.items():
            if not pinned:
                self._tampered(self.input_guards[topic])
                return
        if self.pacer is not None and self.start_paused:
            self.pacer.pause()
        if self.consensus is not None:
            self.consensus.running = True
        collector.release()  # the run begins (a no-op unless the process entry held it)
        self._count_dds_readers()
        self._publish(self.lockstep.start(), 0)
        self.lockstep.mark_published(0.0)
        self._try_step()

    def _disagreeing(self) -> bool:
        """True while the turbine's configuration digests differ. The refusal waits until every
        node has every digest (`PlanConsensus.settled`, or the start-up timeout), so that every
        node names the same odd one out whatever order the digests came in and none is left
        waiting for a digest, then LINGER_S more while this node keeps repeating its own; then
        the node exits with the refusal line."""
        from windtwin_ros.consensus import LINGER_S

        refusal = self.consensus.disagreement()
        if not refusal:
            return False
        now = time.perf_counter()
        timed_out = 0 < self.startup_timeout_s < now - self.created
        if not self.consensus.settled() and not timed_out:
            return True
        self._refused_at = self._refused_at or now
        if now - self._refused_at > LINGER_S:
            self._fail(ERROR, EXIT_REFUSED, refusal)
        return True

    # -- stepping ---------------------------------------------------------------------------
    def _on_payload(self, topic: str, payload: bytes) -> None:
        guard = self.input_guards[topic]
        if not guard.admit():
            self._tampered(guard)
            return
        self._on_local_payload(topic, payload)

    def _on_local_payload(self, topic: str, payload: bytes) -> None:
        """A payload admitted, or one from a node of this process (`intra`, which no other writer
        can reach): filed, and the steps it completes are run."""
        self.lockstep.offer(topic, payload)
        if self.lockstep.started:
            self._try_step()

    def _try_step(self) -> None:
        ls = self.lockstep
        while not self.future.done():
            if self.follower.queue:
                self.follower.apply()
            if not ls.ready():
                break
            k = ls.k
            try:
                out, due = ls.advance()
            except SimulationError as exc:
                self._fail(ERROR, EXIT_FAULT, self._describe_fault(exc, k))
                return
            if due:
                sleep_until(due)
            if out:
                self._publish(out, ls.k * ls.step_ns)
                ls.mark_published(due)
            self._announce_settings()
            if ls.done:
                self._diagnostics(ls.n_steps * ls.step_ns, "finished")
                self._end(self.exit_code)
            elif ls.k % self.diag_every == 0:
                self._diagnostics(ls.k * ls.step_ns, "running")
        if self.pacer is not None and ls.held and self._announced_hold != (ls.epoch, ls.k):
            self._announced_hold = (ls.epoch, ls.k)
            self._diagnostics(ls.stamp_ns, f"paused at t = {ls.stamp_ns / 1e9:.3f} s")

    def _publish(self, payloads: dict[str, bytes], stamp_ns: int) -> None:
        readers, intra = self._dds_readers, self.intra
        for topic, payload in payloads.items():
            if readers[topic]:
                self.pubs[topic].publish(payload)
            if intra is not None:
                intra.publish(self._own_full, payload)     # a node publishes its own topic only
        clock = self.clock_pub
        if clock is not None and readers[self._clock_topic]:
            clock.publish(clock_payload(stamp_ns))

    # -- intruders ---------------------------------------------------------------------------
    def _on_matched(self, guard: "ProducerGuard", info) -> None:
        guard.on_matched(info)
        if guard.intrusion:
            self._tampered(guard)

    def _tampered(self, guard: "ProducerGuard") -> None:
        """An input topic has a writer besides its producer: stop, naming it (nothing it sent is used).

        A writer is matched before the graph knows its node's name; the name is looked up again
        for up to 3 s (no input is used meanwhile: the guard admits nothing any more)."""
        if self.future.done() or self._naming is not None:
            return
        tries = [0]

        def name_and_fail():
            tries[0] += 1
            if "_NODE_NAME_UNKNOWN_" in guard.intrusion and tries[0] < 60:
                guard.rename()
                return
            self._naming.cancel()
            self.intruders = guard.intruders
            self._fail(ERROR, EXIT_TAMPERED, f"tampered: {guard.intrusion}")

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._naming = self.create_timer(0.05, name_and_fail, clock=steady)
        name_and_fail()

    # -- faults -----------------------------------------------------------------------------
    def _check_stall(self) -> None:
        if self.future.done():
            return
        ls = self.lockstep
        # The first steps wait on producers that may still be at their own start barrier (the
        # processes of a bring-up start over seconds on a loaded machine): within as many steps
        # as the graph has nodes, every node has passed its barrier, so the startup timeout
        # applies until then and the step timeout after.
        limit = self.startup_timeout_s if ls.k < self.n_nodes and ls.epoch == 0 else self.timeout_s
        if limit > 0 and ls.stalled_for() > limit:
            parts = []
            for topic in ls.missing():
                node = self.producers.get(topic)
                parts.append(f"{self._full(topic)} from node {self._full(node)}" if node else f"{topic} (live source)")
            self._fail(STALE, EXIT_STALL, f"no input for {ls.stalled_for():.1f} s at t = {ls.stamp_ns / 1e9:.3f} s: "
                       f"missing {', '.join(parts)}")

    def _full(self, name: str) -> str:
        return name if name.startswith("/") else f"{self.ns.rstrip('/')}/{name}"

    def _describe_fault(self, exc: SimulationError, k: int) -> str:
        """The error with the topic and entry that carry a non-finite value, when there is one."""
        from windtwin.bag.cdr import decode

        slot_stamp = k * self.lockstep.step_ns
        for topic, payload in self.lockstep.last_slot.items():
            try:
                msg = decode(self.wait_types[topic], payload)
            except InputError:
                return f"{self._full(topic)}: undecodable payload at t = {slot_stamp / 1e9:.3f} s"
            bad = _nonfinite_entry(msg)
            if bad:
                return f"{self._full(topic)} entry {bad} at t = {slot_stamp / 1e9:.3f} s rejected ({exc})"
        return f"input rejected: {exc}"

    def _fail(self, level: int, code: int, message: str) -> None:
        if self.future.done():
            return
        self.level, self.exit_code, self.problem = level, code, message
        if not self.supervised:  # under a bring-up its supervisor prints the one line
            self.get_logger().error(message)
        self._diagnostics(self.lockstep.stamp_ns, message)
        self._end(code)

    def stop(self, reason: str) -> None:
        """End the run from outside (a signal): diagnostics at WARN, exit status 130."""
        if self.future.done():
            return
        pending = [g for g in self.input_guards.values() if g.intrusion]
        if pending:  # an intrusion still being named: report it as it stands
            self.intruders = pending[0].intruders
            self._fail(ERROR, EXIT_TAMPERED, f"tampered: {pending[0].intrusion}")
            return
        self.level, self.exit_code, self.problem = WARN, EXIT_INTERRUPTED, reason
        self._diagnostics(min(self.lockstep.k, self.lockstep.n_steps) * self.lockstep.step_ns, reason)
        self._end(EXIT_INTERRUPTED)

    def _end(self, code: int) -> None:
        # Timers left running keep the EventsExecutor from returning once the future is done.
        self._barrier_timer.cancel()
        self._watchdog.cancel()
        if self.consensus is not None:
            self.consensus.timer.cancel()
        if self._naming is not None:
            self._naming.cancel()
        self.future.set_result(code)

    # -- diagnostics ------------------------------------------------------------------------
    def _diagnostics(self, stamp_ns: int, message: str) -> None:
        self._count_dds_readers()
        ls = self.lockstep
        stats = ls.stats
        rate = stats.rate_hz()
        values = {
            "step": ls.k if ls.k <= ls.n_steps else ls.n_steps,
            "n_steps": ls.n_steps,
            "last_stamp_ns": min(ls.k, ls.n_steps) * ls.step_ns,
            "step_rate_hz": round(rate, 1),
            "real_time_factor": round(rate * ls.step_ns / 1e9, 3),
            "lateness_p50_ms": round(stats.lateness_ms(50), 4),
            "lateness_p99_ms": round(stats.lateness_ms(99), 4),
            "pace": self.pace,
        }
        if self.consensus is not None:
            values["plan_digest"] = self.consensus.digest
        if ls.epoch:
            values["run"] = ls.epoch + 1
        unit = getattr(self.stepper, "unit", None)
        for name, value in getattr(unit, "values", {}).items():
            if value != unit.default(name):
                values[f"setting/{name}"] = value
        for name, residual in getattr(self.stepper, "energy_residuals", lambda: {})().items():
            values[f"energy_residual_j/{name}"] = repr(float(residual))
        missing = ls.missing() if ls.started and not ls.done else []
        if self.level == STALE and missing:
            values["missing_topics"] = ",".join(self._full(t) for t in missing)
            values["missing_nodes"] = ",".join(self._full(self.producers[t]) if t in self.producers else "live source"
                                               for t in missing)
        if ls.rejected:
            values["rejected"] = "; ".join(ls.rejected[-3:])
        if self.intruders:
            values["intruders"] = "; ".join(self.intruders)
        level = self.level if self.level != OK else (WARN if ls.rejected else OK)
        self.diag_pub.publish(diagnostics_payload(stamp_ns, [status(self.get_fully_qualified_name(), level, message,
                                                                   values)]))

    # -- a live source (windtwin_ros.live) --------------------------------------------------------
    def _setup_source(self) -> None:
        """A stepper fed by a live topic (`source`) gets its samples through a best-effort
        subscription; each sample may let a waiting step go."""
        self.source_sub = None
        source = getattr(self.stepper, "source", None)
        if source is None or not hasattr(self.stepper, "offer"):
            return
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.source_sub = self.create_subscription(message_class(self.stepper.type), source, self._on_sample, qos,
                                                   raw=True)

    def _on_sample(self, payload: bytes) -> None:
        self.stepper.offer(payload)
        if self.stepper.rejected:
            self.lockstep.rejected += self.stepper.rejected
            self.stepper.rejected.clear()
        if self.lockstep.started:
            self._try_step()

    # -- control surface and runtime settings --------------------------------------------------
    def _setup_control(self, wiring, p: dict, qos, extra: int) -> None:
        """The pacer publishes commands on the control topic and serves the services; every other
        node of the turbine follows the commands (`windtwin_ros.control`)."""
        pacer = control.pacer_role(wiring)
        offsets = control.hold_offsets(wiring, pacer)
        self.follower = control.CommandFollower(self.lockstep, offsets[self.role], self._restart)
        self.start_paused = bool(p["start_paused"])
        self._announced_hold = None
        self.pacer = None
        if self.role != pacer:
            guard = ProducerGuard(self._full(control.CONTROL_TOPIC), self.ns, (pacer, f"{pacer}_drive"), node=self,
                                  graph_count=True)
            events = SubscriptionEventCallbacks(matched=partial(self._on_matched, guard))
            guard.subscription = self.create_subscription(message_class(DIAGNOSTIC_ARRAY), control.CONTROL_TOPIC,
                                                          partial(self._on_command, guard), qos, raw=True,
                                                          event_callbacks=events)
            self.input_guards[control.CONTROL_TOPIC] = guard
            self.subs.append(guard.subscription)
            return
        followers = tuple(n for n in wiring.node_names if n != self.role)
        pub = self.create_publisher(message_class(DIAGNOSTIC_ARRAY), control.CONTROL_TOPIC, qos)
        self._all_pubs[control.CONTROL_TOPIC] = pub
        self.consumers[control.CONTROL_TOPIC] = followers
        self.expected[control.CONTROL_TOPIC] = len(followers) + extra
        fqn = self.get_fully_qualified_name()
        self.pacer = control.Pacer(self.lockstep, self.follower,
                                   lambda command: pub.publish(command.payload(fqn, self.lockstep.step_ns)),
                                   max(offsets.values()), p["clock_topic"])
        if not self.has_parameter(control.STEP_COUNT):
            self.declare_parameter(control.STEP_COUNT, 1)
        from std_srvs.srv import SetBool, Trigger

        def trigger(action):
            def serve(_request, response):
                response.success, response.message = action()
                self._try_step()
                return response
            return serve

        def set_paused(request, response):
            response.success, response.message = self.pacer.pause() if request.data else self.pacer.resume()
            self._try_step()
            return response

        actions = {control.PAUSE: self.pacer.pause, control.RESUME: self.pacer.resume,
                   control.RESET: self.pacer.reset, control.STATE: self.pacer.state,
                   control.STEP: lambda: self.pacer.step(int(self.get_parameter(control.STEP_COUNT).value))}
        self._control_services = [self.create_service(Trigger, f"{control.SERVICE_PREFIX}/{name}", trigger(action))
                         for name, action in actions.items()]
        self._control_services.append(self.create_service(SetBool, f"{control.SERVICE_PREFIX}/{control.SET_PAUSED}", set_paused))

    def _on_command(self, guard: ProducerGuard, payload: bytes) -> None:
        if not guard.admit():
            self._tampered(guard)
            return
        self.follower.offer(control.Command.from_payload(payload))
        self._try_step()

    def _restart(self) -> None:
        """Begin the next run (a reset): the unit from its spec, stamp 0, settings at their defaults."""
        ls = self.lockstep
        self._publish(ls.restart(), 0)
        ls.mark_published(0.0)
        unit = getattr(self.stepper, "unit", None)
        defaults = [Parameter(name, value=unit.default(name)) for name in getattr(unit, "offered", {})]
        if defaults:
            self.set_parameters(defaults)
        self._diagnostics(0, f"run {ls.epoch + 1} started (reset)")

    def _setup_settings(self) -> None:
        """The unit's runtime settings as ROS parameters, applied at the node's next step."""
        from rcl_interfaces.msg import ParameterDescriptor

        unit = getattr(self.stepper, "unit", None)
        offered = getattr(unit, "offered", {})
        for name, setting in offered.items():
            descriptor = ParameterDescriptor(description=f"{setting.description} ({setting.unit})".replace(" ()", ""),
                                             dynamic_typing=True)
            if not self.has_parameter(name):
                self.declare_parameter(name, unit.default(name), descriptor)
            value = self.get_parameter(name).value
            if value != unit.default(name):
                unit.request(name, value)  # given at the start: from the first step on
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _on_set_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult

        unit = getattr(self.stepper, "unit", None)
        offered = getattr(unit, "offered", {})
        checked = []
        try:
            for param in params:
                if param.name in offered:
                    checked.append((param.name, unit.check(param.name, param.value)))
                elif param.name == control.STEP_COUNT and (not isinstance(param.value, int) or param.value < 1):
                    raise InputError(control.STEP_COUNT, param.value, "a whole number of steps >= 1")
        except InputError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        for name, value in checked:
            unit.request(name, value)
        return SetParametersResult(successful=True)

    def _announce_settings(self) -> None:
        """A diagnostics status, stamped with the first stamp it affects, for each setting applied."""
        applied = getattr(getattr(self.stepper, "unit", None), "applied", None)
        while applied:
            name, value, stamp = applied.pop(0)
            message = f"{name} = {value} from t = {stamp / 1e9:.3f} s"
            self.diag_pub.publish(diagnostics_payload(stamp, [status(
                self.get_fully_qualified_name(), OK, message, {"event": "setting", name: value, "stamp_ns": stamp})]))

    def flush(self, timeout_s: float = 2.0) -> None:
        """Wait (bounded) until every subscriber acknowledged what this node published."""
        for pub in self._all_pubs.values():
            pub.wait_for_all_acked(Duration(seconds=timeout_s))


def _named(want: str, names: set[tuple[str, str]]) -> bool:
    """A node of that name among (namespace, name) pairs: a full name (/ns/name) or a base name."""
    for ns, name in names:
        full = f"{ns.rstrip('/')}/{name}"
        if want == full or want == name:
            return True
    return False


def _nonfinite_entry(msg: dict) -> str:
    """'name.field = value' of the first non-finite number of a decoded message, else ''."""
    if "vector" in msg:
        for axis in ("x", "y", "z"):
            if not np.isfinite(msg["vector"][axis]):
                return f"vector.{axis} = {msg['vector'][axis]}"
    names = list(msg.get("name", []))
    for field in ("position", "velocity", "effort"):
        for i, value in enumerate(msg.get(field, [])):
            if not np.isfinite(value):
                entry = names[i] if i < len(names) else f"[{i}]"
                return f"{entry} {field} = {value}"
    return ""


def plan_from_parameters(node: Node, settings: dict):
    """The run's plan: the bring-up's plan file, else planned here from the `config.*`
    parameters (the embedded default when there are none) or by the `twin_factory`."""
    from windtwin.cosim.plan import Plan, import_object, make_plan

    source = settings.get("plan_file")
    if source:
        if source == PLAN_ON_STDIN:  # the bring-up sends the plan on stdin
            plan = Plan.from_bytes(sys.stdin.buffer.read(), "plan on stdin")
        else:
            plan = Plan.load(source)
        if plan.namespace != node.get_namespace():
            raise InputError("plan_file", source, f"a plan for namespace {node.get_namespace()} "
                             f"(it is for {plan.namespace})", node.get_fully_qualified_name())
        return plan
    from windtwin.cosim.config import load_config

    flat = {name: param.value for name, param in node.get_parameters_by_prefix("config").items()}
    factory = settings.get("twin_factory")
    planner = import_object(factory, "twin_factory") if factory else make_plan
    config = load_config(unflatten({f"config.{k}": v for k, v in flat.items()}), namespace=node.get_namespace(),
                         where=node.get_fully_qualified_name(), extensions=getattr(planner, "config_sections", ()))
    made = planner(config)
    return getattr(made, "plan", made)


def spin_node(node: LockstepNode, executor=None, stop: list | None = None) -> int:
    """Spin until the node is done (or a signal lands in `stop`); flush; returns its exit code.

    The executor lets go of the node before this returns: a node still held by an
    EventsExecutor cannot be destroyed (rclpy's destroy_when_not_in_use waits for it forever)."""
    own = executor is None
    executor = executor or make_executor(node.context)
    executor.add_node(node)
    try:
        # in slices of 0.1 s, so that a stop signal is seen within one
        while not node.future.done() and node.context.ok() and not stop:
            spin_for(executor, 0.1, until=node.future)
        if stop and not node.future.done():
            node.stop(f"stopped by {signal.Signals(stop[0]).name}")
            node.flush(timeout_s=0.5)
            return EXIT_INTERRUPTED
        if not node.future.done():
            return EXIT_INTERRUPTED
        node.flush()
        return node.exit_code
    finally:
        executor.remove_node(node)
        if own:
            executor.shutdown()


def die_with_parent() -> None:
    """Started by a bring-up (WINDTWIN_PARENT_PID): SIGTERM when it dies, even by SIGKILL (Linux
    prctl PR_SET_PDEATHSIG), and exit at once if it is already gone."""
    import os

    parent = os.environ.get("WINDTWIN_PARENT_PID")
    if not parent or not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except OSError:
        return
    if str(os.getppid()) != parent:  # the bring-up died before the prctl took effect
        sys.exit(EXIT_INTERRUPTED)


def main(args: list[str] | None = None, default_name: str = "twin_node") -> NoReturn:
    """Entry point of `python -m windtwin_ros.node` and the per-node console scripts: runs the node
    and ends the process with its exit status (`end_process`)."""
    collector.hold()  # until the start barrier (windtwin.collector)
    end_process(run_node(args, default_name))


def run_node(args: list[str] | None = None, default_name: str = "twin_node") -> int:
    """Run one node of the twin in this process (its parameters from `args`); returns its exit status."""
    die_with_parent()
    args = sys.argv if args is None else args
    # Our own SIGINT/SIGTERM handlers only note the signal: the spin loop sees it within 0.1 s and
    # the node ends its run with a last diagnostics message, no exception raised in a callback
    # (rclpy's default handler makes the executor print FATAL and a traceback).
    stop = STOP_SIGNALS
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: stop.append(s))
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = EXIT_INTERRUPTED
    try:
        if not stop:
            scheduling.batch()  # before the node: the DDS threads its participant starts inherit it
            node = LockstepNode(default_name)
            code = spin_node(node, stop=stop)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        code = EXIT_INTERRUPTED
    except InputError as exc:
        print(f"{default_name}: error: {exc}", file=sys.stderr)
        code = 2
    finally:
        exit_after(DESTROY_LIMIT_S, code)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


# rclpy's Node.destroy_node at times busy-waits forever for its node handle after the run is over
# (destroy_when_not_in_use; seen here in farms of 6-8 turbines, the node's work done and flushed),
# and a bring-up waits for its children to end: the process ends this long after the run anyway.
# The busy wait can hold the GIL (seen in a clean-clone CI run: 12 min at 100 % CPU in
# destroy_node, the timer thread never woke), so a SIGALRM with its default action, which the
# kernel carries out without Python, ends the process TEARDOWN_ALARM_S later still; the bring-up
# and the hosts' nodes.sh read that signal as "run over, teardown hung" (`bringup._exit_code`).
# The barrier's graph must stay complete this long before stamp 0 goes out: a publisher sees a
# reader matched (get_subscription_count) before that reader has matched the publisher, and a
# volatile reader takes nothing sent before its own match (a recorder lost stamp 0 of one
# topic in about 1 of 4 runs of the processes layout without it).
GRAPH_SETTLE_S = 0.25

DESTROY_LIMIT_S = 5.0
# s after DESTROY_LIMIT_S (whole seconds: alarm(2)). It was 60, so that a slow teardown that does
# end kept its own exit code; since end_process skips the interpreter's finalization the teardown
# is destroy_node and rclpy's shutdown (0.1 s here), and a hung one (2 of about 25 runs of
# `up --duration 60` one evening, after the tower's or rotor's run was over and flushed) held the
# whole `windtwin up` 65 s past its end
TEARDOWN_ALARM_S = 10


def exit_after(seconds: float, code: int, alarm_s: int = TEARDOWN_ALARM_S) -> None:
    """End the process with `code` in `seconds` unless it has ended by then (a daemon timer), and
    by TEARDOWN_SIGNAL alarm_s later if the timer cannot run (the GIL held in C)."""
    import math
    import os
    import threading

    timer = threading.Timer(seconds, lambda: (sys.stdout.flush(), sys.stderr.flush(), os._exit(code)))
    timer.daemon = True
    timer.start()
    signal.signal(TEARDOWN_SIGNAL, signal.SIG_DFL)
    signal.alarm(int(math.ceil(seconds)) + int(alarm_s))


def end_process(code: int) -> NoReturn:
    """End a node process whose run is over and whose rclpy context is shut down: the atexit
    handlers run (logging's, and numba's where it is loaded) and standard output and error are
    flushed, then the process exits at once. The interpreter's own finalization (module teardown, then the DDS library's
    static destructors) is skipped: it took 0.2 s of a lone process here and 0.5-0.8 s of each of
    six node processes ending together, between the last step and the end of `windtwin up`."""
    import atexit
    import os

    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass  # a closed or broken pipe: nothing more can be said there
    os._exit(code)


if __name__ == "__main__":
    main()
