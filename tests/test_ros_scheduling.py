"""The twin's processes run under SCHED_BATCH (`windtwin_ros.scheduling`): a reader woken by a
message does not preempt the writer still publishing it (pacing lateness p99 1.38-2.36 ms ->
0.29-0.45 ms in six processes, docs/performance.md "Scheduling")."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from windtwin.errors import InputError
from windtwin_ros import scheduling

pytestmark = pytest.mark.skipif(not hasattr(os, "SCHED_BATCH"), reason="Linux scheduling policies")


def in_thread(body):
    """Run body() in a new thread (the policy is per thread: pytest's own stays as it is)."""
    out = {}

    def target():
        try:
            out["value"] = body()
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            out["error"] = exc

    t = threading.Thread(target=target)
    t.start()
    t.join()
    if "error" in out:
        raise out["error"]
    return out["value"]


def test_batch_puts_the_thread_and_the_threads_it_starts_under_sched_batch_and_back(monkeypatch):
    monkeypatch.delenv(scheduling.VARIABLE, raising=False)

    def body():
        before = os.sched_getscheduler(0)
        restore = scheduling.batch()
        during = os.sched_getscheduler(0)
        started = in_thread(lambda: os.sched_getscheduler(0))   # a DDS thread started after it
        restore()
        return before, during, started, os.sched_getscheduler(0)

    assert in_thread(body) == (os.SCHED_OTHER, os.SCHED_BATCH, os.SCHED_BATCH, os.SCHED_OTHER)


def test_normal_keeps_the_default_policy_and_another_policy_is_left_alone(monkeypatch):
    monkeypatch.setenv(scheduling.VARIABLE, "normal")
    assert in_thread(lambda: (scheduling.batch()(), os.sched_getscheduler(0))[1]) == os.SCHED_OTHER
    monkeypatch.delenv(scheduling.VARIABLE)

    def idle_thread():      # a policy the user chose (chrt --idle): not switched, not "restored"
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        restore = scheduling.batch()
        during = os.sched_getscheduler(0)
        restore()
        return during, os.sched_getscheduler(0)

    assert in_thread(idle_thread) == (os.SCHED_IDLE, os.SCHED_IDLE)


def test_batched_holds_for_a_block_only(monkeypatch):
    monkeypatch.delenv(scheduling.VARIABLE, raising=False)

    def body():
        with scheduling.batched():
            inside = os.sched_getscheduler(0)
        return inside, os.sched_getscheduler(0)

    assert in_thread(body) == (os.SCHED_BATCH, os.SCHED_OTHER)


def test_a_bad_value_names_the_variable_and_what_it_takes(monkeypatch):
    monkeypatch.setenv(scheduling.VARIABLE, "fifo")
    with pytest.raises(InputError, match=r"WINDTWIN_SCHED = 'fifo': expected batch \(the default\) or normal"):
        scheduling.wanted()


def _policies_of_children() -> dict[str, set[int]]:
    """{command line: the policies of its threads} of this process's child processes."""
    found = {}
    me = str(os.getpid())
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if (proc / "stat").read_text().rsplit(")", 1)[1].split()[1] != me:
                continue
            cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            found[cmd] = {os.sched_getscheduler(int(tid.name)) for tid in (proc / "task").iterdir()}
        except (OSError, IndexError):
            continue    # ended meanwhile
    return found


@pytest.mark.ros
@pytest.mark.parametrize("setting, policy", [("", "SCHED_BATCH"), ("normal", "SCHED_OTHER")])
def test_a_bring_up_runs_its_node_processes_under_the_policy_and_restores_its_thread(monkeypatch, setting, policy):
    pytest.importorskip("rclpy")
    from ros_helpers import TOY, domain
    from windtwin_ros.bringup import run

    if setting:
        monkeypatch.setenv(scheduling.VARIABLE, setting)
    else:
        monkeypatch.delenv(scheduling.VARIABLE, raising=False)
    seen = {}

    class Look:     # the bring-up's progress hook, called while the twin steps
        total = 0

        def update(self, _steps):
            if not seen:
                seen["children"] = _policies_of_children()
                seen["bring-up"] = os.sched_getscheduler(0)

        def close(self):
            pass

    before = os.sched_getscheduler(0)
    summary = run({"duration_s": 1.0}, layout="processes", pace="realtime", domain_id=domain(),
                  twin_factory=TOY, echo=None, progress=Look())
    assert summary.exit_code == 0, summary.format()
    nodes = {cmd: p for cmd, p in seen["children"].items() if "windtwin_ros.node" in cmd}
    assert len(nodes) == 6, seen
    assert all(p == {getattr(os, policy)} for p in nodes.values()), nodes
    assert seen["bring-up"] == getattr(os, policy)
    assert os.sched_getscheduler(0) == before == os.SCHED_OTHER


@pytest.mark.ros
def test_windtwin_record_reads_under_sched_batch(tmp_path):
    """A reader beside the twin (here `windtwin record`) runs under SCHED_BATCH: under the default
    policy its wake-ups preempted the nodes' publishes (p99 lateness 2.7-3.7 ms beside a paced
    twin)."""
    pytest.importorskip("rclpy")
    import subprocess
    import sys
    import time

    from ros_helpers import domain

    env = {k: v for k, v in os.environ.items() if k != scheduling.VARIABLE}
    proc = subprocess.Popen([sys.executable, "-m", "windtwin", "record", "-a", "-o", str(tmp_path / "r.mcap"),
                             "--duration", "6", "--domain-id", str(domain()), "--no-progress"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    main, batch_threads = None, 0
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                main = os.sched_getscheduler(proc.pid)
                batch_threads = sum(os.sched_getscheduler(int(t.name)) == os.SCHED_BATCH
                                    for t in Path(f"/proc/{proc.pid}/task").iterdir())
            except OSError:
                break   # ended meanwhile
            if main == os.SCHED_BATCH and batch_threads >= 3:   # DDS's threads, started after it
                break
            time.sleep(0.05)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    # the main thread and the threads it started since (numpy's BLAS pool is older and idle)
    assert main == os.SCHED_BATCH and batch_threads >= 3, (main, batch_threads, out)
