"""Oye's dynamic inflow (AeroDyn's DBEMT) as states of the BEM stations (`windtwin.aero.dynamic_inflow`,
`windtwin.aero.unsteady`).

The filter is checked against Oye's equations in their original form (Snel & Schepers 1995,
ECN-C--94-107; the OpenFAST AeroDyn theory, "Dynamic BEM Theory"),
    W_int + tau1 dW_int/dt = W_qs + k tau1 dW_qs/dt,   W + tau2 dW/dt = W_int,
solved independently: by hand for a step of W_qs (W_int jumps by k times the step, then both
stages relax), and by scipy's DOP853 for a smooth W_qs with its derivative; the implementation
uses the reduced state W_red = W_int - k W_qs and an exact zero-order-hold step instead.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from windtwin.aero import BEM
from windtwin.aero.dynamic_inflow import OYE_K, TAU1_MAX, OyeInflow
from windtwin.aero.unsteady import UnsteadyBEM
from windtwin.turbine import load


@pytest.fixture(scope="module")
def bem():
    return BEM(load("nrel5mw"), n_elements=3)


def oye_step_response(t, w0, w1, tau1, tau2, k=OYE_K):
    """Oye's two equations for W_qs stepping from w0 to w1 at t = 0, from rest, by hand:
    W_int(0+) = w0 + k (w1 - w0) (the derivative term integrated across the step), then
    W_int = w1 - (1 - k)(w1 - w0) e^(-t/tau1), and tau2 W' + W = W_int from W(0) = w0."""
    dw = w1 - w0
    e1, e2 = np.exp(-t / tau1), np.exp(-t / tau2)
    return w1 - dw * e2 - (1 - k) * dw * tau1 / (tau1 - tau2) * (e1 - e2)


def test_step_of_the_quasi_steady_induction_follows_oyes_two_stages(bem):
    inflow = OyeInflow(bem.rotor)
    B, S = inflow.shape
    w0 = np.stack([np.full((B, S), -2.5), np.full((B, S), 0.3)])
    w1 = np.stack([np.full((B, S), -3.2), np.full((B, S), 0.5)])
    tau1, h = 11.0, 0.01
    state = inflow.steady(w0)
    times = np.arange(1, 4001) * h
    induced = []
    for _ in times:
        state = inflow.step(state, w1, tau1, h)
        induced.append(state.induced)
    induced = np.array(induced)                                  # (T, 2, B, S)
    tau2 = inflow.tau2_ratio * tau1                              # (S,)
    expected = oye_step_response(times[:, None, None, None], w0[None], w1[None], tau1, tau2[None, None, None, :])
    assert np.max(np.abs(induced - expected)) < 1e-12
    # W itself does not jump; after a few tau2 the fast share k of the step is in, the slow
    # share (1 - k) still follows tau1
    s_mid = S // 2
    share = lambda t: (induced[int(round(t / h)) - 1, 0, 0, s_mid] + 2.5) / -0.7  # noqa: E731
    assert share(h) < 0.01
    assert OYE_K < share(5 * tau2[s_mid]) < 1 - 0.5 * (1 - OYE_K) * np.exp(-5 * tau2[s_mid] / tau1)
    assert share(40.0) == pytest.approx(1.0, abs=0.03)


def test_smooth_quasi_steady_induction_matches_an_ode_solution_of_oyes_form(bem):
    """W_qs rising smoothly from w0 by dw between 2 and 8 s (a cosine ramp) fed to the filter
    at each step start (held over the step), against DOP853 on the W_int form with dW_qs/dt
    analytic: first order in h."""
    inflow = OyeInflow(bem.rotor)
    B, S = inflow.shape
    tau1 = 8.0
    tau2 = float(inflow.tau2_ratio[0]) * tau1
    w0, dw = -2.0, -1.0
    ramp = lambda t: np.clip((t - 2.0) / 6.0, 0.0, 1.0)                     # noqa: E731
    wqs = lambda t: w0 + dw * 0.5 * (1 - np.cos(np.pi * ramp(t)))           # noqa: E731
    dwqs = lambda t: dw * 0.5 * np.pi / 6.0 * np.sin(np.pi * ramp(t))        # noqa: E731

    def rhs(t, y):
        w_int, w = y
        return [(wqs(t) + OYE_K * tau1 * dwqs(t) - w_int) / tau1, (w_int - w) / tau2]

    ref = solve_ivp(rhs, (0.0, 20.0), [w0, w0], method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True,
                    max_step=0.05)
    errors = []
    for h in (0.02, 0.01):
        state = inflow.steady(np.full((2, B, S), w0))
        worst = 0.0
        for n in range(int(round(20.0 / h))):
            state = inflow.step(state, np.full((2, B, S), wqs(n * h)), tau1, h)
            worst = max(worst, abs(state.induced[0, 0, 0] - ref.sol((n + 1) * h)[1]))
        errors.append(worst)
    assert errors[1] < 2e-3
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)   # zero-order hold: first order


