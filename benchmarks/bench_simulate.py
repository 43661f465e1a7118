"""Benchmark: whole commands as a user starts them, timed from start to exit, side by side with
OpenFAST's run of its deck (issue 12's "whole commands" aims):

- `windtwin simulate --duration 60` (interpreter start, imports, the plan from its cache, the
  run, the bag written), with each kernel of `--kernels` (WINDTWIN_KERNEL);
- `windtwin up --duration 60` (six processes, as fast as possible, no bag), with `--up`;
- OpenFAST on `--openfast-deck FILE.fst` when its binary is found (on PATH or under
  /work/openfast*), its TMax as the deck says.

The commands alternate within each round, so the load of a shared machine falls on all of
them alike. Prints each command's median wall and CPU seconds over the repeats, its real-time
factor, and, with OpenFAST, how many times faster than OpenFAST each command ran (the ratio of
the median walls; the aims are 25x for simulate and 2.5x for up). The first round fills the
plan and numba caches and is printed apart as the cold start.
Run: .venv/bin/python benchmarks/bench_simulate.py [--duration 60] [--repeat 3] [--up]
     [--openfast-deck /work/openfast-v5/deck/NREL-5MW.fst]
"""

from __future__ import annotations

import argparse
import glob
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed(cmd: list[str], env: dict, cwd: str | None = None) -> tuple[float, float]:
    """(wall s, CPU s user + system) of one command, start to exit."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: exit status {done.returncode} (its output above)")
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def openfast_binary() -> str | None:
    found = shutil.which("openfast")
    if found:
        return found
    for path in sorted(glob.glob("/work/openfast*/**/openfast", recursive=True)):
        if os.access(path, os.X_OK) and Path(path).is_file():
            return path
    return None


def deck_duration(fst: str) -> float:
    """TMax (s) of an OpenFAST .fst deck (the line `value  TMax  - ...`)."""
    if not Path(fst).is_file():
        raise SystemExit(f"--openfast-deck = {fst!r}: expected an OpenFAST .fst file that exists")
    for line in Path(fst).read_text(errors="replace").splitlines():
        words = line.split()
        if len(words) > 1 and words[1] == "TMax":
            return float(words[0])
    raise SystemExit(f"{fst}: no TMax line")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--kernels", default="numpy,numba",
                        help="WINDTWIN_KERNEL values to time simulate with (comma separated)")
    parser.add_argument("--up", action="store_true", help="time `windtwin up --duration D` too")
    parser.add_argument("--domain-id", type=int, default=170 + os.getpid() % 30,
                        help="ROS_DOMAIN_ID of the up runs")
    parser.add_argument("--openfast-deck", help="the .fst deck OpenFAST runs (its TMax as it says)")
    args = parser.parse_args()
    if args.repeat < 1:
        raise SystemExit(f"--repeat = {args.repeat}: expected at least 1 round after the first")
    duration = f"{args.duration:g}"
    binary = openfast_binary()
    openfast = binary is not None and args.openfast_deck is not None
    if openfast:
        deck = Path(args.openfast_deck).resolve()
        t_max = deck_duration(str(deck))
    tmp = tempfile.TemporaryDirectory()
    bag = str(Path(tmp.name) / "run.mcap")
    commands: dict[str, tuple[list[str], dict, str | None]] = {}
    for kernel in [k for k in args.kernels.split(",") if k]:
        commands[f"simulate ({kernel})"] = (
            [sys.executable, "-m", "windtwin", "simulate", "--duration", duration, "--out", bag, "--overwrite",
             "--quiet"], dict(os.environ, WINDTWIN_KERNEL=kernel), None)
    if args.up:
        commands["up (six processes)"] = (
            [sys.executable, "-m", "windtwin", "up", "--duration", duration, "--domain-id", str(args.domain_id)],
            dict(os.environ), None)
    if openfast:
        commands["OpenFAST"] = ([binary, deck.name], dict(os.environ), str(deck.parent))
    runs: dict[str, list[tuple[float, float]]] = {name: [] for name in commands}
    with tmp:
        for i in range(args.repeat + 1):
            for name, (cmd, env, cwd) in commands.items():
                wall, cpu = timed(cmd, env, cwd)
                if i == 0:
                    print(f"{name:20s} first round (fills the caches): {wall:6.2f} s wall, {cpu:6.2f} s CPU")
                else:
                    runs[name].append((wall, cpu))
    print(f"whole commands, start to exit, median of {args.repeat} (alternated):")
    medians = {name: (statistics.median(w for w, _ in r), statistics.median(c for _, c in r))
               for name, r in runs.items()}
    for name, (wall, cpu) in medians.items():
        simulated = t_max if name == "OpenFAST" else args.duration
        line = (f"  {name:20s} {wall:6.2f} s wall ({simulated / wall:5.1f}x real time), "
                f"{cpu:6.2f} s CPU ({simulated / cpu:5.1f}x)")
        if openfast and name != "OpenFAST":
            of_wall = medians["OpenFAST"][0] * args.duration / t_max     # OpenFAST's wall for the same duration
            line += f", {of_wall / wall:5.2f}x faster than OpenFAST"
        print(line)
        print("    all: " + ", ".join(f"{w:.2f}" for w, _ in runs[name]) + " s wall")
    if openfast:
        print(f"  (OpenFAST: {binary}, {deck}, TMax {t_max:g} s; a duration other than TMax is compared "
              f"at OpenFAST's wall scaled to it)")
    else:
        print("OpenFAST: " + ("no binary on PATH or under /work/openfast*" if binary is None
                              else f"{binary} found; give --openfast-deck to run it"))


if __name__ == "__main__":
    main()
