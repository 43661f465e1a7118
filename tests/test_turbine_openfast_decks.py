"""Every OpenFAST deck of the rosco package's Examples/Test_Cases: onshore and fixed-bottom ones
import and run `steady`, floating and marine ones are refused with one line naming the switch.

Independent figures: the deck files themselves (TipRad, NumBl, GBRatio and the controller's
rated power, read here with a plain regular expression, not the importer), ElastoDyn's
hub-height rule, and the rotor performance tables ROSCO's toolbox computed with CCBlade for
four of the turbines (Cp_Ct_Cq.*.txt beside the decks).
"""

from __future__ import annotations

import math
import re
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import RectBivariateSpline

from windtwin.cli import main
from windtwin.errors import InputError
from windtwin.turbine import load, save
from windtwin.turbine.openfast import import_openfast
from windtwin.turbine.turbinefile import to_dict

CASES = Path(sysconfig.get_paths()["purelib"]) / "Examples" / "Test_Cases"
DECKS = sorted(CASES.rglob("*.fst")) if CASES.is_dir() else []
pytestmark = pytest.mark.skipif(not DECKS, reason="rosco package data not installed")


def _value(path: Path, label: str) -> str:
    """The value in front of `label` in an OpenFAST file (the first match after the two
    header lines), read without the importer."""
    for line in path.read_text().splitlines()[2:]:
        tokens = line.split()
        if len(tokens) >= 2 and tokens[1] == label:
            return tokens[0].strip('"')
    raise KeyError(label)


def _floating_or_marine(fst: Path) -> list[str]:
    """The switches that make a deck one the twin does not model, read from the .fst."""
    found = []
    for label in ("CompMooring", "MHK"):
        try:
            if _value(fst, label) != "0":
                found.append(label)
        except KeyError:
            continue
    return found


SUPPORTED = [d for d in DECKS if not _floating_or_marine(d)]
REFUSED = [d for d in DECKS if _floating_or_marine(d)]
# ROSCO toolbox rotor tables (CCBlade): deck -> Cp_Ct_Cq file, relative to Test_Cases
CP_TABLES = {"NREL-5MW": "NREL-5MW/Cp_Ct_Cq.NREL5MW.txt",
             "NREL-2p8-127": "NREL_2p8_127/NREL-2p8-127_Cp_Ct_Cq.txt",
             "IEA-15-240-RWT-Monopile": "IEA-15-240-RWT/IEA-15-240-RWT/Cp_Ct_Cq.IEA15MW.txt"}


def _ids(decks):
    return [d.stem for d in decks]


def test_the_package_holds_the_decks_the_issue_names():
    names = {d.stem for d in SUPPORTED}
    assert {"NREL-5MW", "IEA-15-240-RWT-Monopile", "BAR_10", "NREL-2p8-127"} <= names
    assert "IEA-15-240-RWT-UMaineSemi" in {d.stem for d in REFUSED}


def _rated_power(fst: Path) -> float:
    servo = (fst.parent / _value(fst, "ServoFile")).resolve()
    infile = (servo.parent / _value(servo, "DLL_InFile")).resolve()
    text = infile.read_text()
    rosco = re.search(r"^\s*(\S+)\s+!\s*VS_RtPwr\b", text, re.M)
    if rosco:
        return float(rosco.group(1))
    dtu = re.search(r"^\s*constant\s+1\s+(\S+)", text, re.M)  # DTU controller: rated power, kW
    return 1e3 * float(dtu.group(1))


@pytest.mark.parametrize("fst", SUPPORTED, ids=_ids(SUPPORTED))
def test_deck_imports_with_its_own_figures(fst, tmp_path):
    turbine = import_openfast(fst)
    ed = (fst.parent / _value(fst, "EDFile")).resolve()
    assert turbine.n_blades == int(_value(ed, "NumBl"))
    assert turbine.tip_radius == float(_value(ed, "TipRad"))
    assert turbine.drivetrain.gearbox_ratio == float(_value(ed, "GBRatio"))
    tilt = math.radians(float(_value(ed, "ShftTilt")))
    hub = float(_value(ed, "TowerHt")) + float(_value(ed, "Twr2Shft")) + float(_value(ed, "OverHang")) * math.sin(tilt)
    assert turbine.hub_height == pytest.approx(hub, rel=1e-12)
    tower_length = float(_value(ed, "TowerHt")) - float(_value(ed, "TowerBsHt"))
    assert turbine.tower.height[-1] == pytest.approx(tower_length, rel=1e-9)
    assert turbine.operation.rated_power == pytest.approx(_rated_power(fst))
    assert len(set(turbine.blade_aero.airfoil)) >= 2 and set(turbine.blade_aero.airfoil) <= set(turbine.airfoils)
    path = save(turbine, tmp_path / "t.yaml")
    assert to_dict(load(path)) == to_dict(turbine)


