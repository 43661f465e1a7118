"""The control surface of the live twin, used from outside as a ROS user would: services and
parameters called from a separate rclpy process (tests/twin_client.py), outside recorders and
players that must not lose the start, a live topic driving the wind. Each test on its own
ROS_DOMAIN_ID; the toy twin (windtwin_ros.toy) in six processes unless said otherwise.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from ros_helpers import COUPLING, TOY, domain, offline_bag, up_command  # noqa: E402

from windtwin.bag import cdr, read_messages  # noqa: E402
from windtwin.bag.reader import payload_digest  # noqa: E402
from windtwin.cosim.diagnostics import read_statuses  # noqa: E402
from windtwin.cosim.master import Master  # noqa: E402
from windtwin.cosim.runtime import ControlledUnit  # noqa: E402

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
STEP = 10_000_000
WIND = "/wt1/wind/inflow"


def ros_env(dom: int) -> dict:
    from windtwin_ros.bringup import ros_env as twin_env

    return twin_env(dom)


def client(dom: int, steps: list) -> list[dict]:
    """Run the steps in a separate rclpy process; its answers."""
    done = subprocess.run([sys.executable, str(HERE / "twin_client.py"), json.dumps(steps)], env=ros_env(dom),
                          capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-3000:]
    return [json.loads(line) for line in done.stdout.splitlines()]


def by_stamp(bag, topic):
    """[(log time, header stamp, payload)] of a topic."""
    return [(m.log_time_ns, cdr.header_stamp_ns(m.payload), m.payload) for m in read_messages(bag, [topic])]


def offline_payloads(duration: float, changes: dict[int, tuple[str, str, object]] | None = None) -> dict:
    """Payloads per topic of the offline master of the toy twin, with runtime settings requested
    before step k (changes: {k: (node, setting, value)}), through the nodes' own wrapper."""
    from windtwin_ros.toy import build_toy_twin

    twin = build_toy_twin({"duration_s": duration})
    for node in twin.wiring.node_names:
        twin.units[node] = ControlledUnit(twin.units[node], node)
    streams: dict[str, list] = {}

    class Sink:
        def add_topic(self, *a, **k):
            pass

        def write(self, topic, payload, stamp):
            streams.setdefault(topic, []).append(payload)

    def on_step(k, _audits):
        if k in (changes or {}):
            node, name, value = changes[k]
            twin.units[node].request(name, value)

    Master(twin).run(twin.n_steps, writer=Sink(), on_step=on_step)
    return streams


