"""Where the microseconds of one offline step go (docs/performance.md).

Runs the offline master on the embedded default (NREL 5-MW, 100 Hz, NTM wind) with a timer
around each part of the step: every unit's `do_step` and `outputs`, the codec's `encode` and
`inputs`, and inside the aero unit the BEM stages (`operating_point`, `inflow`, the warm
solver's stencil loop, the kernel `residual`, `stations_at_phi`, `rotor_result`). What the
timers do not cover is the master's own bookkeeping (dicts, the finiteness check, the bond
audits, the history). Times are the thread's CPU time (the machine is shared). Each timer's own cost (measured on an empty call) is taken off.

Both kernels (`WINDTWIN_KERNEL=numpy|numba`, `windtwin.aero.compiled`) are profiled in the same
run, alternating, and each figure is the median over the rounds (the machine is shared).
`--quasi-steady` runs the aero at its cheapest (`aero: {dynamic_inflow: off, inflow:
rotor_effective}`), where the rest of the step shows most. `benchmarks/profile_step_ab.py`
profiles two trees (main's and a branch's) in one session, alternating.
Run: .venv/bin/python benchmarks/profile_step.py [--steps N] [--rounds R] [--kernels numpy,numba]
[--quasi-steady]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections import defaultdict

from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.plan import cached_plan

QUASI_STEADY = {"aero": {"dynamic_inflow": "off", "inflow": "rotor_effective"}}
CLOCK = time.thread_time  # CPU time of this thread: the machine is shared, wall time is not ours
AERO_STAGES = ("operating_point", "inflow", "residual", "stations_at_phi", "rotor_result")
COMPILED_STEP = "aero compiled aero_step (numba: one call)"


class Timers:
    """Accumulated seconds per label; `wrap(obj, name, label)` times obj.name."""

    def __init__(self):
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    def wrap(self, obj, name: str, label: str) -> None:
        inner = getattr(obj, name)
        seconds, calls, clock = self.seconds, self.calls, CLOCK

        def timed(*args, **kwargs):
            t0 = clock()
            try:
                return inner(*args, **kwargs)
            finally:
                seconds[label] += clock() - t0
                calls[label] += 1

        setattr(obj, name, timed)


def timer_cost() -> float:
    """Seconds one timed call adds (an empty function, timed)."""
    class Empty:
        def f(self):
            return None

    e = Empty()
    t = Timers()
    t.wrap(e, "f", "f")
    n = 20000
    t0 = CLOCK()
    for _ in range(n):
        e.f()
    timed = CLOCK() - t0
    t0 = CLOCK()
    for _ in range(n):
        Empty.f(e)
    return max(0.0, (timed - (CLOCK() - t0)) / n)


def run_config(steps: int, quasi_steady: bool = False):
    """The embedded default for `steps` steps at 100 Hz, with the quasi-steady aero if asked."""
    return load_config(dict(QUASI_STEADY if quasi_steady else {}, duration_s=steps / 100.0))


def profile(kernel: str, steps: int, quasi_steady: bool = False) -> dict[str, float]:
    """Microseconds per step of each part, for one run of `steps` steps with `kernel`."""
    os.environ["WINDTWIN_KERNEL"] = kernel
    twin = cached_plan(run_config(steps, quasi_steady)).twin()
    timers = Timers()
    for name, unit in twin.units.items():
        timers.wrap(unit, "do_step", f"unit {name}")
        timers.wrap(unit, "outputs", "units' outputs()")
    timers.wrap(twin.codec, "encode", "codec encode")
    timers.wrap(twin.codec, "inputs", "codec inputs")
    aero = twin.units["aero"]
    for stage in AERO_STAGES:
        timers.wrap(aero.bem.kernel, stage, f"aero {stage}")
    timers.wrap(aero.solver, "_warm", "aero warm loop")
    if aero.dynamics._compiled is not None:
        timers.wrap(aero.dynamics._compiled, "step", COMPILED_STEP)
    for obj, name, label in _aero_parts(aero):
        timers.wrap(obj, name, label)
    labels = [f"aero {s}" for s in AERO_STAGES] + ["aero warm loop", COMPILED_STEP]
    labels += [label for _, _, label in _aero_parts(aero)]
    cpu0 = CLOCK()
    result = Master(twin).run(twin.n_steps, keep_history=False)
    cpu = CLOCK() - cpu0
    n = result.steps
    per_call = timer_cost()
    us = {k: 1e6 * (v - per_call * timers.calls[k]) / n for k, v in timers.seconds.items()}
    for label in labels:
        us.setdefault(label, 0.0)
    # nested timers: the stencil loop holds most residual calls, the aero unit all its stages
    us["aero warm loop"] -= us.get("aero residual", 0.0) * _share_in_loop(aero)
    aero_stages = sum(us[f"aero {s}"] for s in AERO_STAGES) + us["aero warm loop"] + us[COMPILED_STEP]
    aero_stages += sum(us.get(label, 0.0) for _, _, label in _aero_parts(aero))
    us["aero rest (unit, warm solver outside the loop)"] = us["unit aero"] - aero_stages
    del us["unit aero"]
    timed = sum(us.values())
    us["step (CPU)"] = 1e6 * (cpu - per_call * sum(timers.calls.values())) / n   # the timers' own cost off
    us["master bookkeeping"] = us["step (CPU)"] - timed
    return us


def _aero_parts(aero):
    """(object, method, label) of the aero unit's parts outside the BEM kernel: the unit's
    input check, the station wind (shear, tower potential), the warm solver's bookkeeping and
    Oye's dynamic inflow, and the outputs' packing."""
    parts = [(aero, "check_inputs", "aero unit check_inputs"),
             (aero.station_inflow, "wind", "aero station wind (shear, tower)"),
             (aero, "_pack", "aero unit _pack"),
             (aero.solver, "_remember", "aero warm _remember (predictor gains)"),
             (aero.bem.kernel, "stations_at_induction", "aero stations_at_induction")]
    oye = aero.dynamics.inflow
    if oye is not None:
        parts += [(oye, name, f"aero oye {name}") for name in ("quasi_steady", "time_constant", "step", "factors", "reset")]
    return parts


def _share_in_loop(aero) -> float:
    """Share of the residual evaluations made inside the stencil loop (the rest follow a cold
    hand-over or the first, cold call)."""
    stats = aero.solver.stats
    calls = stats["evaluations"] + stats["calls"] - stats["warm_calls"]
    return stats["evaluations"] / max(1, calls)


def row_order(labels) -> list[str]:
    """The table's rows: the step, the master's and codec's parts, then the units and the aero parts."""
    order = ["step (CPU)", "master bookkeeping", "codec encode", "codec inputs", "units' outputs()"]
    order += sorted(x for x in labels if x.startswith("unit "))
    return order + sorted(x for x in labels if x.startswith("aero "))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--kernels", default="numpy,numba")
    parser.add_argument("--quasi-steady", action="store_true")
    args = parser.parse_args()
    kernels = tuple(args.kernels.split(","))
    runs = {k: [] for k in kernels}
    for k in kernels:           # warm-up: numba's cache load (or compilation) is start-up, not a step
        profile(k, 50)
    for _ in range(args.rounds):
        for k in kernels:
            runs[k].append(profile(k, args.steps, args.quasi_steady))
    order = row_order(runs[kernels[0]][0])
    aero = ", quasi-steady aero" if args.quasi_steady else ""
    print(f"offline step, embedded default{aero}, {args.steps} steps, median of {args.rounds} rounds "
          f"(us of CPU time per step)")
    print(f"{'':48s} " + " ".join(f"{k:>9s}" for k in kernels))
    for label in order:
        values = [statistics.median(r[label] for r in runs[k]) for k in kernels]
        print(f"{label:48s} " + " ".join(f"{v:9.1f}" for v in values))
    walls = [statistics.median(r["step (CPU)"] for r in runs[k]) for k in kernels]
    print("steps per CPU second: " + ", ".join(f"{k} {1e6 / w:.0f} (real-time factor {1e4 / w:.1f})"
                                               for k, w in zip(kernels, walls)))


if __name__ == "__main__":
    main()
