"""`windtwin monitor --once --json`, `windtwin topics` and the Foxglove bridge against a
fake twin: a small rclpy process publishing contract messages (encoded by windtwin.bag.cdr,
published as bytes like the real nodes) with known values, on its own ROS_DOMAIN_ID."""

from __future__ import annotations

import base64
import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros_helpers import read_ws_frame

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
WINDTWIN = [sys.executable, "-m", "windtwin"]
RATE_HZ = 50.0          # fake publishing rate, wall
SIM_STEP_NS = 10_000_000  # fake sim step: 10 ms per message -> real-time factor 0.5

# Known values the fake twin publishes and the dashboard must show.
ROTOR_SPEED = 1.2          # rad/s -> 11.459 rpm
GENERATOR_SPEED = 116.0    # rad/s
PITCH = 0.05               # rad -> 2.865 deg
POWER = 4.2e6              # W
TOWER_TOP = 0.31           # m


def fake_twin(namespace: str, seconds: float) -> None:
    """Publish every contract topic at RATE_HZ for `seconds` (run in a subprocess)."""
    import numpy as np
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from windtwin.cosim.codec import TopicCodec
    from windtwin.cosim.wiring import TWIN_WIRING
    from windtwin_ros.topics import message_class

    rclpy.init()
    node = Node("fake_twin", namespace=namespace)
    codec = TopicCodec(TWIN_WIRING, {"blades": 3, "elements": 3}, node.get_namespace())
    pubs = {t.name: node.create_publisher(message_class(t.type), t.name, 10) for t in TWIN_WIRING.topics}
    clock = node.create_publisher(message_class("rosgraph_msgs/msg/Clock"), "/clock", 10)
    diag = node.create_publisher(message_class("diagnostic_msgs/msg/DiagnosticArray"),
                                 "diagnostics", 10)
    element_position = np.array([[0.1, 0.2, 0.9], [0.1, 0.2, 1.0], [0.1, 0.2, 1.1]])
    outputs = {
        "wind": {"wind_speed": np.array([11.0])},
        "controller": {"pitch": np.array([PITCH]), "pitch_rate": np.array([0.0]),
                       "measured_generator_speed": np.array([GENERATOR_SPEED]),
                       "generator_torque": np.array([40e3]), "electrical_power": np.array([POWER])},
        "aero": {"element_force": np.ones((3, 3)), "element_force_ip": np.zeros((3, 3)), "rotor_torque": np.array([3.9e6]),
                 "thrust": np.array([7.0e5])},
        "rotor": {"element_position": element_position, "element_velocity": np.zeros((3, 3)),
                  "element_load": np.ones((3, 3)), "hub_velocity": np.array([0.0]),
                  "root_force": np.ones(3)},
        "drivetrain": {"rotor_angle": np.array([0.0]), "generator_angle": np.array([0.0]),
                       "rotor_speed": np.array([ROTOR_SPEED]),
                       "generator_speed": np.array([GENERATOR_SPEED]),
                       "lss_torque": np.array([1.0]), "hss_torque": np.array([1.0])},
        "tower": {"top_displacement": np.array([TOWER_TOP]), "top_velocity": np.array([0.0]),
                  "top_force": np.array([0.0])},
    }
    print("publishing", flush=True)  # the fixture waits for this line
    end = time.monotonic() + seconds
    try:
        _publish_loop(node, pubs, clock, diag, codec, outputs, end)
    except (KeyboardInterrupt, ExternalShutdownException):
        return  # SIGINT/SIGTERM from the fixture: rclpy has already shut down
    node.destroy_node()
    rclpy.shutdown()


def _publish_loop(node, pubs, clock, diag, codec, outputs, end):
    """Publish all topics every 1/RATE_HZ wall seconds, stamps SIM_STEP_NS apart."""
    import rclpy

    from windtwin.bag import cdr
    from windtwin.cosim.codec import clock_payload

    k = 0
    next_t = time.monotonic()
    while time.monotonic() < end:
        stamp = k * SIM_STEP_NS
        for name, y in outputs.items():
            pubs[codec.wiring.topic_of(name).name].publish(codec.encode(name, y, stamp))
        clock.publish(clock_payload(stamp))
        diag.publish(cdr.encode("diagnostic_msgs/msg/DiagnosticArray", {
            "header": {"stamp": cdr.stamp(stamp), "frame_id": ""},
            "status": [
                {"level": 0, "name": "wt1/aero", "message": "ok", "hardware_id": "wt1",
                 "values": [{"key": "step_rate", "value": "50.0"},
                            {"key": "energy_residual_J/aero-rotor", "value": "0.25"}]},
                {"level": 1, "name": "wt1/tower", "message": "late input", "hardware_id": "wt1",
                 "values": [{"key": "energy_residual_J/rotor-tower", "value": "0.5"}]},
            ]}))
        k += 1
        next_t += 1.0 / RATE_HZ
        rclpy.spin_once(node, timeout_sec=max(0.0, next_t - time.monotonic()))