def test_services_and_a_setting_from_a_separate_client_process(tmp_path):
    dom = domain()
    bag = tmp_path / "run.mcap"
    up = subprocess.Popen(up_command("--twin-factory", TOY, "--duration", "1", "--paused", "--record", str(bag),
                                     "--pace", "realtime", "--domain-id", str(dom), "--timeout", "5"),
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        answers = client(dom, [
            ["wait", "/wt1", "paused at t = 0.000 s (step 0 of 100, run 1)"],
            ["pause", "/wt1"],
            ["param", "/wt1/wind", "step_count", 5],
            ["step", "/wt1"],
            ["wait", "/wt1", "paused at t = 0.050 s (step 5 of 100"],
            ["param", "/wt1/wind", "wind_speed_override", 14.0],
            ["param", "/wt1/wind", "wind_speed_override", "fast"],
            ["step", "/wt1"],
            ["wait", "/wt1", "paused at t = 0.100 s (step 10 of 100"],
            ["reset", "/wt1"],
            ["wait", "/wt1", "paused at t = 0.000 s (step 0 of 100, run 2)"],
            ["resume", "/wt1"],
            ["set_paused", "/wt1", True],
            ["set_paused", "/wt1", False],
        ])
        out, _ = up.communicate(timeout=120)
    finally:
        if up.poll() is None:
            up.kill()
            up.communicate()
    assert up.returncode == 0, out
    ok = [a["success"] for a in answers]
    assert ok == [True, False, True, True, True, True, False, True, True, True, True, True, True, True], answers
    assert "already paused" in answers[1]["message"]
    assert "wind_speed_override = 'fast'" in answers[6]["message"]  # one line: field, value, expected
    assert "reset 1 time(s)" in out

    # run 1: stamps 0..5 as planned, the override from stamp 6 on (the step it was applied at), held at 10
    wind = by_stamp(bag, WIND)
    restart = [i for i, (_, stamp, _) in enumerate(wind) if stamp == 0][1]
    first, second = wind[:restart], wind[restart:]
    assert [s for _, s, _ in first] == [k * STEP for k in range(11)]
    values = [cdr.decode("geometry_msgs/msg/Vector3Stamped", p)["vector"]["x"] for _, _, p in first]
    assert values[6:] == [14.0] * 5 and 14.0 not in values[:6]
    changed = offline_payloads(1.0, {5: ("wind", "wind_speed_override", 14.0)})
    planned = offline_payloads(1.0)
    from windtwin_ros import control
    from windtwin_ros.toy import TOY_WIRING

    offsets = control.hold_offsets(TOY_WIRING, "wind")
    for topic in COUPLING:
        stream = by_stamp(bag, topic)
        n_first = 10 + offsets[TOY_WIRING.topic(topic.split("/", 2)[2]).producer] + 1  # the old run ends at its hold
        assert [p for _, _, p in stream[:n_first]] == changed[topic][:n_first], topic
        # run 2 is the plan's run from its start, byte for byte
        assert [p for _, _, p in stream[n_first:]] == planned[topic], topic
        logs = [t for t, _, _ in stream]
        assert logs == sorted(logs) and len(set(logs)) == len(logs)  # log times keep growing over the reset
        assert stream[n_first][0] == (10 + 3 + 1) * STEP  # run 2 after the old run's last stamp
    assert [s for _, s, _ in second] == [k * STEP for k in range(101)]

    # what changed when: the setting in diagnostics at the stamp it took effect, the commands on twin/control
    events = []
    for m in read_messages(bag, ["/wt1/diagnostics", "/wt1/twin/control"]):
        stamp = cdr.stamp_ns(cdr.decode(m.type_name, m.payload)["header"]["stamp"])
        for st in read_statuses(cdr.decode(m.type_name, m.payload)):
            if m.topic.endswith("control") or st["values"].get("event"):
                events.append((m.topic.rsplit("/", 1)[1], stamp, st["message"]))
    assert ("diagnostics", 6 * STEP, "wind_speed_override = 14.0 from t = 0.060 s") in events
    commands = [(stamp, text) for topic, stamp, text in events if topic == "control"]
    assert [text.split(" at ")[0].split(":")[0] for _, text in commands] == ["hold", "hold", "hold", "reset", "run",
                                                                             "hold", "run"]
    assert commands[3][0] == 10 * STEP


def test_an_outside_recorder_started_before_up_gets_every_step(tmp_path):
    dom = domain()
    outside = tmp_path / "outside.mcap"
    recorder = subprocess.Popen([sys.executable, "-m", "windtwin", "record", "--all", "-o", str(outside),
                                 "--domain-id", str(dom)], env=ros_env(dom), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(2.0)
        done = subprocess.run(up_command("--twin-factory", TOY, "--duration", "1", "--wait-for-subscribers", "1",
                                         "--record", str(tmp_path / "own.mcap"), "--domain-id", str(dom)),
                              capture_output=True, text=True, timeout=180)
        assert done.returncode == 0, done.stdout + done.stderr
        time.sleep(1.0)
    finally:
        recorder.send_signal(signal.SIGINT)
        out, _ = recorder.communicate(timeout=30)
    assert recorder.returncode == 0, out
    reference = tmp_path / "offline.mcap"
    offline_bag(reference, 1.0)
    topics = COUPLING + ["/clock"]
    counts = {t: sum(1 for _ in read_messages(outside, [t])) for t in topics}
    assert counts == {t: 101 for t in topics}  # stamps 0 .. 1 s, none lost at the start
    assert payload_digest(outside, topics) == payload_digest(reference, topics)


def test_up_waits_for_a_named_node(tmp_path):
    """Named by --wait-for-node, the twin's first step waits for that node's subscriptions."""
    dom = domain()
    outside = tmp_path / "outside.mcap"
    up = subprocess.Popen(up_command("--twin-factory", TOY, "--duration", "0.5", "--wait-for-node", "windtwin_recorder",
                                     "--domain-id", str(dom)), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True)
    try:
        time.sleep(6.0)
        assert up.poll() is None  # still waiting: no such node yet
        recorder = subprocess.Popen([sys.executable, "-m", "windtwin", "record", "--all", "-o", str(outside),
                                     "--domain-id", str(dom)], env=ros_env(dom), stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True)
        out, _ = up.communicate(timeout=120)
        time.sleep(1.0)
        recorder.send_signal(signal.SIGINT)
        recorder.communicate(timeout=30)
    finally:
        for proc in (up,):
            if proc.poll() is None:
                proc.kill()
    assert up.returncode == 0, out
    counts = {t: sum(1 for _ in read_messages(outside, [t])) for t in COUPLING}
    assert counts == {t: 51 for t in COUPLING}


def test_a_live_topic_drives_the_wind_with_the_stamps_of_its_samples(tmp_path):
    """A 20 Hz 'met mast' (Vector3Stamped on /mast/wind, its own stamps from 1000 s on) drives the
    100 Hz twin: the wind at twin stamp t is the last sample stamped <= 1000 s + t."""
    dom = domain()
    bag = tmp_path / "driven.mcap"
    mast = subprocess.Popen([sys.executable, "-c", MAST], env=ros_env(dom), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        done = subprocess.run(up_command("--twin-factory", TOY, "--duration", "1", "--layout", "single",
                                         "--drive", "wind:=/mast/wind", "--record", str(bag), "--domain-id", str(dom),
                                         "--timeout", "10"),
                              capture_output=True, text=True, timeout=180)
    finally:
        mast.kill()
        mast.communicate()
    assert done.returncode == 0, done.stdout + done.stderr
    wind = [cdr.decode("geometry_msgs/msg/Vector3Stamped", p)["vector"]["x"] for _, _, p in by_stamp(bag, WIND)]
    assert wind == [6.0 + 0.25 * (k // 5) for k in range(101)]  # sample j (50 ms apart) holds for 5 steps


MAST = """
import time, rclpy
from rclpy.node import Node
from geometry_msgs.msg import Vector3Stamped
rclpy.init()
node = Node('mast', namespace='/mast')
pub = node.create_publisher(Vector3Stamped, 'wind', 10)
while pub.get_subscription_count() < 1:
    time.sleep(0.05)
time.sleep(0.5)
for j in range(60):
    msg = Vector3Stamped()
    stamp = 1000 * 10**9 + j * 50_000_000
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
    msg.vector.x = 6.0 + 0.25 * j
    pub.publish(msg)
    time.sleep(0.01)
time.sleep(30)
"""


def test_replay_drive_runs_as_long_as_the_bag(tmp_path):
    """Without --duration, `replay --drive` runs the bag's length (not the configuration's 60 s,
    which used to end at the bag's end with exit 3); a longer --duration is refused."""
    source = tmp_path / "source.mcap"
    offline_bag(source, 0.5)
    driven = tmp_path / "driven.mcap"
    done = subprocess.run([sys.executable, "-m", "windtwin", "replay", "--drive", "wind", "controller", str(source),
                           "--layout", "single", "--twin-factory", TOY, "--record", str(driven),
                           "--domain-id", str(domain())], capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "simulated 0.500 s in 50 of 50 steps" in done.stdout and "problem" not in done.stdout
    assert payload_digest(driven, COUPLING) == payload_digest(source, COUPLING)
    refused = subprocess.run([sys.executable, "-m", "windtwin", "replay", str(source), "--drive", "wind",
                              "--duration", "2", "--twin-factory", TOY, "--domain-id", str(domain())],
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines() == [
        "windtwin replay: error: --duration = 2.0: expected at most 0.5 s, the length of the driving bag"]


FORGER = """
import sys, time, rclpy
from windtwin_ros.control import RESET, Command
from windtwin_ros.qos import message_class, twin_qos
rclpy.init()
node = rclpy.create_node('forger', namespace='/wt1')
pub = node.create_publisher(message_class('diagnostic_msgs/msg/DiagnosticArray'), 'twin/control', twin_qos())
print('forging', flush=True)
end = time.monotonic() + 10
while time.monotonic() < end:
    pub.publish(Command(RESET, 0, 0).payload('/wt1/wind', 10_000_000))
    rclpy.spin_once(node, timeout_sec=0.01)
"""


def test_a_forged_command_on_the_control_topic_is_refused(tmp_path):
    """Only the pacer may write twin/control: a forged reset stops the twin (exit 5, tampered),
    and no node restarts."""
    from ros_helpers import finish_up, start_up

    dom = domain()
    proc, bag, nodes = start_up(tmp_path, "--domain-id", str(dom))
    forger = None
    try:
        time.sleep(2.0)
        forger = subprocess.Popen([sys.executable, "-c", FORGER], env=ros_env(dom), stdout=subprocess.PIPE, text=True)
        assert forger.stdout.readline().strip() == "forging"
        proc.wait(timeout=30)
    finally:
        out = finish_up(proc, nodes)
        if forger is not None:
            forger.kill()
            forger.wait()
    assert proc.returncode == 5, out
    assert "tampered" in out and "/wt1/forger" in out and "twin/control" in out
    for topic in COUPLING:
        stamps = [s for _, s, _ in by_stamp(bag, topic)]
        assert stamps.count(0) == 1 and stamps == sorted(stamps), topic  # one run: nothing restarted
