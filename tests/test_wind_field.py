"""The wind over the rotor: uniform inputs as fields with power-law shear, .hh files with every
column, the rotor-disc average and the configuration keys."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from windtwin.errors import InputError
from windtwin.wind import (FileWind, RotorAverage, Steady, Step, UniformField,
                           UniformWindFileField, disc_quadrature, field_from_config, from_config)

HUB, DIAMETER = 90.0, 126.0  # NREL 5-MW (Jonkman et al. 2009, Table 1-1)
# three blades of 17 stations at azimuths 0, 120, 240 deg in the rotor plane x = -5 m
R = np.linspace(2.0, 63.0, 17)
AZ = np.radians([0.0, 120.0, 240.0])
BLADES = np.stack([np.stack([np.full_like(R, -5.0), -R * np.sin(a), HUB + R * np.cos(a)], -1)
                   for a in AZ])                                          # (3, 17, 3)


def test_without_shear_the_field_is_the_rotor_effective_speed_everywhere():
    for config in ({"type": "steady", "speed": 8.0},
                   {"type": "eog", "speed": 11.4, "t_start": 1.0},
                   {"type": "ntm", "speed": 10.0, "duration": 60.0}):
        wind = from_config(config, HUB, DIAMETER)
        field = field_from_config(config, HUB, DIAMETER)
        for t in (0.0, 5.25, 33.3):
            v = field.velocity(t, BLADES)
            assert v.shape == (3, 17, 3)
            assert np.all(v[..., 0] == wind.speed(t)) and np.all(v[..., 1:] == 0.0)
    np.testing.assert_array_equal(field.velocity(1.0, [[0, 0, 0.0], [3, 1, -2.0]]), 0.0)


def test_power_law_shear_by_hand():
    field = UniformField(Step(8.0, 12.0, t_start=10.0), reference_height=HUB, shear_exponent=0.2)
    pts = np.array([[0.0, 0.0, 90.0], [0.0, 5.0, 180.0], [0.0, 0.0, 45.0]])
    # (180/90)^0.2 = 2^0.2 = 1.148698355; (45/90)^0.2 = 0.870550563
    np.testing.assert_allclose(field.velocity(0.0, pts)[:, 0], [8.0, 9.18958684, 6.96440451],
                               rtol=1e-8)
    np.testing.assert_allclose(field.velocity(11.0, pts)[:, 0], [12.0, 13.78438026, 10.44660676],
                               rtol=1e-8)


def test_gusts_and_turbulence_ride_on_the_sheared_mean():
    # IEC 61400-1 eq. (17): V(z, t) = V(z) - 0.37 V_gust sin(3 pi t/T)(1 - cos(2 pi t/T)):
    # the gust is added to the profile of V_hub, not sheared itself
    config = {"type": "eog", "speed": 11.4, "t_start": 0.0, "shear_exponent": 0.2}
    wind, field = from_config(config, HUB, DIAMETER), field_from_config(config, HUB, DIAMETER)
    peak = wind.speed(5.25) - 11.4                     # 0.74 V_gust
    u = field.velocity(5.25, [0.0, 0.0, 153.0])[0]     # blade tip up
    assert u == pytest.approx(11.4 * (153.0 / 90.0) ** 0.2 + peak, rel=1e-12)
    config = {"type": "ntm", "speed": 10.0, "duration": 60.0, "shear_exponent": 0.14}
    wind, field = from_config(config, HUB, DIAMETER), field_from_config(config, HUB, DIAMETER)
    u = field.velocity(12.34, [0.0, 0.0, 40.0])[0]
    assert u == pytest.approx(10.0 * (40.0 / 90.0) ** 0.14 + wind.speed(12.34) - 10.0, rel=1e-12)


def test_direction_turns_the_flow_towards_minus_y_as_inflowwind():
    config = {"type": "ecd", "speed": 10.0, "t_start": 0.0, "shear_exponent": 0.1}
    wind, field = from_config(config, HUB, DIAMETER), field_from_config(config, HUB, DIAMETER)
    t = 4.0
    delta, speed = wind.direction(t), wind.speed(t)
    assert delta > 0.0
    u, v, w = field.velocity(t, [0.0, 0.0, HUB])
    assert (u, v, w) == pytest.approx((speed * np.cos(delta), -speed * np.sin(delta), 0.0))


def test_extreme_wind_shear_varies_over_the_rotor():
    for orientation, axis in (("vertical", 2), ("horizontal", 1)):
        config = {"type": "ews", "speed": 10.0, "t_start": 0.0, "orientation": orientation}
        wind, field = from_config(config, HUB, DIAMETER), field_from_config(config, HUB, DIAMETER)
        t = 6.0                                          # the transient's peak, 2 A
        top, bottom = np.array([0.0, 0.0, HUB]), np.array([0.0, 0.0, HUB])
        top[axis] += 63.0
        bottom[axis] -= 63.0
        diff = field.velocity(t, top)[0] - field.velocity(t, bottom)[0]
        assert diff == pytest.approx(float(wind.shear_difference(t)), rel=1e-12)
        assert diff == pytest.approx(2.0 * wind.amplitude, rel=1e-12)
        assert field.velocity(t, [0.0, 0.0, HUB])[0] == pytest.approx(10.0)


HH_ROWS = """! time speed dir vert_speed horiz_shear vert_shear linv_shear gust upflow
0   10  0   0.5  0.1  0.2  0.05  1.0  0
10  10  90  0.5  0.1  0.2  0.05  1.0  90
"""


def test_hh_file_field_applies_every_column_as_inflowwind(tmp_path):
    (tmp_path / "w.hh").write_text(HH_ROWS)
    field = field_from_config({"type": "file", "path": "w.hh"}, HUB, DIAMETER, base_dir=tmp_path)
    assert isinstance(field, UniformWindFileField)
    # t = 0: no turn, no upflow; at y = 12.6 m, z = 180 m (RefHt 90, RefLength D = 126):
    # V1 = 10 (2^0.2 + (0.1*12.6 + 0.05*90)/126) + 1 = 10 (1.148698355 + 0.045714286) + 1
    np.testing.assert_allclose(field.velocity(0.0, [3.0, 12.6, 180.0]),
                               [12.94412641, 0.0, 0.5], rtol=1e-8)
    # t = 10: direction 90 deg (towards -y) and upflow 90 deg; the horizontal shear now acts
    # along x: V1 = 10 (2^0.2 + (0.1*3 + 4.5)/126) + 1 = 10 (1.148698355 + 0.038095238) + 1;
    # u' = V1 cos 90 - 0.5 sin 90 = -0.5, w = V1 sin 90 + 0.5 cos 90 = V1; (u, v) = (0, 0.5)
    np.testing.assert_allclose(field.velocity(10.0, [3.0, 12.6, 180.0]),
                               [0.0, 0.5, 12.86793593], rtol=1e-8, atol=1e-12)
    # the rotor-effective input stays the hub-height speed plus gust, as before
    assert from_config({"type": "file", "path": str(tmp_path / "w.hh")}, HUB, DIAMETER).speed(5.0) == 11.0
    with pytest.raises(InputError, match="own vertical shear"):
        field_from_config({"type": "file", "path": str(tmp_path / "w.hh"),
                           "shear_exponent": 0.1}, HUB, DIAMETER)


def test_hh_file_without_shear_column_takes_the_configured_exponent(tmp_path):
    (tmp_path / "s.hh").write_text("0 8 0 0 0 0 0 0\n60 8 0 0 0 0 0 0\n")
    field = field_from_config({"type": "file", "path": str(tmp_path / "s.hh"),
                               "shear_exponent": 0.2}, HUB, DIAMETER)
    assert field.velocity(1.0, [0.0, 0.0, 180.0])[0] == pytest.approx(8.0 * 2.0**0.2)


def test_disc_quadrature_weights_and_exactness():
    points, weights = disc_quadrature([-5.0, 0.0, HUB], 63.0)
    assert points.shape == (720, 3) and weights.sum() == pytest.approx(1.0, abs=1e-14)
    assert np.all(np.hypot(points[:, 1], points[:, 2] - HUB) < 63.0)
    # exact for functions linear in y and z: the mean is the value at the centre
    assert weights @ (3.0 + 0.2 * points[:, 1] - 0.7 * (points[:, 2] - HUB)) == pytest.approx(3.0)


def test_rotor_average_of_a_sheared_field_against_an_independent_integral():
    alpha = 0.2
    field = UniformField(Steady(10.0), reference_height=HUB, shear_exponent=alpha)
    average = RotorAverage(field, HUB, 63.0)

    def profile(r, psi):              # area element r dr dpsi over pi R^2
        return ((HUB + r * np.cos(psi)) / HUB) ** alpha * r / (np.pi * 63.0**2)

    exact, _ = integrate.dblquad(profile, 0.0, 2.0 * np.pi, 0.0, 63.0, epsabs=1e-12)
    assert average.speed(0.0) == pytest.approx(10.0 * exact, rel=2e-5)
    assert 10.0 * exact == pytest.approx(9.8894, abs=1e-4)     # 1.1 % below the hub speed
    assert average.direction(0.0) == 0.0
    # the rotor-effective input of the configuration keeps the hub-height speed
    wind = from_config({"type": "steady", "speed": 10.0, "shear_exponent": alpha}, HUB, DIAMETER)
    assert isinstance(wind, Steady) and wind.speed(0.0) == 10.0


def test_configuration_errors_name_the_key(tmp_path):
    for config, key in (({"type": "steady", "speed": 8.0, "shear_exponent": "a"},
                         "wind.shear_exponent"),
                        ({"type": "steady", "speed": 8.0, "shear_exponent": float("nan")},
                         "wind.shear_exponent"),
                        ({"type": "file", "path": "x.bts", "shear_exponent": 0.2},
                         "wind.shear_exponent"),
                        ({"type": "file", "path": "x.bts", "time_column": "t"},
                         "wind.time_column"),
                        ({"type": "file", "path": "x.nc"}, "wind.format"),
                        ({"type": "file", "format": "bts", "path": str(tmp_path / "no.bts")},
                         "wind.path")):
        for build in (from_config, field_from_config):
            with pytest.raises(InputError) as caught:
                build(config, HUB, DIAMETER)
            assert caught.value.field == key


def test_csv_file_field_shears_the_whole_speed(tmp_path):
    (tmp_path / "w.csv").write_text("time,speed\n0,6\n10,8\n")
    field = field_from_config({"type": "file", "path": str(tmp_path / "w.csv"),
                               "shear_exponent": 0.3}, HUB, DIAMETER)
    assert isinstance(field.wind, FileWind)
    assert field.velocity(5.0, [0.0, 0.0, 45.0])[0] == pytest.approx(7.0 * 0.5**0.3)
