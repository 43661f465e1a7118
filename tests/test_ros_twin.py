"""The ROS 2 twin for real: bring-up, recording, determinism, replay and faults.

Each test runs its ROS participants with its own ROS_DOMAIN_ID and leaves no process behind.
Most use the toy twin (`windtwin_ros.toy`: the real nodes, topics and codec, tiny dynamics) so
that a run takes a fraction of a second; one slow test runs the real twin.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("rclpy")
rosbags = pytest.importorskip("rosbags")

from windtwin.bag.reader import open_bag, payload_digest, read_messages  # noqa: E402

pytestmark = pytest.mark.ros

from ros_helpers import TOY, COUPLING, alive, cmdline, domain, finish_up, offline_bag, start_up  # noqa: E402

def test_a_paced_run_reads_real_time_from_its_first_computed_steps():
    """The summary times the run from the second computed step: stamp 0 goes out before the graph
    has settled (GRAPH_SETTLE_S) and the pacer counts real time from the moment its loop has
    closed once (Lockstep.advance at step 1), so a wall time counted from stamp 0 read 0.94-0.98
    for 10 s runs, and less for short ones.

    The claim holds only for a run whose pacer kept its schedule, and the summary says whether it
    did (its lateness). A host that cannot keep a 100 Hz pace reads below 1 and rightly so: CI
    once ran the toy graph at 87 steps/s, the pacer 1.2 s late at p50, and read 0.87. Such a run
    is tried again, up to three runs in all."""
    from windtwin_ros.bringup import run

    kept_pace = 0.050  # s of p99 lateness; on schedule it reads 1-2 ms (benchmarks/bench_ros.py)
    tried = []
    for _ in range(3):
        summary = run({"duration_s": 2.0}, layout="processes", pace="realtime", domain_id=domain(),
                      twin_factory=TOY, echo=None)
        assert summary.exit_code == 0, summary.format()
        assert summary.steps == 200 and summary.timed_steps == 198 and summary.resets == 0
        assert summary.lateness_ms("p50") > 0, summary.format()  # it was paced, and says so
        if summary.lateness_ms("p99") < kept_pace * 1e3:
            break
        tried.append(summary.format())
    else:
        pytest.skip("the host kept no 100 Hz pace in three runs:\n" + "\n".join(tried))
    # counted from stamp 0 it read below 0.98; a host stall after the first timed step reads
    # above 1, since the pacer keeps its schedule and catches the stall up (1.03 once, beside
    # another CPU-bound job on the 2 cores)
    assert 0.98 <= summary.real_time_factor <= 1.10, summary.format()


def test_back_to_back_bring_ups_in_one_process_record_every_message(tmp_path):
    """Each bring-up destroys all the nodes of its process: a recorder left alive kept its DDS
    readers matched, and the next bring-up in the process took them for its own recorder at the
    start barrier and recorded nothing of some topics (7 of 10 runs)."""
    from windtwin_ros.bringup import run

    dom = domain()
    for i in range(3):
        bag = tmp_path / f"run{i}.mcap"
        summary = run({"duration_s": 0.3}, layout="processes", record=str(bag), domain_id=dom, twin_factory=TOY,
                      echo=None)
        assert summary.exit_code == 0, summary.format()
        assert all(summary.recorded[topic] == 31 for topic in COUPLING), summary.recorded


def test_a_bag_that_misses_messages_of_the_run_fails_it_saying_so(tmp_path, monkeypatch):
    from windtwin_ros import recorder as rec
    from windtwin_ros.bringup import run

    on_message = rec.Recorder._on_message

    def dropping(self, topic, stamped, payload):
        if topic == "/wt1/rotor/state" and self.counts.get(topic, 0) >= 10:
            return                                   # as if the bag had lost the rest of one topic
        on_message(self, topic, stamped, payload)

    monkeypatch.setattr(rec.Recorder, "_on_message", dropping)
    summary = run({"duration_s": 0.3}, layout="single", record=str(tmp_path / "b.mcap"), domain_id=domain(),
                  twin_factory=TOY, echo=None)
    assert summary.exit_code == 6, summary.format()
    assert "recorder: messages of the run missing from the bag: /wt1/rotor/state 10 of 31" in summary.problems


def test_multiprocess_run_recorded_and_read_back_with_rosbags(tmp_path):
    from rosbags.highlevel import AnyReader
    from windtwin_ros.bringup import run

    bag = tmp_path / "up.mcap"
    summary = run({"duration_s": 1.0}, layout="processes", record=str(bag), domain_id=domain(), twin_factory=TOY,
                  echo=None)
    assert summary.exit_code == 0, summary.format()
    assert summary.steps == 100 and summary.real_time_factor > 0
    with AnyReader([bag]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        for topic in COUPLING + ["/clock", "/wt1/diagnostics"]:
            assert topic in topics
        assert topics["/wt1/aero/loads"] == "sensor_msgs/msg/JointState"
        stamps: dict[str, list[int]] = {}
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic in COUPLING:
                stamps.setdefault(conn.topic, []).append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
        for conn in reader.connections:
            qos = conn.ext.offered_qos_profiles[0]
            assert qos.reliability.name == "RELIABLE" and qos.depth == 1000, conn.topic
    for topic in COUPLING:
        assert sorted(stamps[topic]) == [k * 10_000_000 for k in range(101)], topic  # one per step, none lost
    diag = [s for s in summary.statuses.values() if s["name"] == "/wt1/aero"]
    assert diag and diag[0]["level"] == 0 and "energy_residual_j/aero-rotor" in diag[0]["values"]


def test_layouts_and_offline_master_carry_identical_payloads(tmp_path):
    from windtwin_ros.bringup import run

    digests, residuals = {}, {}
    for layout in ("single", "processes", "turbines"):
        bag = tmp_path / f"{layout}.mcap"
        summary = run({"duration_s": 0.5}, layout=layout, record=str(bag), domain_id=domain(), twin_factory=TOY,
                      echo=None)
        assert summary.exit_code == 0, summary.format()
        digests[layout] = payload_digest(bag, COUPLING + ["/clock"])
        residuals[layout] = summary.energy_residual_j
    result = offline_bag(tmp_path / "offline.mcap", 0.5)
    for value in residuals.values():  # the nodes' bond audits add up to the master's
        assert value == pytest.approx(result.energy_residual, rel=1e-12)
    digests["offline"] = payload_digest(tmp_path / "offline.mcap", COUPLING + ["/clock"])
    assert len(set(digests.values())) == 1, digests


def test_nan_input_is_rejected_naming_topic_and_entry(tmp_path):
    from windtwin_ros.bringup import run

    bag = tmp_path / "nan.mcap"
    summary = run({"duration_s": 1.0, "toy": {"nan_at_s": 0.3}}, layout="single", record=str(bag),
                  domain_id=domain(), twin_factory=TOY, echo=None)
    assert summary.exit_code == 3
    text = " ".join(summary.problems)
    assert "/wt1/aero/loads entry rotor_torque effort = nan" in text
    assert open_bag(bag).info().message_count > 0  # finished and readable


def test_replay_round_trip_and_drive(tmp_path):
    import threading

    from windtwin_ros.bringup import run
    from windtwin_ros.recorder import record
    from windtwin_ros.replay import play

    source = tmp_path / "source.mcap"
    assert run({"duration_s": 0.5}, layout="single", record=str(source), domain_id=domain(), twin_factory=TOY,
               echo=None).exit_code == 0

    # plain replay into a recorder: same payload stream
    dom = domain()
    copy = tmp_path / "copy.mcap"
    done = threading.Event()
    counts = {}
    thread = threading.Thread(target=lambda: counts.update(
        record(COUPLING, str(copy), domain_id=dom, stop=done.is_set)))
    thread.start()
    try:
        time.sleep(1.0)
        n = play(str(source), rate=20.0, topics=COUPLING, domain_id=dom, wait_for_subscribers_s=5.0)
        time.sleep(0.5)
    finally:
        done.set()
        thread.join(10)
    assert n == 6 * 51 and counts == {t: 51 for t in COUPLING}
    assert payload_digest(copy, COUPLING) == payload_digest(source, COUPLING)

    # drive: the recorded wind and controller commands in place of those nodes -> the same loads
    driven = tmp_path / "driven.mcap"
    summary = run({"duration_s": 0.5}, layout="single", record=str(driven), domain_id=domain(), twin_factory=TOY,
                  drive={"wind": str(source), "controller": str(source)}, echo=None)
    assert summary.exit_code == 0, summary.format()
    assert payload_digest(driven, COUPLING) == payload_digest(source, COUPLING)


def test_replay_errors_are_clear(tmp_path):
    from windtwin.errors import InputError
    from windtwin_ros.replay import play

    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a bag at all")
    with pytest.raises(InputError, match="MCAP"):
        play(str(junk))
    source = tmp_path / "s.mcap"
    offline_bag(source, 0.1)
    with pytest.raises(InputError, match="topics"):
        play(str(source), topics=["/wt9/nothing"])


def test_killed_node_is_reported_and_the_bag_stays_readable(tmp_path):
    proc, bag, nodes = start_up(tmp_path)
    aero = [p for p in nodes if "__node:=aero" in cmdline(p)]
    try:
        assert aero, "the aero node did not start"
        time.sleep(3.0)  # the run is under way (paced at real time; the first steps may wait on late nodes)
        os.kill(aero[0], signal.SIGKILL)
    finally:
        out = finish_up(proc, nodes)
    assert proc.returncode == 4, out
    assert "fault: node /wt1/aero was killed by signal 9 (SIGKILL) at t = " in out
    assert "missing /wt1/aero/loads from node /wt1/aero" in out
    from windtwin.bag.cdr import decode

    stale = [decode(m.type_name, m.payload) for m in read_messages(bag, ["/wt1/diagnostics"])]
    levels = {s["name"]: s["level"] for d in stale for s in d["status"]}
    assert levels.get("/wt1/rotor") == 3 or levels.get("/wt1/wind") == 3
    assert not [p for p in nodes if alive(p)]


def test_sigint_leaves_a_finished_bag_and_no_process(tmp_path):
    proc, bag, nodes = start_up(tmp_path)
    try:
        assert len(nodes) == 6
        time.sleep(3.0)  # the first steps may wait on nodes still at their start barrier
        proc.send_signal(signal.SIGINT)
    finally:
        out = finish_up(proc, nodes)
    assert proc.returncode == 130, out
    info = open_bag(bag).info()
    counts = {t.topic: t.message_count for t in info.topics}
    assert counts["/wt1/aero/loads"] > 50
    assert not [p for p in nodes if alive(p)]


@pytest.mark.slow
def test_sigkill_of_the_recorder_loses_little_and_bag_repair_recovers_it(tmp_path):
    proc, bag, nodes = start_up(tmp_path)
    try:
        time.sleep(5.0)  # a few seconds of the run, paced at real time, after a staggered start
        proc.kill()
    finally:
        finish_up(proc, nodes)
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and [p for p in nodes if alive(p)]:
        time.sleep(0.1)
    assert not [p for p in nodes if alive(p)]  # the nodes follow their parent
    fixed = tmp_path / "fixed.mcap"
    result = subprocess.run([sys.executable, "-m", "windtwin", "bag-repair", str(bag), "-o", str(fixed)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    counts = {t.topic: t.message_count for t in open_bag(fixed).info().topics}
    # at most the last chunk interval (1 s of wall time) is lost
    assert counts["/wt1/aero/loads"] >= 150


@pytest.mark.slow
def test_real_twin_processes_equal_offline_simulate(tmp_path):
    from windtwin.cosim.config import load_config
    from windtwin.cosim.twin import build_twin
    from windtwin_ros.bringup import run

    bag = tmp_path / "real.mcap"
    summary = run({"duration_s": 0.5}, layout="processes", record=str(bag), domain_id=domain(), echo=None)
    assert summary.exit_code == 0, summary.format()
    offline_bag(tmp_path / "offline.mcap", 0.5, factory=lambda c: build_twin(load_config(c)))
    assert payload_digest(bag, COUPLING + ["/clock"]) == payload_digest(tmp_path / "offline.mcap", COUPLING + ["/clock"])
    assert summary.energy_residual_j > 0


def test_a_node_started_by_hand_reads_its_params_file_and_reports_a_missing_graph(tmp_path):
    from windtwin_ros.params import write_params_file

    params = write_params_file(tmp_path / "aero.yaml", "/wt7", "aero", {"duration_s": 1.0, "rate_hz": 50.0},
                               twin_factory=TOY, startup_timeout_s=1.0)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    result = subprocess.run([sys.executable, "-m", "windtwin_ros.node", "--ros-args", "-r", "__node:=aero",
                             "-r", "__ns:=/wt7", "--params-file", str(params)],
                            capture_output=True, text=True, timeout=60, env=env)
    assert result.returncode == 4, result.stderr
    assert "graph incomplete" in result.stderr and "/wt7/aero/loads has 0/3 twin" in result.stderr


@pytest.mark.slow
def test_modal_twin_processes_equal_offline_simulate(tmp_path):
    """The modal structure's units (structure.model: modal) in seven processes give the offline
    master's bytes."""
    from windtwin.cosim.config import load_config
    from windtwin.cosim.twin import build_twin
    from windtwin.cosim.wiring import MODAL_WIRING
    from windtwin_ros.bringup import run

    modal = {"structure": {"model": "modal"}, "wind": {"type": "steady", "speed": 8.0}, "rate_hz": 100.0}
    topics = [f"/wt1/{t.name}" for t in MODAL_WIRING.topics] + ["/clock"]
    bag = tmp_path / "modal.mcap"
    summary = run(dict(modal, duration_s=0.5), layout="processes", record=str(bag), domain_id=domain(), echo=None)
    assert summary.exit_code == 0, summary.format()
    offline_bag(tmp_path / "offline.mcap", 0.5, factory=lambda c: build_twin(load_config(dict(modal, **c))))
    assert payload_digest(bag, topics) == payload_digest(tmp_path / "offline.mcap", topics)


