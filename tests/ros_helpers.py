"""Shared by the ROS tests: domain ids of their own, process inspection, the toy twin up in a
subprocess, offline reference bags."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

from windtwin.cosim.wiring import TWIN_WIRING

TOY = "windtwin_ros.toy:build_toy_twin"
COUPLING = [f"/wt1/{t.name}" for t in TWIN_WIRING.topics]
_ids = itertools.count()


def domain() -> int:
    """A ROS_DOMAIN_ID no other test of this session (or a parallel session) uses now.

    WINDTWIN_TEST_DOMAINS=first:count keeps a session's tests in a range of their own (several
    sessions on one machine); the default is 10:150."""
    first, _, count = os.environ.get("WINDTWIN_TEST_DOMAINS", "10:150").partition(":")
    return int(first) + (os.getpid() * 13 + next(_ids)) % int(count or 150)


def script_lines(script: str, timeout: float = 120) -> list[str]:
    """Run a Python script on a domain of its own; the lines it printed (it must exit with 0)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain()))
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=timeout)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.splitlines()


def children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except OSError:
        return False
    return state != "Z"


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def up_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "windtwin", "up", *args]


INJECTOR = textwrap.dedent('''
    """Publishes forged control/command messages for the next stamps, as fast as it can."""
    import sys, time
    import numpy as np
    import rclpy
    from windtwin.cosim.codec import TopicCodec
    from windtwin_ros.qos import message_class, twin_qos
    from windtwin_ros.toy import TOY_WIRING, NB, NE

    rclpy.init()
    node = rclpy.create_node("injector", namespace="/wt1")
    pub = node.create_publisher(message_class("sensor_msgs/msg/JointState"), "control/command", twin_qos())
    codec = TopicCodec(TOY_WIRING, {"blades": NB, "elements": NE}, "/wt1")
    forged = {"pitch": np.array([0.3]), "pitch_rate": np.array([0.0]), "generator_torque": np.array([9e9]),
              "measured_generator_speed": np.array([0.0]), "electrical_power": np.array([0.0])}
    print("injecting", flush=True)
    end = time.monotonic() + float(sys.argv[1])
    k = 0
    while time.monotonic() < end:
        pub.publish(codec.encode("controller", forged, (k % 3000) * 10_000_000))
        k += 1
        rclpy.spin_once(node, timeout_sec=0.001)
''')


def start_injector(folder: Path, seconds: float, dom: int) -> subprocess.Popen:
    """The INJECTOR script on domain `dom` for `seconds`; returns once it publishes."""
    script = Path(folder) / "injector.py"
    script.write_text(INJECTOR)
    env = dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([sys.executable, str(script), str(seconds)], env=env, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "injecting"
    return proc


def offline_bag(path: Path, duration: float, factory=None) -> None:
    from windtwin.bag.writer import BagWriter
    from windtwin.cosim.master import Master

    if factory is None:
        from windtwin_ros.toy import build_toy_twin as factory
    twin = factory({"duration_s": duration})
    with BagWriter(path) as writer:
        return Master(twin).run(twin.n_steps, writer=writer)


def start_up(tmp_path, *extra, twin=None, duration="20"):
    bag = tmp_path / "run.mcap"
    """`windtwin up` of the toy twin paced at real time, recorded, in a subprocess; returns when the
    run is under way (its "running:" line) with (process, bag path, node pids)."""
    cmd = up_command("--twin-factory", twin or TOY, "--pace", "realtime", "--duration", duration, "--timeout", "1",
                     "--record", str(bag), "--domain-id", str(domain()), *extra)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True)
    reader.start()
    proc.lines, proc.reader = lines, reader
    nodes: list[int] = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if len(nodes) < 6:
            nodes = [c for c in children(proc.pid) if "windtwin_ros.node" in cmdline(c)]
        if any(line.startswith("running:") for line in lines):
            break
        time.sleep(0.05)
    return proc, bag, nodes


def spawn_up(bag: Path, *extra, duration: str = "3", twin: str | None = None, dom: int | None = None):
    """`windtwin up` of the toy twin paced at real time, recorded to `bag`, in a subprocess; returns
    as soon as its six node processes exist, with (process, node pids). `proc.lines` collects
    (monotonic time, line) of its output as they come."""
    cmd = up_command("--twin-factory", twin or TOY, "--pace", "realtime", "--duration", duration, "--timeout", "1",
                     "--record", str(bag), "--domain-id", str(domain() if dom is None else dom), *extra)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    proc.lines = []
    proc.reader = threading.Thread(target=lambda: proc.lines.extend(
        (time.monotonic(), line) for line in iter(proc.stdout.readline, "")), daemon=True)
    proc.reader.start()
    nodes: list[int] = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None and len(nodes) < 6:
        nodes = [c for c in children(proc.pid) if "windtwin_ros.node" in cmdline(c)]
        time.sleep(0.01)
    return proc, nodes


def first_line(proc, text: str, since: float) -> float | None:
    """Seconds from `since` to the first output line of `proc` (spawn_up) containing `text`."""
    return next((t - since for t, line in list(proc.lines) if text in line), None)


def node_pid(nodes: list[int], role: str) -> int:
    return next(p for p in nodes if f"__node:={role}" in cmdline(p))


def finish_up(proc, nodes):
    try:
        proc.wait(timeout=40)
        proc.reader.join(5)
        out = "".join(line if isinstance(line, str) else line[1] for line in proc.lines)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in nodes:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
    return out


def read_ws_frame(sock) -> tuple[int, bytes]:
    """One WebSocket frame from the server (RFC 6455 section 5.2; server frames are unmasked)."""
    def exactly(n):
        data = b""
        while len(data) < n:
            chunk = sock.recv(n - len(data))
            if not chunk:
                raise ConnectionError("server closed the connection")
            data += chunk
        return data

    first, second = exactly(2)
    length = second & 0x7F
    if length == 126:
        length = int.from_bytes(exactly(2), "big")
    elif length == 127:
        length = int.from_bytes(exactly(8), "big")
    return first & 0x0F, exactly(length)
