"""Wind inputs: deterministic shapes, IEC 61400-1 gusts against hand-computed figures, files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from windtwin.errors import InputError
from windtwin.wind import (ExtremeWindShear, FileWind, IECSite, Ramp, Step, from_config)

HUB, DIAMETER = 90.0, 126.0  # NREL 5-MW (Jonkman et al. 2009, Table 1-1)


def test_step_and_ramp_shapes():
    step = Step(8.0, 12.0, t_start=5.0)
    assert step.speed(4.999) == 8.0 and step.speed(5.0) == 12.0
    ramp = Ramp(8.0, 12.0, t_start=2.0, duration=4.0)
    np.testing.assert_allclose(ramp.speeds(np.array([0.0, 2.0, 3.0, 6.0, 100.0])),
                               [8.0, 8.0, 9.0, 12.0, 12.0])
    assert ramp.direction(3.0) == 0.0


def test_turbulence_scale_and_sigmas_by_hand():
    low = IECSite.from_class("I", "B", hub_height=50.0, rotor_diameter=40.0)
    assert low.turbulence_scale == pytest.approx(35.0)        # 0.7 z for z <= 60 m
    site = IECSite.from_class("I", "B", hub_height=HUB, rotor_diameter=DIAMETER)
    assert site.turbulence_scale == 42.0
    # NTM sigma_1 = 0.14 (0.75*10 + 5.6) = 1.834; ETM 2*0.14*(0.072*(5+3)*(5-4)+10) = 2.96128
    assert site.sigma_ntm(10.0) == pytest.approx(1.834)
    assert site.sigma_etm(10.0) == pytest.approx(2.96128)
    assert IECSite.from_class("III", "A+", hub_height=HUB, rotor_diameter=DIAMETER).i_ref == 0.18


def test_eog_against_hand_figures():
    # Class I B, V_hub = 11.4: sigma_1 = 0.14*(8.55 + 5.6) = 1.981;
    # V_gust = min(1.35*(56 - 11.4), 3.3*1.981/(1 + 0.1*126/42)) = 6.5373/1.3 = 5.02869 m/s
    gust = from_config({"type": "eog", "speed": 11.4, "t_start": 10.0}, HUB, DIAMETER)
    assert gust.v_gust == pytest.approx(6.5373 / 1.3, rel=1e-9)
    assert gust.speed(10.0 + 10.5 / 2) == pytest.approx(11.4 + 0.74 * gust.v_gust)
    assert gust.speed(9.0) == 11.4 and gust.speed(21.0) == 11.4
    tau = np.linspace(0.0, 10.5, 1001)
    v = gust.speeds(10.0 + tau)
    np.testing.assert_allclose(v, v[::-1], atol=1e-12)          # symmetric about T/2
    # the two dips: minimum of -sin(3x)(1-cos 2x) on [0, pi] is found numerically here
    x = np.linspace(0.0, np.pi, 200001)
    dip = np.max(np.sin(3 * x) * (1 - np.cos(2 * x)))
    assert v.min() == pytest.approx(11.4 - 0.37 * gust.v_gust * dip, abs=1e-4)


def test_eog_limited_by_extreme_speed_near_ve1():
    # Class III: V_e1 = 0.8*1.4*37.5 = 42 m/s; at V_hub = 40: 1.35*2 = 2.7 < 3.3 sigma_1/1.3
    gust = from_config({"type": "eog", "speed": 40.0, "iec_class": "III",
                        "turbulence_category": "A"}, HUB, DIAMETER)
    assert gust.v_gust == pytest.approx(2.7)


def test_ecd_speed_and_direction():
    ecd = from_config({"type": "ecd", "speed": 10.0, "t_start": 1.0, "sign": -1}, HUB, DIAMETER)
    assert ecd.speed(1.0 + 5.0) == pytest.approx(17.5)          # half of V_cg = 15 at T/2
    assert ecd.speed(30.0) == pytest.approx(25.0)
    assert ecd.direction(30.0) == pytest.approx(-math.radians(72.0))   # 720/V_hub deg
    assert ecd.direction(6.0) == pytest.approx(-math.radians(36.0))
    assert ecd.shaft_speed(30.0) == pytest.approx(25.0 * math.cos(math.radians(72.0)))
    slow = from_config({"type": "ecd", "speed": 3.0}, HUB, DIAMETER)
    assert slow.direction(100.0) == pytest.approx(math.pi)       # 180 deg below 4 m/s


def test_edc_by_hand_and_capped():
    edc = from_config({"type": "edc", "speed": 10.0}, HUB, DIAMETER)
    # theta_e = 4 atan(1.834/(10*1.3)) = 0.56063 rad = 32.12 deg
    assert edc.direction(6.0) == pytest.approx(4 * math.atan(1.834 / 13.0))
    assert edc.direction(3.0) == pytest.approx(0.5 * 4 * math.atan(1.834 / 13.0))
    assert edc.speed(3.0) == 10.0
    # 4 atan(1.0 (0.75 0.5 + 5.6) / (0.5 1.3)) = 5.85 rad: capped at pi
    wild = from_config({"type": "edc", "speed": 0.5, "i_ref": 1.0}, HUB, DIAMETER)
    assert wild.direction(10.0) == pytest.approx(math.pi)
    with pytest.raises(InputError, match="wind.i_ref"):  # beyond the turbulence_intensity bound
        from_config({"type": "edc", "speed": 0.5, "i_ref": 5.0}, HUB, DIAMETER)


def test_ews_rotor_average_is_zero_but_shear_is_kept():
    ews = from_config({"type": "ews", "speed": 10.0, "t_start": 0.0}, HUB, DIAMETER)
    assert isinstance(ews, ExtremeWindShear)
    # A = 2.5 + 0.2*6.4*1.834*(126/42)^0.25
    assert ews.amplitude == pytest.approx(2.5 + 0.2 * 6.4 * 1.834 * 3.0 ** 0.25)
    t = 6.0                                                   # peak: 1 - cos(pi) = 2
    assert ews.shear_difference(np.array([t]))[0] == pytest.approx(2 * ews.amplitude)
    # independent check of the reduction: average the transient over the disk (polar grid)
    r = (np.arange(400) + 0.5) / 400 * DIAMETER / 2
    psi = (np.arange(360) + 0.5) / 360 * 2 * np.pi
    rr, pp = np.meshgrid(r, psi)
    offsets = rr * np.cos(pp)
    local = ews.speed_at(np.array([t]), offsets)              # speed over the disk grid
    assert local.max() - local.min() > 10.0                   # the shear is large...
    disk_mean = np.sum(local * rr) / np.sum(rr)               # area weights r dr dpsi
    assert disk_mean == pytest.approx(10.0, abs=1e-9)         # ...its disk average is zero
    assert ews.speed(t) == 10.0


def test_unknown_type_key_and_bad_values_name_the_field():
    with pytest.raises(InputError, match="wind.type"):
        from_config({"type": "tornado", "speed": 10}, HUB, DIAMETER)
    with pytest.raises(InputError, match="wind.sped"):
        from_config({"type": "steady", "sped": 10}, HUB, DIAMETER)
    with pytest.raises(InputError, match="wind.speed"):
        from_config({"type": "steady"}, HUB, DIAMETER)
    with pytest.raises(InputError, match="wind.speed"):
        from_config({"type": "steady", "speed": "fast"}, HUB, DIAMETER)
    with pytest.raises(InputError, match="iec_class"):
        from_config({"type": "eog", "speed": 10, "iec_class": "IV"}, HUB, DIAMETER)
    with pytest.raises(InputError, match="turbulence_category"):
        from_config({"type": "ntm", "speed": 10, "turbulence_category": "D"}, HUB, DIAMETER)
    with pytest.raises(InputError, match="sign"):
        from_config({"type": "edc", "speed": 10, "sign": 2}, HUB, DIAMETER)
    with pytest.raises(InputError, match="wind.seed"):
        from_config({"type": "ntm", "speed": 10, "seed": -3}, HUB, DIAMETER)


# ---- files ---------------------------------------------------------------------------------

def test_csv_interpolates_and_clamps(tmp_path):
    path = tmp_path / "wind.csv"
    path.write_text("# measured\ntime,speed\n0.0,8.0\n10.0,12.0\n20.0,10.0\n")
    wind = from_config({"type": "file", "path": str(path)}, HUB, DIAMETER)
    np.testing.assert_allclose(wind.speeds(np.array([-5.0, 0.0, 5.0, 15.0, 20.0, 99.0])),
                               [8.0, 8.0, 10.0, 11.0, 10.0, 10.0])


def test_csv_named_columns_and_relative_path(tmp_path):
    (tmp_path / "w.csv").write_text("t_sec,u_hub,other\n0,5,1\n1,6,1\n")
    wind = from_config({"type": "file", "path": "w.csv", "time_column": "t_sec",
                        "speed_column": "u_hub"}, HUB, DIAMETER, base_dir=tmp_path)
    assert wind.speed(0.5) == pytest.approx(5.5)


@pytest.mark.parametrize("body, field, line", [
    ("time,speed\n0,8\n1,\n2,9\n", "speed", 3),          # a gap
    ("time,speed\n0,8\n1,nan\n", "speed", 3),            # NaN
    ("time,speed\n0,8\n1,9\n1,10\n", "time", 4),         # not increasing
    ("time,speed\n0,8\n1,-1\n", "speed", 3),             # negative speed
    ("time,speed\n0,8\n1\n", "row", 3),                  # missing column
])
def test_csv_errors_name_file_and_line(tmp_path, body, field, line):
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(InputError) as err:
        FileWind.from_file(path)
    assert err.value.field == field
    assert err.value.where == f"{path}:{line}"


def test_csv_without_speed_column(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("time,rpm\n0,8\n")
    with pytest.raises(InputError, match="speed column"):
        FileWind.from_file(path)


HH = """! OpenFAST uniform wind file
! Time  Wind   Wind  Vert.  Horiz. Vert.  LinV  Gust
! (s)   speed  dir    speed  shear  shear  shear speed
   0.0   10.0   0.0   0.0    0.0    0.2    0.0   0.0
  10.0   12.0  30.0   0.0    0.1    0.2    0.0   1.0
  20.0   12.0  30.0   0.0    0.1    0.2    0.0   0.0
