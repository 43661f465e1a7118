"""Benchmark: the speed cost of the aero states (issue 10) on the embedded default.

The embedded default (NREL 5-MW, NTM near rated, baseline controller, 100 Hz) run offline with
`aero: {dynamic_inflow: off}` (main's quasi-steady BEM), `oye` (the default) and `oye` with
the HGM unsteady airfoil model, in one process, rounds alternating so that the load of a
shared machine falls on all three alike. Prints steps/s of the Jacobi master (no recording)
per round, the median, the ratio to `off` and the aero unit's time per step.
Run: .venv/bin/python benchmarks/bench_aero_states.py [--duration S] [--rounds N]
"""

from __future__ import annotations

import argparse
import statistics

from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.twin import build_twin

VARIANTS = {
    "off": {"dynamic_inflow": "off"},
    "oye": {"dynamic_inflow": "oye"},
    "oye+hgm": {"dynamic_inflow": "oye", "unsteady_airfoil": "hgm"},
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    configs = {name: load_config({"aero": aero}, duration_s=args.duration) for name, aero in VARIANTS.items()}
    rates: dict[str, list[float]] = {name: [] for name in VARIANTS}
    aero_us: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for _ in range(args.rounds):
        for name, cfg in configs.items():
            twin = build_twin(cfg)
            result = Master(twin).run(twin.n_steps)
            rates[name].append(result.steps / result.wall_s)
            aero_us[name].append(1e6 * result.share_s["aero"] / result.steps)
    base = statistics.median(rates["off"])
    print(f"embedded default, {args.duration:g} s simulated per run, {args.rounds} rounds alternating")
    for name in VARIANTS:
        med = statistics.median(rates[name])
        print(f"{name:8s}: {med:7.0f} steps/s (rounds {', '.join(f'{r:.0f}' for r in rates[name])}), "
              f"{med / base:5.2f} of off; aero {statistics.median(aero_us[name]):6.0f} us per step")


if __name__ == "__main__":
    main()
