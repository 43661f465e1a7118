"""In-process delivery between the twin nodes of one process (`windtwin_ros.intra`), and the
executor's slices of wall time (`windtwin_ros.node.spin_for`).

The first tests drive `IntraProcess` with a stand-in executor that only queues tasks, so the rounds
of delivery can be seen one by one. The others run the twin: the toy twin in one process, its payloads
through intra-process delivery, against the same run through DDS only and against the offline master.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("rclpy")

from windtwin_ros.intra import IntraProcess  # noqa: E402

from ros_helpers import COUPLING, TOY, domain, offline_bag  # noqa: E402


class QueuedTasks:
    """An executor's create_task that runs nothing until told: one list per round."""

    def __init__(self):
        self.tasks = []

    def create_task(self, fn):
        self.tasks.append(fn)

    def run_round(self) -> int:
        tasks, self.tasks = self.tasks, []
        for fn in tasks:
            fn()
        return len(tasks)


def test_a_payload_goes_to_every_reader_of_its_topic_in_the_next_round_only():
    tasks = QueuedTasks()
    bus = IntraProcess(tasks, ["/wt1/a", "/wt1/b", "/wt1/c"])
    got = []
    bus.subscribe("/wt1/a/out", lambda p: got.append(("b", p)))
    bus.subscribe("/wt1/a/out", lambda p: got.append(("c", p)))
    bus.subscribe("/wt1/b/out", lambda p: got.append(("a", p)))
    bus.publish("/wt1/a/out", b"one")
    bus.publish("/wt1/a/out", b"two")
    bus.publish("/wt1/nobody/out", b"lost")     # no reader here: DDS alone carries it
    assert got == [] and len(tasks.tasks) == 1   # one task for the round, nothing delivered yet
    assert tasks.run_round() == 1
    assert got == [("b", b"one"), ("c", b"one"), ("b", b"two"), ("c", b"two")]
    assert bus.delivered == 4 and not tasks.tasks


def test_what_a_reader_publishes_while_it_is_served_waits_for_the_next_round():
    tasks = QueuedTasks()
    bus = IntraProcess(tasks, ["/wt1/a", "/wt1/b"])
    trail = []

    def b_reads(payload):
        trail.append(("b", payload))
        bus.publish("/wt1/b/out", payload + b"'")

    bus.subscribe("/wt1/a/out", b_reads)
    bus.subscribe("/wt1/b/out", lambda p: trail.append(("a", p)))
    bus.publish("/wt1/a/out", b"x")
    tasks.run_round()
    assert trail == [("b", b"x")]    # a's reading of b's answer is not nested inside b's callback
    assert len(tasks.tasks) == 1
    tasks.run_round()
    assert trail == [("b", b"x"), ("a", b"x'")]


def test_a_reader_unsubscribed_gets_nothing_more_not_even_what_was_queued():
    tasks = QueuedTasks()
    bus = IntraProcess(tasks, ["/wt1/a", "/wt1/b"])
    got = []
    reader = lambda p: got.append(p)  # noqa: E731
    bus.subscribe("/wt1/a/out", reader)
    bus.publish("/wt1/a/out", b"queued")
    bus.unsubscribe([reader])
    bus.publish("/wt1/a/out", b"later")
    tasks.run_round()
    assert got == [] and bus.readers_of("/wt1/a/out") == 0


def test_holds_names_the_nodes_of_this_process_and_their_replayers():
    bus = IntraProcess(QueuedTasks(), ["/wt1/aero", "/wt1/wind_drive", "/wt2/rotor"])
    assert bus.holds("/wt1", ("aero", "aero_drive"))
    assert bus.holds("/wt1/", ("wind", "wind_drive"))
    assert not bus.holds("/wt1", ("rotor", "rotor_drive"))   # that rotor is another turbine's
    assert bus.holds("/wt2", ("rotor", "rotor_drive"))


