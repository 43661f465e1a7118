"""BEM solver checked against hand calculations, the Betz limit and published NREL 5-MW figures."""

import copy

import numpy as np
import pytest

from test_aero_fixtures import (full_circle_polar, make_turbine, needs_deck, nrel5mw_from_deck,
                                rosco_cp_table)
from windtwin.aero import BEM, cp_curve, element_edges
from windtwin.errors import InputError

BETZ_CP = 16 / 27


def betz_rotor(tsr=7.0, alpha_design=np.radians(6.0), n=400, n_blades=3, radius=50.0, hub=0.5):
    """Zero-drag blade with the chord of momentum theory's optimum a = 1/3 at every station
    (no wake rotation): k = sigma' cl cos(phi) / (4 sin^2 phi) = a / (1 - a) = 1/2 gives
    c = 4 pi r sin^2 phi / (B cl cos phi), tan phi = (1 - a) / (tsr r / R)."""
    airfoil = full_circle_polar("ideal", lambda a: np.pi * np.sin(2 * a), lambda a: 0 * a)
    r = np.linspace(hub, radius, n)
    phi = np.arctan2(2.0 / 3.0, tsr * r / radius)
    cl = np.pi * np.sin(2 * alpha_design)
    chord = 4 * np.pi * r * np.sin(phi) ** 2 / (n_blades * cl * np.cos(phi))
    return make_turbine(r, chord, phi - alpha_design, {"ideal": airfoil}, ["ideal"] * n,
                        n_blades=n_blades)


def test_ideal_rotor_reaches_betz_limit():
    turbine = betz_rotor()
    bem = BEM(turbine, tip_loss=False, hub_loss=False, tangential_induction=False)
    U = 10.0
    res = bem.solve(U, 7.0 * U / bem.r_disk, 0.0)
    assert res.converged
    np.testing.assert_allclose(res.a, 1.0 / 3.0, atol=1e-8)   # the design induction, by hand
    assert res.cp == pytest.approx(BETZ_CP, rel=0.01)
    assert res.cp < BETZ_CP
    assert res.ct == pytest.approx(8.0 / 9.0, rel=0.01)       # CT = 4 a (1 - a) at a = 1/3


def test_flat_plate_small_solidity_matches_hand_calculation():
    """Tiny chord: induction ~ sigma' -> 0 and the loads are 1/2 rho W^2 c (cl cos phi + cd sin phi)
    with W^2 = U^2 + (omega r)^2 and phi = atan(U / (omega r)) (no twist, pitch 0.1 rad)."""
    plate = full_circle_polar("plate", lambda a: 2 * np.sin(a) * np.cos(a) * np.pi,
                              lambda a: 0.01 + 1.98 * np.sin(a) ** 2)
    r = np.array([1.0, 20.0, 30.0, 40.0])
    turbine = make_turbine(r, np.full(4, 1e-3), np.zeros(4), {"plate": plate}, ["plate"] * 4)
    bem = BEM(turbine)
    U, omega, pitch, rho = 10.0, 1.0, 0.1, 1.225
    res = bem.solve(U, omega, pitch, rho=rho)
    s = list(res.r).index(30.0)
    phi0 = np.arctan2(U, omega * 30.0)
    alpha = phi0 - pitch
    cl, cd = 2 * np.pi * np.sin(alpha) * np.cos(alpha), 0.01 + 1.98 * np.sin(alpha) ** 2
    q = 0.5 * rho * (U ** 2 + (omega * 30.0) ** 2) * 1e-3
    assert res.fn[0, s] == pytest.approx(q * (cl * np.cos(phi0) + cd * np.sin(phi0)), rel=1e-3)
    assert res.ft[0, s] == pytest.approx(q * (cl * np.sin(phi0) - cd * np.cos(phi0)), rel=1e-3)
    assert res.phi[0, s] == pytest.approx(phi0, abs=1e-4)
    # first-order induction a ~ k = sigma' cn / (4 F sin^2 phi), F the Prandtl factor
    sigma = 3 * 1e-3 / (2 * np.pi * 30.0)
    F = (2 / np.pi) ** 2 * np.arccos(np.exp(-1.5 * 10.0 / (30.0 * np.sin(phi0)))) * \
        np.arccos(np.exp(-1.5 * 29.0 / (1.0 * np.sin(phi0))))
    k = sigma * (cl * np.cos(phi0) + cd * np.sin(phi0)) / (4 * F * np.sin(phi0) ** 2)
    assert res.a[0, s] == pytest.approx(k, rel=0.02)


@pytest.fixture(scope="module")
def nrel():
    return BEM(nrel5mw_from_deck())


