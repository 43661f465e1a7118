"""`windtwin bem`: steady rotor aerodynamics of a turbine at one operating point.

Rigid blades (v_struct = 0), steady wind. Pitch on the command line is in degrees (users'
convention) and converted to radians inside. `--json` prints the rotor-level figures;
`--plot DIR` writes Cp(TSR) for several pitch angles and the spanwise induction (a, a') and
load (Fn, Ft) distributions of the operating point as PNGs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from windtwin.argparsing import cli_number

PLOT_PITCH_DEG = (0.0, 2.0, 4.0, 6.0, 10.0)
PLOT_TSR = np.arange(2.0, 14.01, 0.5)


def register(sub) -> None:
    p = sub.add_parser("bem", help="steady BEM rotor aerodynamics at one operating point")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--preset", default=None, help="turbine preset (default nrel5mw)")
    src.add_argument("--file", default=None, help="windtwin turbine YAML file")
    op = p.add_mutually_exclusive_group(required=True)
    op.add_argument("--tsr", type=cli_number("tip_speed_ratio"), help="tip-speed ratio omega R cos(cone) / U")
    op.add_argument("--rpm", type=cli_number("rotor_speed_rpm"), help="rotor speed (rpm)")
    p.add_argument("--pitch", type=cli_number("pitch_deg"), default=0.0,
                   help="collective blade pitch (deg, + to feather)")
    p.add_argument("--wind", type=cli_number("wind_speed"), default=8.0, help="wind speed (m/s), default 8")
    p.add_argument("--rho", type=cli_number("air_density"), default=None,
                   help="air density (kg/m^3), default the turbine's")
    p.add_argument("--n-elements", type=cli_number("elements"), default=3, help="lumped blade elements (default 3)")
    p.add_argument("--n-stations", type=cli_number("bem_stations"), default=None,
                   help="BEM stations (default: the turbine's)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--plot", default=None, metavar="DIR", help="write PNG plots to DIR")
    p.set_defaults(func=run_bem)


def operating_point(args, r_disk: float) -> tuple[float, float, float]:
    """(wind m/s, omega rad/s, pitch rad) from the command-line values (checked by their types)."""
    omega = args.tsr * args.wind / r_disk if args.tsr is not None else args.rpm * math.pi / 30.0
    return args.wind, omega, math.radians(args.pitch)


def run_bem(args) -> int:
    from windtwin.aero import BEM, cp_curve
    from windtwin.turbine import DEFAULT_PRESET, load

    turbine = load(args.file if args.file else (args.preset or DEFAULT_PRESET))
    bem = BEM(turbine, n_elements=args.n_elements, n_stations=args.n_stations)
    wind, omega, pitch = operating_point(args, bem.r_disk)
    result = bem.solve(wind, omega, pitch, 0.0, args.rho)
    summary = result.summary()
    summary["turbine"] = turbine.name
    if args.plot:
        summary["plots"] = write_plots(Path(args.plot), bem, result, cp_curve)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{turbine.name}: U = {wind:.3f} m/s, {summary['rotor_speed_rpm']:.3f} rpm, pitch "
              f"{summary['pitch_deg']:.3f} deg, TSR {result.tsr:.4f}")
        print(f"  Cp {result.cp:.5f}  Ct {result.ct:.5f}  Cq {result.cq:.5f}  converged {result.converged}")
        print(f"  power {result.power / 1e3:.2f} kW  thrust {result.thrust / 1e3:.2f} kN  "
              f"torque {result.torque / 1e3:.2f} kN m")
        forces = ", ".join(f"{f / 1e3:.2f}" for f in result.element_force[0])
        print(f"  element forces, blade 1 (kN, root to tip): {forces}")
        for path in summary.get("plots", []):
            print(f"  wrote {path}")
    return 0


def write_plots(directory: Path, bem, result, cp_curve) -> list[str]:
    """Cp(TSR) for PLOT_PITCH_DEG (and the given pitch), a and a', Fn and Ft along blade 1."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    pitches = sorted(set(PLOT_PITCH_DEG) | {round(math.degrees(result.pitch), 6)})
    wind = result.wind if result.wind > 0 else 8.0
    curve = cp_curve(bem, PLOT_TSR, np.radians(pitches), wind=wind, rho=result.rho)
    written = []

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, p in enumerate(pitches):
        ax.plot(curve.tsr, curve.cp[i], label=f"pitch {p:g} deg")
    ax.axhline(16 / 27, color="grey", ls="--", lw=0.8, label="Betz 16/27")
    ax.set_xlabel("tip-speed ratio (-)")
    ax.set_ylabel("Cp (-)")
    ax.set_ylim(bottom=min(0.0, float(np.max(curve.cp)) - 0.6), top=0.65)
    ax.set_title(f"{bem.turbine.name}: power coefficient, U = {wind:g} m/s")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    written.append(_save(fig, directory / "cp_tsr.png", plt))

    r = result.r
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(r, result.a[0], "o-", label="a (axial)")
    ax.plot(r, result.ap[0], "s-", label="a' (tangential)")
    ax.set_xlabel("r (m)")
    ax.set_ylabel("induction factor (-)")
    ax.set_title(f"induction, blade 1, TSR {result.tsr:.2f}, pitch {math.degrees(result.pitch):g} deg")
    ax.grid(True, alpha=0.3)
    ax.legend()
    written.append(_save(fig, directory / "induction.png", plt))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(r, result.fn[0] / 1e3, "o-", label="Fn (out of plane)")
    ax.plot(r, result.ft[0] / 1e3, "s-", label="Ft (in plane)")
    for edge in bem.edges:
        ax.axvline(edge, color="grey", lw=0.6, ls=":")
    ax.set_xlabel("r (m)")
    ax.set_ylabel("load per unit length (kN/m)")
    ax.set_title("spanwise loads, blade 1 (dotted: lumped element edges)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    written.append(_save(fig, directory / "loads.png", plt))
    return written


def _save(fig, path: Path, plt) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
