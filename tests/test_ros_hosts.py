"""The twin over several hosts: `windtwin hosts` files, the configuration digest at the start
barrier, `windtwin summary` from any host, and nodes in separate network namespaces.

The node processes run the toy twin (`windtwin_ros.toy`) from the plan files `windtwin hosts`
wrote, each test on a ROS domain of its own (ros_helpers.domain).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ros_helpers import TOY, domain
from windtwin.aero.compiled import kernel_choice
from windtwin.errors import InputError

pytest.importorskip("rclpy")


def _write(out: Path, hosts: str, dom: int, **kw) -> dict:
    from windtwin_ros.hosts import write_hosts

    config = {"duration_s": 1.0, **kw.pop("config", {})}
    return write_hosts(config, hosts, out, domain_id=dom, python=sys.executable, twin_factory=TOY,
                       timeout_s=2.0, **kw)


def _env(dom: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(dom))
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    return env


def test_hosts_writes_plans_and_node_commands_for_each_host(tmp_path):
    manifest = _write(tmp_path / "h", "a,b,c", 7)
    assert sorted(manifest["hosts"]) == ["a", "b", "c"]
    placed = sorted(n for nodes in manifest["hosts"].values() for n in nodes)
    assert placed == sorted(f"/wt1/{r}" for r in ("wind", "controller", "aero", "rotor", "drivetrain", "tower"))
    for host, nodes in manifest["hosts"].items():
        folder = tmp_path / "h" / host
        script = (folder / "nodes.sh").read_text()
        assert script.count("-m windtwin_ros.node --ros-args") == len(nodes) == 2
        assert f'plan_file:="$HERE"/wt1.plan' in script
        env_file = (folder / "ros.env").read_text()
        assert "ROS_DOMAIN_ID=7" in env_file
        assert f"WINDTWIN_KERNEL={kernel_choice()}" in env_file.splitlines()   # the kernel the digests hold
        compose = (folder / "compose.yaml").read_text()
        assert compose.count("image: windtwin:jazzy") == 2 and "plan_file:=/plans/wt1.plan" in compose
        from windtwin.cosim.plan import Plan

        assert Plan.load(folder / "wt1.plan").digest() == manifest["turbines"]["/wt1"]
    assert json.loads((tmp_path / "h" / "hosts.json").read_text()) == manifest
    # the script's environment: ROS_STATIC_PEERS keeps its ';' (a plain `. ros.env` ran the part
    # after it as a command), read the way nodes.sh reads ros.env
    folder = tmp_path / "h" / "a"
    reader = [line for line in (folder / "nodes.sh").read_text().splitlines() if "ros.env" in line and "read" in line]
    (tmp_path / "ros.env").write_text("ROS_DOMAIN_ID=7\nROS_STATIC_PEERS=10.0.0.2;10.0.0.3\n")
    probe = subprocess.run(["sh", "-c", f'HERE="{tmp_path}"; {reader[0]}; printf "%s" "$ROS_STATIC_PEERS"'],
                           capture_output=True, text=True, timeout=10)
    assert probe.returncode == 0 and probe.stderr == "", probe.stderr
    assert probe.stdout == "10.0.0.2;10.0.0.3"
    with pytest.raises(InputError, match="--out"):
        _write(tmp_path / "h", "a,b", 7)  # not over an earlier run's files
    with pytest.raises(InputError, match="--hosts"):
        _write(tmp_path / "x", "a,a", 7)
    with pytest.raises(InputError, match="--assign"):
        _write(tmp_path / "y", "a,b", 7, assign={"aero": "z"})


def _run(script: Path, env: dict, prefix: tuple[str, ...] = ()) -> subprocess.Popen:
    return subprocess.Popen([*prefix, "sh", str(script)], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def test_a_node_started_with_another_wind_speed_is_refused_naming_it(tmp_path):
    dom = domain()
    same = _write(tmp_path / "same", "a,b", dom, assign={"aero": "b"})
    other = _write(tmp_path / "other", "a,b", dom, assign={"aero": "b"}, config={"wind": {"speed": 12.0}})
    assert same["hosts"]["b"] == ["/wt1/aero"]
    mine, theirs = same["turbines"]["/wt1"], other["turbines"]["/wt1"]
    assert mine != theirs
    env = _env(dom)
    procs = [_run(tmp_path / "same" / "a" / "nodes.sh", env), _run(tmp_path / "other" / "b" / "nodes.sh", env)]
    outs = [p.communicate(timeout=240)[0] for p in procs]
    assert [p.returncode for p in procs] == [2, 2], outs  # refused (windtwin_ros.node exit codes)
    line = f"refused: /wt1/aero run(s) configuration {theirs[:16]}, the other nodes of /wt1 run {mine[:16]}"
    assert line in outs[0] and line in outs[1], outs
    assert "Traceback" not in "".join(outs)


def _netns_allowed() -> str:
    if os.geteuid() != 0 or not shutil.which("ip"):
        return "network namespaces need root and iproute2"
    probe = subprocess.run(["ip", "netns", "add", "wtprobe"], capture_output=True, text=True)
    if probe.returncode != 0:
        return f"ip netns not permitted here: {probe.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", "wtprobe"], check=False)
    return ""


class _Hosts:
    """Network namespaces joined by veth pairs to one bridge: one 'host' each, 10.77.<n>.<i>/24."""

    def __init__(self, count: int, tag: int):
        self.tag = tag
        self.names = [f"wt{tag}h{i}" for i in range(1, count + 1)]
        self.addresses = [f"10.77.{tag}.{i}" for i in range(1, count + 1)]
        self.bridge = f"wtbr{tag}"

    def __enter__(self):
        sh = lambda *a: subprocess.run(["ip", *a], check=True, capture_output=True)  # noqa: E731
        sh("link", "add", self.bridge, "type", "bridge")
        sh("link", "set", self.bridge, "up")
        for i, (name, address) in enumerate(zip(self.names, self.addresses), 1):
            sh("netns", "add", name)
            sh("link", "add", f"wt{self.tag}v{i}", "type", "veth", "peer", "name", "eth0", "netns", name)
            sh("link", "set", f"wt{self.tag}v{i}", "master", self.bridge, "up")
            sh("-n", name, "addr", "add", f"{address}/24", "dev", "eth0")
            sh("-n", name, "link", "set", "eth0", "up")
            sh("-n", name, "link", "set", "lo", "up")
        return self

    def __exit__(self, *exc):
        for name in self.names:
            subprocess.run(["ip", "netns", "del", name], capture_output=True)
        subprocess.run(["ip", "link", "del", self.bridge], capture_output=True)

    def prefix(self, i: int) -> tuple[str, ...]:
        return ("ip", "netns", "exec", self.names[i])


def test_nodes_on_three_hosts_in_network_namespaces_run_and_any_host_reads_the_summary(tmp_path):
    reason = _netns_allowed()
    if reason:
        pytest.skip(reason)
    dom = domain()
    with _Hosts(3, dom % 200 + 20) as net:
        # paced, so that the summary (started with the nodes) is in the graph before the end
        manifest = _write(tmp_path / "h", ",".join(net.addresses), dom, config={"duration_s": 3.0}, pace="realtime")
        ros = (tmp_path / "h" / net.addresses[0] / "ros.env").read_text()
        assert f"ROS_STATIC_PEERS={net.addresses[1]};{net.addresses[2]}" in ros
        env = _env(dom)
        # the summary on the third host, with that host's ros.env (no multicast route in a namespace)
        lines = (tmp_path / "h" / net.addresses[2] / "ros.env").read_text().splitlines()
        peers = next(line for line in lines if line.startswith("ROS_STATIC_PEERS=")).split("=", 1)[1]
        summary = subprocess.Popen([*net.prefix(2), sys.executable, "-m", "windtwin", "summary", "--domain-id",
                                    str(dom), "--wait", "200"],
                                   env=dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", ROS_STATIC_PEERS=peers),
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        procs = [_run(tmp_path / "h" / address / "nodes.sh", env, net.prefix(i))
                 for i, address in enumerate(net.addresses)]
        outs = [p.communicate(timeout=240)[0] for p in procs]
        read = summary.communicate(timeout=240)[0]
    assert [p.returncode for p in procs] == [0, 0, 0], outs
    assert all(len(nodes) == 2 for nodes in manifest["hosts"].values())
    assert summary.returncode == 0, read
    assert "simulated 3.000 s in 300 of 300 steps" in read, read
    assert "energy residual" in read and "real-time factor" in read