@pytest.mark.parametrize("fst", REFUSED, ids=_ids(REFUSED))
def test_floating_or_marine_deck_is_refused_in_one_line(fst, tmp_path, capsys):
    assert main(["import", "openfast", str(fst), "--out", str(tmp_path / "t.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert any(f"{switch} = " in err for switch in _floating_or_marine(fst))
    assert "onshore and fixed-bottom" in err
    assert not (tmp_path / "t.yaml").exists()


def test_the_5mw_deck_gives_the_committed_preset():
    """The parser rewrite reads the NREL-5MW deck to the numbers the preset was built from."""
    fst = next(d for d in DECKS if d.stem == "NREL-5MW")
    imported = to_dict(import_openfast(fst, name="nrel5mw", rated_wind=11.4))
    preset = to_dict(load("nrel5mw"))
    for key in ("source", "published_frequencies"):  # set by presets/build.py
        imported.pop(key), preset.pop(key)
    assert imported == preset


@pytest.mark.slow
@pytest.mark.parametrize("fst", SUPPORTED, ids=_ids(SUPPORTED))
def test_steady_on_every_imported_deck(fst, tmp_path):
    """`windtwin steady --turbine FILE --wind 8`: a converged point below rated, with a
    power coefficient near ROSCO's CCBlade table where the package has one."""
    from windtwin.cosim.config import load_config
    from windtwin.cosim.steady import steady_row
    from windtwin.cosim.twin import build_plant, trim_plant

    path = save(import_openfast(fst), tmp_path / f"{fst.stem}.yaml")
    turbine = load(path)
    plant = build_plant(load_config({"turbine": str(path)}))
    row = steady_row(plant, 8.0, trim_plant(plant, 8.0))
    assert row["converged"] and row["region"] == "below rated"
    assert 0.0 < row["power_kw"] * 1e3 < turbine.operation.rated_power
    rpm = 30.0 / math.pi
    assert turbine.operation.min_rotor_speed * rpm * 0.999 <= row["rotor_speed_rpm"]
    assert row["rotor_speed_rpm"] <= turbine.operation.rated_rotor_speed * rpm * 1.001
    assert 0.3 < row["cp"] < 16 / 27
    if fst.stem in CP_TABLES:
        rows = [line for line in (CASES / CP_TABLES[fst.stem]).read_text().splitlines()
                if line.strip() and not line.startswith("#")]
        pitch, tsr = (np.array(rows[i].split(), float) for i in (0, 1))
        cp = np.array([r.split() for r in rows[3:3 + tsr.size]], float)
        table = float(RectBivariateSpline(tsr, pitch, cp)(row["tsr"], row["pitch_deg"])[0, 0])
        # measured: NREL-5MW +2.9 %, NREL-2p8-127 +0.6 %, IEA-15 monopile +3.5 % (flexible
        # blades, no prebend or sweep in the twin's BEM)
        assert row["cp"] == pytest.approx(table, rel=0.05)


@pytest.mark.slow
def test_a_fixed_bottom_deck_simulates(tmp_path, capsys):
    """`windtwin simulate` on the IEA-15 monopile deck's turbine, 1 s at 8 m/s from the trim:
    the rotor stays at the trimmed speed."""
    from windtwin.outputs.channels import read_channels

    fst = next(d for d in DECKS if d.stem == "IEA-15-240-RWT-Monopile")
    path = save(import_openfast(fst), tmp_path / "iea15_monopile.yaml")
    config = tmp_path / "run.yaml"
    config.write_text(f"turbine: {path}\nduration_s: 1.0\nwind:\n  type: steady\n  speed: 8.0\n")
    bag = tmp_path / "run.mcap"
    assert main(["simulate", "--config", str(config), "--out", str(bag), "--quiet"]) == 0
    speed = read_channels(bag).column("RotSpeed")
    assert np.all(np.isfinite(speed)) and np.ptp(speed) < 1e-3 * speed[0]


def test_missing_rated_power_names_the_option(tmp_path):
    """A deck whose controller input gives no rated power asks for --rated-power."""
    import shutil

    src = next(d for d in DECKS if d.stem == "NREL-5MW").parent
    deck = tmp_path / "deck"
    shutil.copytree(src, deck)
    discon = deck / "DISCON.IN"
    discon.write_text(re.sub(r"\bVS_RtPwr\b", "VS_Renamed", discon.read_text()))
    with pytest.raises(InputError, match="--rated-power"):
        import_openfast(deck / "NREL-5MW.fst")
    assert import_openfast(deck / "NREL-5MW.fst", rated_power=5e6).operation.rated_power == 5e6