@pytest.mark.slow
def test_aerodyn5_inflow_processes_equal_offline_simulate(tmp_path):
    """`aero.dynamic_inflow: oye_aerodyn5` keeps the previous step's wind in the aero node (not a
    state on any topic): a wind step inside the run gives the offline master's bytes."""
    from windtwin.cosim.config import load_config
    from windtwin.cosim.twin import build_twin
    from windtwin_ros.bringup import run

    held = {"aero": {"dynamic_inflow": "oye_aerodyn5"},
            "wind": {"type": "step", "speed": 8.0, "final_speed": 10.0, "t_start": 0.2}}
    bag = tmp_path / "held.mcap"
    summary = run(dict(held, duration_s=0.5), layout="processes", record=str(bag), domain_id=domain(), echo=None)
    assert summary.exit_code == 0, summary.format()
    offline_bag(tmp_path / "offline.mcap", 0.5, factory=lambda c: build_twin(load_config(dict(held, **c))))
    assert payload_digest(bag, COUPLING + ["/clock"]) == payload_digest(tmp_path / "offline.mcap", COUPLING + ["/clock"])
    oye = dict(held, aero={"dynamic_inflow": "oye"})
    offline_bag(tmp_path / "oye.mcap", 0.5, factory=lambda c: build_twin(load_config(dict(oye, **c))))
    assert payload_digest(bag, COUPLING + ["/clock"]) != payload_digest(tmp_path / "oye.mcap", COUPLING + ["/clock"])
