"""The modal structure in the co-simulation (structure.model: modal) against OpenFAST v5.0.0.

One 60 s run of the NREL 5-MW in steady 8 m/s wind with the baseline torque law and pitch 0
(the controller the reference run used: tests/data/openfast_nrel5mw/SOURCE.md) is compared,
mean over its last 30 s, with OpenFAST's steady_8_baseline_vs.tsv over 60-120 s: tip
out-of-plane deflection and tower-top fore-aft displacement within 10 %, the shaft force
RotThrust within 10 %. The 1P of the in-plane root moment (gravity on the rotating blade) is
checked against the blade's weight times its centre of mass radius from the turbine's mass
distribution (independent of the modal reduction), and the 1P of the in-plane tip deflection
against OpenFAST's. Then: every bond of MODAL_WIRING audited, the offline run deterministic,
and the OpenFAST channels of a modal bag equal to the units' outputs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.plan import make_plan

pytestmark = pytest.mark.slow

OPENFAST = Path(__file__).parent / "data" / "openfast_nrel5mw" / "steady_8_baseline_vs.tsv"
MODAL_8MS = {"structure": {"model": "modal"}, "wind": {"type": "steady", "speed": 8.0},
             "controller": {"type": "static"}, "duration_s": 60.0, "rate_hz": 100.0}


def openfast_columns() -> dict[str, np.ndarray]:
    names = OPENFAST.read_text().splitlines()[0].split("\t")
    values = np.loadtxt(OPENFAST, skiprows=2)
    return {name: values[:, k] for k, name in enumerate(names)}


def one_p(azimuth: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Mean and 1P amplitude of y by least squares on 1, cos, sin of the azimuth and of 3 x it."""
    X = np.column_stack([np.ones_like(azimuth), np.cos(azimuth), np.sin(azimuth), np.cos(3 * azimuth),
                         np.sin(3 * azimuth)])
    c = np.linalg.lstsq(X, y, rcond=None)[0]
    return float(c[0]), float(math.hypot(c[1], c[2]))


@pytest.fixture(scope="module")
def plan():
    return make_plan(load_config(MODAL_8MS))


@pytest.fixture(scope="module")
def run(plan):
    return Master(plan.twin()).run(plan.n_steps)


@pytest.fixture(scope="module")
def openfast():
    data = openfast_columns()
    keep = data["Time"] >= 60.0
    return {k: v[keep] for k, v in data.items()}


def last_half(run, node, port, index=0):
    keep = run.t >= run.t[-1] / 2
    return run.outputs[node][port][keep, index]


@pytest.mark.parametrize("ours, theirs", [(("rotor", "OoPDefl"), "OoPDefl1"), (("tower", "TTDspFA"), "TTDspFA")])
def test_steady_8_deflections_within_10_percent_of_openfast(run, openfast, ours, theirs):
    twin, reference = float(np.mean(last_half(run, *ours))), float(np.mean(openfast[theirs]))
    assert abs(twin / reference - 1) < 0.10, (twin, reference)


def test_steady_8_shaft_force_is_thrust_plus_the_rotor_weight_along_the_tilted_shaft(run, openfast, plan):
    shaft = float(np.mean(last_half(run, "rotor", "RotThrust")))
    aero = float(np.mean(last_half(run, "aero", "thrust")))
    assert abs(shaft * 1e-3 / np.mean(openfast["RotThrust"]) - 1) < 0.10
    turbine = plan.plant.turbine
    blades = turbine.n_blades * np.trapezoid(turbine.blade_structure.mass, turbine.blade_structure.span)
    weight = (blades + turbine.hub_mass) * 9.80665 * math.sin(abs(turbine.shaft_tilt))
    assert abs((shaft - aero) / weight - 1) < 0.10, (shaft - aero, weight)


def test_in_plane_root_moment_1p_is_the_blade_weight_times_its_centre_of_mass(run, plan):
    turbine = plan.plant.turbine
    blade = turbine.blade_structure
    first_moment = np.trapezoid(blade.mass * blade.span, blade.span)  # about the root, kg m
    estimate = 9.80665 * math.cos(turbine.shaft_tilt) * first_moment
    _, amplitude = one_p(last_half(run, "drivetrain", "rotor_angle"), last_half(run, "rotor", "RootMxc"))
    assert abs(amplitude / estimate - 1) < 0.05, (amplitude, estimate)


