"""Benchmark: the speed cost of each aero effect of issue 10, offline, in one process.

The embedded default (NREL 5-MW, NTM near rated, baseline controller, 100 Hz) run with the
Jacobi master (no recording) in these variants, rounds alternating so that the load of a
shared machine falls on all of them alike:

- `main`: `aero: {dynamic_inflow: off, inflow: rotor_effective}` (main's quasi-steady,
  rotor-effective BEM; the reference of the ratios);
- `per_blade`: each blade at its azimuth with the shaft tilt skew (quasi-steady, no tower);
- `+tower`: and the tower's potential flow;
- `+shear`: and the power-law shear (exponent 0.2);
- `+oye`: and Oye's dynamic inflow (the default run: per_blade, tower, oye, no shear);
- `+hgm`: and the HGM unsteady airfoil model;
- `+aerodyn5`: `+oye` with AeroDyn v5.0.0's frozen-wind stepping (`oye_aerodyn5`: the wind
  changes every step here, so every step pays its extra station-velocity evaluation);
- `+bl_steady`: `+oye` with UA_Mod 3's steady coefficients (`bl_steady`).

Prints steps per CPU second of the process (time.process_time around the run, less sensitive
to the other jobs of a shared machine than the wall clock) per round, the median, the ratio to
`main`, and the aero unit's wall time per step as the master measures it.
Run: .venv/bin/python benchmarks/bench_aero_states.py [--duration S] [--rounds N]
"""

from __future__ import annotations

import argparse
import statistics
import time

from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.twin import build_twin

QUASI_STEADY = {"dynamic_inflow": "off"}
VARIANTS = {
    "main": ({"dynamic_inflow": "off", "inflow": "rotor_effective"}, 0.0),
    "per_blade": ({**QUASI_STEADY, "inflow": "per_blade", "tower_potential": False}, 0.0),
    "+tower": ({**QUASI_STEADY, "inflow": "per_blade", "tower_potential": True}, 0.0),
    "+shear": ({**QUASI_STEADY, "inflow": "per_blade", "tower_potential": True}, 0.2),
    "+oye": ({"dynamic_inflow": "oye", "inflow": "per_blade", "tower_potential": True}, 0.2),
    "+hgm": ({"dynamic_inflow": "oye", "unsteady_airfoil": "hgm", "inflow": "per_blade",
              "tower_potential": True}, 0.2),
    "+aerodyn5": ({"dynamic_inflow": "oye_aerodyn5", "inflow": "per_blade", "tower_potential": True}, 0.2),
    "+bl_steady": ({"dynamic_inflow": "oye", "unsteady_airfoil": "bl_steady", "inflow": "per_blade",
                   "tower_potential": True}, 0.2),
}


def variant_config(aero: dict, shear: float, duration: float):
    base = load_config(None).to_dict()
    wind = dict(base["wind"], shear_exponent=shear) if shear else base["wind"]
    return load_config({"aero": aero, "wind": wind}, duration_s=duration)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    configs = {name: variant_config(aero, shear, args.duration) for name, (aero, shear) in VARIANTS.items()}
    rates: dict[str, list[float]] = {name: [] for name in VARIANTS}
    aero_us: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for _ in range(args.rounds):
        for name, cfg in configs.items():
            twin = build_twin(cfg)
            cpu = time.process_time()
            result = Master(twin).run(twin.n_steps)
            rates[name].append(result.steps / (time.process_time() - cpu))
            aero_us[name].append(1e6 * result.share_s["aero"] / result.steps)
    base = statistics.median(rates["main"])
    print(f"embedded default, {args.duration:g} s simulated per run, {args.rounds} rounds alternating")
    for name in VARIANTS:
        med = statistics.median(rates[name])
        print(f"{name:10s}: {med:7.0f} steps per CPU s (rounds {', '.join(f'{r:.0f}' for r in rates[name])}), "
              f"{med / base:5.2f} of main; aero {statistics.median(aero_us[name]):6.0f} us per step (wall)")


if __name__ == "__main__":
    main()