def test_one_process_hands_payloads_over_in_memory_with_the_bytes_of_dds_and_of_the_master(tmp_path, monkeypatch):
    from windtwin.bag.reader import payload_digest
    from windtwin_ros.bringup import run

    delivered, buses, subscribed = [], [], []
    plain, made, subscribe = IntraProcess._deliver, IntraProcess.__init__, IntraProcess.subscribe
    monkeypatch.setattr(IntraProcess, "_deliver", lambda self: (plain(self), delivered.append(self.delivered)))
    monkeypatch.setattr(IntraProcess, "__init__", lambda self, *a, **kw: (made(self, *a, **kw), buses.append(self))[0])
    monkeypatch.setattr(IntraProcess, "subscribe", lambda self, t, cb: (subscribed.append(t), subscribe(self, t, cb)))
    digests = {}
    for intra in (True, False):
        bag = tmp_path / f"intra-{intra}.mcap"
        summary = run({"duration_s": 0.5}, layout="single", record=str(bag), domain_id=domain(), twin_factory=TOY,
                      intra_process=intra, echo=None)
        assert summary.exit_code == 0, summary.format()
        digests[intra] = payload_digest(bag, COUPLING + ["/clock"])
        if intra:
            # every coupling payload of the 50 steps reached its readers in this process from here
            assert delivered and delivered[-1] >= 50 * 6, delivered[-1:]
            through_intra = len(delivered)
            # the supervisor took the pacing topic from here too, and counted every step
            from windtwin.cosim.wiring import TWIN_WIRING

            pacing = "/wt1/wind/inflow"
            assert buses[-1].others == {pacing: 1}
            assert subscribed.count(pacing) == len(TWIN_WIRING.readers("wind/inflow")) + 1
            assert summary.steps == 50, summary.format()
    assert len(delivered) == through_intra   # and none without it
    offline_bag(tmp_path / "offline.mcap", 0.5)
    digests["offline"] = payload_digest(tmp_path / "offline.mcap", COUPLING + ["/clock"])
    assert len(set(digests.values())) == 1, digests


def test_a_sigint_ends_a_run_of_one_process_going_as_fast_as_it_can():
    """The nodes of one process keep its executor busy from the first step to the last; the
    bring-up's loop must still come back to see the signal (it did not before 2026-12-25: a
    300 s run went on to its end)."""
    cmd = [sys.executable, "-m", "windtwin", "up", "--twin-factory", TOY, "--layout", "single",
           "--duration", "3000", "--no-progress", "--domain-id", str(domain())]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(6.0)
        assert proc.poll() is None, proc.communicate()[0]
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, out
    assert "stopped by SIGINT" in out and "Traceback" not in out
    assert "of 300000 steps" in out and took < 10.0, out


def test_one_process_writes_to_dds_only_what_a_reader_outside_reads(monkeypatch):
    """With every reader of a coupling topic in the process, its payloads are not written to DDS
    (as rclcpp's intra-process publisher does); a subscriber that joins mid-run (another DDS
    participant) is matched and gets every stamp from then on."""
    import threading

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.publisher import Publisher
    from sensor_msgs.msg import JointState

    from windtwin.bag import cdr
    from windtwin_ros.bringup import run
    from windtwin_ros.qos import twin_qos

    writes: dict[str, int] = {}
    plain = Publisher.publish

    def counted(self, msg):
        writes[self.topic_name] = writes.get(self.topic_name, 0) + 1
        return plain(self, msg)

    monkeypatch.setattr(Publisher, "publish", counted)
    dom = domain()
    topic = "/wt1/drivetrain/state"
    stamps: list[int] = []
    done = threading.Event()

    def late_reader():
        time.sleep(2.0)     # the twin is running by then (paced: 4 s of simulated time)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=dom)
        node = rclpy.create_node("late_reader", context=context)
        node.create_subscription(JointState, topic, lambda raw: stamps.append(cdr.header_stamp_ns(raw)),
                                 twin_qos(), raw=True)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        while not done.is_set():
            executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
        context.try_shutdown()

    reader = threading.Thread(target=late_reader, daemon=True)
    reader.start()
    try:
        summary = run({"duration_s": 4.0}, layout="single", pace="realtime", domain_id=dom, twin_factory=TOY,
                      echo=None)
    finally:
        done.set()
        reader.join(timeout=30)
    assert summary.exit_code == 0, summary.format()
    steps = summary.steps
    assert steps == 400, summary.format()
    # no reader outside: the other coupling topics were never written to DDS
    for other in COUPLING:
        if other != topic:
            assert writes.get(other, 0) == 0, (other, writes)
    # the late reader's topic from its match on, every stamp once and in order
    assert 0 < writes.get(topic, 0) < steps, writes
    assert len(stamps) >= writes[topic] - 5 and len(stamps) > 100, (len(stamps), writes[topic])
    step_ns = stamps[1] - stamps[0]
    assert step_ns > 0 and all(b - a == step_ns for a, b in zip(stamps, stamps[1:]))
    assert stamps[-1] == steps * step_ns
