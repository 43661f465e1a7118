"""The allocation-free hot path of the master (issue 12): the codec's reused payload buffers,
its remembered template match and the fast path of `Subsystem.check_inputs` behave exactly as
the plain code did."""

from __future__ import annotations

import numpy as np
import pytest

from windtwin.bag import cdr
from windtwin.cosim.config import load_config
from windtwin.cosim.twin import build_twin
from windtwin.errors import SimulationError


@pytest.fixture(scope="module")
def twin():
    return build_twin(load_config({"duration_s": 0.1, "wind": {"type": "steady", "speed": 8.0}}))


def test_a_payload_is_not_changed_by_the_next_encode(twin):
    codec = twin.codec
    y = twin.units["drivetrain"].outputs()
    first = codec.encode("drivetrain", y, 10_000_000)
    kept = bytes(first)
    other = {k: v + 1.0 for k, v in y.items()}
    second = codec.encode("drivetrain", other, 20_000_000)
    assert first == kept and second != first
    topic = twin.wiring.topic_of("drivetrain")
    msg = cdr.decode(topic.type, second)
    assert msg["header"]["stamp"] == {"sec": 0, "nanosec": 20_000_000}


def test_the_encoded_values_are_the_outputs_in_the_message(twin):
    codec = twin.codec
    y = twin.units["rotor"].outputs()
    payload = codec.encode("rotor", y, 0)
    assert np.isin(np.asarray(y["element_velocity"]), codec.last_values("rotor")).all()
    topic = twin.wiring.topic_of("rotor")
    assert codec.encode("rotor", y, 0) == cdr.encode(topic.type, cdr.decode(topic.type, payload))


def test_a_payload_with_another_layout_is_decoded_by_name_after_a_matching_one(twin):
    codec = twin.codec
    payloads = {twin.wiring.topic_of(n).name: codec.encode(n, twin.units[n].outputs(), 0)
                for n in twin.wiring.node_names}
    wind_topic = twin.wiring.topic_of("wind").name
    layout = codec.layouts[wind_topic]
    before = codec.inputs("aero", payloads)
    assert layout.matches(payloads[wind_topic])
    msg = cdr.decode(layout.type, payloads[wind_topic])
    msg["header"]["frame_id"] += "_moved"              # other static bytes: not the template
    msg["vector"]["x"] += 1.0
    moved = cdr.encode(layout.type, msg)
    assert not layout.matches(moved)
    after = codec.inputs("aero", dict(payloads, **{wind_topic: moved}))
    assert after["wind_speed"][0] == before["wind_speed"][0] + 1.0      # read by name, not by offset
    assert layout.matches(payloads[wind_topic])


def _valid_inputs(unit) -> dict:
    """A value of the right size for every input of the unit (the controller also reads the
    hub wind and the azimuth since issue 10)."""
    return {p.name: np.ones(p.size) for p in unit.input_ports}


@pytest.mark.parametrize("bad, message", [
    ({"generator_speed": np.array([np.nan])}, "not finite"),
    ({"generator_speed": np.array([1.0, 2.0])}, "expected 1 entries"),
    ({"generator_speed": None}, "input missing"),
    ({"generator_speed": [float("inf")]}, "not finite"),
])
def test_check_inputs_names_the_port(twin, bad, message):
    unit = twin.units["controller"]
    inputs = _valid_inputs(unit)
    for name, value in bad.items():
        if value is None:
            del inputs[name]
        else:
            inputs[name] = value
    with pytest.raises(SimulationError, match=message) as info:
        unit.check_inputs(5, inputs)
    assert info.value.subsystem == "controller" and "generator_speed" in str(info.value)


def test_check_inputs_accepts_lists_and_arrays_of_the_right_size(twin):
    unit = twin.units["controller"]
    unit.check_inputs(0, dict(_valid_inputs(unit), generator_speed=np.array([100.0])))
    unit.check_inputs(0, dict(_valid_inputs(unit), generator_speed=[100.0]))
