"""Shared by the ROS tests: domain ids of their own, process inspection, the toy twin up in a
subprocess, offline reference bags."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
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


def finish_up(proc, nodes):
    try:
        proc.wait(timeout=40)
        proc.reader.join(5)
        out = "".join(proc.lines)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in nodes:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
    return out