def test_time_constants_are_oyes(bem):
    inflow = OyeInflow(bem.rotor)
    B, S = inflow.shape
    vx = np.full(B * S, 9.0)
    a = np.full((B, S), 0.3)
    R = bem.r_tip * np.cos(bem.cone)
    assert inflow.time_constant(a, vx) == pytest.approx(1.1 / (1 - 1.3 * 0.3) * R / 9.0, rel=1e-12)
    assert inflow.time_constant(np.full((B, S), 0.8), vx) == pytest.approx(1.1 / (1 - 1.3 * 0.5) * R / 9.0)
    assert inflow.time_constant(a, np.full(B * S, 1e-3)) == TAU1_MAX
    # a_disk: AeroDyn's kernel around 70 % span (only those stations count)
    weights = inflow.disc_weights
    span = bem.r / bem.r_tip
    assert weights.sum() * B == pytest.approx(1.0)
    assert np.all(weights[np.abs(span - 0.7) >= 0.1] == 0.0) and weights[np.argmin(np.abs(span - 0.7))] > 0
    assert np.allclose(inflow.tau2_ratio, 0.39 - 0.26 * span ** 2)


def test_held_inputs_give_the_quasi_steady_loads(bem):
    model = UnsteadyBEM(bem, "oye")
    op = bem.kernel.operating_point(9.0, 1.0, 0.02, v_struct=0.1)
    steady = bem.solve(9.0, 1.0, 0.02, v_struct=0.1)
    for res in [model.start(op)] + [model.step(op, 0.01) for _ in range(50)]:
        assert np.allclose(res.element_force, steady.element_force, rtol=1e-8, atol=1e-6)
        assert res.torque == pytest.approx(steady.torque, rel=1e-8)
        assert np.allclose(res.a, steady.a, atol=1e-9)


def test_a_wind_step_lags_the_induction_and_raises_the_torque(bem):
    """At the rotor speed of 8 m/s, a step to 10 m/s: the induced velocity follows with Oye's
    lags, so the torque is above the quasi-steady one while the induction builds up, and both
    meet once it has settled."""
    omega = 9.149 * np.pi / 30
    model = UnsteadyBEM(bem, "oye")
    model.start(bem.kernel.operating_point(8.0, omega, 0.0))
    op = bem.kernel.operating_point(10.0, 1.15 * omega, 0.0)
    steady = bem.solve(10.0, 1.15 * omega, 0.0)
    torques = [model.step(op, 0.05).torque for _ in range(2400)]
    assert torques[20] > 1.02 * steady.torque
    assert torques[-1] == pytest.approx(steady.torque, rel=1e-4)


def test_parked_rotor_falls_back_to_the_quasi_steady_result(bem):
    """Rotor at rest: Vy = 0 where the tilt's crossflow vanishes (blade 1 up), a' has no bound
    there; those stations take the quasi-steady flow, the others filter, all finite."""
    model = UnsteadyBEM(bem, "oye")
    op = bem.kernel.operating_point(40.0, 0.0, np.pi / 2)
    start = model.start(op)
    res = [model.step(op, 0.01) for _ in range(20)][-1]
    steady = bem.solve(40.0, 0.0, np.pi / 2)
    assert model.stats["quasi_steady_stations"] > 0
    assert np.isfinite(model.state_vector()).all()
    for r in (start, res):
        assert np.allclose(r.element_force, steady.element_force, rtol=1e-6, atol=1e-3)


def test_no_wind_is_finite(bem):
    model = UnsteadyBEM(bem, "oye")
    op = bem.kernel.operating_point(0.0, 1.0, 0.0)
    model.start(op)
    res = model.step(op, 0.01)
    assert np.isfinite(res.element_force).all() and np.isfinite(model.state_vector()).all()


def test_the_same_calls_give_the_same_bits_and_states_carry_over(bem):
    ops = [bem.kernel.operating_point(8.0 + 0.3 * np.sin(0.1 * k), 1.0 + 0.01 * k, 0.0) for k in range(30)]
    a, b = UnsteadyBEM(bem, "oye"), UnsteadyBEM(bem, "oye")
    a.start(ops[0])
    b.start(ops[0])
    for op in ops[1:15]:
        assert np.array_equal(a.step(op, 0.01).element_force, b.step(op, 0.01).element_force)
    c = UnsteadyBEM(bem, "oye")
    c.start(ops[14])
    c.set_state_vector(a.state_vector())
    for op in ops[15:]:
        ra, rc = a.step(op, 0.01), c.step(op, 0.01)
        assert np.allclose(ra.element_force, rc.element_force, rtol=1e-9)   # the solvers' tolerance
    assert len(a.state_names()) == a.n_states == 4 * 3 * bem.n_stations


@pytest.mark.parametrize("airfoil", ["off", "hgm"])
def test_the_continuous_form_is_the_limit_of_the_step(bem, airfoil):
    model = UnsteadyBEM(bem, "oye", airfoil)
    model.start(bem.kernel.operating_point(8.0, 1.0, 0.0))
    op = bem.kernel.operating_point(10.0, 1.05, 0.01)
    for _ in range(30):
        model.step(op, 0.01)
    x0 = model.state_vector()
    states = model.states
    rate = model.derivatives(op, states)
    h = 1e-5
    model.step(op, h)
    finite_difference = (model.state_vector() - x0) / h
    scale = np.maximum(np.abs(rate), 1e-3 * np.abs(rate).max())
    assert np.max(np.abs(finite_difference - rate) / scale) < 0.02
