"""The offline master on the NREL 5-MW: trimmed start, determinism, bytes, faults."""

import numpy as np
import pytest

from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.twin import build_twin
from windtwin.errors import SimulationError


@pytest.fixture(scope="module")
def steady_twin_result():
    # the rotor-effective inflow on the paper's chain: the trim is its equilibrium (per blade,
    # the tower's potential flow makes the loads periodic; the modal structure's gravity and
    # tilt make them periodic too: tests/test_modal_cosim.py)
    twin = build_twin(load_config({"duration_s": 2.0, "wind": {"type": "steady", "speed": 8.0},
                                   "aero": {"inflow": "rotor_effective"}, "structure": {"model": "chain"}}))
    return twin, Master(twin).run(twin.n_steps)


def test_trimmed_start_stays_in_equilibrium(steady_twin_result):
    twin, result = steady_twin_result
    assert result.stopped is None and result.steps == twin.n_steps
    for node, port in (("drivetrain", "rotor_speed"), ("tower", "top_displacement"), ("rotor", "element_position")):
        series = result.outputs[node][port]
        assert np.max(np.abs(series - series[0])) <= 1e-6 * np.max(np.abs(series[0]))
    # a trimmed steady run creates next to no coupling energy (J) against MJ flowing per second
    assert result.energy_residual < 1.0
    assert result.outputs["controller"]["electrical_power"][0, 0] == pytest.approx(twin.trim.electrical_power)


def test_same_config_same_numbers_twice():
    cfg = load_config({"duration_s": 0.5, "wind": {"type": "ntm", "speed": 12.0, "seed": 3}})
    a = Master(build_twin(cfg)).run(50)
    b = Master(build_twin(cfg)).run(50)
    for node in a.outputs:
        for port in a.outputs[node]:
            assert np.array_equal(a.outputs[node][port], b.outputs[node][port]), (node, port)


def test_non_finite_input_stops_the_run_naming_subsystem_and_port():
    twin = build_twin(load_config({"duration_s": 0.2, "wind": {"type": "steady", "speed": 8.0}}))
    twin.units["wind"].wind.speed = lambda t: float("nan") if t > 0.05 else 8.0
    result = Master(twin).run(twin.n_steps)
    assert isinstance(result.stopped, SimulationError)
    assert result.stopped.subsystem == "wind" and result.stopped.port == "wind_speed"
    assert 0.05 < result.stopped.t_ns * 1e-9 < 0.1
