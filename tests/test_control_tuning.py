"""Tuning rules against an independent rotor: the NREL-5MW Cp surface of the rosco package.

`Cp_Ct_Cq.NREL5MW.txt` (rosco package data, computed by ROSCO's toolbox with CCBlade) gives
Cp(TSR, pitch). From it: the trimmed region-3 power sensitivity dP/dtheta at rated rotor speed,
a rotor model for `BaselineParams.from_turbine`, and a check that the fitted gain schedule
GK(theta) = 1/(1 + theta/theta_K) keeps the pitch loop gain GK KP (-dP/dtheta) level across
region 3, which is what the schedule is for (Jonkman et al. 2009 sec. 7.3).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.interpolate import RectBivariateSpline
from scipy.optimize import brentq

from windtwin.control import BaselineController, BaselineParams, fit_sensitivity
from windtwin.errors import InputError
from windtwin.control.discon import rosco_nrel5mw_discon_in

DISCON_IN = rosco_nrel5mw_discon_in()
CP_FILE = None if DISCON_IN is None else DISCON_IN.parent / "Cp_Ct_Cq.NREL5MW.txt"
pytestmark = pytest.mark.skipif(CP_FILE is None or not CP_FILE.exists(),
                                reason="rosco package data (Cp_Ct_Cq.NREL5MW.txt) not installed")

RADIUS, RHO, N_G = 63.0, 1.225, 97.0
OMEGA = 12.1 * math.pi / 30.0
P_MECH = 5.0e6 / 0.944


def cp_surface():
    rows = [line for line in CP_FILE.read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    pitch = np.radians(np.array(rows[0].split(), float))
    tsr = np.array(rows[1].split(), float)
    cp = np.array([row.split() for row in rows[3:3 + tsr.size]], float)
    return tsr, pitch, cp, RectBivariateSpline(tsr, pitch, cp)


def rotor_model():
    tsr, pitch, cp, spline = cp_surface()
    area = math.pi * RADIUS**2

    def power(v, theta):
        return 0.5 * RHO * area * v**3 * float(spline(OMEGA * RADIUS / v, theta)[0, 0])

    def sensitivity(theta):
        v = brentq(lambda v: power(v, theta) - P_MECH, 9.0, 30.0, xtol=1e-8)
        d = 1e-3
        return (power(v, theta + d) - power(v, theta - d)) / (2 * d)

    i, j = np.unravel_index(np.argmax(cp), cp.shape)
    return SimpleNamespace(cp_max=float(cp[i, j]), tsr_opt=float(tsr[i]),
                           power_sensitivity=sensitivity,
                           region3_pitch=np.radians(np.arange(0.0, 17.0, 2.0)))


def nrel5mw_turbine():
    return SimpleNamespace(
        tip_radius=RADIUS, air_density=RHO,
        drivetrain=SimpleNamespace(gearbox_ratio=N_G, generator_inertia=534.116,
                                   rotor_inertia=38759228.0, generator_efficiency=0.944),
        operation=SimpleNamespace(rated_power=5.0e6, rated_rotor_speed=OMEGA,
                                  min_rotor_speed=670.0 / N_G * math.pi / 30.0))


def test_schedule_levels_the_loop_gain_of_an_independent_rotor():
    rotor = rotor_model()
    params = BaselineParams.from_turbine(nrel5mw_turbine(), rotor)
    angles = np.radians([4.0, 8.0, 12.0, 16.0])
    loop = [params.pitch_kp / (1 + th / params.pitch_kk) * -rotor.power_sensitivity(th)
            for th in angles]
    assert max(loop) / min(loop) < 1.05                # level within 5 % over 4..16 deg
    # without the schedule the loop gain would grow by the sensitivity ratio (> 3x)
    sens = [-rotor.power_sensitivity(th) for th in angles]
    assert max(sens) / min(sens) > 3.0


def test_region2_gain_from_the_cp_surface():
    rotor = rotor_model()
    params = BaselineParams.from_turbine(nrel5mw_turbine(), rotor)
    # Cp_max = 0.4659 at TSR 7.5 (this table) vs 0.482 at 7.55 (Jonkman): within 3 %
    assert params.region2_gain == pytest.approx(2.332287, rel=0.03)
    # ROSCO's own tuning of the same table wrote VS_Rgn2K = 2.31055 into its DISCON.IN
    rosco_k = next(float(line.split()[0]) for line in DISCON_IN.read_text().splitlines()
                   if "! VS_Rgn2K" in line)
    assert params.region2_gain == pytest.approx(rosco_k, rel=1e-3)


def test_fit_recovers_a_linear_sensitivity_exactly():
    a, theta_k = -25.52e6, math.radians(6.302336)
    intercept, fitted_k = fit_sensitivity(lambda th: a * (1 + th / theta_k),
                                          np.linspace(0.0, 0.4, 9))
    assert intercept == pytest.approx(a, rel=1e-9)
    assert fitted_k == pytest.approx(0.1099965, rel=1e-6)


# -- IEA-15-240-RWT: a rotor on its Cp peak at rated (ROSCO's own Cp surface) ----------------

IEA15_CP = None if DISCON_IN is None else (DISCON_IN.parents[1] / "IEA-15-240-RWT" / "IEA-15-240-RWT"
                                           / "Cp_Ct_Cq.IEA15MW.txt")
IEA15_RADIUS, IEA15_OMEGA, IEA15_POWER = 120.0, 0.79168, 15.0e6   # Gaertner et al. 2020, Table 1


def iea15_rotor(first_pitch_deg: float):
    """Rotor model from ROSCO's CCBlade table of the IEA-15 (direct drive, efficiency 1)."""
    rows = [line for line in IEA15_CP.read_text().splitlines() if line.strip() and not line.startswith("#")]
    pitch = np.radians(np.array(rows[0].split(), float))
    tsr = np.array(rows[1].split(), float)
    cp = np.array([row.split() for row in rows[3:3 + tsr.size]], float)
    spline = RectBivariateSpline(tsr, pitch, cp)
    area = math.pi * IEA15_RADIUS**2

    def power(v, theta):
        return 0.5 * RHO * area * v**3 * float(spline(IEA15_OMEGA * IEA15_RADIUS / v, theta)[0, 0])

    def sensitivity(theta):
        v = brentq(lambda v: power(v, theta) - IEA15_POWER, 8.0, 30.0, xtol=1e-8)
        d = 1e-3
        return (power(v, theta + d) - power(v, theta - d)) / (2 * d)

    i, j = np.unravel_index(np.argmax(cp), cp.shape)
    return SimpleNamespace(cp_max=float(cp[i, j]), tsr_opt=float(tsr[i]), power_sensitivity=sensitivity,
                           region3_pitch=np.radians(np.arange(first_pitch_deg, 20.1, 2.0)))