@needs_deck
def test_nrel5mw_cp_peak_matches_jonkman_2009(nrel):
    """Jonkman et al. 2009 (NREL/TP-500-38060): Cp max 0.482 at TSR 7.55, 0 deg pitch."""
    curve = cp_curve(nrel, np.arange(6.0, 9.01, 0.25), 0.0, wind=8.0)
    cp_max, tsr_at_max, _ = curve.peak()
    assert 0.46 <= cp_max <= 0.49
    assert cp_max == pytest.approx(0.482, abs=0.006)
    assert 7.0 <= tsr_at_max <= 8.0
    assert curve.converged.all()


@needs_deck
def test_nrel5mw_cp_surface_matches_rosco_ccblade_table(nrel):
    """The deck's Cp_Ct_Cq.NREL5MW.txt (ROSCO toolbox, CCBlade with smoothed spline polars)."""
    tsr, pitch, cp = rosco_cp_table()
    for pitch_deg in (0.0, 5.0, 10.0):
        j = list(pitch).index(pitch_deg)
        for i in range(2, len(tsr), 3):
            res = nrel.solve(11.4, tsr[i] * 11.4 / nrel.r_disk, np.radians(pitch_deg))
            # 0.02 absolute near the peak, 4 % where |Cp| is large (deep negative Cp)
            assert abs(res.cp - cp[i, j]) <= 0.02 + 0.04 * abs(cp[i, j]), (tsr[i], pitch_deg)


@needs_deck
@pytest.mark.parametrize("wind, omega, pitch_deg, v", [
    (70.0, 0.0, 90.0, 0.0),     # parked, storm, feathered
    (70.0, 0.0, 0.0, 0.0),      # parked, storm, fine pitch
    (70.0, 1.27, 0.0, 0.0),     # storm at rated speed (deep stall)
    (25.0, 1.27, 90.0, 0.0),    # feathered while spinning (negative torque)
    (8.0, -1.0, 0.0, 0.0),      # rotor turning backwards
    (5.0, 1.27, -17.0, 0.0),    # high TSR, negative pitch: propeller-brake region
    (8.0, 1.0, 0.0, 20.0),      # blade moving downwind faster than the wind: reverse flow
    (8.0, 1.0, 0.0, -30.0),     # blade moving upwind fast
    (0.0, 0.0, 0.0, 0.0),       # nothing moves
])
def test_extreme_inputs_converge_with_finite_results(nrel, wind, omega, pitch_deg, v):
    res = nrel.solve(wind, omega, np.radians(pitch_deg), v)
    assert res.converged
    for name in ("fn", "ft", "a", "ap", "phi", "alpha", "cl", "cd", "W", "element_force"):
        assert np.all(np.isfinite(getattr(res, name))), name
    for name in ("torque", "thrust", "power", "cp", "ct", "cq", "tsr"):
        assert np.isfinite(getattr(res, name)), name


@needs_deck
def test_no_wind_spinning_rotor_is_finite(nrel):
    res = nrel.solve(0.0, 1.2, 0.0)
    assert np.all(np.isfinite(res.fn)) and np.all(np.isfinite(res.ft))
    assert res.torque < 0  # air resists a rotor spun in still air
    assert res.cp == 0.0 and res.tsr == 0.0


@needs_deck
def test_parked_feathered_rotor_has_small_thrust_and_torque(nrel):
    parked_fine = nrel.solve(70.0, 0.0, 0.0)
    feathered = nrel.solve(70.0, 0.0, np.pi / 2)
    assert abs(feathered.thrust) < 0.1 * abs(parked_fine.thrust)
    # cambered sections at alpha ~ -twist still lift, in the rotor plane: the torque changes
    # sign (a feathered rotor idles backwards) but stays finite
    assert feathered.torque < 0 < parked_fine.torque
    # no rotation: the inflow is near axial, only the swirl the in-plane loads induce turns it
    np.testing.assert_allclose(feathered.phi[0], np.pi / 2, atol=0.05)  # blade 1 up: no tilt crossflow


@needs_deck
def test_identical_inputs_give_identical_results(nrel):
    args = (11.4, 1.2, np.radians(3.0), np.array([[0.5, -0.2, 1.0]] * 3))
    first = nrel.solve(*args)
    nrel.solve(25.0, 0.3, 0.4)
    again = nrel.solve(*args)
    other = BEM(nrel5mw_from_deck()).solve(*args)
    for name in ("fn", "ft", "a", "ap", "phi", "element_force"):
        assert np.array_equal(getattr(first, name), getattr(again, name))
        assert np.array_equal(getattr(first, name), getattr(other, name))
    assert first.torque == again.torque == other.torque


