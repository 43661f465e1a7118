"""Benchmark: the offline twin (Jacobi master) at the embedded default's coupling rate.

Prints steps per second, real-time factor, the share of the step each subsystem takes, and
the same with every message encoded and recorded to MCAP (what `windtwin simulate` does).
Run: .venv/bin/python benchmarks/bench_twin.py [--duration S]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.twin import build_twin


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=30.0, help="simulated seconds per run")
    args = parser.parse_args()
    cfg = load_config(duration_s=args.duration)
    t0 = time.perf_counter()
    twin = build_twin(cfg)
    build_s = time.perf_counter() - t0
    print(f"embedded default: {cfg.turbine}, {cfg.rate_hz:g} Hz, {cfg.wind.type} wind, "
          f"{args.duration:g} s simulated; build {build_s:.2f} s")
    result = Master(twin).run(twin.n_steps)
    sim_s = result.steps * twin.step_ns * 1e-9
    print(f"master, no recording : {result.steps / result.wall_s:8.0f} steps/s   "
          f"real-time factor {sim_s / result.wall_s:6.1f}")
    total = sum(result.share_s.values())
    print("  share of the step   : " + ", ".join(f"{k} {100 * v / total:.1f} %" for k, v in result.share_s.items()))
    from windtwin.bag.writer import BagWriter

    with tempfile.TemporaryDirectory() as tmp:
        twin = build_twin(cfg)
        with BagWriter(str(Path(tmp) / "bench.mcap")) as writer:
            t0 = time.perf_counter()
            result = Master(twin).run(twin.n_steps, writer=writer)
            wall = time.perf_counter() - t0
        print(f"master, recording    : {result.steps / wall:8.0f} steps/s   real-time factor {sim_s / wall:6.1f}")


if __name__ == "__main__":
    main()