def iea15_turbine():
    return SimpleNamespace(
        tip_radius=IEA15_RADIUS, air_density=RHO,
        drivetrain=SimpleNamespace(gearbox_ratio=1.0, generator_inertia=1836784.0,
                                   rotor_inertia=3.2e8, generator_efficiency=1.0),
        operation=SimpleNamespace(rated_power=IEA15_POWER, rated_rotor_speed=IEA15_OMEGA,
                                  min_rotor_speed=0.5236))


needs_iea15 = pytest.mark.skipif(IEA15_CP is None or not IEA15_CP.exists(), reason="rosco IEA-15 data not installed")


@needs_iea15
def test_region3_sensitivity_line_passes_near_the_origin():
    """The physics of the fix, on ROSCO's CCBlade tables: at rated wind and 0 deg both rotors
    run near the top of Cp(theta) (the IEA-15 on it: lambda 8.97 against its optimum 9), so
    dP/dtheta is small there and the region-3 line passes near the origin. Written about
    0 deg, Jonkman's schedule then has theta_K of a fraction of a degree: the gains at 0 deg
    would be more than ten times those at 4 deg."""
    iea15, nrel = iea15_rotor(4.0), rotor_model()
    assert iea15.power_sensitivity(0.0) > 0.0                               # +1.1 MW/rad
    # 5-MW: -3.3 MW/rad at 0 deg, a sixth of its -19.3 MW/rad at 4 deg
    assert 0.0 < nrel.power_sensitivity(0.0) / nrel.power_sensitivity(math.radians(4.0)) < 0.25
    for rotor in (iea15, nrel):
        pitches = np.radians(np.arange(4.0, 20.1, 2.0))
        at_zero, theta_k = fit_sensitivity(rotor.power_sensitivity, pitches, 0.0)
        assert abs(at_zero) < 0.1 * abs(rotor.power_sensitivity(pitches[0]))
        assert 1.0 + pitches[0] / theta_k > 10.0          # Kp(0) / Kp(4 deg) about the origin
        at_start, theta_k4 = fit_sensitivity(rotor.power_sensitivity, pitches, pitches[0])
        assert at_start < 0.0 and math.radians(3.0) < theta_k4 < math.radians(5.0)


@needs_iea15
def test_iea15_schedule_from_region3_levels_the_loop_gain():
    rotor = iea15_rotor(4.0)
    params = BaselineParams.from_turbine(iea15_turbine(), rotor)
    assert params.pitch_schedule_start == pytest.approx(math.radians(4.0))
    controller = BaselineController(params)
    angles = np.radians([4.0, 8.0, 12.0, 16.0, 20.0])
    loop = [controller.gain_schedule(th) * params.pitch_kp * -rotor.power_sensitivity(th) for th in angles]
    assert max(loop) / min(loop) < 1.12                # measured 1.095 over 4..20 deg
    sens = [-rotor.power_sensitivity(th) for th in angles]
    assert max(sens) / min(sens) > 4.0                 # what the schedule levels
    # below the schedule's start the gains of 4 deg hold (GK = 1), they do not grow without bound
    assert controller.gain_schedule(0.0) == controller.gain_schedule(math.radians(4.0)) == 1.0


@needs_iea15
def test_iea15_region2_gain_is_capped_at_rated_torque():
    """K_opt from Cp_max would reach rated torque below rated speed: the cap puts the meeting
    point of K w^2 and the region-2.5 line at VS_RtGnSp, within rounding."""
    params = BaselineParams.from_turbine(iea15_turbine(), iea15_rotor(4.0))
    optimal = math.pi * RHO * IEA15_RADIUS**5 * 0.47036 / (2 * 8.5**3)   # table peak: 0.47036 at 8.5
    assert params.region2_gain < optimal
    assert params.region2_gain * params.rated_generator_speed**3 == pytest.approx(params.rated_power, rel=1e-5)
    assert params.transition_speed <= params.rated_generator_speed
