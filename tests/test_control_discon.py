"""ROSCO's compiled DISCON library through the ctypes adapter, against the baseline torque law.

Runs only where the rosco package's libdiscon.so loads (skipped otherwise, with the reason).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from windtwin.control import BaselineController
from windtwin.control.discon import DisconController, rosco_library, rosco_nrel5mw_discon_in
from windtwin.errors import InputError

LIB = rosco_library()
DISCON_IN = rosco_nrel5mw_discon_in()


def _loadable() -> str:
    if LIB is None or DISCON_IN is None:
        return "the rosco package (libdiscon.so and its NREL-5MW DISCON.IN) is not installed"
    try:
        DisconController(LIB, DISCON_IN)
    except InputError as exc:
        return f"libdiscon.so does not load here: {exc}"
    return ""


REASON = _loadable()
pytestmark = pytest.mark.skipif(bool(REASON), reason=REASON or "loads")


def _edited_discon_in(tmp_path: Path, **values) -> tuple[Path, dict[str, float]]:
    """A copy of ROSCO's NREL-5MW DISCON.IN with some entries replaced (name -> value)."""
    lines = DISCON_IN.read_text().splitlines()
    read: dict[str, float] = {}
    for name, value in values.items():
        pattern = re.compile(r"^(\S+)(\s+!\s*%s\b.*)$" % re.escape(name))
        for i, line in enumerate(lines):
            match = pattern.match(line)
            if match:
                lines[i] = f"{value}{match.group(2)}"
                break
        else:
            raise KeyError(name)
    for line in lines:
        match = re.match(r"^(\S+)\s+!\s*VS_Rgn2K\b", line)
        if match:
            read["VS_Rgn2K"] = float(match.group(1))
    path = tmp_path / "DISCON.IN"
    path.write_text("\n".join(lines) + "\n")
    return path, read


def test_region2_torque_matches_k_omega_squared(tmp_path):
    # VS_ControlMode 1: K omega^2 in region 2 (ROSCO Controllers.f90, VariableSpeedControl);
    # WE_Mode 0: no estimator, the measured hub wind is used.
    perf = DISCON_IN.parent / "Cp_Ct_Cq.NREL5MW.txt"
    path, read = _edited_discon_in(tmp_path, LoggingLevel=0, VS_ControlMode=1, WE_Mode=0,
                                   PerfFileName=f'"{perf}"')
    rosco = DisconController(LIB, path)
    baseline = BaselineController()
    h, speed = 0.01, 100.0                                     # rad/s, inside region 2
    baseline.initialize(speed, 0.0, 0.0)
    for k in range(600):
        pitch, torque = rosco.step(k * h, h, speed, wind_speed=8.0)
        _, torque_baseline = baseline.step((k + 1) * h, h, speed)
    rosco.finish(600 * h)
    assert pitch == pytest.approx(0.0, abs=1e-6)
    assert torque == pytest.approx(read["VS_Rgn2K"] * speed**2, rel=1e-4)
    # ROSCO's K = 2.31055 (from Cp_Ct_Cq.NREL5MW.txt) vs the baseline 2.332287: 0.9 %
    assert torque == pytest.approx(torque_baseline, rel=0.02)


def test_shipped_tsr_tracking_controller_runs(tmp_path):
    rosco = DisconController(LIB, DISCON_IN)
    h = 0.01
    for k in range(200):
        pitch, torque = rosco.step(k * h, h, 100.0, wind_speed=8.0)
        assert math.isfinite(pitch) and math.isfinite(torque)
        assert 0.0 <= torque <= 47403.0 and -1e-6 <= pitch <= 1.571
    assert rosco.swap()[0] == 1.0                              # status record: running


def test_bad_discon_in_and_missing_library_are_input_errors(tmp_path):
    bad = tmp_path / "bad.IN"
    bad.write_text("nothing useful\n")
    controller = DisconController(LIB, bad)
    with pytest.raises(InputError, match="discon_in_path"):
        controller.step(0.0, 0.01, 100.0, wind_speed=8.0)
    with pytest.raises(InputError, match="lib_path"):
        DisconController(tmp_path / "libnothing.so", DISCON_IN)
    with pytest.raises(InputError, match="discon_in_path"):
        DisconController(LIB, tmp_path / "missing.IN")


def test_the_twin_passes_the_hub_wind_and_the_azimuth_to_the_library():
    """Issue 10: the controller unit fills record 27 (hub wind speed) from the wind node and
    record 60 (azimuth) from the drivetrain's rotor angle, as ServoDyn does."""
    from windtwin.cosim.master import Master
    from windtwin.cosim.plan import make_plan

    twin = make_plan({"duration_s": 0.5, "controller": {"type": "discon"},
                      "wind": {"type": "steady", "speed": 8.0}}).twin()
    master = Master(twin)
    master.run(20)
    swap = twin.units["controller"].controller.swap()
    assert swap[26] == pytest.approx(8.0)                                  # record 27
    # record 60 is the azimuth the unit held for its last step: the angle one step before the end
    angle = twin.units["drivetrain"].outputs()["rotor_angle"][0]
    speed = twin.units["drivetrain"].outputs()["rotor_speed"][0]
    assert swap[59] == pytest.approx(angle - speed * 0.01, rel=1e-3)
    assert 0.0 < swap[59] < angle


