"""Every fault and bad input tried on the twin: what it did and how soon it said so.

Runs each case as a subprocess of `windtwin` (the real command line), times it and writes the
Markdown table of docs/reliability.md: the bad inputs of tests/hostile_inputs.py (plus windIO
files, whose importer is checked elsewhere), and the faults of the live twin that
tests/test_ros_integrity.py and tests/test_ros_twin.py exercise, on the toy twin
(`--twin-factory windtwin_ros.toy:build_toy_twin`: the real nodes, topics and recorder around
tiny dynamics): a forged publisher mid-run and at the start, a second twin on the domain, a
file-size limit while recording (`up` and `simulate`), and SIGKILL, SIGSTOP, SIGINT and
SIGTERM of a node and of the bring-up at start-up, mid-run and in the final drain.

    python benchmarks/reliability.py                 # everything, writes docs/reliability.md
    python benchmarks/reliability.py --only inputs   # the bad inputs only (no ROS needed)

"time to report" is, for a bad input, the wall time of the whole command; for a fault, the
time from the fault (the signal sent, the intruder publishing) to the first line naming it.
ROS domains: WINDTWIN_TEST_DOMAINS (first:count, as the tests), default 200:20.
"""

from __future__ import annotations

import argparse
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "tests"), str(REPO / "src"), str(REPO / "ros_ws" / "src" / "windtwin_ros")]
os.environ.setdefault("WINDTWIN_TEST_DOMAINS", "200:20")
os.environ["PYTHONPATH"] = os.pathsep.join([str(REPO / "src"), str(REPO / "ros_ws" / "src" / "windtwin_ros"),
                                            os.environ.get("PYTHONPATH", "")])

from hostile_inputs import CASES, Case, alias_bomb, materialise  # noqa: E402

TOY = "windtwin_ros.toy:build_toy_twin"
REPORT_WORDS = ("fault:", "stopped by", "refused", "tampered", "recording stopped", "error:", "run stopped")


@dataclass
class Row:
    group: str
    case: str
    status: str
    line: str
    report_s: float | None
    note: str = ""

    def markdown(self) -> str:
        t = "-" if self.report_s is None else f"{self.report_s:.2f}"
        line = self.line.replace("|", "\\|").strip()
        line = line if len(line) <= 220 else line[:217] + "..."
        note = f" {self.note}" if self.note else ""
        return f"| {self.case} | {self.status} | `{line}`{note} | {t} |"


def windtwin(*argv: str) -> list[str]:
    return [sys.executable, "-m", "windtwin", *argv]


# -- bad inputs ---------------------------------------------------------------------------------
WINDIO_CASES = [
    Case("windIO file empty", ("import", "windio", "{dir}/w.yaml", "--out", "{dir}/t.yaml"), {"w.yaml": b""}),
    Case("windIO file a list", ("import", "windio", "{dir}/w.yaml", "--out", "{dir}/t.yaml"), {"w.yaml": b"- 1\n"}),
    Case("windIO file random bytes", ("import", "windio", "{dir}/w.yaml", "--out", "{dir}/t.yaml"),
         {"w.yaml": bytes(range(256)) * 8}),
    Case("windIO alias bomb", ("import", "windio", "{dir}/w.yaml", "--out", "{dir}/t.yaml"),
         {"w.yaml": alias_bomb("name")}),
]


def bad_input_rows() -> list[Row]:
    rows = []
    for case in CASES + WINDIO_CASES:
        with tempfile.TemporaryDirectory(prefix="reliability_") as folder:
            argv, env = materialise(case, folder)
            t0 = time.monotonic()
            result = subprocess.run(windtwin(*argv), capture_output=True, text=True, timeout=300, cwd=folder,
                                    env={**os.environ, **env})
            took = time.monotonic() - t0
        err = result.stderr.replace(folder, "DIR").strip().splitlines()
        note = "" if len(err) <= 1 else f"({len(err)} lines{', a traceback' if 'Traceback' in result.stderr else ''})"
        line = next((x for x in err if "error" in x.lower()), err[-1] if err else result.stdout.strip()[-200:])
        rows.append(Row("input", case.name, str(result.returncode), line, took, note))
        print(rows[-1].markdown(), flush=True)
    return rows


# -- faults of the live twin --------------------------------------------------------------------
def _report(proc, since: float) -> tuple[str, float | None]:
    """The first line after `since` that names the fault, and how long after `since` it came."""
    for t, line in list(proc.lines):
        if t >= since and any(word in line for word in REPORT_WORDS):
            return line.strip(), t - since
    return "", None


def _status(proc) -> str:
    code = proc.returncode
    return f"killed ({signal.Signals(-code).name})" if code is not None and code < 0 else str(code)


def _last(proc, text: str) -> str:
    return next((line.strip() for _, line in reversed(list(proc.lines)) if text in line), "")


