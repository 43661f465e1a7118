"""Induction as an explicit stage: loads at given inductions (`BEM.loads_at_induction`,
`StationKernel.stations_at_induction`) against a hand calculation and against the solvers, and
the wind per blade and station / azimuth per blade of the kernel's inflow."""

import ast
from pathlib import Path

import numpy as np
import pytest

from test_aero_fixtures import full_circle_polar, make_turbine, needs_deck, nrel5mw_from_deck
from windtwin.aero import BEM
from windtwin.errors import InputError

RHO = 1.2


def _cl(a):
    return 2 * np.pi * np.sin(a) * np.cos(a)


def _cd(a):
    return 0.02 + 1.2 * np.sin(a) ** 2


@pytest.fixture(scope="module")
def tilted():
    """A coned (beta = 0.05 rad upwind), tilted (0.1 rad) 3-blade rotor of one plate airfoil,
    twisted, with 6 stations from 2 to 30 m."""
    r = np.linspace(2.0, 30.0, 8)
    turbine = make_turbine(r, np.linspace(2.0, 0.8, 8), np.linspace(0.3, 0.02, 8),
                           {"plate": full_circle_polar("plate", _cl, _cd)}, ["plate"] * 8,
                           precone=-0.05, shaft_tilt=0.1)
    return BEM(turbine, n_elements=3)


def _hand_geometric_loads(bem, wind, omega, pitch, v_blade, psi_blades):
    """No induction, by hand: Vx = U (cos tau cos beta + sin tau sin beta cos psi) - v,
    Vy = Omega r cos beta + U sin tau sin psi, phi = atan2(Vx, Vy), W^2 = Vx^2 + Vy^2,
    cl, cd interpolated in the airfoil's own table, fn, ft = 1/2 rho W^2 c (cn, ct)."""
    turbine = bem.turbine
    beta, tau = -turbine.precone, turbine.shaft_tilt
    r = bem.r
    chord = np.interp(r, turbine.blade_aero.r, turbine.blade_aero.chord)
    twist = np.interp(r, turbine.blade_aero.r, turbine.blade_aero.twist)
    polar = turbine.airfoils["plate"].polars[0]
    U = np.broadcast_to(wind, (3, len(r)))
    psi = np.asarray(psi_blades)[:, None]
    vx = U * (np.cos(tau) * np.cos(beta) + np.sin(tau) * np.sin(beta) * np.cos(psi)) - np.asarray(v_blade)[:, None]
    vy = omega * r * np.cos(beta) + U * np.sin(tau) * np.sin(psi)
    phi = np.arctan2(vx, vy)
    alpha = phi - (twist + pitch)
    cl = np.interp(alpha, polar.alpha, polar.cl)
    cd = np.interp(alpha, polar.alpha, polar.cd)
    q = 0.5 * RHO * (vx ** 2 + vy ** 2) * chord
    return phi, q * (cl * np.cos(phi) + cd * np.sin(phi)), q * (cl * np.sin(phi) - cd * np.cos(phi))


def _hand_integrals(bem, fn, ft):
    """Thrust, torque and element forces of loads linear between (hub, 0), the stations and
    (tip, 0): trapezoids (exact for fn), Simpson per interval for ft r (a quadratic)."""
    beta = -bem.turbine.precone
    x = np.concatenate([[bem.r_hub], bem.r, [bem.r_tip]])
    pad = np.zeros((fn.shape[0], 1))
    fn_x, ft_x = np.hstack([pad, fn, pad]), np.hstack([pad, ft, pad])
    thrust = np.cos(beta) * np.trapezoid(fn_x, x, axis=1).sum()
    h = np.diff(x)
    g0, g1 = ft_x[:, :-1] * x[:-1], ft_x[:, 1:] * x[1:]
    g_mid = 0.5 * (ft_x[:, :-1] + ft_x[:, 1:]) * 0.5 * (x[:-1] + x[1:])
    torque = np.cos(beta) * np.sum(h / 6 * (g0 + 4 * g_mid + g1))
    elements = []
    for lo, hi in zip(bem.edges[:-1], bem.edges[1:]):
        xe = np.unique(np.concatenate([[lo, hi], x[(x > lo) & (x < hi)]]))
        elements.append([np.trapezoid(np.interp(xe, x, row), xe) for row in fn_x])
    return thrust, torque, np.array(elements).T