@pytest.mark.slow
def test_with_the_hub_wind_the_rosco_rotor_holds_its_speed():
    """Issue 10: from the 8 m/s trim (9.15 rpm) the twin with ROSCO fell to 5 rpm while record
    27 was 0; OpenFAST + ROSCO from the same start stays within 8.85-9.40 rpm
    (tests/data/openfast_nrel5mw/step_8_10_rosco.tsv, before the step)."""
    import numpy as np

    from windtwin.cosim.config import load_config
    from windtwin.cosim.runs import simulate

    config = load_config({"wind": {"type": "steady", "speed": 8.0}, "controller": {"type": "discon"},
                          "duration_s": 20.0})
    result, _ = simulate(config, None)
    rpm = result.series("drivetrain", "rotor_speed") * 30.0 / np.pi
    assert 8.85 < rpm.min() and rpm.max() < 9.40


PC_MIN_PIT = 0.0   # rad, PC_MinPit of ROSCO's NREL-5MW DISCON.IN (Examples/Test_Cases/NREL-5MW)


@pytest.mark.slow
def test_the_deck_as_openfast_v5_runs_it_follows_openfast_with_rosco():
    """Issue 10's time histories: the 8 -> 10 m/s step with ROSCO's DISCON, the twin running the
    deck's aero as OpenFAST v5.0.0 does (`oye_aerodyn5`, `bl_steady`: docs/aero.md, "Against
    OpenFAST"), against OpenFAST v5.0.0 + ROSCO from the same start
    (tests/data/openfast_nrel5mw/step_8_10_rosco.tsv). Over 40-120 s the rotor speeds differ by
    0.024 rpm RMS and the powers by 29 kW RMS (the default aero: 0.21 rpm, 170 kW); peaks
    12.03 against 12.05 rpm, 3705 against 3691 kW."""
    from pathlib import Path

    import numpy as np

    from windtwin.cosim.config import load_config
    from windtwin.cosim.runs import simulate

    reference = Path(__file__).parent / "data" / "openfast_nrel5mw"
    names = (reference / "step_8_10_rosco.tsv").read_text().splitlines()[0].split("\t")
    data = np.loadtxt(reference / "step_8_10_rosco.tsv", skiprows=2)
    openfast = {name.strip(): data[:, i] for i, name in enumerate(names)}
    config = load_config({"wind": {"type": "file", "format": "hh", "path": str(reference / "step_8_10.hh")},
                          "controller": {"type": "discon"}, "duration_s": 120.0,
                          "aero": {"dynamic_inflow": "oye_aerodyn5", "unsteady_airfoil": "bl_steady"}})
    result, _ = simulate(config, None)
    assert result.stopped is None
    t = result.t
    # ROSCO's wind speed estimator (WE_Mode 2) leaves operation for good when the measured pitch
    # it is handed differs in any bit from its saturation at PC_MinPit (ControllerBlocks.f90,
    # `ABS(WE_Inp_Pitch - BlPitchCMeas) > 0`); its rate limiter, x + ((0 - x)/dt) dt, can land its
    # own command 1e-22 rad below 0 as the pitch returns to fine pitch, depending on round-off
    # upstream: on one CPU (AMD, no AVX-512) at 77.9 s, after which ROSCO tracks the filtered hub
    # wind and settles 0.1 rpm higher; the OpenFAST run and the twin on an AVX-512 CPU kept it.
    # The comparison ends there (the command is the next step's measured pitch), and still spans
    # the step at 50 s and both peaks
    below = np.nonzero(result.series("controller", "pitch") < PC_MIN_PIT)[0]
    end = t[below[0]] if len(below) else np.inf
    assert end > 75.0
    window = (t >= 40.0) & (t < end)
    ours = {"RotSpeed": result.series("drivetrain", "rotor_speed") * 30.0 / np.pi,
            "GenPwr": result.series("controller", "electrical_power") / 1e3}
    for column, rms_bound, peak_rel in (("RotSpeed", 0.05, 0.01), ("GenPwr", 50.0, 0.02)):
        theirs = np.interp(t, openfast["Time"], openfast[column])
        rms = float(np.sqrt(np.mean((ours[column][window] - theirs[window]) ** 2)))
        assert rms < rms_bound, (column, rms)
        assert ours[column][t > 50.0].max() == pytest.approx(theirs[t > 50.0].max(), rel=peak_rel), column
