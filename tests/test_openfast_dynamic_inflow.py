"""Dynamic inflow against OpenFAST v5.0.0 (issue 10): the NREL 5-MW after a wind step 8 -> 10 m/s.

References (`tests/data/openfast_nrel5mw/`, SOURCE.md there): `step_8_10_baseline_vs.tsv`, the
shared reference run (AeroDyn with DBEMT_Mod 2, Oye's time constants, UA_Mod 3; ServoDyn's
variable-speed torque law with the baseline constants, pitch held at 0; start at 9.149 rpm,
windtwin's 8 m/s trim), and the same deck run by the team with AeroDyn's frozen-wind bug fixed
(`*_windfix.tsv`: AeroDyn.f90 AD_UpdateStates, OpenFAST issue #3447; one line, SOURCE.md) and
with UA_Mod 0 (`*_ua0*.tsv`). The twin runs offline on the same wind file (`step_8_10.hh`)
from its trimmed start, with the `static` controller (the baseline's torque law, pitch held at
`pitch_deg` 0: ServoDyn's VS law in region 2, which is where this step stays).

What the runs show (docs/aero.md, "Against OpenFAST"): OpenFAST v5.0.0's overshoot of 13 % and
16 % is mostly its frozen wind, which keeps the wind's jump out of Oye's derivative term; with
the fix OpenFAST overshoots 5.4 % and 7.0 %, as the twin's `oye` does (5.1 %, 6.4 %). The
twin's `oye_aerodyn5` steps the same filter with AeroDyn v5.0.0's frozen wind; with
`unsteady_airfoil: bl_steady` (UA_Mod 3's steady coefficients) the twin runs the deck's aero as
OpenFAST v5.0.0 does and overshoots as the reference does. Compared: the overshoot of rotor speed and electrical power over their
final value, (peak - final) / (final - initial), and the time of the peak after the step;
OpenFAST's figures are computed from its files the same way.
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


def columns(name: str) -> dict:
    path = REFERENCE / f"{name}.tsv"
    names = path.read_text().splitlines()[0].split("\t")
    data = np.loadtxt(path, skiprows=2)
    return {name.strip(): data[:, i] for i, name in enumerate(names)}


def responses(column: dict) -> dict:
    t = column["Time"]
    return {"rpm": step_response(t, column["RotSpeed"]), "power": step_response(t, column["GenPwr"] * 1e3)}


@pytest.fixture(scope="module")
def openfast_columns() -> dict:
    return columns("step_8_10_baseline_vs")


@pytest.fixture(scope="module")
def openfast(openfast_columns):
    """The shared reference: OpenFAST v5.0.0 as released, the deck as it is."""
    return responses(openfast_columns)


@pytest.fixture(scope="module")
def openfast_windfix():
    """The same deck, OpenFAST v5.0.0 with AeroDyn's frozen wind fixed (SOURCE.md)."""
    return responses(columns("step_8_10_baseline_vs_windfix"))