"""


def test_hh_reads_speed_plus_gust_and_direction(tmp_path):
    path = tmp_path / "gust.hh"
    path.write_text(HH)
    wind = from_config({"type": "file", "path": str(path)}, HUB, DIAMETER)
    assert wind.speed(10.0) == pytest.approx(13.0)
    assert wind.speed(5.0) == pytest.approx(11.5)
    assert wind.direction(10.0) == pytest.approx(math.radians(30.0))
    assert wind.speed(-1.0) == 10.0 and wind.speed(50.0) == 12.0


def test_hh_gap_and_nan_are_errors(tmp_path):
    path = tmp_path / "gap.hh"
    path.write_text(HH.replace("  10.0   12.0  30.0   0.0    0.1    0.2    0.0   1.0",
                               "  10.0   12.0  30.0   0.0    0.1    0.2    0.0"))
    with pytest.raises(InputError) as err:
        FileWind.from_file(path)
    assert err.value.where == f"{path}:5"
    path.write_text(HH.replace("12.0  30.0   0.0    0.1    0.2    0.0   1.0",
                               "NaN   30.0   0.0    0.1    0.2    0.0   1.0"))
    with pytest.raises(InputError, match="finite"):
        FileWind.from_file(path)
    with pytest.raises(InputError, match="path"):
        FileWind.from_file(tmp_path / "missing.hh")
    with pytest.raises(InputError, match="format"):
        FileWind.from_file(tmp_path / "wind.bts")