def drain_check(count: int) -> None:
    """In one process: publish `count` coupling messages at once, let the monitor service its
    node for 0.5 s, print how many it processed (run in a subprocess, own domain)."""
    import rclpy
    from rclpy.node import Node

    from windtwin.bag import cdr
    from windtwin_ros.monitor import Monitor
    from windtwin_ros.topics import message_class

    rclpy.init()
    publisher_node = Node("burst_publisher", namespace="/wt1")
    pub = publisher_node.create_publisher(message_class("sensor_msgs/msg/JointState"),
                                          "drivetrain/state", 1000)
    monitor = Monitor("/wt1")
    deadline = time.monotonic() + 10
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        monitor.spin_for(0.05)
    for k in range(count):
        pub.publish(cdr.joint_state(k * SIM_STEP_NS, "hub", ["rotor", "generator"],
                                    [0.0, 0.0], [1.0, 97.0], [0.0, 0.0]))
    monitor.spin_for(0.5)
    print(monitor.state.counts.get("drivetrain/state", 0), len(monitor.state.arrivals), flush=True)


def _env(domain: int) -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "tests"), env.get("PYTHONPATH", "")])
    return env


def _domain(offset: int) -> int:
    from ros_helpers import domain

    return domain()


@pytest.fixture
def twin():
    """A fake twin publishing in /wt1 on a private domain; yields that domain."""
    domain = _domain(0)
    proc = subprocess.Popen(
        [sys.executable, "-c", "import test_monitor_live as t; t.fake_twin('/wt1', 20.0)"],
        env=_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Wait until it publishes (imports take seconds on a loaded machine).
        assert proc.stdout.readline().strip() == "publishing", proc.stderr.read()
        yield domain
    finally:
        _stop(proc)


def _stop(proc) -> None:
    """SIGTERM, then SIGKILL after 5 s: no process outlives its test."""
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _run(args, domain, timeout=30):
    return subprocess.run(WINDTWIN + args, env=_env(domain), capture_output=True, text=True,
                          timeout=timeout)


def test_monitor_once_json_shows_the_published_values(twin):
    result = _run(["monitor", "--once", "--json", "--timeout", "15"], twin)
    assert result.returncode == 0, result.stderr
    dash = json.loads(result.stdout)
    assert dash["missing"] == []
    assert dash["rotor_speed_rpm"] == pytest.approx(ROTOR_SPEED * 60 / (2 * math.pi))
    assert dash["generator_speed_rpm"] == pytest.approx(GENERATOR_SPEED * 60 / (2 * math.pi))
    assert dash["pitch_deg"] == pytest.approx(math.degrees(PITCH))
    assert dash["electrical_power_kw"] == pytest.approx(POWER / 1e3)
    assert dash["tower_top_fa_m"] == pytest.approx(TOWER_TOP)
    assert dash["blade_tip_flap_m"] == pytest.approx({"blade1": 0.9, "blade2": 1.0, "blade3": 1.1})
    assert dash["energy_residual_j"]["bonds"] == {"aero-rotor": 0.25, "rotor-tower": 0.5}
    assert dash["energy_residual_j"]["total"] == pytest.approx(0.75)
    assert dash["nodes"]["wt1/tower"]["level"] == "WARN"
    assert dash["nodes"]["wt1/aero"]["level"] == "OK"
    # 50 messages per wall second, 10 ms of sim time each: loose bounds for a loaded machine.
    assert 30.0 < dash["step_rate_hz"] < 70.0
    assert dash["real_time_factor"] == pytest.approx(dash["step_rate_hz"] * SIM_STEP_NS / 1e9)


def test_monitor_live_falls_back_to_lines_without_a_terminal(twin):
    env_term = {"TERM": "dumb"}
    result = subprocess.run(WINDTWIN + ["monitor", "--duration", "4", "--refresh", "0.5"],
                            env={**_env(twin), **env_term}, capture_output=True, text=True,
                            timeout=30)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) >= 3 and "\x1b" not in result.stdout
    # Discovery takes a moment (longer on a loaded machine): the later lines carry values.
    assert any("11.459 rpm" in line and "4200.0 kW" in line for line in lines)


def test_monitor_bad_namespace_is_a_one_line_error():
    result = _run(["monitor", "--once", "--namespace", "/1wt"], _domain(2))
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "--namespace" in result.stderr


