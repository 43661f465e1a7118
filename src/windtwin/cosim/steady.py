"""Steady operating points and the power curve of the closed loop (`windtwin steady`).

Each point is the trim of `windtwin.cosim.trim` plus the static structural response to its
loads: blade tip flap deflection and tower-top displacement from the reduced linear models
(A x + B u = 0, y = C x + D u), so the numbers are those the twin starts from. With the modal
structure (`modal_steady_row`) the response is the modal units' trimmed state, blade 1 up,
and the row carries OpenFAST's channels (`openfast`: name -> value in the channel's unit,
windtwin.outputs.channels).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from windtwin.cosim.trim import OperatingPoint


def _static_output(ss, inputs: dict[str, float], outputs: list[str]) -> dict[str, float]:
    A, B, C, D = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
    u = np.array([inputs.get(name, 0.0) for name in ss.inputs])
    x = np.linalg.lstsq(A, -B @ u, rcond=None)[0]
    y = C @ x + D @ u
    return {name: float(y[ss.outputs.index(name)]) for name in outputs}


def steady_row(plant, wind_speed: float, op: OperatingPoint) -> dict:
    """The operating point at `wind_speed` as a flat dict of SI-derived user units."""
    n = plant.n_elements
    force = np.asarray(op.bem.element_force, dtype=float)
    tips, roots = [], []
    for b in range(force.shape[0]):
        y = _static_output(plant.blade_ss, {f"F{i + 1}": force[b, i] for i in range(n)}, [f"x{n}", "F_root"])
        tips.append(y[f"x{n}"])
        roots.append(y["F_root"])
    tower = _static_output(plant.tower_ss, {"F_top": float(np.sum(roots))}, ["x_top"])
    row = op.as_dict()
    row.update({
        "blade_tip_flap_m": float(np.mean(tips)),
        "tower_top_fa_m": tower["x_top"],
        "converged": bool(getattr(op.bem, "converged", True)),
    })
    return row


def power_curve(plant, speeds=None) -> list[dict]:
    from windtwin.cosim.twin import trim_plant

    speeds = np.arange(3.0, 25.0 + 1e-9, 0.5) if speeds is None else speeds
    return [steady_row(plant, float(u), trim_plant(plant, float(u))) for u in speeds]


COLUMNS = ("wind_speed_m_s", "rotor_speed_rpm", "pitch_deg", "generator_torque_knm", "electrical_power_kw", "thrust_kn",
           "cp", "tsr",
           "tower_top_fa_m", "blade_tip_flap_m", "region")


def format_table(rows: list[dict]) -> str:
    head = " ".join(f"{c:>16s}" for c in COLUMNS)
    lines = [head]
    for r in rows:
        lines.append(" ".join(f"{r[c]:>16.4g}" if isinstance(r[c], float) else f"{r[c]!s:>16s}" for c in COLUMNS))
    return "\n".join(lines)


def write_power_curve(rows: list[dict], out_dir: str | Path, name: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = out / "power_curve.csv"
    with table.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        writer.writeheader()
        for r in rows:
            writer.writerow({c: r[c] for c in COLUMNS})
    u = np.array([r["wind_speed_m_s"] for r in rows])
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    for ax, key, label in zip(
        axes.ravel(),
        ("electrical_power_kw", "rotor_speed_rpm", "pitch_deg", "thrust_kn"),
        ("electrical power (kW)", "rotor speed (rpm)", "pitch (deg)", "thrust (kN)"),
    ):
        ax.plot(u, [r[key] for r in rows], "o-", ms=3)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("wind speed (m/s)")
    fig.suptitle(f"{name}: closed-loop steady operating points")
    fig.tight_layout()
    plot = out / "power_curve.png"
    fig.savefig(plot, dpi=110)
    plt.close(fig)
    return [table, plot]


# the modal structure's OpenFAST channels: channel -> (unit, output port, index)
MODAL_CHANNELS = {
    **{f"OoPDefl{b}": ("rotor", "OoPDefl", b - 1) for b in (1, 2, 3)},
    **{f"IPDefl{b}": ("rotor", "IPDefl", b - 1) for b in (1, 2, 3)},
    **{f"RootMyc{b}": ("rotor", "RootMyc", b - 1) for b in (1, 2, 3)},
    **{f"RootMxc{b}": ("rotor", "RootMxc", b - 1) for b in (1, 2, 3)},
    "RotThrust": ("rotor", "RotThrust", 0), "TTDspFA": ("tower", "TTDspFA", 0), "TTDspSS": ("tower", "TTDspSS", 0),
    "TwrBsMyt": ("tower", "TwrBsMyt", 0), "TwrBsMxt": ("tower", "TwrBsMxt", 0),
}


def modal_steady_row(plant, wind_speed: float, op: OperatingPoint, step_s: float = 0.01) -> dict:
    """The operating point with the modal structure's static response (blade 1 up): the
    chain's keys (blade_tip_flap_m: the mean tip out-of-plane deflection, tower_top_fa_m)
    and `openfast`, the OpenFAST channels in their units (aerodynamic thrust: thrust_kn)."""
    from windtwin.cosim.modal_plan import modal_specs
    from windtwin.cosim.modal_units import ModalRotorUnit, ModalTowerUnit
    from windtwin.outputs.channels import channel

    specs = modal_specs(plant, step_s, op)
    outputs = {"rotor": ModalRotorUnit.from_spec(specs["rotor"]).outputs(ahead=0.0),
               "tower": ModalTowerUnit.from_spec(specs["tower"]).outputs()}
    n_blades = int(plant.turbine.n_blades)
    row = op.as_dict()
    row.update({
        "blade_tip_flap_m": float(np.mean(outputs["rotor"]["OoPDefl"])),
        "tower_top_fa_m": float(outputs["tower"]["TTDspFA"][0]),
        "converged": bool(getattr(op.bem, "converged", True)),
        "openfast": {name: float(outputs[node][port][index] * channel(name).sources[0].scale)
                     for name, (node, port, index) in MODAL_CHANNELS.items() if index < n_blades},
    })
    return row
