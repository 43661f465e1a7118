"""The large rotors: the committed IEA-15 configuration runs (its controller tuning used to
fail, see windtwin.control.tuning), and the IEA-22-280-RWT of the windio package imports and
runs `steady` below and above rated; a windIO file or an OpenFAST deck handed to a run instead
of a turbine file says how to convert it."""

from __future__ import annotations

import json
import math
import sysconfig
from pathlib import Path

import pytest

from windtwin.cli import main
from windtwin.errors import InputError
from windtwin.turbine import load, save

REPO = Path(__file__).resolve().parents[1]
IEA22 = Path(sysconfig.get_paths()["purelib"]) / "windIO" / "examples" / "turbine" / "IEA-22-280-RWT.yaml"
needs_iea22 = pytest.mark.skipif(not IEA22.exists(), reason="windio package data not installed")


@pytest.mark.slow
def test_committed_iea15_config_simulates(tmp_path, capsys):
    bag = tmp_path / "iea15.mcap"
    assert main(["simulate", "--config", str(REPO / "configs" / "iea15mw_steady.yaml"), "--duration", "1",
                 "--out", str(bag), "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 100 and bag.exists()


@pytest.fixture(scope="module")
def iea22_file(tmp_path_factory):
    from windtwin.turbine.windio import import_windio

    return save(import_windio(IEA22), tmp_path_factory.mktemp("iea22") / "iea22.yaml")


@needs_iea22
def test_iea22_imports_with_the_size_its_assembly_states(iea22_file):
    """The blade geometry gives the rotor diameter the file's assembly section states (284 m),
    22 MW, 3 blades, direct drive, the hub height 170 m."""
    from windtwin.yamlio import load_yaml

    assembly = load_yaml(IEA22)["assembly"]
    t = load(iea22_file)
    assert t.n_blades == assembly["number_of_blades"] == 3 and t.drivetrain.gearbox_ratio == 1.0
    assert 2 * t.tip_radius * math.cos(t.precone) == pytest.approx(assembly["rotor_diameter"], rel=0.01)
    assert t.operation.rated_power == assembly["rated_power"] == 22e6
    assert t.hub_height == assembly["hub_height"]


@pytest.mark.slow
@needs_iea22
@pytest.mark.parametrize("wind, region", [(8.0, "below rated"), (14.0, "above rated")])
def test_iea22_steady(iea22_file, wind, region, capsys):
    assert main(["steady", "--turbine", str(iea22_file), "--wind", str(wind), "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row["converged"] and row["region"] == region
    if region == "above rated":
        assert row["power_kw"] == pytest.approx(22e3, rel=1e-6) and row["pitch_deg"] > 2.0
    else:
        assert 0.4 < row["cp"] < 16 / 27 and row["pitch_deg"] == 0.0


@needs_iea22
def test_a_windio_file_or_a_deck_given_as_turbine_says_how_to_convert(tmp_path):
    with pytest.raises(InputError, match="this is a windIO file: convert it first, windtwin import windio"):
        load(IEA22)
    deck = tmp_path / "x.fst"
    deck.write_text("dummy\n")
    with pytest.raises(InputError, match="this is an OpenFAST deck: convert it first, windtwin import openfast"):
        load(deck)
