"""The one table of plausible ranges (windtwin.bounds) and what reads it: the checks refuse
what no real input is, admit every preset, and a long run stays small in memory."""

from __future__ import annotations

import argparse
import math
import time

import pytest

from windtwin import bounds
from windtwin.argparsing import cli_number
from windtwin.cosim.config import RunConfig, load_config
from windtwin.errors import InputError, shown
from windtwin.yamlio import loads_yaml


def test_every_bound_has_a_range_a_unit_and_a_reason():
    for name, b in bounds.BOUNDS.items():
        assert b.lo < b.hi and b.unit and len(b.reason) > 10, name
        assert name in bounds.markdown_table()


@pytest.mark.parametrize("value", [True, "3", None, [3], float("nan"), float("inf"), -1, 21, 3.0])
def test_an_integer_bound_refuses_what_is_not_a_whole_number_in_range(value):
    with pytest.raises(InputError, match="elements.*expected an integer from 1 to 20"):
        bounds.check("elements", value, "elements")


def test_a_bound_names_its_reason_and_keeps_the_type():
    assert bounds.check("elements", 5, "elements") == 5
    assert bounds.check("wind_speed", 70, "speed") == 70.0 and isinstance(bounds.check("wind_speed", 3, "v"), float)
    with pytest.raises(InputError, match="V_e50 = 1.4 V_ref = 70 m/s"):
        bounds.check("wind_speed", 70.000001, "wind.speed")
    with pytest.raises(InputError, match="above 0"):
        bounds.check("duration_s", 0.0, "duration_s")  # lo excluded


def test_the_defaults_and_every_preset_lie_within_the_bounds():
    from windtwin.turbine import load

    default = RunConfig()
    assert 1 <= default.elements <= 20 and bounds.bound("duration_s").contains(default.duration_s)
    for preset in ("nrel5mw", "iea15mw", "paper"):
        load(preset)  # every field checked against its bound on the way in


def test_run_configuration_values_out_of_their_bounds_are_refused():
    cases = [({"duration_s": 1e9}, "duration_s"), ({"rate_hz": 1.0}, "rate_hz"), ({"elements": 21}, "elements"),
             ({"turbines": 17}, "turbines"), ({"turbines": [{}] * 17}, "turbines"),
             ({"wind": {"type": "steady", "speed": 1e308}}, "wind.speed"),
             ({"wind": {"type": "ntm", "speed": 10.0, "shear_exponent": 3.0}}, "wind.shear_exponent"),
             ({"wind": {"type": "ntm", "speed": 10.0, "duration": 1e6, "dt": 0.01}}, "wind.duration"),
             ({"wind": {"type": "ecd", "speed": 10.0, "sign": 0.5}}, "wind.sign"),
             ({"controller": {"type": "static", "pitch_deg": 400.0}}, "controller.pitch_deg"),
             ({"controller": {"type": "fixed", "generator_torque": 1e12}}, "controller.generator_torque")]
    for data, field in cases:
        with pytest.raises(InputError, match=f"^{field}"):
            load_config(data)
    assert load_config({"duration_s": bounds.YEAR_S}).duration_s == bounds.YEAR_S


def test_a_long_run_repeats_a_capped_turbulence_record(monkeypatch):
    from windtwin.wind import turbulence

    monkeypatch.setattr(turbulence, "MAX_SAMPLES", 1024)
    wind = turbulence.KaimalTurbulence(10.0, 1.0, 340.2, duration=1e5, dt=0.05)
    assert wind.n_samples == 1024 and wind.period == pytest.approx(51.2)
    t = [3.0, 17.31]
    assert list(wind.speeds([x + 7 * wind.period for x in t])) == pytest.approx(list(wind.speeds(t)))


def test_a_large_shared_structure_is_shown_short_and_fast():
    bomb = ["lol"] * 9
    for _ in range(8):
        bomb = [bomb] * 9  # 9^9 items when expanded
    t0 = time.perf_counter()
    message = str(InputError("elements", bomb, "an integer"))
    assert time.perf_counter() - t0 < 0.1 and len(message) < 200
    assert len(shown("x" * 10**6)) <= 120 and "bits" in shown(10**5000)


def test_yaml_exponent_floats_read_as_numbers():
    data = loads_yaml("a: 1e9\nb: 1.0e9\nc: -2.5E-3\nd: 12\ne: '1e9'\nf: 1e\n")
    assert data == {"a": 1e9, "b": 1e9, "c": -2.5e-3, "d": 12, "e": "1e9", "f": "1e"}
    with pytest.raises(InputError, match="^duration_s = 1000000000.0"):
        load_config(loads_yaml("duration_s: 1.0e9"))


def test_cli_numbers_are_one_type_per_bound():
    parse = cli_number("domain_id")
    assert parse is cli_number("domain_id") and parse("232") == 232
    for text in ("-1", "233", "1.5", "nan", "x"):
        with pytest.raises(argparse.ArgumentTypeError, match="from 0 to 232"):
            parse(text)
    assert cli_number("timeout_s")("0.5") == 0.5
    assert math.isclose(cli_number("pace_factor")("2.5"), 2.5)


def test_the_longest_namespace_leaves_room_for_every_twin_topic():
    rclpy_names = pytest.importorskip("rclpy.validate_full_topic_name")
    from windtwin.cosim.wiring import DIAGNOSTICS_TOPIC, TWIN_WIRING, absolute

    ns = load_config({"namespace": "/" + "x" * 199}).namespace
    for rel in [t.name for t in TWIN_WIRING.topics] + [DIAGNOSTICS_TOPIC]:
        rclpy_names.validate_full_topic_name(absolute(ns, rel))


def test_a_namespace_too_long_for_the_twin_topics_is_refused():
    with pytest.raises(InputError, match="^namespace.*at most 200 characters"):
        load_config({"namespace": "/" + "x" * 201})
