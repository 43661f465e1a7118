"""Benchmark: the offline twin's aero step, numpy against the compiled path (`aero.jitted`,
WINDTWIN_KERNEL=numba), and the compiled path's start-up (docs/performance.md).

1. The aero unit's step on the embedded default (NREL 5-MW, 100 Hz, per-blade inflow with tilt,
   shear and tower potential, Oye's dynamic inflow): the inputs of --steps steps of an offline
   run are recorded once, then replayed into a fresh aero unit of each kernel, alternating, the
   fastest of --rounds rounds; CPU microseconds per step of the unit's `do_step` (input check,
   station wind, operating point, `UnsteadyBEM.step`, packing) and of `UnsteadyBEM.step` alone.
2. Start-up in fresh processes, CPU seconds: `import numba`, then building the default twin and
   its first aero step, with an empty numba cache (compilation) and again with that cache
   filled (load), against the numpy kernel's.
Run: .venv/bin/python benchmarks/bench_aero_step.py [--steps N] [--rounds R]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from windtwin.aero import compiled
from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.plan import cached_plan

CLOCK = time.thread_time
START_UP = """
import os, time
c0 = time.process_time()
if os.environ["WINDTWIN_KERNEL"] == "numba":
    import numba
c1 = time.process_time()
from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.plan import cached_plan
twin = cached_plan(load_config(duration_s=0.02)).twin()
Master(twin).run(twin.n_steps, keep_history=False)
c2 = time.process_time()
print(f"{c1 - c0:.3f} {c2 - c1:.3f}")
"""


def recorded_inputs(steps: int):
    """The aero unit's (t_ns, h_ns, inputs) and operating points of `steps` offline steps."""
    os.environ["WINDTWIN_KERNEL"] = "numpy"
    twin = cached_plan(load_config(duration_s=steps / 100.0)).twin()
    aero = twin.units["aero"]
    calls, ops = [], []
    step, operating_point = aero.do_step, aero._operating_point

    def record(t_ns, h_ns, u):
        calls.append((t_ns, h_ns, {k: v.copy() for k, v in u.items()}))
        step(t_ns, h_ns, u)

    def record_op(u, t):
        op = operating_point(u, t)
        ops.append(op)
        return op

    aero.do_step, aero._operating_point = record, record_op
    Master(twin).run(twin.n_steps, keep_history=False)
    return calls, ops


def replay_us(kernel: str, calls, ops) -> tuple[float, float]:
    """CPU us per step of the aero unit's do_step and of UnsteadyBEM.step, fresh units."""
    os.environ["WINDTWIN_KERNEL"] = kernel
    twin = cached_plan(load_config(duration_s=len(calls) / 100.0)).twin()
    aero = twin.units["aero"]
    t0 = CLOCK()
    for t_ns, h_ns, u in calls:
        aero.do_step(t_ns, h_ns, u)
    unit = CLOCK() - t0
    dynamics = cached_plan(load_config(duration_s=len(calls) / 100.0)).twin().units["aero"].dynamics
    h = calls[0][1] * 1e-9
    t0 = CLOCK()
    for op in ops[1:]:
        dynamics.step(op, h)
    step = CLOCK() - t0
    return 1e6 * unit / len(calls), 1e6 * step / (len(ops) - 1)


def start_up(kernel: str, cache_dir: str) -> tuple[float, float]:
    """(import numba, twin built and first step) CPU s in a fresh process."""
    env = dict(os.environ, WINDTWIN_KERNEL=kernel, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", START_UP], env=env, capture_output=True, text=True, check=True)
    a, b = out.stdout.split()[-2:]
    return float(a), float(b)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    if compiled.load() is None:
        print("numba not installed: nothing to compare")
        return
    calls, ops = recorded_inputs(args.steps)
    kernels = ("numpy", "numba")
    replay_us("numba", calls[:20], ops[:20])        # the cache loaded before timing
    best = {k: (float("inf"), float("inf")) for k in kernels}
    for _ in range(args.rounds):
        for k in kernels:
            best[k] = tuple(map(min, best[k], replay_us(k, calls, ops)))
    print(f"aero step, embedded default, {args.steps} recorded steps, fastest of {args.rounds} rounds "
          f"(CPU us per step)")
    for k in kernels:
        print(f"  {k:5s}: aero unit do_step {best[k][0]:7.1f} us, UnsteadyBEM.step {best[k][1]:7.1f} us")
    print(f"  numba / numpy: do_step {best['numpy'][0] / best['numba'][0]:.2f}x, "
          f"UnsteadyBEM.step {best['numpy'][1] / best['numba'][1]:.2f}x")
    with tempfile.TemporaryDirectory() as cache:
        cold = start_up("numba", cache)
        warm = start_up("numba", cache)
        numpy = start_up("numpy", cache)
    print("start-up in a fresh process (CPU s): import numba; twin built and first step")
    print(f"  numba, empty cache (compiles): {cold[0]:.2f} + {cold[1]:.2f} s")
    print(f"  numba, cache filled (loads):   {warm[0]:.2f} + {warm[1]:.2f} s")
    print(f"  numpy:                         {numpy[0]:.2f} + {numpy[1]:.2f} s")


if __name__ == "__main__":
    main()
