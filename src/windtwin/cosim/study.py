"""The coupling study: what coupling at a fixed rate costs, against a monolithic reference.

For each coupling rate the Jacobi co-simulation runs the NREL 5-MW through an IEC extreme
operating gust below rated, with the static controller (torque law, fixed pitch) so that the
monolithic reference (`windtwin.cosim.monolithic`, DOP853 at rtol 1e-10) has exactly the same
physics. Reported per rate: the largest error of rotor speed, tower-top displacement, blade
tip deflection and LSS torque over the run, each relative to the reference signal's range,
and the total energy residual of the bonds. Jacobi coupling with inputs held over a step is
first order: the errors should halve when the rate doubles; the fitted slopes say whether they do.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.monolithic import MonolithicTwin
from windtwin.cosim.twin import build_twin
from windtwin.errors import InputError

STUDY_CONFIG = {
    "turbine": "nrel5mw",
    "wind": {"type": "eog", "speed": 9.0, "t_start": 2.0, "iec_class": "I", "turbulence_category": "B"},
    "controller": {"type": "static"},
    # the paper's chain: the modal structure's cut (docs/structure.md) has no monolithic form,
    # its rotor and drivetrain each feed a port of the other straight through
    "structure": {"model": "chain"},
}

METRICS = (
    ("rotor_speed", ("drivetrain", "rotor_speed")),
    ("tower_top_fa", ("tower", "top_displacement")),
    ("blade_tip_flap", ("rotor", "element_position")),
    ("lss_torque", ("drivetrain", "lss_torque")),
)


def _series(outputs, node, port, twin):
    """One signal of a run's outputs (node -> port -> array per sample): the tip element of
    blade 1 for the element positions, the first entry otherwise."""
    if port == "element_position":
        n = twin.plan.dims["elements"]
        return outputs[node][port][:, n - 1]
    return outputs[node][port][:, 0]


def coupling_study(rates: list[float], duration: float, config: dict | None = None, progress=None) -> list[dict]:
    """One row per coupling rate (see the module docstring). progress: a `windtwin.progress.Progress`
    told the co-simulation steps done over all rates (after the monolithic reference)."""
    base = dict(STUDY_CONFIG if config is None else config)
    base["duration_s"] = duration
    ref_twin = build_twin(load_config({**base, "rate_hz": min(rates)}))
    grid_dt = 0.1  # every rate of the study is a multiple of 10 Hz, so all have samples here
    t_grid = np.arange(0.0, duration + 1e-12, grid_dt)
    for rate in rates:
        if abs(rate * grid_dt - round(rate * grid_dt)) > 1e-9:
            raise InputError("--rates", rate, "rates that are multiples of 10 Hz")
    if progress is not None:
        progress.total = sum(int(round(rate * duration)) for rate in rates)
        progress.update(0, "monolithic reference")
    _, _, ref = MonolithicTwin(ref_twin).run(duration, t_grid)
    rows = []
    done = 0
    for rate in rates:
        twin = build_twin(load_config({**base, "rate_hz": rate}))
        def on_step(k, _audits, base_steps=done, label=f"at {rate:g} Hz"):
            progress.update(base_steps + k, label)

        result = Master(twin).run(twin.n_steps, on_step=on_step if progress is not None else None)
        done += twin.n_steps
        index = np.round(t_grid * rate).astype(int)
        row = {"rate_hz": rate, "steps": result.steps, "wall_s": result.wall_s}
        for label, (node, port) in METRICS:
            co = _series(result.outputs, node, port, twin)[index]
            r = _series(ref, node, port, ref_twin)
            span = max(float(np.ptp(r)), 1e-12)
            row[f"{label}_err"] = float(np.max(np.abs(co - r)) / span)
        row["energy_residual_j"] = result.energy_residual
        for name, audit in result.audits.items():
            row[f"residual_{name}_j"] = audit.energy_residual
        rows.append(row)
    return rows


def convergence_order(rows: list[dict], key: str) -> float:
    """Least-squares slope of log(error) against log(step): ~1 for first order."""
    h = np.log([1.0 / r["rate_hz"] for r in rows])
    e = np.log([max(r[key], 1e-300) for r in rows])
    return float(np.polyfit(h, e, 1)[0])


def format_study(rows: list[dict]) -> str:
    keys = ["rate_hz"] + [f"{m[0]}_err" for m in METRICS] + ["energy_residual_j"]
    lines = [" ".join(f"{k:>20s}" for k in keys)]
    for r in rows:
        lines.append(" ".join(f"{r[k]:>20.4g}" for k in keys))
    lines.append("order: " + ", ".join(f"{m[0]} {convergence_order(rows, m[0] + '_err'):.2f}" for m in METRICS)
                 + f", energy residual {convergence_order(rows, 'energy_residual_j'):.2f}")
    return "\n".join(lines)


def write_study(rows: list[dict], out_dir: str | Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = out / "coupling_study.csv"
    with table.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0].keys()))
        writer.writeheader()
        writer.writerows(rows)
    rates = np.array([r["rate_hz"] for r in rows])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for label, _, _ in METRICS:
        ax1.loglog(rates, [r[f"{label}_err"] for r in rows], "o-", label=label)
    ax1.loglog(rates, rows[0][f"{METRICS[0][0]}_err"] * rates[0] / rates, "k--", lw=0.8, label="first order")
    ax1.set_xlabel("coupling rate (Hz)")
    ax1.set_ylabel("max error / reference range")
    ax1.legend(fontsize=8)
    ax1.grid(True, which="both", alpha=0.3)
    ax2.loglog(rates, [r["energy_residual_j"] for r in rows], "o-")
    ax2.set_xlabel("coupling rate (Hz)")
    ax2.set_ylabel("total energy residual (J)")
    ax2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    plot = out / "coupling_study.png"
    fig.savefig(plot, dpi=110)
    plt.close(fig)
    return [table, plot]
