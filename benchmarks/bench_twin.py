"""Benchmark: the offline twin (Jacobi master) at the embedded default's coupling rate.

Prints steps per second and real-time factor with the numpy and the compiled BEM kernel
(`WINDTWIN_KERNEL=numpy|numba`, `windtwin.aero.compiled`) in the same run, on wall and on CPU
time (the machine is shared: CPU time is the less disturbed figure), the share of the step
each subsystem takes, and the same with every message encoded and recorded to MCAP (what
`windtwin simulate` does); then the compiled default on the paper's flap chain
(`structure: {model: chain}`) beside the default's modal structure, the cost of the modes.
Each figure is the best of --rounds runs.
Run: .venv/bin/python benchmarks/bench_twin.py [--duration S] [--rounds R]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from windtwin.aero import compiled
from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.plan import cached_plan


def run(cfg, kernel: str, record: bool):
    """(steps, wall s, CPU s, share per unit) of one run of the master."""
    os.environ["WINDTWIN_KERNEL"] = kernel
    twin = cached_plan(cfg).twin()
    with tempfile.TemporaryDirectory() as tmp:
        writer = None
        if record:
            from windtwin.bag.writer import BagWriter

            writer = BagWriter(str(Path(tmp) / "bench.mcap"))
        t0, c0 = time.perf_counter(), time.thread_time()
        result = Master(twin).run(twin.n_steps, writer=writer, keep_history=False)
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
        if writer is not None:
            writer.close()
    return result.steps, wall, cpu, result.share_s


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=30.0, help="simulated seconds per run")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    cfg = load_config(duration_s=args.duration)
    t0 = time.perf_counter()
    cached_plan(cfg).twin()
    print(f"embedded default: {cfg.turbine}, {cfg.rate_hz:g} Hz, {cfg.wind.type} wind, "
          f"{args.duration:g} s simulated; plan and twin {time.perf_counter() - t0:.2f} s")
    kernels = ["numpy"] + (["numba"] if compiled.load() is not None else [])
    for record in (False, True):
        best = {}
        for _ in range(args.rounds):
            for kernel in kernels:
                r = run(cfg, kernel, record)
                if kernel not in best or r[2] < best[kernel][2]:
                    best[kernel] = r
        label = "recording" if record else "no recording"
        for kernel in kernels:
            steps, wall, cpu, share = best[kernel]
            sim_s = steps / cfg.rate_hz
            print(f"master, {label:12s}, {kernel:5s}: {steps / wall:6.0f} steps/s wall ({sim_s / wall:5.1f}x real "
                  f"time), {steps / cpu:6.0f} per CPU s ({sim_s / cpu:5.1f}x)")
            if not record:
                total = sum(share.values())
                print("  share of the step: " + ", ".join(f"{k} {100 * v / total:.1f} %" for k, v in share.items()))
        if len(kernels) == 2:
            print(f"  numba / numpy on CPU time ({label}): {best['numpy'][2] / best['numba'][2]:.2f}x")
    kernel = kernels[-1]
    chain = load_config({"structure": {"model": "chain"}}, duration_s=args.duration)
    cpu = {"default": [], "chain": []}
    for _ in range(args.rounds):
        for name, c in (("default", cfg), ("chain", chain)):
            steps, _, seconds, _ = run(c, kernel, False)
            cpu[name].append(steps / seconds)
    modal, flap = max(cpu["default"]), max(cpu["chain"])
    print(f"structure, {kernel}: default (modal) {modal:6.0f} per CPU s, chain {flap:6.0f} per CPU s, "
          f"modal / chain {modal / flap:.2f}")


if __name__ == "__main__":
    main()
