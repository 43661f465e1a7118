"""Hostile or broken windIO and OpenFAST files: one InputError line (field, shortened value,
what was expected), exit status 2, never a traceback; and the spellings OpenFAST v3-v5 accept
are read alike."""

from __future__ import annotations

import copy
import os
import shutil
import sysconfig
from pathlib import Path

import pytest
import yaml

from windtwin.cli import main
from windtwin.turbine.openfast import import_openfast
from windtwin.turbine.turbinefile import to_dict
from windtwin.yamlio import load_yaml

SITE = Path(sysconfig.get_paths()["purelib"])
DECK = SITE / "Examples" / "Test_Cases" / "NREL-5MW"
IEA15 = SITE / "windIO" / "examples" / "turbine" / "IEA-15-240-RWT.yaml"
needs_deck = pytest.mark.skipif(not DECK.is_dir(), reason="rosco package data not installed")
needs_windio = pytest.mark.skipif(not IEA15.exists(), reason="windio package data not installed")
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _refused(capsys, argv: list[str]) -> str:
    """Run the command line; it must exit 2 with exactly one error line."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err and err.startswith(f"windtwin {argv[0]}: error: ")
    return err


# -- windIO ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def iea15():
    return load_yaml(IEA15)


def _windio(tmp_path, capsys, text: str | bytes | None = None, data=None) -> str:
    path = tmp_path / "turbine.yaml"
    if data is not None:
        path.write_text(yaml.dump(data, Dumper=_DUMPER))
    elif isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return _refused(capsys, ["import", "windio", str(path), "--out", str(tmp_path / "out.yaml")])


def _used_polar(data) -> dict:
    """The first re_set of an airfoil the IEA-15 blade uses."""
    used = {p["name"] for p in data["components"]["blade"]["outer_shape"]["airfoils"]}
    airfoil = next(a for a in data["airfoils"] if a["name"] in used and a["name"] != "circular")
    return airfoil["name"], airfoil["polars"][0]["re_sets"][0]


def test_windio_empty_file(tmp_path, capsys):
    err = _windio(tmp_path, capsys, "")
    assert "windio file = 'an empty file'" in err and "expected a YAML mapping" in err


def test_windio_yaml_list(tmp_path, capsys):
    err = _windio(tmp_path, capsys, "- assembly\n- components\n")
    assert "'a YAML list'" in err and "expected a YAML mapping" in err


def test_windio_random_bytes(tmp_path, capsys):
    blob = b"\xc0\xff" + os.urandom(4096)
    err = _windio(tmp_path, capsys, blob)
    assert "expected UTF-8 text" in err


@needs_windio
def test_windio_short_cl_array(tmp_path, capsys, iea15):
    data = copy.deepcopy(iea15)
    name, re_set = _used_polar(data)
    n = len(re_set["cl"]["grid"])
    re_set["cl"]["values"] = re_set["cl"]["values"][:-3]
    err = _windio(tmp_path, capsys, data=data)
    assert f"airfoils.{name}.polars[0].re_sets[0].cl.values = '{n - 3} values'" in err
    assert f"expected {n}, as many as its grid" in err


@needs_windio
def test_windio_blade_count_as_a_word(tmp_path, capsys, iea15):
    data = copy.deepcopy(iea15)
    data["assembly"]["number_of_blades"] = "three"
    err = _windio(tmp_path, capsys, data=data)
    assert "assembly.number_of_blades = 'three': expected a whole number >= 1" in err


@needs_windio
def test_windio_non_monotonic_polar_is_refused_not_repaired(tmp_path, capsys, iea15):
    """Today's importer dropped the out-of-order point silently; now the file is refused."""
    data = copy.deepcopy(iea15)
    name, re_set = _used_polar(data)
    grid = re_set["cl"]["grid"]
    grid[40], grid[41] = grid[41], grid[40]
    err = _windio(tmp_path, capsys, data=data)
    assert f"airfoils.{name}.polars[0].re_sets[0].cl.grid[41]" in err and "strictly increasing" in err


@needs_windio
def test_windio_nan_and_missing_entries(tmp_path, capsys, iea15):
    data = copy.deepcopy(iea15)
    data["assembly"]["hub_height"] = float("nan")
    assert "assembly.hub_height = nan: expected a finite number" in _windio(tmp_path, capsys, data=data)
    data = copy.deepcopy(iea15)
    del data["components"]["tower"]
    assert "components.tower: expected this windIO entry to be present" in _windio(tmp_path, capsys, data=data)
    data = copy.deepcopy(iea15)
    data["components"]["blade"]["outer_shape"]["chord"]["values"][3] = "wide"
    err = _windio(tmp_path, capsys, data=data)
    assert "components.blade.outer_shape.chord.values[3] = 'wide': expected a finite number" in err


@needs_windio
def test_windio_huge_value_is_shortened(tmp_path, capsys, iea15):
    data = copy.deepcopy(iea15)
    data["components"]["hub"]["diameter"] = list(range(100000))
    err = _windio(tmp_path, capsys, data=data)
    assert "components.hub.diameter" in err and len(err) < 400


