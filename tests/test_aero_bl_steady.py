"""The steady state of AeroDyn's Beddoes-Leishman models (`aero.unsteady_airfoil: bl_steady`,
`windtwin.aero.bl_steady`).

Checked against AeroDyn itself (OpenFAST v5.0.0, the NREL 5-MW deck with UA_Mod 3, rotor held at
8.955 rpm in 8 m/s: the blade-1 nodal lift and drag, means over 20-40 s, with their angles of
attack, `tests/data/openfast_nrel5mw/nodes_8_fixed_speed_ua3.tsv`, SOURCE.md), and against the
model's equations written out here in their forward form (Kirchhoff's reconstruction with the
separation points inverted from the table and held to [0, 1]), which the implementation does
not use.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from windtwin.aero import BEM
from windtwin.aero.bl_steady import UA_CUTOUT, BLSteady
from windtwin.aero.unsteady import UnsteadyBEM
from windtwin.errors import InputError
from windtwin.turbine import load

NODES = Path(__file__).parent / "data" / "openfast_nrel5mw" / "nodes_8_fixed_speed_ua3.tsv"


@pytest.fixture(scope="module")
def bem():
    return BEM(load("nrel5mw"), n_elements=3)


def test_the_preset_carries_the_deck_s_ua_constants():
    """The NREL 5-MW preset's airfoils carry the AirfoilInfo files' alpha0, C_nalpha and Cd0
    (DU25_A17.dat: -3.2 deg, 6.4462 / rad, 0.006); the cylinders (C_nalpha 0) none."""
    airfoils = load("nrel5mw").airfoils
    du25 = airfoils["DU25_A17"].polars[0]
    assert (np.degrees(du25.ua_alpha0), du25.ua_cn_alpha, du25.ua_cd0) == pytest.approx((-3.2, 6.4462, 0.006))
    assert not airfoils["Cylinder1"].polars[0].has_ua


def kirchhoff_forward(alpha, cl, cd, alpha0, cn_alpha, cd0):
    """B-L's steady coefficients by its forward equations: f and f_c from the table, each held
    to [0, 1], then Cn = Cn_lin ((1 + sqrt f) / 2)^2, Cc = Cn_lin tan(alpha) sqrt(f_c)."""
    s, c = np.sin(alpha), np.cos(alpha)
    cn_lin = cn_alpha * (alpha - alpha0)
    f = np.clip((2.0 * np.sqrt((cl * c + (cd - cd0) * s) / cn_lin) - 1.0) ** 2, 0.0, 1.0)
    root_fc = np.clip((cl * s - (cd - cd0) * c) / (cn_lin * np.tan(alpha)), 0.0, 1.0)
    cn = cn_lin * ((1.0 + np.sqrt(f)) / 2.0) ** 2
    cc = cn_lin * np.tan(alpha) * root_fc
    return cn * c + cc * s, cn * s - cc * c + cd0


def test_the_coefficients_are_the_forward_model_s(bem):
    """On every DU and NACA station over -4..40 deg where Kirchhoff's f exists (table's Cn
    at least a quarter of the line's, same sign, |alpha - alpha0| > 1 deg)."""
    model = BLSteady(bem.rotor)
    S = bem.n_stations
    stations = np.arange(S)[model.known[:S]]
    alpha = np.radians(np.linspace(-4.0, 40.0, 441))
    checked = 0
    for s in stations:
        cl, cd = bem.polars.lookup(np.full(alpha.shape, s), alpha)
        a0, cna, cd0 = model.alpha0[s], model.cn_alpha[s], model.cd0[s]
        cn_lin = cna * (alpha - a0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = (cl * np.cos(alpha) + (cd - cd0) * np.sin(alpha)) / cn_lin
            cc_ratio = (cl * np.sin(alpha) - (cd - cd0) * np.cos(alpha)) / (cn_lin * np.tan(alpha))
        ok = (ratio >= 0.25) & (cc_ratio >= 0.0) & (np.abs(alpha - a0) > np.radians(1.0)) & (np.abs(alpha) > 1e-3)
        full = lambda x: np.full(model.known.shape, x)                                  # noqa: E731
        ours = np.array([[v[s] for v in model.coefficients(full(a), full(l), full(d))]
                         for a, l, d in zip(alpha[ok], cl[ok], cd[ok])])
        theirs = np.array(kirchhoff_forward(alpha[ok], cl[ok], cd[ok], a0, cna, cd0)).T
        np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-12)
        checked += int(ok.sum())
    assert checked > 2000


