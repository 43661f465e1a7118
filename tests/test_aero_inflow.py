"""The wind at every blade station (issue 10, `windtwin.aero.inflow`): geometry, shear, tower
potential flow and TurbSim fields, each against a hand derivation; the aero unit's per-blade
inputs and outputs."""

from __future__ import annotations

import numpy as np
import pytest

from windtwin.aero import BEM
from windtwin.aero.inflow import StationInflow
from windtwin.errors import InputError
from windtwin.turbine import load


@pytest.fixture(scope="module")
def bem():
    return BEM(load("nrel5mw"), n_elements=3)


def test_station_positions_follow_tilt_cone_and_azimuth(bem):
    """Blade 1 up: z = z_hub + r cos(tau - beta), x = x_hub + r sin(tau - beta) (the nose-up tilt
    leans the top blade downwind, the upwind cone brings it back); at 90 deg it points to -y
    (clockwise seen from upwind), r cos(beta) from the shaft."""
    inflow = StationInflow(bem.rotor)
    tau, beta, r = bem.rotor.tilt, bem.rotor.cone, bem.rotor.r
    hub = inflow.hub
    assert hub[0] == pytest.approx(-5.0191 * np.cos(np.radians(5.0))) and hub[2] == pytest.approx(90.0)
    up = inflow.positions(0.0)[0]
    np.testing.assert_allclose(up[:, 2], hub[2] + r * np.cos(tau - beta), rtol=1e-12)
    np.testing.assert_allclose(up[:, 0], hub[0] + r * np.sin(tau - beta), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(up[:, 1], 0.0, atol=1e-12)
    side = inflow.positions(np.pi / 2)[0]
    np.testing.assert_allclose(side[:, 1], -r * np.cos(beta), rtol=1e-12)
    # blades 2 and 3 at +120 and +240 deg
    np.testing.assert_allclose(inflow.positions(0.0)[1], inflow.positions(2 * np.pi / 3)[0], atol=1e-12)


def test_power_law_shear_at_each_station(bem):
    inflow = StationInflow(bem.rotor, shear_exponent=0.2)
    wind = inflow.wind(0.0, 8.0, 0.3)
    z = inflow.positions(0.3)[..., 2]
    np.testing.assert_allclose(wind, 8.0 * (z / inflow.hub[2]) ** 0.2, rtol=1e-12)
    assert wind[0, -1] > 8.0 > wind[1, -1]              # blade 1 near the top, blade 2 below the hub


def test_tower_potential_flow_in_front_of_the_tower(bem):
    """Blade 1 down (y = 0): the doublet's deficit V R^2 / x^2 at each station, R the tower's
    radius at the station's height (linear between the preset's diameters, AeroDyn's TwrDiam
    from 6 m at the base to 3.87 m at the top), x the station's distance upwind of the axis."""
    inflow = StationInflow(bem.rotor, tower_potential=True)
    wind = inflow.wind(0.0, 8.0, np.pi)[0]
    points = inflow.positions(np.pi)[0]
    tower = bem.turbine.tower
    assert (tower.diameter[0], tower.diameter[-1]) == (6.0, 3.87)
    radius = 0.5 * np.interp(points[:, 2], tower.height, tower.diameter)
    expected = 8.0 * (1.0 - radius**2 / points[:, 0] ** 2)
    np.testing.assert_allclose(wind, expected, rtol=1e-9)
    assert np.all(wind < 8.0)
    up = inflow.wind(0.0, 8.0, 0.0)[0]                 # above the tower top: no disturbance
    np.testing.assert_allclose(up, 8.0, rtol=1e-12)


def test_a_turbine_without_tower_diameters_refuses_the_tower_model(bem):
    paper = BEM(load("paper"), n_elements=3)
    with pytest.raises(InputError, match="tower.diameter"):
        StationInflow(paper.rotor, tower_potential=True)
    with pytest.raises(InputError, match="aero.inflow"):
        StationInflow(bem.rotor, model="everywhere")


def test_rotor_effective_inflow_is_the_paper_s(bem):
    inflow = StationInflow(bem.rotor, model="rotor_effective", shear_exponent=0.2, tower_potential=True)
    assert inflow.wind(3.0, 8.0, 1.0) == 8.0 and inflow.azimuth(1.0) == 0.0


def test_turbsim_field_sampled_at_every_station(bem, tmp_path):
    """A field linear in height, u = 8 + 0.01 (z - 90), steady: every station gets u at its own
    height (InflowWind's interpolation is exact for a linear field)."""
    from windtwin.wind import write_bts
    from windtwin.wind.full_field import FullField

    n, spacing, bottom = 15, 10.0, 20.0
    z = bottom + spacing * np.arange(n)
    grid = np.zeros((4, n, n, 3))
    grid[..., 0] = 8.0 + 0.01 * (z[None, :, None] - 90.0)
    path = tmp_path / "linear.bts"
    write_bts(path, grid, dz=spacing, dy=spacing, dt=1.0, mean_speed=8.0, hub_height=90.0, z_bottom=bottom,
              periodic=True, description="linear in height")
    inflow = StationInflow(bem.rotor, field=FullField.from_file(str(path)))
    wind = inflow.wind(1.5, 0.0, 0.7)          # the rotor-effective input is not used
    heights = inflow.positions(0.7)[..., 2]
    np.testing.assert_allclose(wind, 8.0 + 0.01 * (heights - 90.0), atol=2e-3)   # int16 storage


def _unit(inflow: str):
    from windtwin.cosim.subsystems import AeroUnit

    start = {"wind_speed": np.array([8.0]), "rotor_speed": np.array([0.96]), "pitch": np.zeros(1),
             "element_velocity": np.zeros(9), "rotor_angle": np.zeros(1)}
    return AeroUnit("nrel5mw", 3, initial_inputs=start, inflow=inflow, tower_potential=inflow == "per_blade"), start


def test_aero_unit_loads_vary_with_the_rotor_angle_per_blade_only():
    for inflow, varies in (("per_blade", True), ("rotor_effective", False)):
        unit, u = _unit(inflow)
        forces = []
        for angle in (0.0, np.pi):
            unit.do_step(0, 10_000_000, dict(u, rotor_angle=np.array([angle])))
            forces.append(unit.outputs()["element_force"])
        assert (not np.allclose(forces[0], forces[1], rtol=1e-6)) == varies, inflow


def test_in_plane_element_forces_drive_the_rotor():
    """element_force_ip (N, in the direction of rotation) times the element radii adds up to
    the rotor torque: sum_e F_ip,e r_e cos(beta) = Q with the load-weighted radius of each element."""
    unit, u = _unit("per_blade")
    unit.do_step(0, 10_000_000, u)
    out = unit.outputs()
    res = unit.dynamics.loads(unit._operating_point(u, 0.0))
    np.testing.assert_allclose(out["element_force_ip"], np.asarray(res.element_inplane_force).ravel(), rtol=1e-12)
    assert out["element_force_ip"].sum() > 0.0
    arm = res.element_torque / res.element_inplane_force                  # m, per element
    assert np.all((arm > unit.bem.r_hub) & (arm < unit.bem.r_tip))
    assert float(np.sum(res.element_torque)) == pytest.approx(out["rotor_torque"][0], rel=1e-12)
