"""The control protocol of windtwin_ros.control without a ROS graph: pause, step, resume and
reset on the toy twin's six locksteps, messages delivered in a shuffled order (each writer's
messages in order, as reliable DDS delivers them), against the offline master.

What must hold: the hold of every node follows from the pacer's hold and the wiring alone
(`hold_offsets`), a paused or stepped run carries the offline bytes, and after a reset every
node starts again from its spec, so the new run carries the offline bytes from stamp 0 and the
old one ends where the holds say.
"""

from __future__ import annotations

import random

import pytest

from windtwin.cosim.master import Master
from windtwin.cosim.wiring import TWIN_WIRING

pytest.importorskip("rclpy")

from windtwin_ros import control  # noqa: E402
from windtwin_ros.lockstep import Lockstep  # noqa: E402
from windtwin_ros.toy import build_toy_twin  # noqa: E402
from windtwin_ros.twin_io import TwinStepper  # noqa: E402

N_STEPS = 40


def offline(n_steps=N_STEPS):
    """Payloads per topic, stamp by stamp, of the offline master."""
    twin = build_toy_twin({"duration_s": n_steps / 100})
    streams = {}

    class Sink:
        def add_topic(self, *a, **k):
            pass

        def write(self, topic, payload, stamp):
            streams.setdefault(topic, []).append(payload)

    Master(twin).run(twin.n_steps, writer=Sink(), record_clock=False)
    return {topic.split("/", 2)[2]: payloads for topic, payloads in streams.items()}


class Graph:
    """Six locksteps of the toy twin joined by an in-memory network with shuffled delivery."""

    def __init__(self, seed: int, n_steps: int = N_STEPS):
        self.twin = build_toy_twin({"duration_s": n_steps / 100})
        wiring = self.twin.wiring
        self.rng = random.Random(seed)
        self.pacer_name = control.pacer_role(wiring)
        self.offsets = control.hold_offsets(wiring, self.pacer_name)
        self.readers = {t.name: wiring.readers(t.name) for t in wiring.topics}
        self.topic_of = {n: wiring.topic_of(n).name for n in wiring.node_names}
        self.queues: dict[tuple[str, str], list[bytes]] = {}  # (writer topic, reader) -> in order
        self.commands: dict[str, list[control.Command]] = {n: [] for n in wiring.node_names}
        self.sent: dict[str, list[bytes]] = {t: [] for t in self.readers}
        self.nodes = {}
        for name in wiring.node_names:
            ls = Lockstep(TwinStepper(self.twin, name), list(wiring.waits(name)), self.twin.step_ns,
                          self.twin.n_steps)
            follower = control.CommandFollower(ls, self.offsets[name], lambda name=name: self._restart(name))
            self.nodes[name] = (ls, follower)
        ls, follower = self.nodes[self.pacer_name]
        self.pacer = control.Pacer(ls, follower, self._broadcast, max(self.offsets.values()))

    def _broadcast(self, command):
        for name in self.nodes:
            if name != self.pacer_name:
                self.commands[name].append(command)

    def _send(self, name, payloads):
        for topic, payload in payloads.items():
            self.sent[topic].append(payload)
            for reader in self.readers[topic]:
                self.queues.setdefault((topic, reader), []).append(payload)

    def _restart(self, name):
        ls, _ = self.nodes[name]
        self._send(name, ls.restart())

    def start(self):
        for name, (ls, _) in self.nodes.items():
            self._send(name, ls.start())

    def _step_all(self):
        for name, (ls, follower) in self.nodes.items():
            while True:
                follower.apply()
                if not ls.ready():
                    break
                out, _ = ls.advance()
                self._send(name, out)

    def run(self, until=lambda: False, limit=100_000):
        """Deliver one message (or command) at a time, in random order, until nothing moves."""
        for _ in range(limit):
            self._step_all()
            if until():
                return
            pending = [key for key, q in self.queues.items() if q] + [("command", n) for n, q in self.commands.items() if q]
            if not pending:
                return
            key = self.rng.choice(pending)
            if key[0] == "command":
                ls, follower = self.nodes[key[1]]
                follower.offer(self.commands[key[1]].pop(0))
            else:
                topic, reader = key
                self.nodes[reader][0].offer(topic, self.queues[key].pop(0))
        raise AssertionError("the graph did not settle")

    def ks(self):
        return {name: ls.k for name, (ls, _) in self.nodes.items()}