# -- OpenFAST --------------------------------------------------------------------------------

@pytest.fixture
def deck(tmp_path) -> Path:
    """A copy of the rosco package's NREL-5MW deck folder (the .fst inside)."""
    target = tmp_path / "NREL-5MW"
    shutil.copytree(DECK, target)
    return target / "NREL-5MW.fst"


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def _import(deck: Path, capsys) -> str:
    return _refused(capsys, ["import", "openfast", str(deck), "--out", str(deck.parent / "out.yaml")])


@needs_deck
def test_openfast_empty_and_random_decks(deck, capsys):
    deck.write_text("")
    assert "expected an OpenFAST input file (it holds no value lines)" in _import(deck, capsys)
    deck.write_bytes(b"\x89PNG" + os.urandom(4096))
    assert "expected UTF-8 text" in _import(deck, capsys)


@needs_deck
def test_openfast_missing_referenced_file(deck, capsys):
    (deck.parent / "NRELOffshrBsline5MW_Blade.dat").unlink()
    err = _import(deck, capsys)
    assert "NRELOffshrBsline5MW_Onshore_ElastoDyn.dat, line" in err
    assert "BldFile(1) = 'NRELOffshrBsline5MW_Blade.dat': expected an existing file (not found:" in err


@needs_deck
def test_openfast_missing_airfoil_file(deck, capsys):
    (deck.parent / "Airfoils" / "DU25_A17.dat").unlink()
    err = _import(deck, capsys)
    assert "AFNames[6] = 'Airfoils/DU25_A17.dat': expected an existing file" in err


@needs_deck
def test_openfast_nan_value_and_nan_table_row(deck, capsys):
    ed = deck.parent / "NRELOffshrBsline5MW_Onshore_ElastoDyn.dat"
    original = ed.read_text()
    _edit(ed, "         63   TipRad", "        NaN   TipRad")
    err = _import(deck, capsys)
    assert "TipRad = 'NaN': expected a finite number" in err and "ElastoDyn.dat, line 46" in err
    ed.write_text(original)
    blade = deck.parent / "NRELOffshrBsline5MW_Blade.dat"
    lines = blade.read_text().splitlines()
    row = next(i for i, line in enumerate(lines) if line.strip().startswith("3.577000000000000E-02"))
    lines[row] = lines[row].replace("3.577000000000000E-02", "nan", 1)
    blade.write_text("\n".join(lines) + "\n")
    err = _import(deck, capsys)
    assert "NBlInpSt table row 4" in err and "finite numbers" in err and f"Blade.dat, line {row + 1}" in err


@needs_deck
def test_openfast_blade_count_as_a_word(deck, capsys):
    ed = deck.parent / "NRELOffshrBsline5MW_Onshore_ElastoDyn.dat"
    _edit(ed, "          3   NumBl", "      three   NumBl")
    assert "NumBl = 'three': expected an integer" in _import(deck, capsys)


@needs_deck
def test_openfast_switch_to_a_floating_platform(deck, capsys):
    _edit(deck, "          0   CompMooring", "          3   CompMooring")
    err = _import(deck, capsys)
    assert "CompMooring = 3: expected 0 (no mooring)" in err and "MoorDyn" in err


@needs_deck
def test_openfast_v4_spellings_read_like_v3(deck):
    """ElastoDyn v4/v5 write BldFile1, BldFlDmp1, TwrFADmp1, PreCone1 where v3 wrote
    BldFile(1)...; labels are not case-sensitive; the title line never holds values."""
    reference = to_dict(import_openfast(deck, name="x"))
    folder = deck.parent
    ed = folder / "NRELOffshrBsline5MW_Onshore_ElastoDyn.dat"
    for old, new in (("BldFile(1)", "BldFile1"), ("PreCone(1)", "PRECONE1"), ("TipRad", "tiprad")):
        _edit(ed, old, new)
    _edit(folder / "NRELOffshrBsline5MW_Blade.dat", "BldFlDmp(1)", "BldFlDmp1")
    _edit(folder / "NRELOffshrBsline5MW_Onshore_ElastoDyn_Tower.dat", "TwrFADmp(1)", "TwrFADmp1")
    _edit(folder / "NRELOffshrBsline5MW_Onshore_AeroDyn15.dat", "ADBlFile(1)", "ADBlFile1")
    lines = deck.read_text().splitlines()
    title = "2 MHK  Floating MHK turbine (a title, not a value line)"
    # a v3 .fst has no MHK line; its Patm description still says "MHK turbine"
    body = [line for line in lines[2:] if line.split()[1:2] != ["MHK"]]
    assert len(body) == len(lines) - 3 and any("MHK turbine" in line for line in body)
    deck.write_text("\n".join([lines[0], title] + body) + "\n")
    assert to_dict(import_openfast(deck, name="x")) == reference
