"""The live twin's integrity: only its own producers drive it, twins do not mix, a full disk ends
cleanly, signals end every process quietly.

Every test starts real processes on a ROS domain of its own (the toy twin: the real nodes, topics
and codec around tiny dynamics, so a run takes seconds).
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("rclpy")

from ros_helpers import (COUPLING, TOY, alive, children, cmdline, domain, finish_up, first_line,  # noqa: E402
                         node_pid, offline_bag, spawn_up, start_injector, start_up, up_command)

from windtwin.bag.reader import open_bag, read_messages  # noqa: E402

pytestmark = pytest.mark.ros

def _genuine_prefix(bag, reference, topic="/wt1/control/command") -> int:
    """Messages of `topic` in bag, each checked equal to the offline reference of its stamp."""
    from windtwin.bag.cdr import header_stamp_ns

    ref = {header_stamp_ns(m.payload): m.payload for m in read_messages(reference, [topic])}
    got = list(read_messages(bag, [topic]))
    for m in got:
        assert m.payload == ref[header_stamp_ns(m.payload)], f"a forged message in the bag at {m.log_time_ns} ns"
    return len(got)


def test_a_forged_publisher_mid_run_stops_the_twin_and_nothing_forged_is_used(tmp_path):
    offline_bag(tmp_path / "offline.mcap", 40.0)
    dom = domain()
    proc, bag, nodes = start_up(tmp_path, "--domain-id", str(dom), duration="40")
    injector = None
    try:
        time.sleep(2.0)  # the run is under way (the first steps may wait on late nodes)
        t0 = time.monotonic()
        # the injector lives 20 s: under a load average of 6 its own start-up and discovery
        # took most of 10 s (a reaction of 10.6 s was seen)
        injector = start_injector(tmp_path, 20.0, dom)
        proc.wait(timeout=40)
        reaction = time.monotonic() - t0
    finally:
        out = finish_up(proc, nodes)
        if injector is not None:
            injector.kill()
            injector.wait()
    assert proc.returncode == 5, out
    assert "tampered" in out and "/wt1/injector" in out
    assert "Traceback" not in out
    assert reaction < 20.0
    assert _genuine_prefix(bag, tmp_path / "offline.mcap") > 0  # every recorded command is the genuine one


def test_a_forged_publisher_present_at_the_start_keeps_the_twin_from_starting(tmp_path):
    """The node processes usually discover the injector before their start barrier, so the
    barrier refuses to pin a producer and no step is taken. Discovery is asynchronous: on a
    machine under heavy load (load average 40 on 2 cores, 4.4 s to discover) the injector is
    seen only after the first steps, and the guard's mid-run check stops the twin then. On a
    quick host the same happens the other way round: the twin's barrier passed 1.9 s after its
    start, and the aero node had not yet heard from the injector (its participant announces
    itself every 3 s, Fast DDS's default). It saw it 0.6 s into the run, in 3 of 14 runs on
    2026-12-25, for the tree before that session too. So the twin must stop as tampered within
    the injector's announcement period and the load's margin, and must never run to its end."""
    from windtwin_ros.bringup import run

    dom = domain()
    injector = start_injector(tmp_path, 60.0, dom)
    try:
        time.sleep(1.0)
        summary = run({"duration_s": 12.0}, layout="processes", domain_id=dom, twin_factory=TOY, echo=None,
                      pace="realtime")
    finally:
        injector.kill()
        injector.wait()
    assert summary.exit_code == 5, summary.format()
    assert any("/wt1/control/command" in p and "/wt1/injector" in p for p in summary.problems), summary.format()
    assert summary.steps < 700, summary.format()     # 7 s at 1x: 3 s of announcement period, 4 s for the load


def test_a_second_twin_on_the_domain_is_refused_unless_it_has_its_own_clock(tmp_path):
    from windtwin_ros.bringup import run

    dom = domain()
    proc, bag, nodes = start_up(tmp_path, "--domain-id", str(dom), duration="8")
    try:
        time.sleep(1.0)
        refused = run({"duration_s": 1.0}, layout="single", namespace="/wt2", domain_id=dom, twin_factory=TOY,
                      echo=None)
        own = run({"duration_s": 1.0}, layout="single", namespace="/wt2", domain_id=dom, twin_factory=TOY,
                  clock_topic="/wt2/clock", echo=None)
    finally:
        out = finish_up(proc, nodes)
    assert refused.exit_code == 2, refused.format()
    assert any("/wt1/wind publishes /clock" in p for p in refused.problems)
    assert own.exit_code == 0 and own.steps == 100, own.format()  # its own steps only
    assert proc.returncode == 0, out
    assert "simulated 8.000 s in 800 of 800 steps" in out
    clock = [m.log_time_ns for m in read_messages(bag, ["/clock"])]
    assert len(clock) == len(set(clock)) == 801  # no second twin's clock in the first twin's bag


def _fsize_limit(limit: int):
    def apply():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


@pytest.mark.parametrize("limit", [400_000, 60_000])
def test_recording_past_a_file_size_limit_ends_cleanly(tmp_path, limit):
    """The bag is finished when its footer fits after the last whole chunk, else left complete up
    to that chunk and repairable; either way the line says which, and the summary prints."""
    bag = tmp_path / "run.mcap"
    cmd = up_command("--twin-factory", TOY, "--duration", "30", "--layout", "single", "--record", str(bag),
                     "--domain-id", str(domain()))
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=120, preexec_fn=_fsize_limit(limit))
    out = result.stdout + result.stderr
    assert result.returncode == 6, out
    assert "recording stopped: recording to" in out and "exit status 6" in out
    assert "Traceback" not in out
    assert bag.stat().st_size <= limit
    if "the bag is finished" in out:
        info = open_bag(bag).info()
        assert sum(t.message_count for t in info.topics) > 0
    else:
        assert "the bag is unfinished: windtwin bag-repair" in out
        fixed = tmp_path / "fixed.mcap"
        rep = subprocess.run([sys.executable, "-m", "windtwin", "bag-repair", str(bag), "-o", str(fixed)],
                             capture_output=True, text=True, timeout=60)
        assert rep.returncode == 0, rep.stderr
        assert sum(t.message_count for t in open_bag(fixed).info().topics) > 0


def test_simulate_past_a_file_size_limit_ends_with_status_6_and_a_readable_bag(tmp_path):
    bag = tmp_path / "sim.mcap"
    cmd = [sys.executable, "-m", "windtwin", "simulate", "--config", str(_toy_free_config(tmp_path)),
           "--duration", "40", "--out", str(bag), "--quiet"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, preexec_fn=_fsize_limit(300_000))
    assert result.returncode == 6, result.stderr
    assert "recording to" in result.stderr and "Traceback" not in result.stderr
    assert '"steps"' in result.stdout  # the summary still prints
    if "the bag is finished" in result.stderr:
        assert sum(t.message_count for t in open_bag(bag).info().topics) > 0


def _toy_free_config(tmp_path):
    path = tmp_path / "steady.yaml"
    path.write_text("wind: {type: steady, speed: 8.0}\n")
    return path


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_to_a_node_ends_the_run_quietly(tmp_path, sig):
    proc, bag, nodes = start_up(tmp_path)
    try:
        rotor = [p for p in nodes if "__node:=rotor" in cmdline(p)]
        assert rotor
        time.sleep(1.0)
        os.kill(rotor[0], sig)
        t0 = time.monotonic()
        proc.wait(timeout=30)
        took = time.monotonic() - t0
    finally:
        out = finish_up(proc, nodes)
    assert proc.returncode in (4, 130), out
    # one fault line for the turbine, naming the rotor: its own exit, or a neighbour missing its
    # input when that is seen first; the other reports follow in the summary
    faults = [line for line in out.splitlines() if line.startswith("fault:")]
    assert len(faults) == 1 and "/wt1/rotor" in faults[0], out
    assert "node /wt1/rotor exited with status 130" in out
    assert "Traceback" not in out and "FATAL" not in out
    assert took < 8.0
    assert not [p for p in nodes if alive(p)]


def test_a_stopped_node_is_reported_stale_within_the_stall_timeout(tmp_path):
    proc, bag, nodes = start_up(tmp_path)
    tower = [p for p in nodes if "__node:=tower" in cmdline(p)]
    try:
        time.sleep(3.0)  # well past the first steps, which wait on late nodes with the start-up timeout
        os.kill(tower[0], signal.SIGSTOP)
        t0 = time.monotonic()
        proc.wait(timeout=40)
        took = time.monotonic() - t0
    finally:
        for pid in tower:
            if alive(pid):
                os.kill(pid, signal.SIGCONT)
        out = finish_up(proc, nodes)
    assert proc.returncode == 4, out
    assert "missing /wt1/tower/state from node /wt1/tower" in out
    assert took < 15.0
    assert not [p for p in nodes if alive(p)]


@pytest.mark.parametrize("when", ["start-up", "mid-run"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_to_the_bring_up_stops_everything_quietly(tmp_path, sig, when):
    bag = tmp_path / "run.mcap"
    cmd = up_command("--twin-factory", TOY, "--pace", "realtime", "--duration", "20", "--record", str(bag),
                     "--domain-id", str(domain()))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    nodes = []
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(nodes) < 6:
            nodes = [c for c in children(proc.pid) if "windtwin_ros.node" in cmdline(c)]
            time.sleep(0.02)
        time.sleep(0.2 if when == "start-up" else 4.0)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, out
    assert f"stopped by {signal.Signals(sig).name}" in out
    assert "Traceback" not in out and "FATAL" not in out
    time.sleep(0.5)
    assert not [p for p in nodes if alive(p)]
    assert open_bag(bag).info() is not None  # finished: it opens with its summary


def _windtwin_temp_entries() -> set[str]:
    import tempfile

    return {n for n in os.listdir(tempfile.gettempdir()) if n.startswith("windtwin")}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_a_signal_to_the_bring_up_in_the_final_drain(tmp_path, sig):
    """Every node has finished its last step and exited; the bring-up is draining the last
    messages and closing the bag. SIGINT/SIGTERM: the summary of the whole run and a finished
    bag; SIGKILL: a bag that bag-repair recovers, nothing left in the temp folder."""
    from windtwin.bag.recovery import repair

    before = _windtwin_temp_entries()
    bag = tmp_path / "run.mcap"
    proc, nodes = spawn_up(bag, duration="2")
    try:
        deadline = time.monotonic() + 90
        while any(alive(p) for p in nodes) and time.monotonic() < deadline:
            time.sleep(0.002)
        assert proc.poll() is None, "the bring-up ended before the drain could be signalled"
        proc.send_signal(sig)
        t0 = time.monotonic()
        out = finish_up(proc, nodes)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in out and "FATAL" not in out, out
    assert took < 8.0
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
        report = repair(bag, tmp_path / "fixed.mcap")
        assert report.messages_recovered > 0
        commands = [m for m in read_messages(str(tmp_path / "fixed.mcap")) if m[0] == "/wt1/control/command"]
        # of 201, the drain's unwritten chunk is lost: its size follows the load (112 and 131
        # recovered at load averages 3 and 14 on a clean clone), so the bound is half
        assert len(commands) >= 100
    else:
        assert proc.returncode in (0, 130), out
        assert "in 200 of 200 steps" in out, out
        assert open_bag(bag).info() is not None  # finished: it opens with its summary
    time.sleep(0.5)
    assert not _windtwin_temp_entries() - before


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGSTOP])
def test_a_node_killed_or_stopped_at_start_up(tmp_path, sig):
    """Before the start barrier. SIGKILL: named at once (within 1 s), the rest stopped. SIGSTOP
    for 3 s: the others wait for it at the barrier and the run then completes."""
    proc, nodes = spawn_up(tmp_path / "run.mcap", duration="2")
    try:
        assert len(nodes) == 6
        rotor = node_pid(nodes, "rotor")
        time.sleep(0.2)
        os.kill(rotor, sig)
        t0 = time.monotonic()
        if sig == signal.SIGSTOP:
            time.sleep(3.0)
            os.kill(rotor, signal.SIGCONT)
        out = finish_up(proc, nodes)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in out and "FATAL" not in out, out
    if sig == signal.SIGKILL:
        assert "fault: node /wt1/rotor was killed by signal 9 (SIGKILL)" in out, out
        reported = first_line(proc, "fault: node /wt1/rotor", t0)
        assert reported is not None and reported < 1.0, reported
        assert proc.returncode != 0
    else:
        assert proc.returncode == 0, out
        assert "in 200 of 200 steps" in out, out
    assert not [p for p in nodes if alive(p)]


def test_nothing_is_left_in_the_temp_folder(tmp_path):
    import tempfile

    before = set(os.listdir(tempfile.gettempdir()))
    proc, bag, nodes = start_up(tmp_path, duration="3")
    time.sleep(0.5)
    proc.kill()  # SIGKILL: no clean-up of its own at all
    finish_up(proc, nodes)
    time.sleep(1.0)
    leftover = {n for n in set(os.listdir(tempfile.gettempdir())) - before if n.startswith("windtwin")}
    assert not leftover


def _udp_sockets(pid: int) -> list[tuple[str, int]]:
    """(local address, port) of the UDP sockets a process holds (from /proc)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for line in open("/proc/net/udp").read().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            addr, port = fields[1].split(":")
            out.append((".".join(str(b) for b in bytes.fromhex(addr)[::-1]), int(port, 16)))
    return out


def test_with_localhost_discovery_the_dds_ports_listen_on_loopback_only(tmp_path):
    """Every RTPS port a node listens on (7400 + 250 x domain and up, DDS-RTPS 2.2 9.6.1.1) is
    bound to 127.0.0.1; what else a node holds are Fast DDS's ephemeral send sockets, which it
    never reads."""
    dom = domain()
    proc, bag, nodes = start_up(tmp_path, "--domain-id", str(dom), duration="6")
    try:
        base = 7400 + 250 * dom
        listening = [(a, p) for pid in nodes for a, p in _udp_sockets(pid) if base <= p < base + 250]
    finally:
        finish_up(proc, nodes)
    assert listening, "no RTPS port found"
    assert {a for a, _ in listening} == {"127.0.0.1"}, listening


def test_with_sros2_enforced_a_node_refuses_to_start_without_security_plugins(tmp_path):
    """The PyPI Fast DDS has no DDS-Security: asking for it must fail closed, not run open."""
    (tmp_path / "keys" / "enclaves" / "wt1" / "aero").mkdir(parents=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain()), ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY="Enforce",
               ROS_SECURITY_KEYSTORE=str(tmp_path / "keys"))
    result = subprocess.run([sys.executable, "-m", "windtwin_ros.node", "--ros-args", "-r", "__node:=aero",
                             "-r", "__ns:=/wt1", "--enclave", "/wt1/aero", "-p", f"twin_factory:={TOY}"],
                            capture_output=True, text=True, timeout=60, env=env)
    assert result.returncode != 0
    assert "security" in (result.stdout + result.stderr).lower()