@needs_deck
def test_element_forces_integrate_the_spanwise_load(nrel):
    res = nrel.solve(11.4, 1.2671, 0.0)
    edges = element_edges(nrel.turbine, 3)
    np.testing.assert_allclose(np.diff(edges), (63.0 - 1.5) / 3)
    fine = np.unique(np.concatenate([np.linspace(1.5, 63.0, 200001), edges]))
    points = np.concatenate([[1.5], res.r, [63.0]])
    for b in range(3):
        fn = np.interp(fine, points, np.concatenate([[0.0], res.fn[b], [0.0]]))
        for i in range(3):
            inside = (fine >= edges[i]) & (fine <= edges[i + 1])
            assert res.element_force[b, i] == pytest.approx(np.trapezoid(fn[inside], fine[inside]), rel=1e-6)
    assert res.thrust == pytest.approx(res.element_force.sum() * np.cos(nrel.cone), rel=1e-12)
    assert res.power == pytest.approx(res.torque * 1.2671, rel=1e-12)


def _no_cone_no_tilt():
    turbine = copy.deepcopy(nrel5mw_from_deck())
    turbine.precone = 0.0
    turbine.shaft_tilt = 0.0
    return BEM(turbine)


@needs_deck
def test_structural_velocity_reduces_the_relative_wind():
    """With no cone and tilt, elements moving downwind at v see the wind U - v."""
    bem = _no_cone_no_tilt()
    moving = bem.solve(10.0, 1.1, 0.02, v_struct=1.5)
    slower_wind = bem.solve(8.5, 1.1, 0.02)
    np.testing.assert_allclose(moving.element_force, slower_wind.element_force, rtol=1e-9)
    assert moving.torque == pytest.approx(slower_wind.torque, rel=1e-9)


@needs_deck
def test_linearisation_gives_positive_aerodynamic_damping():
    bem = _no_cone_no_tilt()
    lin = bem.linearize(8.0, 7.5 * 8.0 / bem.r_disk, 0.0)
    assert np.all(lin.damping > 0)                      # attached flow damps flap motion
    # moving every element by dv is the same as lowering the wind by dv
    np.testing.assert_allclose(lin.dF_dv.sum(axis=2), -lin.dF_dwind, rtol=1e-4)
    assert lin.dtorque_dwind > 0
    assert lin.dtorque_dpitch < 0                       # pitching to feather sheds torque
    # above the Cp peak, torque falls with speed (the rotor's own speed stability)
    lin_high = bem.linearize(8.0, 9.0 * 8.0 / bem.r_disk, 0.0)
    assert lin_high.dtorque_domega < 0
    # the rotor-speed derivative agrees with a wider central difference of solve
    h = 1e-3
    q = [bem.solve(8.0, 9.0 * 8.0 / bem.r_disk + s * h, 0.0).torque for s in (1, -1)]
    assert lin_high.dtorque_domega == pytest.approx((q[0] - q[1]) / (2 * h), rel=1e-3)
    np.testing.assert_allclose(lin.gyrator_secant, lin.base.element_force / lin.base.v_rel)


@needs_deck
def test_bad_inputs_name_the_field(nrel):
    for kwargs, field in [
        (dict(wind=float("nan"), omega=1.0, pitch=0.0), "wind"),
        (dict(wind=float("inf"), omega=1.0, pitch=0.0), "wind"),
        (dict(wind=-1.0, omega=1.0, pitch=0.0), "wind"),
        (dict(wind=8.0, omega=float("nan"), pitch=0.0), "omega"),
        (dict(wind=8.0, omega=1.0, pitch=np.radians(91.0)), "pitch"),
        (dict(wind=8.0, omega=1.0, pitch=0.0, rho=-1.0), "rho"),
        (dict(wind=8.0, omega=1.0, pitch=0.0, v_struct=np.zeros((3, 2))), "v_struct"),
        (dict(wind=8.0, omega=1.0, pitch=0.0, v_struct=np.full((3, 3), np.nan)), "v_struct"),
        # a wind per station (broadcast over the stations): any NaN, infinity or negative entry
        *[(dict(wind=np.array([[8.0], [bad], [8.0]]), omega=1.0, pitch=0.0), "wind")
          for bad in (np.nan, np.inf, -np.inf, -0.5)],
    ]:
        with pytest.raises(InputError) as err:
            nrel.solve(**kwargs)
        assert err.value.field == field


@needs_deck
def test_unknown_airfoil_id_is_an_input_error():
    turbine = copy.deepcopy(nrel5mw_from_deck())
    turbine.blade_aero.airfoil[5] = "NACA0012"
    with pytest.raises(InputError) as err:
        BEM(turbine)
    assert err.value.field == "blade_aero.airfoil[5]" and err.value.value == "NACA0012"
    with pytest.raises(InputError):
        BEM(nrel5mw_from_deck(), n_elements=0)


@needs_deck
def test_user_stations_blend_polars_and_agree_with_the_default_stations():
    fine = BEM(nrel5mw_from_deck(), n_stations=60)
    default = BEM(nrel5mw_from_deck())
    a = fine.solve(8.0, 7.5 * 8 / fine.r_disk, 0.0)
    b = default.solve(8.0, 7.5 * 8 / default.r_disk, 0.0)
    assert a.converged and a.cp == pytest.approx(b.cp, abs=0.02)
