"""Offline runs of the twin against the payload digests main produced before the refactoring
of issue 8 (`tests/data/main_digests.json`, made with /tmp/baseline/short*.py at bb84686).

Each case rebuilds its configuration the way the baseline script did (the config file or the
embedded default, the recorded overrides merged in, no bag from the config), runs it with
`windtwin.cosim.runs.simulate` and compares the 'twin' digest (the six twin topics and
/clock). A change of any payload byte fails the case.

Main's aero unit was quasi-steady; dynamic inflow is on by default since issue 10 (docs/aero.md),
which changes the default's bytes by design. Every case therefore runs with
`aero: {dynamic_inflow: off, inflow: rotor_effective}` added (`QUASI_STEADY`), the
configuration main's bytes belong to. Main ran the paper's flap chain on every turbine; real
turbines run the modal structure by default since issue 10 (docs/structure.md), so every case
adds `structure: {model: chain}` (`MAIN_STRUCTURE`) too. main's bytes are the numpy kernel's: the cases pin it
(`WINDTWIN_KERNEL=numpy`), since the compiled default agrees with it to round-off only
(`windtwin.aero.compiled`, docs/performance.md).
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

import pytest
from numpy._core._multiarray_umath import __cpu_features__

from windtwin.bag.reader import payload_digest
from windtwin.cosim.config import load_config
from windtwin.cosim.plan import Plan
from windtwin.cosim.runs import simulate
from windtwin.cosim.wiring import ELEMENTS_IP, TWIN_WIRING

REPO = Path(__file__).resolve().parents[1]
DIGESTS = json.loads((REPO / "tests" / "data" / "main_digests.json").read_text())["short"]
TWIN_TOPICS = ["/wt1/" + t for t in ("wind/inflow", "aero/loads", "rotor/state", "drivetrain/state",
                                     "tower/state", "control/command")] + ["/clock"]
# aero/loads gained the in-plane element forces (`blade{b}_elem{i}_ip`) in issue 10, a layout
# change of that topic: the runs here publish main's layout of it (the table without those
# entries; nothing reads them), so every other byte is still compared with main's
MAIN_LAYOUT = replace(TWIN_WIRING, topics=tuple(
    replace(t, entries=tuple(e for e in t.entries if e.names != ELEMENTS_IP)) for t in TWIN_WIRING.topics))
QUASI_STEADY = {"aero": {"dynamic_inflow": "off", "inflow": "rotor_effective"}}   # main's aero model (module docstring)
MAIN_STRUCTURE = {"structure": {"model": "chain"}}   # main's structure (module docstring)
# issue 10: the DISCON adapter passes the hub wind speed (record 27, 0 on main) and the azimuth
# (record 60) to ROSCO, which changed the discon case's bytes by design: its digest was made
# again after that change (its entry says so under "regenerated")
# numpy's float64 sin, cos and exp run its AVX512_SKX (SVML) loops where the CPU has them and
# glibc's libm elsewhere, which round differently in the last place: main's digests ('twin') were
# made on an AVX-512 machine, 'twin_no_avx512' by the same code on one without (the file's _about).
# OpenBLAS's kernels matter as well: main's AVX-512 machine ran its SkylakeX kernels, which an
# AVX-512 AMD EPYC does not pick by itself (it takes the Haswell kernels, and gave neither
# digest on 2026-12-25); tests/conftest.py pins SkylakeX on every AVX-512 CPU
DIGEST_KEY = "twin" if __cpu_features__.get("AVX512_SKX") else "twin_no_avx512"
CASES = ["default_5s", "eog_rated_14s", "ntm_10min_8s", "static_8ms_3s", "paper_fixed_2s", "discon_8ms_3s",
         "elements5_step_3s"]


def _merge(base: dict, overrides: dict) -> None:
    """Merge as the baseline script did: a section is merged key by key unless the override
    names another `type`, in which case it replaces the section."""
    for key, value in overrides.items():
        same_type = (isinstance(value, dict) and isinstance(base.get(key), dict)
                     and value.get("type", base[key].get("type")) == base[key].get("type"))
        if same_type:
            _merge(base[key], value)
        else:
            base[key] = value


def _config(case: dict) -> dict:
    path = case.get("config_file")
    cfg = load_config(REPO / path if path else None).to_dict()
    _merge(cfg, case["overrides"])
    _merge(cfg, QUASI_STEADY)
    _merge(cfg, MAIN_STRUCTURE)
    cfg["outputs"]["bag"] = None
    return load_config(cfg)


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_offline_bag_is_byte_identical_to_main(name, tmp_path, monkeypatch):
    if DIGEST_KEY == "twin":     # main's digests need OpenBLAS's SkylakeX kernels (tests/conftest.py)
        assert os.environ.get("OPENBLAS_CORETYPE") == "SkylakeX", \
            f"OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE')!r}: expected 'SkylakeX' on an AVX-512 CPU"
    monkeypatch.setattr(Plan, "wiring_table", lambda self: MAIN_LAYOUT)
    monkeypatch.setenv("WINDTWIN_KERNEL", "numpy")
    case = DIGESTS[name]
    bag = tmp_path / f"{name}.mcap"
    simulate(_config(case), bag)
    assert payload_digest(bag, topics=TWIN_TOPICS) == case[DIGEST_KEY]
