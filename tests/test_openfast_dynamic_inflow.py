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
def openfast_columns() -> dict:
    path = REFERENCE / "step_8_10_baseline_vs.tsv"
    names = path.read_text().splitlines()[0].split("\t")
    data = np.loadtxt(path, skiprows=2)
    return {name.strip(): data[:, i] for i, name in enumerate(names)}


@pytest.fixture(scope="module")
def openfast(openfast_columns):
    column = openfast_columns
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


@pytest.fixture(scope="module")
def twin_oye():
    return twin_step("oye")


@pytest.mark.slow
def test_dynamic_inflow_overshoots_within_the_honest_bounds(openfast, twin_oye):
    """The twin's default aero overshoots (rotor speed 5.1 %, power 6.4 %; peaks 21.2 s and
    22.7 s after the step) where the quasi-steady BEM does not, but less and later than
    OpenFAST (12.6 %, 16.0 %; 16.9 s, 17.6 s): docs/aero.md, "Against OpenFAST", shows with the
    aero model alone along OpenFAST's own rotor-speed history that AeroDyn's torque transient
    is larger than the twin's. Bounds: between 0.3 and 1 of OpenFAST's overshoot, peak within 6 s."""
    for signal in ("rpm", "power"):
        ours, theirs = twin_oye[signal], openfast[signal]
        assert 0.3 * theirs["overshoot"] < ours["overshoot"] < theirs["overshoot"], signal
        assert ours["peak_s"] == pytest.approx(theirs["peak_s"], abs=6.0), signal


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="issue 10's target (overshoot within 25 % of OpenFAST's, peak "
                                       "within 3 s) is not met: test above and docs/aero.md")
def test_dynamic_inflow_overshoots_as_openfast_does(openfast, twin_oye):
    for signal in ("rpm", "power"):
        ours, theirs = twin_oye[signal], openfast[signal]
        assert ours["overshoot"] == pytest.approx(theirs["overshoot"], rel=0.25), signal
        assert ours["peak_s"] == pytest.approx(theirs["peak_s"], abs=3.0), signal


@pytest.mark.slow
def test_quasi_steady_inflow_does_not_overshoot():
    twin = twin_step("off")
    for signal in ("rpm", "power"):
        assert twin[signal]["overshoot"] < 0.01, signal


ROTOR_INERTIA = 38_759_236.0    # kg m^2, NREL 5-MW rotor about the shaft (Jonkman 2009 Table 5-1; ElastoDyn summary)


def torque_drop(t: np.ndarray, q: np.ndarray) -> float:
    """(peak - final) / final of an aerodynamic torque after the step: the peak of its 1 s
    moving mean within 20 s after the step, final its mean over 85-95 s."""
    dt = float(t[1] - t[0])
    n = max(1, int(round(1.0 / dt)))
    mean = np.convolve(q, np.ones(n) / n, mode="same")
    after = (t > STEP_AT + 0.5) & (t < STEP_AT + 20.0)
    final = float(q[(t >= 85.0) & (t < 95.0)].mean())
    return (float(mean[after].max()) - final) / final


def test_aero_alone_along_openfast_s_rotor_speed(openfast_columns):
    """The aero model without the rest of the twin: the BEM with its states driven by
    OpenFAST's own rotor-speed history and the step's wind (pitch 0, rigid blades), against
    OpenFAST's aerodynamic torque RotTorq + J dOmega/dt. After the step OpenFAST's torque falls
    from its peak by 26 % of its final value as the rotor speeds up and the wake builds up; the
    twin's by 13 % quasi-steady and 14 % with Oye's model. If OpenFAST's quasi-steady part is
    the twin's, the dynamic-inflow part of OpenFAST's transient is about ten times the twin's:
    the twin's DBEMT, checked against AeroDyn's equations (tests/test_aero_dynamic_inflow.py),
    gives far less torque excess than OpenFAST shows, which is why the closed loop overshoots
    less (docs/aero.md)."""
    from windtwin.aero import BEM
    from windtwin.aero.unsteady import UnsteadyBEM
    from windtwin.turbine import load

    t_of, rpm = openfast_columns["Time"], openfast_columns["RotSpeed"]
    omega_of = rpm * np.pi / 30.0
    q_of = 1e3 * openfast_columns["RotTorq"] + ROTOR_INERTIA * np.gradient(omega_of, t_of)
    keep = t_of >= 40.0
    drop_of = torque_drop(t_of[keep], q_of[keep])
    bem = BEM(load("nrel5mw"), n_elements=3)
    h = 0.01
    t = np.arange(40.0, 95.0, h)
    omega = np.interp(t, t_of, omega_of)
    wind = np.where(t < STEP_AT + 0.005, 8.0, 10.0)
    drops = {}
    for model in ("off", "oye"):
        aero = UnsteadyBEM(bem, model)
        aero.start(bem.kernel.operating_point(8.0, float(omega[0]), 0.0))
        q = [aero.step(bem.kernel.operating_point(float(u), float(w), 0.0), h).torque for u, w in zip(wind, omega)]
        drops[model] = torque_drop(t, np.asarray(q))
    assert drop_of == pytest.approx(0.26, abs=0.02)
    assert drops["off"] == pytest.approx(0.13, abs=0.02)
    assert drops["off"] + 0.005 < drops["oye"] < drops["off"] + 0.5 * (drop_of - drops["off"])