@pytest.mark.parametrize("wind_kind", ["uniform", "sheared, azimuth per blade"])
def test_zero_induction_gives_the_loads_of_the_geometric_inflow(tilted, wind_kind):
    bem = tilted
    omega, pitch = 0.9, 0.05
    v_blade = np.array([0.3, -0.2, 0.1])
    if wind_kind == "uniform":
        wind, azimuth = 9.0, 0.4
        psi = 0.4 + 2 * np.pi * np.arange(3) / 3
    else:   # a power-law-like profile over blade height and blades not evenly spaced
        psi = np.array([0.2, 2.0, 4.5])
        height = 90.0 + bem.r[None, :] * np.cos(psi)[:, None]
        wind = 9.0 * (height / 90.0) ** 0.2
        azimuth = psi
    v = np.repeat(v_blade[:, None], bem.n_elements, axis=1)
    res = bem.loads_at_induction(wind, omega, pitch, v, RHO, azimuth, a=0.0, ap=0.0)
    phi, fn, ft = _hand_geometric_loads(bem, wind, omega, pitch, v_blade, psi)
    np.testing.assert_allclose(res.phi, phi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.fn, fn, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(res.ft, ft, rtol=1e-10, atol=1e-9)
    thrust, torque, element_force = _hand_integrals(bem, res.fn, res.ft)
    assert res.thrust == pytest.approx(thrust, rel=1e-12)
    assert res.torque == pytest.approx(torque, rel=1e-12)
    np.testing.assert_allclose(res.element_force, element_force, rtol=1e-12)
    assert res.converged and np.all(res.a == 0.0) and np.all(res.ap == 0.0)
    if wind_kind == "uniform":
        beta, tau = 0.05, 0.1
        np.testing.assert_allclose(res.v_rel, 9.0 * np.cos(tau) * np.cos(beta) - v, rtol=1e-14)


def test_the_velocity_triangle_at_given_induction(tilted):
    """Given a, a': phi = atan2(Vx (1 - a), Vy (1 + a')) and W = |(Vx (1 - a), Vy (1 + a'))|,
    with Vx, Vy those of the geometric inflow (a = a' = 0)."""
    bem = tilted
    geometric = bem.loads_at_induction(10.0, 0.8, 0.0, a=0.0, ap=0.0)
    vy = geometric.W * np.cos(geometric.phi)
    vx = geometric.W * np.sin(geometric.phi)
    a = np.linspace(0.05, 0.4, bem.n_stations)[None, :] * np.array([[1.0], [0.9], [1.1]])
    ap = 0.02
    res = bem.loads_at_induction(10.0, 0.8, 0.0, a=a, ap=ap)
    np.testing.assert_allclose(res.phi, np.arctan2(vx * (1 - a), vy * (1 + ap)), atol=1e-12)
    np.testing.assert_allclose(res.W, np.hypot(vx * (1 - a), vy * (1 + ap)), rtol=1e-12)
    np.testing.assert_array_equal(res.a, a)
    # less axial induction, more inflow: thrust grows as a falls
    assert res.thrust < geometric.thrust


@needs_deck
@pytest.mark.parametrize("point", [(8.0, 0.95, 0.0, 0.0, 0.0), (11.4, 1.2671, 0.0, 0.4, 1.1),
                                   (18.0, 1.2671, np.radians(15.0), -0.6, 2.0),
                                   (5.0, 1.2, 0.0, 0.0, 0.3)])
def test_loads_at_the_converged_induction_equal_the_solve(point):
    """The quasi-steady inductions a solve converged to give back its loads (to its 1e-10 rad
    tolerance); the last point (TSR 15) is in Buhl's high-induction region."""
    bem = BEM(nrel5mw_from_deck())
    wind, omega, pitch, v_tip, azimuth = point
    v = np.outer([1.0, 0.8, 1.2], np.linspace(0.2, 1.0, bem.n_elements)) * v_tip
    solved = bem.solve(wind, omega, pitch, v, None, azimuth)
    assert solved.converged and solved.a.max() < 1.0
    if wind == 5.0:
        assert solved.a.max() > 0.4   # Buhl's relation is in use
    res = bem.loads_at_induction(wind, omega, pitch, v, None, azimuth, a=solved.a, ap=solved.ap)
    np.testing.assert_allclose(res.phi, solved.phi, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.W, solved.W, rtol=1e-9)
    scale = np.abs(solved.fn).max()
    np.testing.assert_allclose(res.fn, solved.fn, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(res.ft, solved.ft, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(res.element_force, solved.element_force, rtol=1e-8)
    assert res.torque == pytest.approx(solved.torque, rel=1e-8)
    assert res.thrust == pytest.approx(solved.thrust, rel=1e-8)


@needs_deck
def test_staged_calls_equal_the_one_call_forms():
    """operating_point -> inflow -> solve_point -> stations_at_induction -> rotor_result, as a
    dynamic-inflow model would call them, give the results of solve / loads_at_induction."""
    bem = BEM(nrel5mw_from_deck())
    call = (10.0, 1.1, 0.02, 0.3, None, 0.7)
    kernel = bem.kernel
    op = kernel.operating_point(*call)
    args = kernel.inflow(op)
    warm_a, warm_b = bem.warm_solver(), bem.warm_solver()
    for _ in range(2):
        staged = warm_a.solve_point(op, args)
        direct = warm_b.solve(*call)
        np.testing.assert_array_equal(staged.phi, direct.phi)
        np.testing.assert_array_equal(staged.element_force, direct.element_force)
    a, ap = 0.5 * staged.a, 0.5 * staged.ap
    res = kernel.rotor_result(op, args, kernel.stations_at_induction(args, a, ap))
    other = bem.loads_at_induction(*call, a=a, ap=ap)
    np.testing.assert_array_equal(res.element_force, other.element_force)
    assert res.torque == other.torque
    np.testing.assert_array_equal(bem.cold.solve_point(op, args).phi, bem.solve(*call).phi)


@needs_deck
def test_uniform_arrays_are_the_scalar_call():
    """Wind given per blade and station, and azimuth per blade, at the scalar call's values:
    the same numbers to the bit (cold and warm)."""
    bem = BEM(nrel5mw_from_deck())
    psi = 0.3
    per_blade = psi + 2 * np.pi * np.arange(bem.n_blades) / bem.n_blades
    wind = np.full((bem.n_blades, bem.n_stations), 11.0)
    scalar, arrays = bem.solve(11.0, 1.2, 0.01, 0.2, None, psi), bem.solve(wind, 1.2, 0.01, 0.2, None, per_blade)
    warm_s, warm_a = bem.warm_solver(), bem.warm_solver()
    for res_s, res_a in [(scalar, arrays)] + [(warm_s.solve(u, 1.2, 0.01, 0.2, None, psi),
                                               warm_a.solve(np.full((bem.n_blades, 1), u), 1.2, 0.01, 0.2, None,
                                                            per_blade)) for u in (11.0, 11.3)]:
        for name in ("phi", "a", "ap", "fn", "ft", "element_force", "element_torque"):
            np.testing.assert_array_equal(getattr(res_a, name), getattr(res_s, name), err_msg=name)
        assert res_a.torque == res_s.torque and res_a.thrust == res_s.thrust


def test_bad_inductions_wind_and_azimuth_arrays_are_input_errors(tilted):
    bem = tilted
    cases = [(dict(a=np.zeros((2, 2)), ap=0.0), "a"), (dict(a=0.0, ap=float("nan")), "ap"),
             (dict(a="x", ap=0.0), "a")]
    for kwargs, field in cases:
        with pytest.raises(InputError) as err:
            bem.loads_at_induction(8.0, 1.0, 0.0, **kwargs)
        assert err.value.field == field
    for wind, azimuth, field in [(np.ones((2, bem.n_stations)), 0.0, "wind"),
                                 (np.full((3, 1), -1.0), 0.0, "wind"),
                                 (8.0, np.zeros(2), "azimuth"), (8.0, [0.0, np.inf, 1.0], "azimuth")]:
        with pytest.raises(InputError) as err:
            bem.solve(wind, 1.0, 0.0, azimuth=azimuth)
        assert err.value.field == field
    with pytest.raises(InputError) as err:
        bem.linearize(np.full((3, 1), 8.0), 1.0, 0.0)
    assert err.value.field == "wind"


def test_warm_solver_uses_no_private_member_of_another_object():
    """aero/warm.py reaches BEM, the kernel, the cold solver and the polars through their
    public API only: no `x._name` with x other than self."""
    source = Path(__file__).resolve().parents[1] / "src/windtwin/aero/warm.py"
    private = [f"{ast.unparse(node)} (line {node.lineno})" for node in ast.walk(ast.parse(source.read_text()))
               if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
               and not (isinstance(node.value, ast.Name) and node.value.id == "self")]
    assert private == []
