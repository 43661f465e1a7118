"""Benchmark of the BEM solver: microseconds per solve for the NREL 5-MW rotor (3 blades, the
turbine's 17 default stations, 3 lumped elements).

1. `BEM.solve` (cold: the full bracketing search every call) at a few operating points;
2. a turbulent sequence of twin inputs at 100 Hz (IEC NTM class B at 11.4 m/s, the blade
   element velocities of a lumped flexible blade): cold `BEM.solve` against the warm-started
   `bem.warm_solver().solve` on the same sequence, their ratio, the warm solver's kernel
   evaluations per call and the largest difference in phi and element force;
3. `bem.loads_at_induction` on the same sequence at the cold solves' inductions (the stage a
   dynamic-inflow model calls once per step after filtering them), and `bem.linearize`.

Run: .venv/bin/python benchmarks/bench_aero.py [--repeat N] [--rounds R] [--steps S]
Each figure is the fastest of R rounds (the machine is shared; the minimum is the least
disturbed); a 100 Hz twin has 10 000 us per step for all subsystems.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from windtwin.aero import BEM
from windtwin.turbine import load
from windtwin.wind import from_config

POINTS = {  # name: (wind m/s, tsr, pitch deg)
    "region 2, TSR 7.5": (8.0, 7.5, 0.0),
    "rated, 11.4 m/s": (11.4, 7.0, 0.0),
    "above rated, 18 m/s, 15 deg": (18.0, 4.4, 15.0),
    "parked, 70 m/s, 90 deg": (70.0, 0.0, 90.0),
}


def turbulent_sequence(bem: BEM, steps: int, rate_hz: float = 100.0):
    """(wind, omega, pitch, v_struct) per step: NTM wind; rotor speed and pitch following the
    wind slowly (first-order lags), element velocities of a 0.7 Hz flap mode driven by the
    wind's fluctuation (amplitude growing towards the tip)."""
    turbine = bem.turbine
    wind = from_config({"type": "ntm", "speed": 11.4, "turbulence_category": "B", "seed": 3,
                        "duration": max(60.0, steps / rate_hz + 1.0)},
                       turbine.hub_height, 2.0 * turbine.tip_radius)
    h = 1.0 / rate_hz
    t = np.arange(steps) * h
    u = np.array([float(wind.speed(x)) for x in t])
    omega = np.empty(steps)
    pitch = np.empty(steps)
    om, p = 1.2671, 0.0
    for k in range(steps):
        om += h / 5.0 * (min(u[k], 11.4) / 11.4 * 1.2671 - om)
        p += h / 2.0 * (max(0.0, np.radians(3.0) * (u[k] - 11.4)) - p)
        omega[k], pitch[k] = om, p
    shape = np.linspace(0.3, 1.0, bem.n_elements)
    flap = np.sin(2 * np.pi * 0.7 * t)[:, None, None] * (0.1 * (u - 11.4))[:, None, None]
    blade_phase = np.cos(2 * np.pi * np.arange(bem.n_blades) / bem.n_blades)[None, :, None]
    v = flap * (1.0 + 0.2 * blade_phase) * shape[None, None, :]
    return [(u[k], omega[k], pitch[k], v[k]) for k in range(steps)]


def per_call(fn, calls, rounds):
    best = np.inf
    for _ in range(rounds):
        t0 = time.process_time()
        for c in calls:
            fn(*c)
        best = min(best, (time.process_time() - t0) / len(calls) * 1e6)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=200, help="cold solves per operating point and round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=1000, help="length of the turbulent sequence")
    args = parser.parse_args()
    bem = BEM(load("nrel5mw"))
    print(f"NREL 5-MW: {bem.n_blades} blades x {bem.n_stations} stations, {bem.n_elements} elements, "
          f"numpy {np.__version__}")
    print("cold BEM.solve at fixed operating points:")
    for name, (wind, tsr, pitch_deg) in POINTS.items():
        omega = tsr * wind / bem.r_disk
        call = (wind, omega, np.radians(pitch_deg), np.zeros((bem.n_blades, bem.n_elements)))
        us = per_call(bem.solve, [call] * args.repeat, args.rounds)
        res = bem.solve(*call)
        print(f"  {name:30s} {us:8.1f} us/solve, Cp {res.cp:.4f}, converged {res.converged}")

    calls = turbulent_sequence(bem, args.steps)
    warm = bem.warm_solver()
    dphi = dforce = 0.0
    for c in calls:
        cold_res, warm_res = bem.solve(*c), warm.solve(*c)
        dphi = max(dphi, float(np.abs(cold_res.phi - warm_res.phi).max()))
        scale = float(np.abs(cold_res.element_force).max())
        dforce = max(dforce, float(np.abs(cold_res.element_force - warm_res.element_force).max()) / scale)
    evals = warm.stats["evaluations"] / max(1, warm.stats["warm_calls"])
    cold_us = per_call(bem.solve, calls, args.rounds)

    def warm_run(*c):
        return warm.solve(*c)

    best_warm = np.inf
    for _ in range(args.rounds):
        warm.reset()
        best_warm = min(best_warm, per_call(warm_run, calls, 1))
    print(f"turbulent sequence, {len(calls)} steps at 100 Hz (NTM B, 11.4 m/s):")
    print(f"  cold BEM.solve                 {cold_us:8.1f} us/solve")
    print(f"  warm WarmBEM.solve             {best_warm:8.1f} us/solve "
          f"({evals:.2f} kernel evaluations per call, {warm.stats['cold_stations']} stations sent cold)")
    print(f"  ratio cold / warm              {cold_us / best_warm:8.1f}")
    print(f"  max |phi_warm - phi_cold|      {dphi:.2e} rad, max element force difference "
          f"{dforce:.2e} of the largest")
    quasi_steady = [bem.solve(*c) for c in calls]
    best_loads = np.inf
    for _ in range(args.rounds):
        t0 = time.process_time()
        for c, res in zip(calls, quasi_steady):
            bem.loads_at_induction(*c, a=res.a, ap=res.ap)
        best_loads = min(best_loads, (time.process_time() - t0) / len(calls) * 1e6)
    print(f"  loads_at_induction             {best_loads:8.1f} us/call (at the cold solves' a, a')")
    lin_t0 = time.process_time()
    bem.linearize(8.0, 7.5 * 8.0 / bem.r_disk, 0.0)
    print(f"linearize (12 cold solves)       {(time.process_time() - lin_t0) * 1e6:8.1f} us")


if __name__ == "__main__":
    main()