def test_hold_offsets_follow_the_waits_of_the_wiring():
    assert control.pacer_role(TWIN_WIRING) == "wind"
    # the controller reads the wind directly (a DISCON library's record 27, issue 10): one step from the pacer
    assert control.hold_offsets(TWIN_WIRING, "wind") == {"wind": 0, "aero": 1, "rotor": 2, "drivetrain": 2,
                                                          "tower": 3, "controller": 1}


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_pause_holds_every_node_where_the_offsets_say_and_the_bytes_stay_offline(seed):
    reference = offline()
    g = Graph(seed)
    g.start()
    g.run(until=lambda: g.nodes["wind"][0].k >= 7)
    ok, message = g.pacer.pause()
    assert ok, message
    hold = g.nodes["wind"][0].k
    g.run()
    assert g.ks() == {name: hold + d for name, d in g.offsets.items()}  # the graph stands still
    assert all(ls.held and ls.stalled_for() == 0.0 for ls, _ in g.nodes.values())
    # the holds are where the graph stops by itself: but for the pacer, no node has its next inputs
    assert all(ls.missing() for name, (ls, _) in g.nodes.items() if name != "wind")
    assert not g.pacer.pause()[0]  # already paused
    ok, message = g.pacer.step(5)
    assert ok and "5 steps" in message
    g.run()
    assert g.ks() == {name: hold + 5 + d for name, d in g.offsets.items()}
    assert g.pacer.resume()[0]
    g.run()
    assert all(ls.done for ls, _ in g.nodes.values())
    assert g.sent == reference  # pausing and stepping change nothing in the bytes


@pytest.mark.parametrize("seed", [4, 5, 6])
@pytest.mark.parametrize("paused", [False, True])
def test_a_reset_restarts_every_node_from_its_spec_at_stamp_0(seed, paused):
    reference = offline()
    g = Graph(seed)
    g.start()
    g.run(until=lambda: g.nodes["wind"][0].k >= 9)
    if paused:
        assert g.pacer.pause()[0]
        g.run()
    hold = g.nodes["wind"][0].k
    ok, message = g.pacer.reset()
    assert ok, message
    g.run()
    assert all(ls.epoch == 1 for ls, _ in g.nodes.values())
    if paused:  # paused stays paused, at stamp 0 of the new run
        assert g.ks() == g.offsets
        assert g.pacer.resume()[0]
        g.run()
    assert all(ls.done for ls, _ in g.nodes.values())
    for name, topic in g.topic_of.items():
        last_old = hold + g.offsets[name]  # the old run ends at the node's hold
        assert g.sent[topic] == reference[topic][:last_old + 1] + reference[topic], (name, hold)


def test_a_reset_too_close_to_the_end_is_refused():
    g = Graph(7, n_steps=12)
    g.start()
    g.run(until=lambda: g.nodes["wind"][0].k >= 10)
    ok, message = g.pacer.reset()
    assert not ok and "too close to the end" in message
    g.run()
    assert all(ls.done and ls.epoch == 0 for ls, _ in g.nodes.values())


def test_a_recorder_keeps_log_times_growing_over_a_reset():
    """`RunOffsets`: run 1 of each topic starts at the offset its reset command names, the clock
    topic follows the turbine whose commands name it; a message that comes before its command waits."""
    offsets = control.RunOffsets()
    control_topic = "/wt1/" + control.CONTROL_TOPIC
    offsets.note(control_topic, control.Command(control.HOLD, 0, 0, clock_topic="/clock"))
    assert [offsets.run_of("/wt1/wind/inflow", k * 10) for k in range(3)] == [0, 0, 0]
    assert offsets.run_of("/wt1/wind/inflow", 0) == 1  # a second stamp 0: the next run
    assert offsets.offset("/wt1/wind/inflow", 1) is None  # its command not here yet: wait
    offsets.note(control_topic, control.Command(control.RESET, 0, 2, log_offset_ns=60))
    assert offsets.offset("/wt1/wind/inflow", 1) == 60 and offsets.offset("/clock", 1) == 60
    assert offsets.offset("/wt2/wind/inflow", 1) is None  # another turbine's runs are its own
    assert control.RunOffsets.control_namespace(control_topic) == "/wt1"
