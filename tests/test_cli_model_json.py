"""`windtwin model ... --json`: contract fields, zero Lagrange residual, and eigenfrequencies
against independent mass-spring models built from the reported parameters; bad inputs."""

import json

import numpy as np
import pytest
from scipy.linalg import eigh

from windtwin.cli import main

REQUIRED = ("states", "inputs", "outputs", "parameters", "A", "B", "C", "D",
            "eigenfrequencies_hz", "damping_ratios", "causality", "lagrange_residual",
            "structurally_controllable", "structurally_observable")

_CACHE = {}


def model_json(capsys, *argv):
    key = argv
    if key not in _CACHE:
        rc = main(["model", *argv, "--json"])
        out = capsys.readouterr().out
        assert rc == 0
        _CACHE[key] = json.loads(out)
    return _CACHE[key]


@pytest.mark.parametrize("name", ["blade", "drivetrain", "tower", "turbine"])
def test_json_contract_and_zero_lagrange_residual(capsys, name):
    d = model_json(capsys, name, "--preset", "paper")
    for key in REQUIRED:
        assert key in d, key
    n = len(d["states"])
    assert np.shape(d["A"]) == (n, n)
    assert np.shape(d["B"]) == (n, len(d["inputs"]))
    assert np.shape(d["C"]) == (len(d["outputs"]), n)
    assert d["lagrange_residual"] == 0.0
    assert d["lagrange_residual_numeric"] < 1e-12
    assert d["structurally_controllable"] and d["structurally_observable"]
    for p in d["parameters"].values():
        assert set(p) >= {"value", "unit"} and p["value"] >= 0
    assert all(v in ("integral", "derivative", "fixed") or v.startswith(("junction", "resistive",
               "effort-in")) for v in d["causality"].values())


def chain_poles(m, c, k):
    """Poles of a damped chain of masses m (root clamped) with springs k and dampers c
    between consecutive masses (companion form of M x'' + Cd x' + K x = 0)."""
    n = len(m)
    K = np.zeros((n, n))
    Cd = np.zeros((n, n))
    for i in range(n):  # spring i joins mass i to mass i-1 (or to the clamped root)
        for mat, val in ((K, k[i]), (Cd, c[i])):
            mat[i, i] += val
            if i > 0:
                mat[i - 1, i - 1] += val
                mat[i, i - 1] -= val
                mat[i - 1, i] -= val
    Minv = np.diag(1 / np.asarray(m))
    companion = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ Cd]])
    undamped = np.sqrt(eigh(K, np.diag(m), eigvals_only=True)) / (2 * np.pi)
    return np.linalg.eigvals(companion), undamped


def freq_list(lam):
    lam = [l for l in lam if l.imag >= -1e-9 * np.max(np.abs(lam))]
    return np.sort([abs(l) / (2 * np.pi) for l in lam])


@pytest.mark.parametrize("n", [3, 5])
def test_blade_eigenfrequencies_equal_an_independent_chain(capsys, n):
    d = model_json(capsys, "blade", "--preset", "paper", "--elements", str(n))
    p = {k: v["value"] for k, v in d["parameters"].items()}
    assert d["parameters"]["C1"]["unit"] == "m/N"  # compliance
    m = [p[f"I{i}"] for i in range(1, n + 1)]
    k = [1 / p[f"C{i}"] for i in range(1, n + 1)]
    c = [p[f"R{i}"] for i in range(1, n + 1)]
    lam, undamped = chain_poles(m, c, k)
    np.testing.assert_allclose(np.sort(d["eigenfrequencies_hz"]), freq_list(lam), rtol=1e-9)
    np.testing.assert_allclose(d["undamped_eigenfrequencies_hz"], undamped, rtol=1e-9)


def test_tower_eigenfrequency_equals_a_mass_spring(capsys):
    d = model_json(capsys, "tower", "--preset", "paper")
    p = {k: v["value"] for k, v in d["parameters"].items()}
    m = p["I_t"] * p["m_1"] ** 2
    k = p["m_2"] ** 2 / p["C_t"]
    c = p["R_t"] * p["m_2"] ** 2
    lam, undamped = chain_poles([m], [c], [k])
    np.testing.assert_allclose(d["eigenfrequencies_hz"], freq_list(lam), rtol=1e-9)
    np.testing.assert_allclose(d["undamped_eigenfrequencies_hz"], undamped, rtol=1e-9)
    assert d["damping_ratios"][0] == pytest.approx(c / (2 * np.sqrt(k * m)), rel=1e-9)


def test_set_overrides_and_changes_the_modes(capsys):
    base = model_json(capsys, "tower", "--preset", "paper")
    stiffer = model_json(capsys, "tower", "--preset", "paper", "--set",
                         f"C_t={base['parameters']['C_t']['value'] / 4}", "--set", "R_t=0")
    assert stiffer["parameters"]["R_t"]["value"] == 0.0
    # four times the stiffness, no damping: twice the undamped frequency
    assert stiffer["eigenfrequencies_hz"][0] == pytest.approx(
        2 * base["undamped_eigenfrequencies_hz"][0], rel=1e-9)
    assert stiffer["damping_ratios"][0] == pytest.approx(0.0, abs=1e-12)


