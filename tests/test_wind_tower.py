"""The tower's potential flow (AeroDyn TwrPotent = 1) against the analytic flow past a cylinder."""

from __future__ import annotations

import numpy as np
import pytest

from windtwin.errors import InputError
from windtwin.wind import tower_offsets, tower_potential_flow

D = 6.0           # NREL 5-MW tower base diameter (m); radius 3 m
RADIUS = D / 2.0
W = 10.0


def total(offset, inflow=(W, 0.0, 0.0), diameter=D, axis=(0.0, 0.0, 1.0)):
    """Disturbed velocity: the undisturbed inflow plus the tower's disturbance."""
    inflow = np.asarray(inflow, dtype=float)
    return inflow + tower_potential_flow(offset, diameter, inflow, axis)


def analytic(points_xy: np.ndarray, heading: float) -> np.ndarray:
    """Flow past a cylinder of radius R in a stream W at angle `heading` (from +x towards +y),
    from the complex potential F(s) = W (e^{-i b} s + R^2 e^{i b} / s): u - i v = dF/ds."""
    s = points_xy[:, 0] + 1j * points_xy[:, 1]
    dF = W * (np.exp(-1j * heading) - RADIUS**2 * np.exp(1j * heading) / s**2)
    return np.stack([dF.real, -dF.imag], axis=-1)


def test_against_the_complex_potential_at_random_points_and_headings():
    rng = np.random.default_rng(11)
    r = RADIUS * rng.uniform(1.05, 35.0, 400)
    theta = rng.uniform(-np.pi, np.pi, 400)
    xy = np.stack([r * np.cos(theta), r * np.sin(theta)], -1)
    for heading in (0.0, 0.4, -2.0):
        inflow = W * np.array([np.cos(heading), np.sin(heading), 0.0])
        offsets = np.column_stack([xy, np.zeros(400)])
        got = total(offsets, np.tile(inflow, (400, 1)))
        np.testing.assert_allclose(got[:, :2], analytic(xy, heading), atol=1e-12)
        assert np.all(got[:, 2] == 0.0)


def test_polar_form_no_flow_through_the_surface():
    # u_r = W cos(theta) (1 - R^2/r^2), u_theta = -W sin(theta) (1 + R^2/r^2)
    theta = np.linspace(-np.pi, np.pi, 37)
    for ratio in (1.03, 1.5, 4.0):
        r = ratio * RADIUS
        offsets = np.column_stack([r * np.cos(theta), r * np.sin(theta), np.zeros_like(theta)])
        v = total(offsets)
        u_r = v[:, 0] * np.cos(theta) + v[:, 1] * np.sin(theta)
        u_t = -v[:, 0] * np.sin(theta) + v[:, 1] * np.cos(theta)
        np.testing.assert_allclose(u_r, W * np.cos(theta) * (1 - ratio**-2), atol=1e-12)
        np.testing.assert_allclose(u_t, -W * np.sin(theta) * (1 + ratio**-2), atol=1e-12)


def test_stagnation_sides_and_far_field_by_hand():
    # upstream on the axis, x_bar = -1.03: u = W (1 - 1/1.03^2) = 0.574 m/s, towards stagnation
    assert total([-1.03 * RADIUS, 0.0, 0.0]) == pytest.approx([W * (1 - 1 / 1.03**2), 0, 0])
    upstream = [total([-k * RADIUS, 0.0, 0.0])[0] for k in (1.03, 1.2, 2.0, 5.0)]
    assert upstream == sorted(upstream) and upstream[0] < 0.06 * W
    # at the sides, y_bar = +-1.05: u = W (1 + 1/1.05^2) = 19.07 m/s, no lateral flow
    for side in (1.0, -1.0):
        np.testing.assert_allclose(total([0.0, side * 1.05 * RADIUS, 0.0]),
                                   [W * (1 + 1 / 1.05**2), 0, 0], atol=1e-12)
    # far field: the disturbance falls as 1/r_bar^2 (30 radii: W/900 = 0.0111 m/s)
    far = tower_potential_flow([-30 * RADIUS, 0.0, 0.0], D, [W, 0, 0])
    assert far == pytest.approx([-W / 900, 0, 0])


