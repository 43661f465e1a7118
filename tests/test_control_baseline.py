"""NREL 5-MW baseline controller: torque law, filter, limits, pitch PI, tuning rules.

Published figures: Jonkman et al. 2009, NREL/TP-500-38060 (ch. 7 and Table 1-1) and the
DISCON.F90 constants (listed in /work/shared/reference/turbine-data.md).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from windtwin.control import BaselineController, BaselineParams, pitch_gains, region2_gain
from windtwin.errors import InputError

P = BaselineParams.nrel5mw()
RATED_ROTOR_SPEED = 12.1 * math.pi / 30.0
N_G = 97.0
# drivetrain inertia of sec. 7.3: rotor 38,759,228 kg m^2 + 97^2 * 534.116 kg m^2
INERTIA = 38759228.0 + N_G**2 * 534.116


def test_rated_torque_and_region_speeds_match_the_report():
    # rated generator torque 43,093.55 N m (Table 1-1) = 5296610 W / 122.9096 rad/s
    assert P.rated_torque == pytest.approx(43093.55, rel=1e-5)
    assert P.max_torque == pytest.approx(1.1 * P.rated_torque, rel=1e-5)
    assert P.reference_speed / (N_G * RATED_ROTOR_SPEED) == pytest.approx(1.0, abs=1e-5)
    assert P.cut_in_speed / (670 * math.pi / 30) == pytest.approx(1.0, abs=1e-6)
    assert P.region2_start_speed / (871 * math.pi / 30) == pytest.approx(1.0, abs=1e-6)


def test_region2_gain_from_peak_cp():
    # sec. 7.2: Cp_max = 0.482 at lambda* = 7.55, R = 63 m, rho = 1.225 -> 0.0255764 N m/rpm^2
    k = region2_gain(1.225, 63.0, 0.482, 7.55, N_G)
    assert k == pytest.approx(0.0255764 * (30 / math.pi) ** 2, rel=0.01)
    assert k == pytest.approx(P.region2_gain, rel=0.01)


def test_torque_law_regions_and_continuity():
    c = BaselineController(P)
    eps = 1e-7
    assert c.torque_law(60.0) == 0.0
    assert c.torque_law(80.0) == pytest.approx(P.slope15 * (80.0 - P.cut_in_speed))
    assert c.torque_law(100.0) == pytest.approx(P.region2_gain * 100.0**2)
    w25 = 0.5 * (P.transition_speed + P.rated_generator_speed)
    assert c.torque_law(w25) == pytest.approx(P.slope25 * (w25 - P.synchronous_speed))
    assert c.torque_law(125.0) == pytest.approx(P.rated_power / 125.0)
    # region 3 by pitch even below rated speed
    assert c.torque_law(118.0, pitch=0.02) == pytest.approx(P.rated_power / 118.0)
    assert c.torque_law(110.0, pitch=0.02) == P.max_torque           # P/w above VS_MaxTq
    for w in (P.region2_start_speed, P.transition_speed, P.rated_generator_speed):
        below, above = c.torque_law(w - eps), c.torque_law(w + eps)
        assert below == pytest.approx(above, rel=1e-5), w
    # transition speed of region 2.5: 119.01 rad/s (1136.5 rpm), below VS_RtGnSp
    assert P.synchronous_speed == pytest.approx(121.6805 / 1.1)
    assert P.region2_start_speed < P.transition_speed < P.rated_generator_speed
    assert c.torque_law(60.0 * N_G * 0.1) <= P.max_torque
    assert c.torque_law(0.0, pitch=1.0) == P.max_torque              # DISCON: min(Inf, MaxTq)
    assert c.torque_law(80.0, pitch=1.0) == pytest.approx(min(P.rated_power / 80.0, P.max_torque))


def test_filter_is_the_exact_first_order_response():
    c = BaselineController(P)
    c.initialize(100.0, 0.0, P.region2_gain * 100.0**2)
    h = 0.0125
    times = np.arange(1, 201) * h
    filtered = []
    for t in times:
        c.step(t, h, 110.0)
        filtered.append(c.filtered_speed)
    exact = 110.0 - 10.0 * np.exp(-P.corner_frequency * times)   # y' = w_c (u - y)
    np.testing.assert_allclose(filtered, exact, rtol=0, atol=1e-10)


def test_torque_rate_limit_and_max_torque():
    c = BaselineController(P)
    c.initialize(100.0, 0.0, 10000.0)
    h = 0.01
    torques = [c.step(k * h, h, 100.0)[1] for k in range(1, 101)]
    steps = np.diff(np.concatenate([[10000.0], torques]))
    assert np.max(np.abs(steps)) <= P.max_torque_rate * h * (1 + 1e-12)
    assert steps[0] == pytest.approx(P.max_torque_rate * h)
    target = P.region2_gain * 100.0**2
    assert abs(torques[-1] - target) < abs(10000.0 - target)
    fast = BaselineController(P)
    fast.initialize(60.0, 0.3, P.max_torque)
    for k in range(1, 50):
        _, torque = fast.step(k * h, h, 60.0)
        assert torque <= P.max_torque + 1e-9


def test_trimmed_start_holds_pitch_and_power():
    c = BaselineController(P)
    c.initialize(P.reference_speed, 0.2, P.rated_power / P.reference_speed)
    for k in range(1, 200):
        pitch, torque = c.step(k * 0.01, 0.01, P.reference_speed)
    assert pitch == pytest.approx(0.2, abs=1e-12)
    assert torque == pytest.approx(P.rated_power / P.reference_speed, rel=1e-12)
    power = c.electrical_power(torque, P.reference_speed)
    assert power == pytest.approx(0.944 * 5296610.0, rel=1e-9)          # 5.0 MW
    assert power == pytest.approx(5.0e6, rel=1e-4)


def test_pitch_rate_limit_and_anti_windup():
    c = BaselineController(P)
    c.initialize(100.0, 0.0, P.region2_gain * 100.0**2)
    h = 0.01
    for k in range(1, 10001):                                  # 100 s below rated
        pitch, _ = c.step(k * h, h, 100.0)
    assert pitch == 0.0
    assert c.speed_error_integral == 0.0                       # clipped at the lower limit
    pitches = []
    for k in range(10001, 10301):                              # 3 s far above rated
        pitches.append(c.step(k * h, h, 1.3 * P.reference_speed)[0])
    rates = np.diff(np.concatenate([[0.0], pitches])) / h
    assert np.max(rates) <= P.max_pitch_rate * (1 + 1e-9)
    # the filtered speed crosses PC_RefSpd at t* = -ln(1 - (ref - 100)/(1.3 ref - 100)) / w_c;
    # with no wound-up integral to undo the pitch moves in the first step after t*
    ref = P.reference_speed
    t_cross = -math.log(1 - (ref - 100.0) / (1.3 * ref - 100.0)) / P.corner_frequency
    first = int(np.flatnonzero(np.asarray(pitches) > 0.0)[0])
    assert first == math.ceil(t_cross / h) - 1
    np.testing.assert_allclose(rates[first + 1:first + 50], P.max_pitch_rate)  # 8 deg/s


def test_pi_design_gives_the_designed_speed_response():
    """Rigid rotor, linear pitch sensitivity a (1 + theta/theta_K), held generator torque.

    At theta = 0 the rotor-speed error must follow the design of sec. 7.3, omega_n = 0.6 rad/s
    and zeta = 0.7. At theta0 > 0 DISCON's schedule multiplies the whole PI output (whose
    integral carries the trim pitch) by GK(theta), so the incremental gain is
    d theta / d u = GK / (1 - GK'(theta0) u0) = 1 / (1 + 2 theta0/theta_K) instead of GK;
    with the sensitivity a (1 + theta0/theta_K) the loop gain is scaled by
    g = (1 + theta0/theta_K) / (1 + 2 theta0/theta_K): omega_n sqrt(g), zeta sqrt(g).
    """
    a, theta_k = -25.52e6, math.radians(6.302336)
    fast = BaselineParams(corner_frequency=2000.0, max_pitch_rate=50.0, min_pitch=-0.5)
    for theta0 in (0.0, 0.05, 0.25):
        c = BaselineController(fast)
        omega0 = RATED_ROTOR_SPEED
        c.initialize(N_G * omega0, theta0, 0.0)
        h, d0 = 0.002, 0.002 * omega0
        omega, errors = omega0 + d0, []
        for k in range(1, 10001):
            pitch, _ = c.step(k * h, h, N_G * omega)
            # aero power change: integral of a (1 + theta/theta_K) from theta0 to pitch
            dp = a * ((pitch - theta0) + (pitch**2 - theta0**2) / (2 * theta_k))
            omega += h * (dp / omega0) / INERTIA
            errors.append(omega - omega0)
        t = np.arange(1, 10001) * h
        g = (1 + theta0 / theta_k) / (1 + 2 * theta0 / theta_k)
        wn, zeta = 0.6 * math.sqrt(g), 0.7 * math.sqrt(g)
        wd = wn * math.sqrt(1 - zeta**2)
        # phi = int(d omega) solves phi'' + 2 zeta wn phi' + wn^2 phi = 0, phi(0)=0, phi'(0)=d0
        expected = d0 * np.exp(-zeta * wn * t) * (np.cos(wd * t) - zeta * wn / wd * np.sin(wd * t))
        assert np.max(np.abs(np.array(errors) - expected)) < 0.02 * d0, theta0


def test_schedule_start_shifts_the_schedule_and_holds_the_gains_below_it():
    """A tuned schedule written about theta_s > 0 (pitch_schedule_start): GK = 1 at and below
    theta_s, 1/2 at theta_s + theta_K; the law acts on x = theta - theta_s, so the speed
    response is the designed one with x0 = theta0 - theta_s in place of theta0 (the derivation
    of the test above), not one slowed by 1 + theta_s/theta_K as the unshifted product
    GK (KP e + KI int e) would be."""
    start = math.radians(4.0)
    a, theta_k = -25.52e6, math.radians(6.302336)     # the sensitivity at theta_s and its PC_KK
    held = BaselineParams(pitch_schedule_start=start, corner_frequency=2000.0, max_pitch_rate=50.0)
    c = BaselineController(held)
    assert c.gain_schedule(0.0) == c.gain_schedule(start) == 1.0
    assert c.gain_schedule(start + held.pitch_kk) == pytest.approx(0.5)
    # theta_s = 0 is DISCON's schedule, which goes on below 0
    assert BaselineController(P).gain_schedule(-0.05) == pytest.approx(1 / (1 - 0.05 / P.pitch_kk))
    theta0 = start + 0.1
    c.initialize(N_G * RATED_ROTOR_SPEED, theta0, 0.0)
    h, d0 = 0.002, 0.002 * RATED_ROTOR_SPEED
    omega, errors = RATED_ROTOR_SPEED + d0, []
    for k in range(1, 10001):
        pitch, _ = c.step(k * h, h, N_G * omega)
        x, x0 = pitch - start, theta0 - start
        dp = a * ((x - x0) + (x**2 - x0**2) / (2 * theta_k))
        omega += h * (dp / RATED_ROTOR_SPEED) / INERTIA
        errors.append(omega - RATED_ROTOR_SPEED)
    t = np.arange(1, 10001) * h
    g = (1 + 0.1 / theta_k) / (1 + 2 * 0.1 / theta_k)
    wn, zeta = 0.6 * math.sqrt(g), 0.7 * math.sqrt(g)
    wd = wn * math.sqrt(1 - zeta**2)
    expected = d0 * np.exp(-zeta * wn * t) * (np.cos(wd * t) - zeta * wn / wd * np.sin(wd * t))
    assert np.max(np.abs(np.array(errors) - expected)) < 0.02 * d0


def test_closed_loop_with_constant_power_returns_to_reference():
    """Full controller (filter, constant-power torque, limits) on a rigid rotor after a wind
    step in region 3: speed back at PC_RefSpd and electrical power back at 5 MW."""
    a, theta_k = -25.52e6, P.pitch_kk
    def power(theta, theta_wind):      # P = P_rated at the trim pitch of the wind speed
        return P.rated_power + a * ((theta - theta_wind) + (theta**2 - theta_wind**2) / (2 * theta_k))
    c = BaselineController(P)
    omega = P.reference_speed / N_G
    c.initialize(P.reference_speed, 0.15, P.rated_power / P.reference_speed)
    h, pitch, torque = 0.01, 0.15, P.rated_power / P.reference_speed
    for k in range(1, 12001):
        theta_wind = 0.15 if k * h < 5.0 else 0.20                   # a gust at 5 s
        aero_torque = power(pitch, theta_wind) / omega
        omega += h * (aero_torque - N_G * torque) / INERTIA
        pitch, torque = c.step(k * h, h, N_G * omega)
    assert N_G * omega == pytest.approx(P.reference_speed, rel=1e-3)
    assert pitch == pytest.approx(0.20, abs=2e-3)
    assert c.electrical_power(torque, N_G * omega) == pytest.approx(5.0e6, rel=2e-3)


def test_from_turbine_reproduces_published_gains():
    # Jonkman 2009 sec. 7.3: dP/dtheta = -25.52e6 W/rad at rated (theta = 0), doubling at
    # theta_K = 6.302336 deg; KP = 0.01882681 s, KI = 0.008068634; K = 2.332287.
    theta_k = math.radians(6.302336)
    rotor = SimpleNamespace(cp_max=0.482, tsr_opt=7.55,
                            power_sensitivity=lambda th: -25.52e6 * (1 + th / theta_k))
    turbine = SimpleNamespace(
        tip_radius=63.0, air_density=1.225,
        drivetrain=SimpleNamespace(gearbox_ratio=97.0, generator_inertia=534.116,
                                   rotor_inertia=38759228.0, generator_efficiency=0.944),
        operation=SimpleNamespace(rated_power=5.0e6, rated_rotor_speed=RATED_ROTOR_SPEED,
                                  min_rotor_speed=670.0 / N_G * math.pi / 30))
    tuned = BaselineParams.from_turbine(turbine, rotor)
    assert tuned.pitch_kp == pytest.approx(0.01882681, rel=0.01)
    assert tuned.pitch_ki == pytest.approx(0.008068634, rel=0.01)
    assert tuned.pitch_kk == pytest.approx(0.1099965, rel=1e-6)
    assert tuned.region2_gain == pytest.approx(2.332287, rel=0.01)
    assert tuned.reference_speed == pytest.approx(122.9096, rel=1e-4)
    assert tuned.rated_generator_speed == pytest.approx(121.6805, rel=1e-3)
    assert tuned.rated_power == pytest.approx(5296610.0, rel=1e-5)
    assert tuned.max_torque == pytest.approx(47402.91, rel=1e-4)
    assert tuned.max_torque_rate == pytest.approx(15000.0, rel=1e-4)
    assert tuned.cut_in_speed == pytest.approx(70.16224, rel=1e-3)
    assert tuned.region2_start_speed == pytest.approx(91.21091, rel=1e-3)
    # a curved sensitivity (10 % above the line mid-range) still lands within ~10 %
    bent = SimpleNamespace(cp_max=0.482, tsr_opt=7.55, power_sensitivity=lambda th: -25.52e6 * (
        1 + th / theta_k) * (1 + 0.4 * th * (0.4 - th)))
    tuned2 = BaselineParams.from_turbine(turbine, bent)
    assert tuned2.pitch_kp == pytest.approx(0.01882681, rel=0.1)
    assert tuned2.pitch_ki == pytest.approx(0.008068634, rel=0.1)
    kp, ki = pitch_gains(INERTIA, RATED_ROTOR_SPEED, N_G, -25.52e6)
    assert (kp, ki) == pytest.approx((tuned.pitch_kp, tuned.pitch_ki), rel=1e-12)


def test_bad_parameters_name_the_field():
    with pytest.raises(InputError, match="pitch_kp"):
        BaselineParams(pitch_kp=float("nan"))
    with pytest.raises(InputError, match="region2_start_speed"):
        BaselineParams(region2_start_speed=60.0)
    with pytest.raises(InputError, match="region2_gain"):
        BaselineParams(region2_gain=50.0)
    with pytest.raises(InputError, match="generator_efficiency"):
        BaselineParams(generator_efficiency=1.5)
    with pytest.raises(InputError, match="controller.kp"):
        BaselineParams.from_dict({"kp": 1.0})
    with pytest.raises(InputError, match="rotor_model.cp_max"):
        BaselineParams.from_turbine(SimpleNamespace(
            tip_radius=63.0, air_density=1.225,
            drivetrain=SimpleNamespace(gearbox_ratio=97.0, generator_inertia=534.116,
                                       rotor_inertia=3.8e7, generator_efficiency=0.944),
            operation=SimpleNamespace(rated_power=5e6, rated_rotor_speed=1.267,
                                      min_rotor_speed=0.7)), SimpleNamespace(tsr_opt=7.55))
    c = BaselineController()
    with pytest.raises(InputError, match="h"):
        c.step(0.0, 0.0, 100.0)
    with pytest.raises(InputError, match="generator_speed"):
        c.step(0.01, 0.01, float("inf"))