def _finish(proc, nodes, wait_s: float = 90.0) -> list[int]:
    """Wait for the bring-up, then the node processes still alive (killed after the look)."""
    from ros_helpers import alive

    try:
        proc.wait(timeout=wait_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    proc.reader.join(5)
    time.sleep(0.5)
    left = [p for p in nodes if alive(p)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    return left


def _wait_line(proc, text: str, limit_s: float = 90.0) -> None:
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline and proc.poll() is None and not any(text in l for _, l in list(proc.lines)):
        time.sleep(0.01)


def signal_row(sig: signal.Signals, target: str, when: str, folder: Path) -> Row:
    from ros_helpers import alive, node_pid, spawn_up

    before = {n for n in os.listdir(tempfile.gettempdir()) if n.startswith("windtwin")}
    bag = folder / f"{sig.name}_{target}_{when}.mcap"
    proc, nodes = spawn_up(bag, duration="3" if when != "mid-run" else "10")
    # named while it runs: in the final drain the node has exited and its command line is gone
    pid = proc.pid if target == "bring-up" else node_pid(nodes, "rotor")
    if when == "start-up":
        time.sleep(0.2)
    elif when == "mid-run":
        _wait_line(proc, "running:")
        time.sleep(1.0)
    else:  # final drain: every node has taken its last step and exited, the bring-up is closing up
        deadline = time.monotonic() + 90
        while any(alive(p) for p in nodes) and time.monotonic() < deadline:
            time.sleep(0.002)
    if proc.poll() is not None:
        return Row("signal", f"{sig.name} to the {target} ({when})", _status(proc), "run ended before the signal",
                   None)
    t0 = time.monotonic()
    try:
        os.kill(pid, sig)
    except ProcessLookupError:  # the node had taken its last step and exited
        _finish(proc, nodes)
        return Row("signal", f"{sig.name} to the {target} ({when})", _status(proc),
                   "node had exited before the signal", None, _bag_state(bag))
    if sig == signal.SIGSTOP:
        _wait_report(proc, t0, 6.0)
        try:
            os.kill(pid, signal.SIGCONT)
        except ProcessLookupError:  # the bring-up has ended the stopped node meanwhile
            pass
    left = _finish(proc, nodes)
    line, took = _report(proc, t0)
    notes = [_last(proc, "simulated "), f"exit status line: {_last(proc, 'exit status') or 'none'}"]
    if sig == signal.SIGSTOP:
        notes.append("continued (SIGCONT) 6 s later")
    if left:
        notes.append(f"{len(left)} node process(es) left running")
    leftover = {n for n in os.listdir(tempfile.gettempdir()) if n.startswith("windtwin")} - before
    if leftover:
        notes.append(f"left in the temp folder: {', '.join(sorted(leftover))}")
    notes.append(_bag_state(bag))
    return Row("signal", f"{sig.name} to the {target} ({when})", _status(proc), line or "(no line)", took,
               "; ".join(n for n in notes if n))


def _wait_report(proc, since: float, limit_s: float) -> None:
    deadline = since + limit_s
    while time.monotonic() < deadline and proc.poll() is None and _report(proc, since)[1] is None:
        time.sleep(0.01)
    time.sleep(max(0.0, deadline - time.monotonic()))


def _bag_state(bag: Path) -> str:
    from windtwin.bag.reader import open_bag
    from windtwin.errors import InputError

    if not bag.exists():
        return "no bag"
    try:
        open_bag(bag).info()
        return "bag finished"
    except InputError:
        from windtwin.bag.recovery import repair

        report = repair(bag, bag.with_suffix(".fixed.mcap"))
        return f"bag unfinished, bag-repair recovers {report.messages_recovered} messages"


def forged_rows(folder: Path) -> list[Row]:
    from ros_helpers import domain, spawn_up, start_injector

    rows = []
    dom = domain()
    proc, nodes = spawn_up(folder / "forged_mid.mcap", duration="20", dom=dom)
    _wait_line(proc, "running:")
    time.sleep(1.0)
    t0 = time.monotonic()
    injector = start_injector(folder, 15.0, dom)
    _finish(proc, nodes)
    injector.kill()
    injector.wait()
    line, took = _report(proc, t0)
    rows.append(Row("ros", "forged control/command publisher mid-run", _status(proc), line, took,
                    _last(proc, "simulated ")))
    dom = domain()
    injector = start_injector(folder, 90.0, dom)
    time.sleep(1.0)
    t0 = time.monotonic()
    proc, nodes = spawn_up(folder / "forged_start.mcap", duration="3", dom=dom)
    _finish(proc, nodes)
    injector.kill()
    injector.wait()
    line, took = _report(proc, t0)
    rows.append(Row("ros", "forged publisher present at the start", _status(proc), line, took,
                    "(time from the bring-up's start) " + _last(proc, "simulated ")))
    return rows


def second_twin_row(folder: Path) -> Row:
    from ros_helpers import domain, spawn_up

    dom = domain()
    proc, nodes = spawn_up(folder / "first.mcap", duration="10", dom=dom)
    _wait_line(proc, "running:")
    t0 = time.monotonic()
    second = subprocess.run(windtwin("up", "--twin-factory", TOY, "--layout", "single", "--namespace", "/wt2",
                                     "--duration", "1", "--domain-id", str(dom)),
                            capture_output=True, text=True, timeout=120)
    took = time.monotonic() - t0
    _finish(proc, nodes)
    out = second.stdout + second.stderr
    line = next((l for l in out.splitlines() if "refused" in l), out.strip().splitlines()[-1])
    return Row("ros", "a second twin on the domain (same /clock)", str(second.returncode), line, took,
               f"(the first twin: exit {proc.returncode}, {_last(proc, 'simulated ')})")


def _fsize(limit: int):
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def file_size_rows(folder: Path) -> list[Row]:
    from ros_helpers import domain

    rows = []
    steady = folder / "steady.yaml"
    steady.write_text("wind: {type: steady, speed: 8.0}\n")
    runs = [("up recording past a 60 kB file-size limit",
             windtwin("up", "--twin-factory", TOY, "--duration", "30", "--layout", "single", "--record",
                      str(folder / "fsize_up.mcap"), "--domain-id", str(domain())), 60_000),
            ("simulate past a 300 kB file-size limit",
             windtwin("simulate", "--config", str(steady), "--duration", "40", "--out", str(folder / "fsize_sim.mcap"),
                      "--quiet"), 300_000)]
    for name, cmd, limit in runs:
        t0 = time.monotonic()
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=600, preexec_fn=_fsize(limit))
        took = time.monotonic() - t0
        out = (result.stdout + result.stderr).splitlines()
        line = next((l for l in out if "recording" in l and "stopped" in l), out[-1] if out else "")
        tb = " (a traceback)" if "Traceback" in result.stdout + result.stderr else ""
        rows.append(Row("ros", name, str(result.returncode), line, took, f"(whole run){tb}"))
    return rows


def ros_rows() -> list[Row]:
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="reliability_") as tmp:
        folder = Path(tmp)
        for make in (forged_rows, lambda f: [second_twin_row(f)], file_size_rows):
            for row in make(folder):
                rows.append(row)
                print(row.markdown(), flush=True)
        for target in ("node", "bring-up"):
            for when in ("start-up", "mid-run", "final drain"):
                for sig in (signal.SIGKILL, signal.SIGSTOP, signal.SIGINT, signal.SIGTERM):
                    rows.append(signal_row(sig, target, when, folder))
                    print(rows[-1].markdown(), flush=True)
    return rows


