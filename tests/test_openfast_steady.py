"""Steady 8 m/s against OpenFAST v5.0.0 (issue 10): rotor speed, power and the aerodynamic torque.

Reference: `tests/data/openfast_nrel5mw/steady_8_baseline_vs.tsv` (SOURCE.md there: AeroDyn 15
with BEMT, DBEMT, UA_Mod 3 and tower potential flow; ElastoDyn; ServoDyn's variable-speed law
with the baseline constants, pitch 0), means over 60-120 s. The twin runs from its trimmed
start with the `static` controller (the same torque law, pitch held at 0), per-blade inflow
with the tilt skew and the tower's potential flow, Oye's dynamic inflow.

With the static airfoil tables (the default) the twin is +6.5 % in power and +2.1 % in rotor
speed: the deck's unsteady airfoil model (UA_Mod 3) takes 5.6 % off OpenFAST's steady torque
(SOURCE.md), because the deck's airfoil files give UA constants whose attached-flow line lies
below their tables (OpenFAST r-test issue #20). Against OpenFAST with UA_Mod 0 the default
meets the issue's targets; with `aero.unsteady_airfoil: bl_steady` (the steady state of
AeroDyn's B-L model with the files' constants, tests/test_aero_bl_steady.py) the twin meets
them against the deck as it is: torque at OpenFAST's operating point within 0.01 %, power
-0.2 %, rotor speed +0.1 %.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from windtwin.cosim.config import load_config
from windtwin.cosim.runs import simulate

REFERENCE = Path(__file__).parent / "data" / "openfast_nrel5mw" / "steady_8_baseline_vs.tsv"
REFERENCE_UA0 = REFERENCE.with_name("steady_8_baseline_vs_ua0.tsv")   # the same deck with UA_Mod 0 (SOURCE.md)
WINDOW_S = 60.0          # means from 60 s on, as SOURCE.md's figures
pytestmark = pytest.mark.skipif(not REFERENCE.is_file(), reason="OpenFAST reference runs not in tests/data")


def openfast_means(path: Path) -> dict:
    names = path.read_text().splitlines()[0].split("\t")
    data = np.loadtxt(path, skiprows=2)
    column = {name.strip(): data[:, i] for i, name in enumerate(names)}
    keep = column["Time"] >= WINDOW_S
    return {"rpm": float(column["RotSpeed"][keep].mean()),
            "power_w": 1e3 * float(column["GenPwr"][keep].mean()),
            "shaft_torque_nm": 1e3 * float(column["RotTorq"][keep].mean())}


@pytest.fixture(scope="module")
def openfast() -> dict:
    return openfast_means(REFERENCE)


def twin_steady(unsteady_airfoil: str) -> dict:
    config = load_config({"wind": {"type": "steady", "speed": 8.0}, "aero": {"unsteady_airfoil": unsteady_airfoil},
                          "controller": {"type": "static", "pitch_deg": 0.0}, "duration_s": 90.0})
    result, _ = simulate(config, None)
    assert result.stopped is None
    keep = result.t >= WINDOW_S
    rpm = result.series("drivetrain", "rotor_speed") * 30.0 / np.pi
    return {"rpm": float(rpm[keep].mean()),
            "power_w": float(result.series("controller", "electrical_power")[keep].mean())}


@pytest.fixture(scope="module")
def twin() -> dict:
    return twin_steady("off")


@pytest.fixture(scope="module")
def twin_bl() -> dict:
    return twin_steady("bl_steady")


def relative(ours: float, theirs: float) -> float:
    return ours / theirs - 1.0


def test_the_reference_figures_are_source_md_s(openfast):
    assert openfast["rpm"] == pytest.approx(8.955, abs=1e-3)
    assert openfast["power_w"] == pytest.approx(1657e3, rel=1e-3)


def test_aero_torque_at_openfast_s_operating_point(openfast):
    """The twin's BEM at OpenFAST's mean operating point, against RotTorq: +6.5 % with the
    static tables (bound 7 %), within 0.1 % with `bl_steady` (0.003 % measured)."""
    from windtwin.aero import BEM
    from windtwin.aero.unsteady import UnsteadyBEM
    from windtwin.turbine import load

    bem = BEM(load("nrel5mw"), n_elements=3)
    res = bem.solve(8.0, openfast["rpm"] * np.pi / 30.0, 0.0)
    gap = relative(res.torque, openfast["shaft_torque_nm"])
    assert 0.0 < gap < 0.07
    op = bem.kernel.operating_point(8.0, openfast["rpm"] * np.pi / 30.0, 0.0)
    steady = UnsteadyBEM(bem, "off", "bl_steady").start(op)
    assert abs(relative(steady.torque, openfast["shaft_torque_nm"])) < 1e-3


@pytest.mark.slow
def test_steady_power_and_speed_within_the_honest_bounds(openfast, twin):
    assert abs(relative(twin["rpm"], openfast["rpm"])) < 0.025
    assert abs(relative(twin["power_w"], openfast["power_w"])) < 0.07


@pytest.mark.slow
def test_steady_power_and_speed_within_the_issue_s_targets(openfast, twin_bl):
    """With the deck's unsteady-airfoil steady state (`bl_steady`): -0.2 % and +0.1 %."""
    assert abs(relative(twin_bl["power_w"], openfast["power_w"])) < 0.03
    assert abs(relative(twin_bl["rpm"], openfast["rpm"])) < 0.01


@pytest.mark.slow
def test_steady_power_and_speed_within_the_issue_s_targets_of_openfast_without_unsteady_airfoils(twin):
    """Against the same deck run with UA_Mod 0 (tests/data/openfast_nrel5mw/SOURCE.md: AeroDyn's
    Beddoes-Leishman model with these airfoil files takes 5.6 % off the steady torque, which is
    the gap above): the issue's targets hold, power within 3 %, rotor speed within 1 %."""
    theirs = openfast_means(REFERENCE_UA0)
    assert theirs["rpm"] == pytest.approx(9.120, abs=2e-3)          # SOURCE.md's figures
    assert abs(relative(twin["power_w"], theirs["power_w"])) < 0.03
    assert abs(relative(twin["rpm"], theirs["rpm"])) < 0.01
