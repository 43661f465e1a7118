"""Turbines at real time per layout, and `windtwin up` timed as a user starts it.

    .venv/bin/python benchmarks/bench_farm.py [--turbines 1 4 8] [--layouts single processes]
                                              [--duration 20] [--whole 60]

For each layout and farm size: `windtwin up --turbines N --duration D --pace 1` (the embedded
NREL 5-MW configuration, 100 Hz), its real-time factor (simulated time over wall time from the
first to the last step, the bring-up's Summary), pacing lateness p99 of the wind nodes, and
whether it held real time (factor >= 0.99 and every turbine to the end). Then the whole command
`windtwin up --duration W` (six processes, as fast as possible) from start to exit, start-up
included, as a user runs it. Printed figures; a shared 2-core machine is noisy: compare the
rows of one run.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time


def farm_row(layout: str, turbines: int, duration: float, domain_id: int) -> str:
    cmd = [sys.executable, "-m", "windtwin", "up", "--layout", layout, "--turbines", str(turbines), "--duration",
           str(duration), "--pace", "1", "--domain-id", str(domain_id), "--no-progress"]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    whole = time.perf_counter() - t0
    out = done.stdout
    rtf = re.search(r"real-time factor ([0-9.]+)", out)
    steps = re.search(r"in (\d+) of (\d+) steps", out)
    p99 = re.search(r"p99 ([0-9.]+) ms", out)
    factor = float(rtf.group(1)) if rtf else 0.0
    complete = bool(steps) and steps.group(1) == steps.group(2)
    held = done.returncode == 0 and complete and factor >= 0.99
    problem = next((line for line in out.splitlines() if line.startswith("problem:")), "")
    return (f"--layout {layout:9s} --turbines {turbines:2d}: real-time factor {factor:5.2f}, lateness p99 "
            f"{float(p99.group(1)) if p99 else float('nan'):9.3f} ms, exit {done.returncode}, "
            f"{'holds' if held else 'misses'} 1x, whole command {whole:6.1f} s"
            + (f"\n    {problem[:200]}" if problem else ""))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--turbines", type=int, nargs="+", default=[1, 4, 8])
    parser.add_argument("--layouts", nargs="+", default=["single", "processes"])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--whole", type=float, default=60.0, help="simulated seconds of the timed whole command")
    parser.add_argument("--domain-id", type=int, default=200 + os.getpid() % 30)
    args = parser.parse_args()
    for layout in args.layouts:
        for n in args.turbines:
            print(farm_row(layout, n, args.duration, args.domain_id), flush=True)
    if args.whole > 0:
        cmd = [sys.executable, "-m", "windtwin", "up", "--duration", str(args.whole), "--domain-id",
               str(args.domain_id), "--no-progress"]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        print(f"windtwin up --duration {args.whole:g} (processes, as fast as possible): start to exit {wall:.1f} s, "
              f"exit {done.returncode}, {args.whole / wall:.2f}x real time", flush=True)


if __name__ == "__main__":
    main()