# -- the page -----------------------------------------------------------------------------------
def page(rows: list[Row], seconds: float) -> str:
    from windtwin.bounds import markdown_table

    header = "| case | exit status | what it printed | time to report (s) |\n| --- | --- | --- | --- |"
    groups = {"input": "Bad inputs", "ros": "Faults of the live twin", "signal": "Signals"}
    parts = [PREAMBLE.format(seconds=seconds, python=sys.version.split()[0])]
    for group, title in groups.items():
        chosen = [r for r in rows if r.group == group]
        if chosen:
            parts.append(f"## {title}\n\n{header}\n" + "\n".join(r.markdown() for r in chosen))
    parts.append("## The bounds (src/windtwin/bounds.py)\n\nEvery number a user gives is checked against "
                 "one of these (`windtwin.bounds.BOUNDS`); the message names the bound and its reason.\n\n"
                 + markdown_table())
    return "\n\n".join(parts) + "\n"


PREAMBLE = """# Reliability: every fault and bad input tried

Made by `python benchmarks/reliability.py` (this page is its output; {seconds:.0f} s on the
project machine, two shared cores, Python {python}). Each case runs `windtwin` as a subprocess:
the bad inputs as a user would type them, the faults on the toy twin
(`--twin-factory windtwin_ros.toy:build_toy_twin`: the real nodes, topics, codec and recorder
around tiny dynamics), paced at real time with a stall timeout of 1 s (`--timeout 1`). A user's
mistake is one line and exit status 2; the bring-up's exit statuses are 0 done, 2 refused, 3 an
input rejected, 4 a node missing or stalled, 5 tampered with, 6 recording failed, 130 stopped
by a signal (ros_ws/src/windtwin_ros/windtwin_ros/bringup.py). "time to report": for a bad input
the wall time of the whole command (mostly Python start-up and imports), for a fault the time
from the fault to the first line naming it. Timings are of a loaded shared machine: compare
them within one run.
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=("inputs", "ros"), help="one group of cases")
    parser.add_argument("--out", default=str(REPO / "docs" / "reliability.md"), help="the Markdown page to write")
    args = parser.parse_args()
    t0 = time.monotonic()
    rows = []
    if args.only in (None, "inputs"):
        rows += bad_input_rows()
    if args.only in (None, "ros"):
        rows += ros_rows()
    Path(args.out).write_text(page(rows, time.monotonic() - t0))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