def test_a_teardown_that_holds_the_gil_still_ends_by_its_alarm():
    """rclpy's destroy_node can busy-wait holding the GIL, so exit_after's timer thread never
    runs (a clean-clone CI run hung 12 min so): the SIGALRM backstop ends the process anyway.
    Here the main thread holds the GIL in one long C call (sum over a huge range)."""
    from windtwin_ros.node import TEARDOWN_SIGNAL

    started = time.monotonic()
    result = subprocess.run([sys.executable, "-c", "from windtwin_ros.node import exit_after; "
                             "exit_after(0.2, 0, alarm_s=1); sum(range(10**13))"], capture_output=True, timeout=60)
    took = time.monotonic() - started
    assert result.returncode == -TEARDOWN_SIGNAL, result.stderr
    assert took < 2 + 10
    # while the GIL is free the timer ends it first, with the run's own code
    result = subprocess.run([sys.executable, "-c", "import time; from windtwin_ros.node import exit_after; "
                             "exit_after(0.2, 7); time.sleep(30)"], capture_output=True, timeout=60)
    assert result.returncode == 7


def test_a_node_ended_by_its_teardown_alarm_does_not_fail_the_run():
    from windtwin_ros.bringup import TEARDOWN_SIGNAL, _exit_code

    class Ended:
        def __init__(self, code):
            self.returncode = code

    finished = {"/wt1/aero": Ended(0), "/wt1/wind": Ended(-TEARDOWN_SIGNAL)}
    assert _exit_code(finished, [], {}) == 0
    assert _exit_code({**finished, "/wt1/rotor": Ended(4)}, [], {}) == 4
    assert _exit_code({"/wt1/wind": Ended(-signal.SIGKILL)}, [], {}) == 4
