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
