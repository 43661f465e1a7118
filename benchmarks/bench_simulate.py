"""Benchmark: `windtwin simulate --duration 60` as a user starts it, timed from start to exit
(interpreter start, imports, the plan from its cache, the run, the bag written), with the
numpy and the compiled BEM kernel alternating in the same run; and OpenFAST's 60 s run side
by side when its binary is found (on PATH or under /work/openfast*; give the deck with
--openfast-deck FILE.fst).

Prints, per kernel, the median wall and CPU seconds of the whole command over the repeats,
and the real-time factor on both. The first run of each kernel also fills the plan and
numba caches (its time is printed on its own line as the cold start).
Run: .venv/bin/python benchmarks/bench_simulate.py [--duration 60] [--repeat 3]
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


def timed(cmd: list[str], env: dict) -> tuple[float, float]:
    """(wall s, CPU s user + system) of one command, start to exit."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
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


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--openfast-deck", help="the .fst deck OpenFAST runs (its TMax as it says)")
    args = parser.parse_args()
    kernels = ("numpy", "numba")
    runs: dict[str, list[tuple[float, float]]] = {k: [] for k in kernels}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat + 1):
            for kernel in kernels:
                env = dict(os.environ, WINDTWIN_KERNEL=kernel)
                out = Path(tmp) / f"{kernel}-{i}.mcap"
                cmd = [sys.executable, "-m", "windtwin", "simulate", "--duration", f"{args.duration:g}",
                       "--out", str(out), "--quiet"]
                wall, cpu = timed(cmd, env)
                out.unlink()
                if i == 0:
                    print(f"{kernel:6s} first run (fills the caches): {wall:6.2f} s wall, {cpu:6.2f} s CPU")
                else:
                    runs[kernel].append((wall, cpu))
    print(f"`windtwin simulate --duration {args.duration:g}`, start to exit, median of {args.repeat}:")
    for kernel in kernels:
        wall = statistics.median(w for w, _ in runs[kernel])
        cpu = statistics.median(c for _, c in runs[kernel])
        print(f"  {kernel:6s} {wall:6.2f} s wall ({args.duration / wall:5.1f}x real time), "
              f"{cpu:6.2f} s CPU ({args.duration / cpu:5.1f}x)")
    binary = openfast_binary()
    if binary is None or args.openfast_deck is None:
        print("OpenFAST: " + ("no binary on PATH or under /work/openfast*" if binary is None
                              else f"{binary} found; give --openfast-deck to run it"))
        return
    t_max = deck_duration(args.openfast_deck)
    wall, cpu = timed([binary, args.openfast_deck], dict(os.environ))
    print(f"  OpenFAST {wall:6.2f} s wall ({t_max / wall:5.1f}x real time), {cpu:6.2f} s CPU "
          f"({t_max / cpu:5.1f}x) for TMax {t_max:g} s ({binary}, {args.openfast_deck})")


def deck_duration(fst: str) -> float:
    """TMax (s) of an OpenFAST .fst deck (the line `value  TMax  - ...`)."""
    for line in Path(fst).read_text(errors="replace").splitlines():
        words = line.split()
        if len(words) > 1 and words[1] == "TMax":
            return float(words[0])
    raise SystemExit(f"{fst}: no TMax line")


if __name__ == "__main__":
    main()