def test_elements_sets_the_blade_size(capsys):
    d = model_json(capsys, "blade", "--preset", "paper", "--elements", "5")
    assert len(d["states"]) == 10 and d["inputs"] == ["v_root"] + [f"F{i}" for i in range(1, 6)]
    assert d["lagrange_residual"] == 0.0


def test_dot_file_is_written(tmp_path, capsys):
    path = tmp_path / "blade.dot"
    assert main(["model", "blade", "--elements", "2", "--dot", str(path)]) == 0
    text = path.read_text()
    assert text.startswith("digraph") and "I2" in text and "C1" in text


@pytest.mark.parametrize("argv,needle", [
    (["blade", "--set", "I1=-1750"], "I1"),
    (["blade", "--set", "I2=0"], "I2"),
    (["blade", "--set", "C3=-1e-9"], "C3"),
    (["drivetrain", "--set", "K_ls=0"], "K_ls"),
    (["drivetrain", "--set", "n_g=-857"], "n_g"),
    (["tower", "--set", "m_1=0"], "m_1"),
    (["tower", "--set", "R_t=-5"], "R_t"),
    (["tower", "--set", "K_t=1e9"], "K_t"),
    (["blade", "--set", "I1=heavy"], "I1"),
    (["blade", "--set", "I1"], "NAME=VALUE"),
    (["blade", "--elements", "0"], "--elements"),
])
def test_bad_input_is_one_clear_line_and_exit_2(capsys, argv, needle):
    rc = main(["model", *argv, "--json"])
    captured = capsys.readouterr()
    assert rc == 2
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "expected" in lines[0]
    assert "Traceback" not in captured.err


def test_missing_parameter_in_a_params_file(tmp_path, capsys):
    f = tmp_path / "tower.json"
    f.write_text(json.dumps({"I_t": 1.0e5, "C_t": 1e-6, "R_t": 10.0, "m_1": 1.0}))
    rc = main(["model", "tower", "--params", str(f), "--json"])
    err = capsys.readouterr().err
    assert rc == 2 and "m_2" in err and "Traceback" not in err
    f.write_text(json.dumps({"I_t": 1.0e5, "C_t": 1e-6, "R_t": 10.0, "m_1": 1.0, "m_2": 1.0}))
    assert main(["model", "tower", "--params", str(f), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["eigenfrequencies_hz"][0] == pytest.approx(
        np.sqrt(1e6 / 1e5) / (2 * np.pi), rel=1e-3)


# -- turbine presets and files (issue 11: `model` worked only for `paper`) ----------------------

@pytest.fixture(scope="module")
def iea15_file(tmp_path_factory):
    from windtwin.turbine import load, save

    return str(save(load("iea15mw"), tmp_path_factory.mktemp("model") / "iea15.yaml"))


@pytest.mark.parametrize("name", ["blade", "drivetrain", "tower", "turbine"])
@pytest.mark.parametrize("source", ["nrel5mw", "iea15mw", "FILE"])
def test_turbine_presets_give_the_reduced_parameters(capsys, name, source, iea15_file):
    """`--preset nrel5mw|iea15mw|FILE`: the parameters are the turbine's reduction (what the twin
    runs), the Lagrange check still holds, and the bond graph's own poles give the reduction's
    blade and tower frequencies (two computations: state-space eigenvalues of the bond graph
    against the reduction's chain and modal formulas)."""
    from windtwin.turbine import load
    from windtwin.turbine.reduction import reduce

    preset = iea15_file if source == "FILE" else source
    d = model_json(capsys, name, "--preset", preset)
    reduced = reduce(load(preset), n_elements=3)
    expected = {**reduced.blade, **reduced.drivetrain, **reduced.tower}
    assert {k: v["value"] for k, v in d["parameters"].items()} == {k: expected[k] for k in d["parameters"]}
    assert all(v["unit"] for v in d["parameters"].values())
    assert d["lagrange_residual"] == 0.0
    undamped = d["undamped_eigenfrequencies_hz"]
    if name == "blade":
        assert undamped[0] == pytest.approx(reduced.frequencies["blade_flap_1"]["reduced_hz"], rel=1e-9)
    if name == "tower":
        assert undamped[0] == pytest.approx(reduced.frequencies["tower_fa_1"]["reduced_hz"], rel=1e-9)
    if name == "drivetrain":   # free rotation without bearing friction: one pole at 0 Hz
        assert d["eigenfrequencies_hz"][0] == 0.0 and d["damping_ratios"][0] == 0.0


def test_unknown_turbine_preset_is_one_line(capsys):
    assert main(["model", "tower", "--preset", "vestas"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "--preset = 'vestas': expected paper (Table 5), a turbine preset (nrel5mw, iea15mw)" in err