def test_in_plane_tip_deflection_1p_within_10_percent_of_openfast(run, openfast):
    _, twin = one_p(last_half(run, "drivetrain", "rotor_angle"), last_half(run, "rotor", "IPDefl"))
    _, reference = one_p(np.radians(openfast["Azimuth"]), openfast["IPDefl1"])
    assert abs(twin / reference - 1) < 0.10, (twin, reference)


def test_every_bond_of_the_modal_wiring_is_audited(run):
    from windtwin.cosim.wiring import MODAL_WIRING

    assert set(run.audits) == {b.name for b in MODAL_WIRING.bonds}
    assert all(math.isfinite(a.energy_residual) for a in run.audits.values())


def test_offline_modal_run_is_deterministic(plan):
    outputs = []
    for _ in range(2):
        result = Master(plan.twin()).run(200)
        outputs.append({f"{n}.{p}": v.tobytes() for n, ports in result.outputs.items() for p, v in ports.items()})
    assert outputs[0] == outputs[1]


def test_openfast_channels_of_a_modal_bag_are_the_units_outputs(plan, tmp_path):
    from windtwin.bag.writer import BagWriter
    from windtwin.outputs.channels import read_channels

    bag = tmp_path / "modal.mcap"
    with BagWriter(bag) as writer:
        result = Master(plan.twin()).run(50, writer=writer)
    channels = read_channels(bag)
    expected = {"OoPDefl1": (("rotor", "OoPDefl", 0), 1.0), "IPDefl2": (("rotor", "IPDefl", 1), 1.0),
                "RootMyc1": (("rotor", "RootMyc", 0), 1e-3), "RootMxc3": (("rotor", "RootMxc", 2), 1e-3),
                "RotThrust": (("rotor", "RotThrust", 0), 1e-3), "TTDspFA": (("tower", "TTDspFA", 0), 1.0),
                "TTDspSS": (("tower", "TTDspSS", 0), 1.0), "TwrBsMyt": (("tower", "TwrBsMyt", 0), 1e-3),
                "TwrBsMxt": (("tower", "TwrBsMxt", 0), 1e-3)}
    for name, ((node, port, index), scale) in expected.items():
        column = channels.column(name)
        assert column[-1] == pytest.approx(result.outputs[node][port][-1, index] * scale, rel=1e-12), name
    assert {"RootFxc1", "YawBrFxp"} <= set(channels.missing)  # the chain's own entries


