"""The `paper` preset: Table 5 readings, completeness and the frequencies they imply."""

import math

import numpy as np
import pytest

from windtwin import models
from windtwin.errors import InputError
from windtwin.models import presets


@pytest.mark.parametrize("name", models.MODELS)
def test_paper_preset_covers_every_parameter(name):
    p = presets.preset("paper", 3)
    for key in models.parameter_names(name):
        value, unit, note = p[key]
        assert math.isfinite(value) and unit and note
    models.state_space(name).numeric(p)   # passes the sign checks


def test_table5_readings():
    t = presets.TABLE5
    assert t["blade_inertia"][1] == 7.5e7
    assert t["tower_mass"][1] == 1.6547e6
    assert t["blade_damping"][1] == 2.569e6
    assert t["tower_damping"][1] == 6.67e6
    p = presets.values("paper", 4)
    assert math.isclose(sum(p[f"I{i}"] for i in range(1, 5)), 5250.0)
    assert math.isclose(1 / sum(p[f"C{i}"] for i in range(1, 5)), 1.2738e9)       # series springs
    assert math.isclose(1 / sum(1 / p[f"R{i}"] for i in range(1, 5)), 2.569e6)    # series dampers
    assert p["K_hs"] == p["K_ls"] == 2.7e9


def test_tower_frequency_is_the_rotational_reading():
    nss = models.state_space("tower").numeric(presets.values("paper"))
    f = nss.natural_frequencies_hz()
    # independent: rigid tower pivoting on its base, sqrt(K_rot / J) / 2 pi, damped slightly
    f_rot = math.sqrt(2.55e10 / 8e9) / (2 * math.pi)
    assert len(f) == 1 and abs(f[0] - f_rot) < 1e-6 * f_rot


def test_drivetrain_first_torsional_frequency_two_inertia_estimate():
    p = presets.values("paper")
    nss = models.state_space("drivetrain").numeric(p)
    f = nss.natural_frequencies_hz()
    # two-inertia estimate: rotor against everything downstream of the LSS, referred to the rotor
    j2 = p["J_G1"] + p["n_g"] ** 2 * (p["J_G2"] + p["J_g"])
    f_est = math.sqrt(p["K_ls"] * (1 / p["J_ls"] + 1 / j2)) / (2 * math.pi)
    assert abs(f[0] - f_est) / f_est < 0.02


def test_unknown_preset():
    with pytest.raises(InputError, match="preset"):
        presets.preset("no-such-turbine")
