"""The model report in the core (windtwin.models.report) and the `windtwin model` command on it.

The JSON files in tests/data/model_json are `windtwin model tower --preset paper --json` and
`windtwin model drivetrain --preset paper --set K_ls=1e9 --json` as printed on main (commit
6c234f1) before the report moved out of windtwin.cli.model: the command must still print
the same object, key for key, in the same order.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from windtwin.cli import main
from windtwin.cli.model import parse_overrides
from windtwin.errors import InputError
from windtwin.models.report import OVERRIDE_NOTE, model_report

GOLDEN = Path(__file__).parent / "data" / "model_json"


def assert_same_json(got, want, where="$", scale=0.0):
    """Equal structure, key order, strings and booleans; floats to 1e-12 relative, a float of a
    list of numbers relative to the list's largest (eigenvalues come from LAPACK to within the
    matrix's norm, not their own size: a 0.001 Hz rigid-body mode beside structural ones moved
    3e-11 of itself between two CPUs' OpenBLAS kernels)."""
    assert type(got) is type(want), where
    if isinstance(want, dict):
        assert list(got) == list(want), where
        for key in want:
            assert_same_json(got[key], want[key], f"{where}.{key}")
    elif isinstance(want, list):
        assert len(got) == len(want), where
        numbers = [abs(w) for w in want if isinstance(w, float)]
        for i, (g, w) in enumerate(zip(got, want)):
            assert_same_json(g, w, f"{where}[{i}]", max(numbers, default=0.0))
    elif isinstance(want, float):
        assert math.isclose(got, want, rel_tol=1e-12, abs_tol=max(1e-12 * scale, 1e-300)), (where, got, want)
    else:
        assert got == want, where


@pytest.mark.parametrize("golden,argv", [
    ("tower.json", ["tower", "--preset", "paper"]),
    ("drivetrain_K_ls_1e9.json", ["drivetrain", "--preset", "paper", "--set", "K_ls=1e9"]),
])
def test_model_json_is_what_main_printed(capsys, golden, argv):
    assert main(["model", *argv, "--json"]) == 0
    printed = capsys.readouterr().out
    want = json.loads((GOLDEN / golden).read_text())
    assert_same_json(json.loads(printed), want)
    # the command prints the core's report as it is
    name, *_ = argv
    overrides = {"K_ls": 1e9} if "--set" in argv else None
    assert json.loads(printed) == json.loads(json.dumps(model_report(name, "paper", overrides=overrides)))


def test_overrides_from_python_are_numbers_or_text():
    by_number = model_report("tower", overrides={"R_t": 0.0})
    by_text = model_report("tower", overrides={"R_t": " 0 "})
    assert by_number["parameters"]["R_t"] == {**by_text["parameters"]["R_t"], "value": 0.0}
    assert by_number["parameters"]["R_t"]["note"] == OVERRIDE_NOTE
    assert by_number["damping_ratios"][0] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(InputError, match="--set K_ls.*tower parameters"):
        model_report("tower", overrides={"K_ls": 1e9})
    with pytest.raises(InputError, match="--elements"):
        model_report("blade", n_elements=True)


def test_set_items_are_parsed_by_the_command_line():
    assert parse_overrides(["K_ls = 1e9", "n_g=97", "K_ls=2e9"]) == {"K_ls": "2e9", "n_g": "97"}
    with pytest.raises(InputError, match="NAME=VALUE"):
        parse_overrides(["K_ls"])
