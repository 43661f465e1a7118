"""A farm of turbines on one machine: discovery sized to the farm, one line per faulty turbine.

The discovery profile's unit tests need no ROS; the bring-ups run the toy twin
(`windtwin_ros.toy`) in node processes, each on a ROS domain of its own (ros_helpers.domain).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest

from ros_helpers import TOY, children, cmdline, domain, up_command
from windtwin.errors import InputError

pytest.importorskip("rclpy")


def test_the_loopback_profile_announces_to_every_participant_of_the_farm():
    from windtwin_ros.bringup import participants
    from windtwin_ros.dds import (HEARTBEAT_NS, MAX_PEERS_RANGE, PROFILE_VARIABLE, loopback_profile, peers_range,
                                  restrict_to_loopback)

    eight = participants("processes", 8, 6)
    assert eight == 49  # 48 node processes and the bring-up
    assert peers_range(eight) >= eight + 16 > 32  # rmw_fastrtps's LOCALHOST range would miss 17 of them
    assert peers_range(participants("single", 8, 6)) == 32
    text = loopback_profile(eight).read_text()
    assert f"<maxInitialPeersRange>{peers_range(eight)}</maxInitialPeersRange>" in text
    assert "<metatrafficUnicastLocatorList>" in text and "<initialPeersList>" in text
    assert "0.0.0.0" not in text and "multicast" not in text.lower().replace("no multicast", "")
    # reliable writers ask for acknowledgements every 0.1 s, not Fast DDS's 3 s: a node's flush at
    # the end of its run waited for them (0.8-2.4 s per node, about 3 s of every `windtwin up`)
    assert f"<heartbeatPeriod><sec>0</sec><nanosec>{HEARTBEAT_NS}</nanosec></heartbeatPeriod>" in text
    assert HEARTBEAT_NS == 100_000_000
    env = restrict_to_loopback({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, eight)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"  # else rmw_fastrtps caps it at 32 again
    assert env[PROFILE_VARIABLE].endswith(f"fastdds_loopback_{peers_range(eight)}_udp.xml")
    assert "<transport_id>windtwin_shm</transport_id>\n        <transport_id>windtwin_loopback" not in text
    one = loopback_profile(participants("processes", 1, 6)).read_text()
    assert "<transport_id>windtwin_shm</transport_id>\n        <transport_id>windtwin_loopback" in one
    subnet = restrict_to_loopback({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, eight)
    assert PROFILE_VARIABLE not in subnet  # another range is the user's choice, left alone
    with pytest.raises(InputError, match="DDS participants"):
        peers_range(MAX_PEERS_RANGE)


def _up(*args: str) -> subprocess.Popen:
    cmd = up_command("--twin-factory", TOY, "--timeout", "1", "--domain-id", str(domain()), "--no-progress", *args)
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_six_turbines_in_processes_discover_each_other():
    """37 DDS processes: more than the 32 participants rmw_fastrtps's LOCALHOST range reaches."""
    proc = _up("--turbines", "6", "--duration", "0.5")
    out, _ = proc.communicate(timeout=400)
    assert proc.returncode == 0, out
    assert "simulated 0.500 s in 50 of 50 steps" in out, out


def test_a_killed_node_stops_its_turbine_with_one_line_and_the_farm_goes_on():
    proc = _up("--turbines", "4", "--duration", "12", "--pace", "realtime")
    lines: list[str] = []
    victim = None
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and victim is None:
            line = proc.stdout.readline()
            lines.append(line)
            if line.startswith("running:"):
                time.sleep(2.0)
                victim = next(p for p in children(proc.pid) if "__node:=aero -r __ns:=/wt3" in cmdline(p))
                os.kill(victim, signal.SIGKILL)
            elif not line and proc.poll() is not None:
                break
        out = "".join(lines) + proc.communicate(timeout=120)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert victim is not None, out
    assert proc.returncode == 4, out  # a node missing (bringup.py's exit codes)
    faults = [line for line in out.splitlines() if line.startswith("fault:")]
    assert faults == [f for f in faults if "/wt3/aero was killed by signal 9" in f] and len(faults) == 1, out
    assert "Traceback" not in out, out
    # the other three turbines ran to the end: the summary counts their steps
    assert "in 1200 of 1200 steps" in out, out
    assert "then in /wt3:" in out  # its neighbours' reports, kept on one line