def test_steady_json_of_the_modal_structure_carries_openfast_channels(capsys):
    import json

    from test_cli_conventions import check_scheme, keys_of

    from windtwin.cli import main
    from windtwin.outputs.channels import CHANNELS_BY_NAME

    assert main(["steady", "--wind", "8", "--structure", "modal", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    check_scheme(keys_of(row))
    channels = row["openfast"]
    assert {"OoPDefl1", "IPDefl1", "RootMyc1", "RootMxc1", "RotThrust", "TTDspFA", "TTDspSS", "TwrBsMyt",
            "TwrBsMxt"} <= set(channels) <= set(CHANNELS_BY_NAME)
    assert row["blade_tip_flap_m"] == pytest.approx(np.mean([channels[f"OoPDefl{b}"] for b in (1, 2, 3)]))
    assert row["tower_top_fa_m"] == channels["TTDspFA"]
    # the shaft force is the aerodynamic thrust plus the rotor weight along the shaft (kN)
    assert 60.0 < channels["RotThrust"] - row["thrust_kn"] < 130.0


def test_docs_topic_table_of_the_chain_twin_is_the_wiring_s():
    """README.md has the default's (modal) table (tests/test_cosim_wiring.py); docs/structure.md
    has the paper's chain's."""
    import re

    from windtwin.cosim.plan import cached_plan
    from windtwin.cosim.wiring import TWIN_WIRING, topic_table_markdown

    text = (Path(__file__).parents[1] / "docs" / "structure.md").read_text()
    block = re.search(r"<!-- chain-wiring-table[^\n]*-->\n(.*?)\n<!-- /chain-wiring-table -->", text, re.S)
    assert block, "docs/structure.md lost its <!-- chain-wiring-table --> markers"
    twin = cached_plan({"duration_s": 1.0, "structure": {"model": "chain"}}).twin()
    assert block.group(1) == topic_table_markdown(TWIN_WIRING, twin.units)


def test_tower_unit_free_decay_has_elastodyn_s_still_air_damping(plan):
    """The tower unit alone (rigid rotor-nacelle on top), released from a fore-aft offset with
    its load held: logarithmic decrement 0.35-0.55 % of critical (OpenFAST's still-air decays,
    SOURCE.md), at the isolated mode's frequency (the integration keeps it)."""
    from windtwin.cosim.modal_units import ModalTowerUnit

    tower = ModalTowerUnit.from_spec(plan.specs["tower"])
    q = tower.model.states.index("q_K_fa_1")
    start = tower.model.x.copy()
    tower.model.x[q] += 0.2
    h_ns = plan.step_ns
    history = []
    for k in range(6000):
        tower.do_step(k * h_ns, h_ns, tower.held)
        history.append(tower.model.x[q] - start[q])
    y = np.array(history)
    peaks = [k for k in range(1, len(y) - 1) if y[k] > y[k - 1] and y[k] >= y[k + 1] and y[k] > 0]
    periods = np.diff(peaks) * h_ns * 1e-9
    frequency = 1.0 / np.mean(periods)
    decrement = math.log(y[peaks[0]] / y[peaks[-1]]) / (len(peaks) - 1)
    zeta = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
    assert 0.0035 <= zeta <= 0.0055, zeta
    expected = plan.specs["tower"]["parameters"]["frequency_tower_fa_1_hz"]
    assert abs(frequency / expected - 1) < 0.01, (frequency, expected)


def test_modal_structure_refuses_a_coupling_rate_below_100_hz():
    from windtwin.errors import InputError

    with pytest.raises(InputError) as info:
        make_plan(load_config(dict(MODAL_8MS, rate_hz=50.0)))
    assert info.value.field == "rate_hz" and "modal" in info.value.expected


def test_rotor_drivetrain_torque_oscillation_does_not_grow(run):
    """The 3.8 Hz mode of the edge modes and the drivetrain across the rotor-drivetrain bond
    decays at 100 Hz with the rotor's inputs extrapolated (it grew with them held)."""
    torque = run.outputs["rotor"]["hub_torque"][:, 0]
    early = torque[(run.t >= 5) & (run.t < 15)].std()
    late = torque[run.t >= 50].std()
    assert late < early


def test_holding_the_rotor_s_inputs_at_100_hz_lets_the_edge_drivetrain_mode_grow(plan, monkeypatch):
    """The same run with the rotor's inputs held over the step (no extrapolation): the 3.8 Hz
    oscillation of the shaft torque grows, which is why the rotor extrapolates."""
    from windtwin.linear.modulated import ModulatedLinear

    step_at = ModulatedLinear.step_at
    monkeypatch.setattr(ModulatedLinear, "step_at",
                        lambda self, psi, pitch, omega, u, du=None: step_at(self, psi, pitch, omega, u))
    run = Master(plan.twin()).run(4000)
    torque = run.outputs["rotor"]["hub_torque"][:, 0]
    early = torque[(run.t >= 5) & (run.t < 15)].std()
    late = torque[run.t >= 30].std()
    assert late > 1.5 * early


def test_modal_wiring_keeps_every_chain_row_off_the_structure():
    """MODAL_WIRING is TWIN_WIRING with the structure's rows written anew: whatever else the
    chain's table connects (wind, controller, aero inputs) the modal twin connects too."""
    from windtwin.cosim.wiring import MODAL_WIRING, TWIN_WIRING

    structure = {"rotor", "tower"}
    for c in TWIN_WIRING.connections:
        if not ({c.source[0], c.target[0]} & structure) and c.source != ("aero", "rotor_torque"):
            assert c in MODAL_WIRING.connections, c
    modal_aero = MODAL_WIRING.topic_of("aero").entries
    assert all(group in modal_aero for group in TWIN_WIRING.topic_of("aero").entries)