def test_monitor_processes_every_coupling_message_of_a_burst():
    """The coupling topic must not fall behind (the step rate counts its messages): 300
    messages published at once are all processed within one 0.5 s servicing."""
    result = subprocess.run([sys.executable, "-c", "import test_monitor_live as t; t.drain_check(300)"],
                            env=_env(_domain(3)), capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    processed, in_window = map(int, result.stdout.split())
    assert processed == 300 and in_window == 300


def test_monitor_once_times_out_listing_missing_topics():
    result = _run(["monitor", "--once", "--json", "--timeout", "1", "--namespace", "/nobody"],
                  _domain(1))
    assert result.returncode == 1
    report = json.loads(result.stdout)
    assert report["error"] == "timeout"
    assert "drivetrain/state" in report["missing"] and "/clock" in report["missing"]


def test_topics_lists_twin_topics_with_rates(twin):
    result = _run(["topics", "--namespace", "/wt1", "--duration", "3", "--json"], twin)
    assert result.returncode == 0, result.stderr
    rows = {row["name"]: row for row in json.loads(result.stdout)["topics"]}
    row = rows["/wt1/drivetrain/state"]
    assert row["types"] == ["sensor_msgs/msg/JointState"]
    assert row["publishers"] == 1 and row["subscribers"] == 0
    assert 20.0 < row["rate_hz"] < 80.0
    assert rows["/clock"]["types"] == ["rosgraph_msgs/msg/Clock"]


def _send_text(sock, text: str) -> None:
    """A masked client text frame (RFC 6455 section 5.3: clients mask every frame)."""
    data = text.encode()
    mask = os.urandom(4)
    header = bytes([0x81])
    if len(data) < 126:
        header += bytes([0x80 | len(data)])
    else:
        header += bytes([0x80 | 126]) + len(data).to_bytes(2, "big")
    sock.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))


