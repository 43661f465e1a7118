"""The collector held off while a command builds its run (`windtwin.collector`): the run itself,
and every command that does not release it, run with the collector on and the start-up frozen."""

from __future__ import annotations

import gc
import subprocess
import sys

from windtwin import collector

PROBE = """
import gc, sys
import windtwin.cosim.master as master
from windtwin import cli
seen = []
steps = master.Master.steps
def probed(self, *args, **kw):
    seen.append((gc.isenabled(), gc.get_freeze_count() > 0))
    return (yield from steps(self, *args, **kw))
master.Master.steps = probed
built = []
import windtwin.cosim.plan as plan
twin = plan.Plan.twin
def probed_twin(self):
    built.append(gc.isenabled())
    return twin(self)
plan.Plan.twin = probed_twin
sys.argv = ['windtwin'] + sys.argv[1:]
code = cli.main()
print('built with the collector on', built, 'run:', seen, 'after', gc.isenabled(), 'exit', code, file=sys.stderr)
"""


def _probe(*argv: str) -> str:
    done = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=300)
    return done.stderr.strip().splitlines()[-1]


def test_simulate_builds_with_the_collector_off_and_runs_with_it_on_and_the_start_up_frozen(tmp_path):
    line = _probe("simulate", "--duration", "0.05", "--out", str(tmp_path / "r.mcap"), "--quiet")
    assert line == "built with the collector on [False] run: [(True, True)] after True exit 0", line


def test_a_command_that_does_not_release_it_starts_with_the_collector_on(tmp_path):
    line = _probe("bag-info", str(tmp_path / "missing.mcap"))
    assert line.startswith("built with the collector on [] run: [] after True exit 2"), line


def test_cli_main_with_arguments_leaves_the_callers_collector_alone(tmp_path):
    from windtwin.cli import main

    assert gc.isenabled()
    assert main(["simulate", "--duration", "0.05", "--out", str(tmp_path / "r.mcap"), "--quiet"]) == 0
    assert gc.isenabled() and not collector.held()


def test_hold_and_release():
    assert gc.isenabled() and not collector.held()
    collector.release()  # nobody held it: nothing happens
    assert gc.isenabled()
    frozen = gc.get_freeze_count()
    collector.hold()
    try:
        assert not gc.isenabled() and collector.held()
        collector.hold()  # a second hold changes nothing
        kept = [[]]
        kept[0].append(kept)  # a cycle made while held
    finally:
        collector.release()
    assert gc.isenabled() and not collector.held()
    assert gc.get_freeze_count() > frozen
    collector.release()  # idempotent
    assert gc.isenabled()
    gc.unfreeze()  # give the test process its objects back
