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


def aerodyn_dbemt_step(v1, vind, u1, u2, tau1, tau2, dt, k=OYE_K):
    """One step of AeroDyn's discrete DBEMT (DBEMT_Mod 1 and 2; OpenFAST v5.0.0 DBEMT.f90,
    DBEMT_UpdateStates, after its eqs. 1.17-1.25): the exact solution of Oye's two equations for
    W_qs linear from u1 at t to u2 at t + dt, written here from those equations:
    B = (u2 - u1) / dt, A = u1 + k tau1 B; W_int = C0 e^(-t/tau1) + A + B (t - tau1);
    W = C2 e^(-t/tau2) + A + B (t - tau1 - tau2) + C0 / (1 - tau2/tau1) e^(-t/tau1)."""
    b = (u2 - u1) / dt
    a = u1 + b * k * tau1
    c0 = v1 - a + b * tau1
    c2 = vind - c0 / (1 - tau2 / tau1) - a + b * (tau1 + tau2)
    v1_next = c0 * np.exp(-dt / tau1) + a + b * (dt - tau1)
    vind_next = (c2 * np.exp(-dt / tau2) + a + b * (dt - tau1 - tau2)
                 + c0 / (1 - tau2 / tau1) * np.exp(-dt / tau1))
    return v1_next, vind_next


def test_held_wind_is_aerodyn_v5_s_stepping_and_oye_is_aerodyn_fixed(bem):
    """A station whose axial induction factor a(t) moves smoothly (the structure's share) while
    the wind's speed V steps 8 -> 10 m/s at 2 s. AeroDyn v5.0.0 gives DBEMT, in each step from
    t to t + dt, u1 = -a(t) V(t + dt) and u2 = -a(t + dt) V(t + dt): both at one wind (AeroDyn.f90
    AD_UpdateStates, OpenFAST issue #3447); with the wind fixed, u1 = -a(t) V(t). The twin's
    `oye` (W_qs held over each step) follows the fixed AeroDyn, its `hold_wind` (the wind's jump
    -a V_jump kept out of the derivative term) follows v5.0.0, both to first order in dt, and
    the two AeroDyns differ by far more than that."""
    inflow = OyeInflow(bem.rotor)
    B, S = inflow.shape
    s = 10
    tau1 = 6.0
    tau2 = float(inflow.tau2_ratio[s]) * tau1
    dt = 0.002
    t = np.arange(0.0, 20.0 + dt / 2, dt)
    wind = np.where(t < 2.0, 8.0, 10.0)
    a = 0.33 - 0.05 * np.clip((t - 2.0) / 3.0, 0.0, 1.0) ** 2
    aerodyn = {}
    for rule in ("v5", "fixed"):
        v1 = vind = -a[0] * wind[0]
        out = [vind]
        for n in range(len(t) - 1):
            u1 = -a[n] * (wind[n + 1] if rule == "v5" else wind[n])
            v1, vind = aerodyn_dbemt_step(v1, vind, u1, -a[n + 1] * wind[n + 1], tau1, tau2, dt)
            out.append(vind)
        aerodyn[rule] = np.array(out)
    full = lambda x: np.full((2, B, S), x)                                             # noqa: E731
    twin = {}
    for rule in ("held", "oye"):
        state = inflow.steady(full(-a[0] * wind[0]))
        out = [state.induced[0, 0, s]]
        for n in range(len(t) - 1):
            if rule == "held" and n > 0 and wind[n] != wind[n - 1]:
                state = inflow.hold_wind(state, full(-a[n - 1] * (wind[n] - wind[n - 1])))
            state = inflow.step(state, full(-a[n] * wind[n]), tau1, dt)
            out.append(state.induced[0, 0, s])
        twin[rule] = np.array(out)
    gap = np.max(np.abs(aerodyn["v5"] - aerodyn["fixed"]))
    assert gap > 0.2                                   # m/s: k of the 0.66 m/s jump, through tau2
    assert np.max(np.abs(twin["held"] - aerodyn["v5"])) < 0.005 * gap       # 3e-4 seen
    assert np.max(np.abs(twin["oye"] - aerodyn["fixed"])) < 0.005 * gap     # 1e-3 seen
    assert np.max(np.abs(twin["held"] - aerodyn["fixed"])) > 0.5 * gap


def test_held_wind_has_no_continuous_form(bem):
    from windtwin.errors import InputError

    aero = UnsteadyBEM(bem, "oye_aerodyn5")
    op = bem.kernel.operating_point(8.0, 1.0, 0.0)
    aero.start(op)
    with pytest.raises(InputError, match="aero.dynamic_inflow.*oye_aerodyn5"):
        aero.derivatives(op, aero.states)
