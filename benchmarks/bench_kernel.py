"""Benchmark of the BEM residual (`StationKernel.residual`): the numpy path against the compiled
one (`windtwin.aero.compiled`, WINDTWIN_KERNEL=numba) in the same run, and numba's start-up.

1. CPU microseconds per residual call on the NREL 5-MW (3 x 17 stations), in the two shapes
   the solvers use: the warm solver's stencil (3, 51) with the polar piece pinned, and one
   phi per station (51,); best of --rounds rounds of --calls calls.
2. Start-up in fresh processes: `import numba`, and the first warm solve (the cache load
   and first dispatch; a compilation when the cache is empty or stale), against the first
   numpy solve.
Run: .venv/bin/python benchmarks/bench_kernel.py [--calls N] [--rounds R]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np

from windtwin.aero import BEM, compiled
from windtwin.turbine import load

START_UP = """
import time
c0 = time.process_time()
import numba
c1 = time.process_time()
from windtwin.aero import BEM
from windtwin.turbine import load
bem = BEM(load("nrel5mw"))
c2 = time.process_time()
bem.warm_solver().solve(11.4, 1.2, 0.0)
c3 = time.process_time()
print(f"{c1 - c0:.3f} {c3 - c2:.3f}")
"""


def best_us(f, calls: int, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        t0 = time.thread_time()
        for _ in range(calls):
            f()
        times.append(time.thread_time() - t0)
    return 1e6 * min(times) / calls


def start_up(kernel: str) -> tuple[float, float]:
    """(import numba s, first warm solve s) of CPU time in a fresh process."""
    env = dict(os.environ, WINDTWIN_KERNEL=kernel)
    out = subprocess.run([sys.executable, "-c", START_UP], env=env, capture_output=True, text=True, check=True)
    a, b = out.stdout.split()
    return float(a), float(b)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    if compiled.load() is None:
        print("numba not installed: nothing to compare")
        return
    turbine = load("nrel5mw")
    kernels = {}
    for name in ("numpy", "numba"):
        os.environ["WINDTWIN_KERNEL"] = name
        kernels[name] = BEM(turbine).kernel
    ref = kernels["numpy"]
    flat = ref.inflow(ref.operating_point(11.4, 1.2, 0.02))
    m = len(flat.vx)
    stencil = np.stack([np.full(m, 0.30), np.full(m, 0.31), np.full(m, 0.32)])
    args3 = type(flat)(*(np.broadcast_to(a, stencil.shape).copy() for a in flat))
    segment = ref.polars.segment_index(stencil[1] - flat.theta)
    phi = stencil[1].copy()
    print(f"BEM residual, NREL 5-MW, {m} stations, CPU us per call (best of {args.rounds} x {args.calls})")
    with np.errstate(all="ignore"):
        for name, kernel in kernels.items():
            kernel.residual(stencil, args3, segment)
            s = best_us(lambda: kernel.residual(stencil, args3, segment), args.calls, args.rounds)
            f = best_us(lambda: kernel.residual(phi, flat), args.calls, args.rounds)
            print(f"  {name:5s}: stencil (3, {m}) {s:6.1f} us, flat ({m},) {f:6.1f} us")
    print("numba start-up in a fresh process (CPU s): import numba, first warm solve; numpy's first solve")
    a, b = start_up("numba")
    _, c = start_up("numpy")
    print(f"  import numba {a:.2f} s, first solve {b:.2f} s (cache load, or a compile if the cache was stale); "
          f"numpy first solve {c:.2f} s")


if __name__ == "__main__":
    main()
