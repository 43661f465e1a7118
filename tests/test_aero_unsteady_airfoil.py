"""The Hansen-Gaunaa-Madsen unsteady airfoil model (`windtwin.aero.unsteady_airfoil`, AeroDyn UA_Mod 4).

Checked against:
- Wagner's indicial lift response to a step in alpha in attached flow, computed independently
  from Theodorsen's function, phi(s) = 1 + (2/pi) int_0^inf (F(k) - 1)/k sin(k s) dk
  (Bisplinghoff, Ashley & Halfman 1955, Aeroelasticity, ch. 5; F = Re C(k),
  C(k) = H1(k) / (H1(k) + i H0(k)), Hankel functions of the second kind): the model's
  circulatory lift is R. T. Jones' two-exponential fit of it, good to about 0.01;
- the static polar in the quasi-steady limit (states at rest), exactly;
- the delay of stall on a fast ramp in alpha (dynamic stall: lift above the static curve
  while the separation point lags).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import hankel2e

from windtwin.aero import BEM
from windtwin.aero.polar import StationPolars
from windtwin.aero.unsteady import UnsteadyBEM
from windtwin.aero.unsteady_airfoil import HGMAirfoil, HGMConstants
from windtwin.turbine import load
from windtwin.turbine.model import Airfoil, Polar

DEG = np.pi / 180


def wagner(s: float) -> float:
    """Wagner's function at s half-chords of travel, from Theodorsen's function (module docstring)."""
    def theodorsen_real(k):
        h1, h0 = hankel2e(1, k), hankel2e(0, k)     # the common exponential factor cancels
        return (h1 / (h1 + 1j * h0)).real

    def integrand(k):
        k = max(k, 1e-8)
        return (theodorsen_real(k) - 1.0) / k

    value, _ = quad(integrand, 0.0, np.inf, weight="sin", wvar=s, limlst=200)
    return 1.0 + 2.0 / np.pi * value


def plate_airfoil() -> HGMAirfoil:
    """A thin section: C_l = 2 pi alpha within +-10 deg, stalled beyond, one chord of 2 m."""
    alpha = np.radians([-20, -15, -10, -5, 0, 5, 10, 15, 20])
    cl = np.where(np.abs(alpha) <= 10 * DEG, 2 * np.pi * alpha, np.sign(alpha) * [0.8, 0.9, 0, 0, 0, 0, 0, 0.9, 0.8])
    cd = np.where(np.abs(alpha) <= 10 * DEG, 0.008, 0.1)
    polars = StationPolars([[(1.0, Airfoil("plate", [Polar(alpha, cl, cd, np.zeros_like(alpha))]))]])
    return HGMAirfoil(polars, [0], [2.0])


def test_the_thin_section_has_the_lift_line_of_thin_airfoil_theory():
    ua = plate_airfoil()
    assert ua.alpha0[0] == pytest.approx(0.0, abs=1e-12)
    assert ua.cl_alpha[0] == pytest.approx(2 * np.pi, rel=1e-12)
    alpha = np.radians([-8.0, 0.0, 3.0, 9.5])
    cl, _ = ua.static(alpha)
    assert np.allclose(ua.separation(alpha, cl), 1.0)                 # attached: f_st = 1
    cl_s, _ = ua.static(np.radians([13.0]))
    assert 0.0 < ua.separation(np.radians([13.0]), cl_s)[0] < 0.6    # past stall


def test_step_in_alpha_gives_wagners_indicial_lift():
    ua = plate_airfoil()
    W, h = 50.0, 0.002
    tu = 2.0 / (2 * W)                      # T_u = c / (2 W): s = t / T_u half-chords
    a0, a1 = 2 * DEG, 5 * DEG
    alpha, speed = np.array([a1]), np.array([W])
    cl_static, cd_static = ua.static(alpha)
    x = ua.steady(np.array([a0]), ua.static(np.array([a0]))[0])
    c = HGMConstants()
    for n in range(1, 1001):
        x = ua.step(x, alpha, speed, cl_static, h)
        s = n * h / tu
        cl, _ = ua.coefficients(x, alpha, speed, cl_static, cd_static)
        jones = 1 - c.A1 * np.exp(-c.b1 * s) - c.A2 * np.exp(-c.b2 * s)
        assert cl[0] == pytest.approx(2 * np.pi * (a0 + (a1 - a0) * jones), abs=1e-12)
        if n in (1, 10, 25, 50, 100, 250, 500, 1000):
            response = (cl[0] / (2 * np.pi) - a0) / (a1 - a0)
            assert response == pytest.approx(wagner(s), abs=0.01), s
    assert wagner(1e-3) == pytest.approx(0.5, abs=1e-3)                # half the lift at once
    assert x[3, 0] == 1.0                                               # stays attached


def test_states_at_rest_give_the_static_polar_everywhere():
    bem = BEM(load("nrel5mw"))
    S = bem.n_stations
    ua = HGMAirfoil(bem.polars, np.arange(S), bem.chord)
    assert ua.active.sum() == S - 3                                     # the three cylinders: static
    for a in np.radians(np.arange(-180.0, 180.0, 0.25)):
        alpha = np.full(S, a)
        cl, cd = ua.static(alpha)
        x = ua.steady(alpha, cl)
        assert np.all((0.0 <= x[3]) & (x[3] <= 1.0))
        cl_u, cd_u = ua.coefficients(x, alpha, np.full(S, 40.0), cl, cd)
        assert np.max(np.abs(cl_u - cl)) < 1e-12 and np.max(np.abs(cd_u - cd)) < 1e-12


def test_held_inputs_relax_to_the_static_polar():
    bem = BEM(load("nrel5mw"))
    S = bem.n_stations
    ua = HGMAirfoil(bem.polars, np.arange(S), bem.chord)
    alpha, W = np.full(S, 9 * DEG), np.full(S, 30.0)
    cl, cd = ua.static(alpha)
    x = ua.steady(alpha - 6 * DEG, ua.static(alpha - 6 * DEG)[0])
    for _ in range(3000):
        x = ua.step(x, alpha, W, cl, 0.01)
    cl_u, cd_u = ua.coefficients(x, alpha, W, cl, cd)
    assert np.allclose(cl_u, cl, atol=1e-9) and np.allclose(cd_u, cd, atol=1e-9)


def test_a_fast_ramp_delays_stall():
    """DU21 (NREL 5-MW, 36 m span) ramped from 4 to 24 deg in 0.4 s at 60 m/s: while the
    separation point lags, the lift rises above the static curve and past its maximum."""
    bem = BEM(load("nrel5mw"))
    s = int(np.argmin(np.abs(bem.r - 36.35)))
    ua = HGMAirfoil(bem.polars, [s], [bem.chord[s]])
    W, h = np.array([60.0]), 0.001
    up = np.linspace(4 * DEG, 24 * DEG, 400)
    path = up
    x = ua.steady(path[:1], ua.static(path[:1])[0])
    lift = []
    for a in path:
        alpha = np.array([a])
        cl, cd = ua.static(alpha)
        x = ua.step(x, alpha, W, cl, h)
        lift.append((ua.coefficients(x, alpha, W, cl, cd)[0][0], cl[0]))
    lift = np.array(lift)
    grid = np.radians(np.arange(4.0, 24.01, 0.1))
    static_max = ua.static(grid)[0].max()
    assert lift[:, 0].max() > static_max + 0.1
    at_18 = int(np.argmin(np.abs(up - 18 * DEG)))
    assert lift[at_18, 0] > lift[at_18, 1] + 0.1


def test_bem_with_unsteady_airfoil_keeps_the_steady_loads():
    bem = BEM(load("nrel5mw"))
    op = bem.kernel.operating_point(11.0, 1.2, 0.0)
    steady = bem.solve(11.0, 1.2, 0.0)
    for inflow in ("off", "oye"):
        model = UnsteadyBEM(bem, inflow, "hgm")
        for res in [model.start(op)] + [model.step(op, 0.01) for _ in range(20)]:
            assert np.allclose(res.element_force, steady.element_force, rtol=1e-8, atol=1e-6)
            assert res.torque == pytest.approx(steady.torque, rel=1e-8)