def twin_step(dynamic_inflow: str, unsteady_airfoil: str = "off") -> dict:
    config = load_config({
        "wind": {"type": "file", "format": "hh", "path": str(REFERENCE / "step_8_10.hh")},
        "controller": {"type": "static", "pitch_deg": 0.0},
        "aero": {"dynamic_inflow": dynamic_inflow, "unsteady_airfoil": unsteady_airfoil},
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


@pytest.fixture(scope="module")
def twin_as_openfast_v5():
    """The deck's aero as OpenFAST v5.0.0 runs it: its DBEMT stepping and its UA_Mod 3's steady
    airfoil coefficients (`bl_steady`, tests/test_aero_bl_steady.py)."""
    return twin_step("oye_aerodyn5", "bl_steady")


def assert_overshoots_as(ours: dict, theirs: dict) -> None:
    """Issue 10's target: overshoots within 25 % of OpenFAST's, peaks within 3 s."""
    for signal in ("rpm", "power"):
        assert ours[signal]["overshoot"] == pytest.approx(theirs[signal]["overshoot"], rel=0.25), signal
        assert ours[signal]["peak_s"] == pytest.approx(theirs[signal]["peak_s"], abs=3.0), signal


def test_the_frozen_wind_makes_most_of_openfast_s_overshoot(openfast, openfast_windfix):
    """The fix takes OpenFAST's overshoots from 12.6 % and 16.0 % to 5.4 % and 7.0 %, its peaks
    from 16.9 s and 17.6 s to 20.1 s and 20.7 s after the step; the final values move < 0.1 %."""
    assert openfast_windfix["rpm"]["overshoot"] == pytest.approx(0.054, abs=0.005)
    assert openfast_windfix["power"]["overshoot"] == pytest.approx(0.070, abs=0.005)
    assert openfast_windfix["rpm"]["peak_s"] == pytest.approx(20.1, abs=0.1)
    for signal in ("rpm", "power"):
        assert openfast_windfix[signal]["final"] == pytest.approx(openfast[signal]["final"], rel=1e-3)


@pytest.mark.slow
def test_oye_overshoots_as_openfast_with_aerodyn_fixed(twin_oye):
    """The twin's default aero (Oye's model, static airfoil tables) against OpenFAST with the
    frozen wind fixed and UA_Mod 0, the same models: 5.1 % and 6.4 % against 4.95 % and 6.1 %."""
    assert_overshoots_as(twin_oye, responses(columns("step_8_10_baseline_vs_ua0_windfix")))


@pytest.mark.slow
def test_the_deck_as_openfast_v5_runs_it_overshoots_as_the_reference(openfast, twin_as_openfast_v5):
    """The issue's target against the shared reference: 12.8 % and 16.1 %, peaks 18.4 and 18.3 s
    after the step, against 12.6 % and 16.0 %, 16.9 and 17.6 s; final rotor speed within 0.5 %."""
    assert_overshoots_as(twin_as_openfast_v5, openfast)
    assert twin_as_openfast_v5["rpm"]["final"] == pytest.approx(openfast["rpm"]["final"], rel=0.005)


@pytest.mark.slow
def test_oye_aerodyn5_without_a_wind_change_is_oye():
    """Held wind, the two stepping rules are one: the same steady 8 m/s start, to round-off."""
    runs = {}
    for model in ("oye", "oye_aerodyn5"):
        config = load_config({"controller": {"type": "static", "pitch_deg": 0.0}, "duration_s": 5.0,
                              "wind": {"type": "steady", "speed": 8.0}, "aero": {"dynamic_inflow": model}})
        result, _ = simulate(config, None)
        runs[model] = result.series("drivetrain", "rotor_speed")
    np.testing.assert_allclose(runs["oye_aerodyn5"], runs["oye"], rtol=1e-12, atol=0.0)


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


def aero_alone_drops(column: dict) -> dict:
    """The torque drop of OpenFAST's aerodynamic torque RotTorq + J dOmega/dt after the step,
    and of the twin's aero unit alone (rigid blades, pitch 0) driven by OpenFAST's rotor-speed
    history and the step's wind, for each dynamic-inflow model."""
    from windtwin.aero import BEM
    from windtwin.aero.unsteady import UnsteadyBEM
    from windtwin.turbine import load

    t_of, rpm = column["Time"], column["RotSpeed"]
    omega_of = rpm * np.pi / 30.0
    q_of = 1e3 * column["RotTorq"] + ROTOR_INERTIA * np.gradient(omega_of, t_of)
    keep = t_of >= 40.0
    drops = {"openfast": torque_drop(t_of[keep], q_of[keep])}
    bem = BEM(load("nrel5mw"), n_elements=3)
    point = bem.kernel.operating_point
    h = 0.01
    t = np.arange(40.0, 95.0, h)
    omega = np.interp(t, t_of, omega_of)
    wind = np.where(t < STEP_AT + 0.005, 8.0, 10.0)
    for model in ("off", "oye", "oye_aerodyn5"):
        aero = UnsteadyBEM(bem, model)
        aero.start(point(8.0, float(omega[0]), 0.0))
        q, before = [], 8.0
        for u, w in zip(wind, omega):
            held = point(before, float(w), 0.0) if u != before else None
            q.append(aero.step(point(float(u), float(w), 0.0), h, held).torque)
            before = u
        drops[model] = torque_drop(t, np.asarray(q))
    return drops


def test_aero_alone_along_openfast_s_rotor_speed():
    """The aero model without the rest of the twin, on the two UA_Mod 0 runs (the twin has no
    Beddoes-Leishman model). OpenFAST's aerodynamic torque falls from its peak after the step by
    22.6 % of its final value as released and by 17.8 % with the frozen wind fixed; the twin's
    by 14 % quasi-steady, 15 % with `oye` and 21 % with `oye_aerodyn5`. The frozen wind's share
    is the same in both codes (4.8 and 5.5 points); what is left (the twin's 15 % against
    17.8 %) is the flexible structure and the tower, which the aero alone does not have."""
    v5 = aero_alone_drops(columns("step_8_10_baseline_vs_ua0"))
    fixed = aero_alone_drops(columns("step_8_10_baseline_vs_ua0_windfix"))
    assert v5["openfast"] == pytest.approx(0.226, abs=0.01)
    assert fixed["openfast"] == pytest.approx(0.178, abs=0.01)
    assert v5["off"] == pytest.approx(0.14, abs=0.01)
    assert v5["off"] + 0.005 < v5["oye"] < v5["oye_aerodyn5"]
    frozen_openfast = v5["openfast"] - fixed["openfast"]
    frozen_twin = v5["oye_aerodyn5"] - v5["oye"]
    assert frozen_twin == pytest.approx(frozen_openfast, abs=0.015)
    assert v5["oye_aerodyn5"] == pytest.approx(v5["openfast"], abs=0.03)
    assert fixed["oye"] == pytest.approx(fixed["openfast"], abs=0.035)
