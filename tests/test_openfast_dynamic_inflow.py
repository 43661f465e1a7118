"""Dynamic inflow against OpenFAST v5.0.0 (issue 10): the NREL 5-MW after a wind step 8 -> 10 m/s.

Reference: `tests/data/openfast_nrel5mw/step_8_10_baseline_vs.tsv` (SOURCE.md there:
AeroDyn with DBEMT_Mod 2, Oye's time constants; ServoDyn's variable-speed torque law with the
baseline constants, pitch held at 0; start at 9.149 rpm, windtwin's 8 m/s trim). The twin runs
offline on the same wind file (`step_8_10.hh`) from its trimmed start, with the `static`
controller (the baseline's torque law, pitch held at `pitch_deg` 0: ServoDyn's VS law in
region 2, which is where this step stays). Compared: the overshoot of rotor speed and
electrical power over their final value, (peak - final) / (final - initial), and the time of
the peak after the step; OpenFAST's figures are computed from the file the same way.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from windtwin.cosim.config import load_config
from windtwin.cosim.runs import simulate

REFERENCE = Path(__file__).parent / "data" / "openfast_nrel5mw"
STEP_AT = 50.0     # s, the wind file's step
pytestmark = pytest.mark.skipif(not (REFERENCE / "step_8_10_baseline_vs.tsv").is_file(),
                                reason="OpenFAST reference runs not on this machine")


def step_response(t: np.ndarray, x: np.ndarray) -> dict:
    """Initial (mean of the 10 s before the step), final (mean of the last 10 s), overshoot
    (peak - final) / (final - initial) and the peak's time after the step."""
    initial = float(x[(t >= STEP_AT - 10.0) & (t < STEP_AT)].mean())
    final = float(x[t >= t[-1] - 10.0].mean())
    after = t > STEP_AT
    k = int(np.argmax(np.where(after, x, -np.inf)))
    return {"initial": initial, "final": final, "overshoot": (x[k] - final) / (final - initial),
            "peak_s": float(t[k] - STEP_AT)}


@pytest.fixture(scope="module")
def openfast():
    path = REFERENCE / "step_8_10_baseline_vs.tsv"
    names = path.read_text().splitlines()[0].split("\t")
    data = np.loadtxt(path, skiprows=2)
    column = {name: data[:, i] for i, name in enumerate(names)}
    t = column["Time"]
    return {"rpm": step_response(t, column["RotSpeed"]), "power": step_response(t, column["GenPwr"] * 1e3)}


def twin_step(dynamic_inflow: str) -> dict:
    config = load_config({
        "wind": {"type": "file", "format": "hh", "path": str(REFERENCE / "step_8_10.hh")},
        "controller": {"type": "static", "pitch_deg": 0.0},
        "aero": {"dynamic_inflow": dynamic_inflow},
        "duration_s": 120.0,
    })
    result, twin = simulate(config, None)
    assert result.stopped is None
    rpm = result.series("drivetrain", "rotor_speed") * 30.0 / np.pi
    assert rpm[0] == pytest.approx(9.149, abs=1e-3)                    # the reference's start
    return {"rpm": step_response(result.t, rpm),
            "power": step_response(result.t, result.series("controller", "electrical_power"))}


def test_openfast_reference_figures_are_the_readmes(openfast):
    assert openfast["rpm"]["overshoot"] == pytest.approx(0.13, abs=0.01)
    assert openfast["rpm"]["peak_s"] == pytest.approx(16.9, abs=0.1)
    assert openfast["power"]["overshoot"] == pytest.approx(0.16, abs=0.01)


@pytest.mark.slow
def test_dynamic_inflow_overshoots_as_openfast_does(openfast):
    twin = twin_step("oye")
    for signal in ("rpm", "power"):
        ours, theirs = twin[signal], openfast[signal]
        assert ours["overshoot"] == pytest.approx(theirs["overshoot"], rel=0.25), signal
        assert ours["peak_s"] == pytest.approx(theirs["peak_s"], abs=3.0), signal


@pytest.mark.slow
def test_quasi_steady_inflow_does_not_overshoot():
    twin = twin_step("off")
    for signal in ("rpm", "power"):
        assert twin[signal]["overshoot"] < 0.01, signal