def test_aerodyn_exclusion_zones():
    # within 0.01 D of the surface and beyond 20 D of clearance: no disturbance
    for offset in ([-RADIUS, 0, 0], [-(RADIUS + 0.009 * D), 0, 0], [0.0, 0.5, 0.0],
                   [-(RADIUS + 20.01 * D), 0, 0]):
        assert np.all(tower_potential_flow(offset, D, [W, 0, 0]) == 0.0)
    assert tower_potential_flow([-(RADIUS + 0.011 * D), 0, 0], D, [W, 0, 0])[0] < -9.0
    assert tower_potential_flow([-(RADIUS + 19.9 * D), 0, 0], D, [W, 0, 0])[0] < 0.0
    assert np.all(tower_potential_flow([0.0, 2 * RADIUS, 0.0], D, [0.0, 0.0, 5.0]) == 0.0)


def test_only_the_wind_normal_to_the_axis_counts():
    # a vertical component neither enters W nor is disturbed
    plain = tower_potential_flow([-2 * RADIUS, RADIUS, 0.0], D, [W, 0.0, 0.0])
    upward = tower_potential_flow([-2 * RADIUS, RADIUS, 0.0], D, [W, 0.0, 3.0])
    np.testing.assert_array_equal(plain, upward)


def test_taper_beyond_the_tower_top():
    # AeroDyn: beyond an end, x_bar and y_bar are divided by cos(pi z_bar / 2): the
    # disturbance is multiplied by cos^2(pi z_bar / 2), and vanishes from z_bar = 1 on
    beside = tower_potential_flow([-2 * RADIUS, 0.5 * RADIUS, 0.0], D, [W, 0, 0])
    above = tower_potential_flow([-2 * RADIUS, 0.5 * RADIUS, 0.5 * RADIUS], D, [W, 0, 0])
    np.testing.assert_allclose(above, 0.5 * beside, atol=1e-12)          # cos^2(pi/4) = 1/2
    assert np.all(tower_potential_flow([-2 * RADIUS, 0, RADIUS], D, [W, 0, 0]) == 0.0)


def test_tower_offsets_clamp_to_the_ends():
    base, top = [0.0, 0.0, 0.0], [0.0, 0.0, 87.6]
    pts = np.array([[-5.0, 1.0, 50.0], [-5.0, 0.0, 88.6], [2.0, 0.0, -3.0]])
    np.testing.assert_allclose(tower_offsets(pts, base, top),
                               [[-5.0, 1.0, 0.0], [-5.0, 0.0, 1.0], [2.0, 0.0, -3.0]])
    with pytest.raises(InputError):
        tower_offsets(pts, base, base)


def test_vectorized_with_a_diameter_per_point_and_a_tilted_axis():
    rng = np.random.default_rng(5)
    offsets = rng.uniform(-20.0, 20.0, (3, 17, 3))
    offsets[..., 2] = 0.0
    diameters = rng.uniform(3.87, 6.0, (3, 17))
    inflow = np.tile([W, 1.0, 0.5], (3, 17, 1))
    out = tower_potential_flow(offsets, diameters, inflow)
    assert out.shape == (3, 17, 3)
    one = tower_potential_flow(offsets[1, 4], diameters[1, 4], inflow[1, 4])
    np.testing.assert_allclose(out[1, 4], one, atol=1e-14)
    # turning the whole picture (tower axis, positions, wind) turns the disturbance with it
    angle = 0.3
    c, s = np.cos(angle), np.sin(angle)
    turn = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    turned = tower_potential_flow(offsets @ turn.T, diameters, inflow @ turn.T,
                                  axis=turn @ [0.0, 0.0, 1.0])
    np.testing.assert_allclose(turned, out @ turn.T, atol=1e-12)


def test_bad_diameter():
    with pytest.raises(InputError, match="tower diameter"):
        tower_potential_flow([-10.0, 0, 0], 0.0, [W, 0, 0])