def test_against_aerodyn_s_nodes_at_8_mps(bem):
    """At AeroDyn's own angles of attack: on the DU35-DU21 nodes the table's lift lies above the
    files' line and AeroDyn's lift is 5-14 % below the table; this model is within 0.8 % of
    AeroDyn's lift and 5e-4 of its drag there, and within 1.5 % / 4e-3 on every airfoil node
    (the DU40 node in stall: its drag 0.130 against AeroDyn's 0.134, the table's)."""
    model = BLSteady(bem.rotor)
    rows = [line.split("\t") for line in NODES.read_text().splitlines()[2:]]
    below_table = []
    for node, _, airfoil, alpha_deg, cl_of, cd_of in rows:
        s = int(node) - 2                      # the twin's stations are AeroDyn's nodes 2..18
        if not 0 <= s < bem.n_stations or not model.known[s]:
            continue
        alpha = np.radians(float(alpha_deg))
        cl_table, cd_table = bem.polars.lookup(np.array([s]), np.array([alpha]))
        full = lambda x: np.full(model.known.shape, float(x))                          # noqa: E731
        cl, cd = (v[s] for v in model.coefficients(full(alpha), full(cl_table[0]), full(cd_table[0])))
        assert cl == pytest.approx(float(cl_of), rel=0.015), node
        assert cd == pytest.approx(float(cd_of), abs=4e-3), node
        if airfoil in ("DU35_A17", "DU30_A17", "DU25_A17", "DU21_A17"):
            assert cl == pytest.approx(float(cl_of), rel=0.008), node
            assert cd == pytest.approx(float(cd_of), abs=5e-4), node
        below_table.append(float(cl_of) / cl_table[0] - 1.0)
    assert min(below_table) < -0.13 and len(below_table) == 14


def test_it_changes_only_the_loads(bem):
    """The inductions are the static table's (AeroDyn's BEMT solves without UA); the torque at
    8 m/s and 8.955 rpm drops by 5-6 %, as OpenFAST's did (1978 -> 1872 kN m with UA_Mod 3)."""
    op = bem.kernel.operating_point(8.0, 8.955 * np.pi / 30.0, 0.0)
    static = UnsteadyBEM(bem, "off", "off").start(op)
    steady = UnsteadyBEM(bem, "off", "bl_steady").start(op)
    np.testing.assert_allclose(steady.a, static.a, rtol=0, atol=1e-12)
    assert 0.05 < 1.0 - steady.torque / static.torque < 0.065
    beyond = np.abs(steady.alpha) >= UA_CUTOUT                    # the table stands there
    np.testing.assert_array_equal(steady.cl[beyond], static.cl[beyond])


def test_a_turbine_without_the_constants_is_refused():
    with pytest.raises(InputError, match="aero.unsteady_airfoil.*bl_steady.*ua_cn_alpha"):
        UnsteadyBEM(BEM(load("iea15mw"), n_elements=3), "oye", "bl_steady")


def test_the_constants_survive_a_turbine_file_round_trip_and_are_checked(tmp_path):
    from windtwin.turbine.turbinefile import from_dict, save, to_dict

    turbine = load("nrel5mw")
    path = save(turbine, tmp_path / "t.yaml")
    again = load(str(path)).airfoils["DU21_A17"].polars[0]
    original = turbine.airfoils["DU21_A17"].polars[0]
    assert (again.ua_alpha0, again.ua_cn_alpha, again.ua_cd0) == (original.ua_alpha0, original.ua_cn_alpha,
                                                                   original.ua_cd0)
    data = to_dict(turbine)
    data["airfoils"]["DU21_A17"]["polars"][0]["ua_cn_alpha"] = -1.0
    with pytest.raises(InputError, match=r"airfoils.DU21_A17.polars\[0\].ua_cn_alpha"):
        from_dict(data)