def test_foxglove_bridge_advertises_twin_topics_as_ros2msg_cdr_and_forwards_payloads(twin):
    bridge = subprocess.Popen(
        [sys.executable, "-m", "windtwin_ros.foxglove_bridge", "--port", "0", "--duration", "25"],
        env=_env(twin), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        banner = bridge.stdout.readline()
        assert "ws://127.0.0.1:" in banner, banner + bridge.stderr.read()
        port = int(banner.split("ws://127.0.0.1:")[1].split()[0])
        # Wait until the bridge has discovered the twin's topics.
        bridged = set()
        deadline = time.monotonic() + 15
        wanted = {"/wt1/drivetrain/state", "/wt1/channels", "/wt1/markers", "/clock", "/wt1/diagnostics"}
        while not wanted <= bridged and time.monotonic() < deadline:
            line = bridge.stdout.readline()
            if "bridging" in line:
                bridged.add(line.split("bridging")[1].strip())
        assert wanted <= bridged, bridged

        # a web page elsewhere may not connect (the Origin check in front of the server)
        refused, evil = _handshake(port, "http://evil.example")
        evil.close()
        assert refused.startswith(b"HTTP/1.1 403"), refused
        response, sock = _handshake(port, None)
        assert response.startswith(b"HTTP/1.1 101"), response
        channels, server_info = {}, None
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and len(channels) < len(bridged):
            opcode, data = read_ws_frame(sock)
            if opcode != 1:
                continue
            message = json.loads(data)
            if message["op"] == "serverInfo":
                server_info = message
            elif message["op"] == "advertise":
                channels.update({c["topic"]: c for c in message["channels"]})
        # Subscribe to the coupling topic and to the view's topics and check the forwarded
        # payloads (messageData: opcode 0x01, subscription id, log time, payload): the CDR
        # message the twin published, and the view's channels and markers of it.
        ids = {7: "/wt1/drivetrain/state", 8: "/wt1/channels", 9: "/wt1/markers"}
        _send_text(sock, json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": channels[topic]["id"]} for i, topic in ids.items()]}))
        payloads = {}
        while time.monotonic() < deadline + 10 and len(payloads) < len(ids):
            opcode, data = read_ws_frame(sock)
            if opcode == 2 and data[0] == 0x01 and int.from_bytes(data[1:5], "little") in ids:
                payloads[ids[int.from_bytes(data[1:5], "little")]] = data[13:]
        sock.close()
        from windtwin.bag import cdr

        message = cdr.decode("sensor_msgs/msg/JointState", payloads["/wt1/drivetrain/state"])
        assert message["name"] == ["rotor", "generator"]
        assert message["velocity"] == [ROTOR_SPEED, GENERATOR_SPEED]
        live = cdr.decode("sensor_msgs/msg/JointState", payloads["/wt1/channels"])
        values = dict(zip(live["name"], live["position"]))
        assert values["RotSpeed"] == pytest.approx(ROTOR_SPEED * 30 / math.pi)
        assert values["GenPwr"] == pytest.approx(POWER / 1e3)
        assert values["BldPitch1"] == pytest.approx(math.degrees(PITCH))
        assert values["TTDspFA"] == pytest.approx(TOWER_TOP)
        markers = cdr.decode("visualization_msgs/msg/MarkerArray", payloads["/wt1/markers"])["markers"]
        assert {m["header"]["frame_id"] for m in markers} == {"wt1/ground"}
        assert markers[0]["points"][-1]["x"] == pytest.approx(TOWER_TOP)  # the tower top, displaced
        for stamp in (markers[0]["header"]["stamp"], live["header"]["stamp"]):  # simulated time, a step's
            assert stamp["sec"] < 100 and stamp["nanosec"] % SIM_STEP_NS == 0
        assert server_info is not None
        for topic, type_name in [("/wt1/drivetrain/state", "sensor_msgs/msg/JointState"),
                                 ("/wt1/wind/inflow", "geometry_msgs/msg/Vector3Stamped"),
                                 ("/wt1/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
                                 ("/wt1/channels", "sensor_msgs/msg/JointState"),
                                 ("/wt1/markers", "visualization_msgs/msg/MarkerArray"),
                                 ("/clock", "rosgraph_msgs/msg/Clock")]:
            channel = channels[topic]
            assert channel["encoding"] == "cdr"
            assert channel["schemaEncoding"] == "ros2msg"
            assert channel["schemaName"] == type_name
        assert "MSG: std_msgs/Header" in channels["/wt1/drivetrain/state"]["schema"]
        assert "MSG: visualization_msgs/Marker" in channels["/wt1/markers"]["schema"]
    finally:
        _stop(bridge)
    assert "refused 1 handshakes by Origin" in bridge.stdout.read()


def _handshake(port: int, origin: str | None):
    """A WebSocket opening handshake on a raw socket: (response head, socket)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                  f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                  "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n"
                  + (f"Origin: {origin}\r\n" if origin else "") + "\r\n").encode())
    response = b""
    while b"\r\n\r\n" not in response:
        chunk = sock.recv(1)
        if not chunk:
            break
        response += chunk
    return response, sock


def receive_view(namespace: str, seconds: float) -> None:
    """Subscribe like a monitoring tool (default QoS) to the view's topics and print the first
    channels message and marker array as JSON (run in a subprocess, own domain)."""
    import rclpy
    from rclpy.node import Node

    from windtwin.bag import cdr
    from windtwin_ros.topics import message_class

    rclpy.init()
    node = Node("view_client")
    got = {}
    for topic, type_name in [("channels", "sensor_msgs/msg/JointState"),
                             ("markers", "visualization_msgs/msg/MarkerArray")]:
        node.create_subscription(message_class(type_name), f"{namespace}/{topic}",
                                 lambda payload, t=topic, n=type_name: got.setdefault(t, cdr.decode(n, payload)),
                                 10, raw=True)
    end = time.monotonic() + seconds
    while len(got) < 2 and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps(got, default=lambda b: b.hex()), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def test_view_publishes_channels_in_openfast_units_and_markers(twin):
    view = subprocess.Popen([sys.executable, "-m", "windtwin_ros.view", "--rate", "10", "--duration", "30"],
                            env=_env(twin), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert "publishing /wt1/channels and /wt1/markers" in view.stdout.readline()
        result = subprocess.run([sys.executable, "-c", "import test_monitor_live as t; t.receive_view('/wt1', 20)"],
                                env=_env(twin), capture_output=True, text=True, timeout=60)
    finally:
        _stop(view)
    assert result.returncode == 0, result.stderr
    got = json.loads(result.stdout)
    values = dict(zip(got["channels"]["name"], got["channels"]["position"]))
    assert values["RotSpeed"] == pytest.approx(11.459156)          # 1.2 rad/s in rpm
    assert values["GenSpeed"] == pytest.approx(1107.7184)          # 116 rad/s in rpm
    assert values["GenPwr"] == pytest.approx(4200.0) and values["BldPitch2"] == pytest.approx(2.8647890)
    assert [values[f"OoPDefl{b}"] for b in (1, 2, 3)] == pytest.approx([0.9, 1.0, 1.1])
    markers = got["markers"]["markers"]
    assert [m["id"] for m in markers] == [0, 1, 2, 3, 10, 11, 12]
    blade1 = markers[4]["points"]
    assert len(blade1) == 3 + 2 and blade1[-1]["z"] > 150.0  # azimuth 0: blade 1 up, tip above 150 m
    for stamp in (markers[0]["header"]["stamp"], got["channels"]["header"]["stamp"]):  # simulated time, a step's
        assert stamp["sec"] < 100 and stamp["nanosec"] % SIM_STEP_NS == 0
