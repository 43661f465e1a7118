"""Configuration validation, the topic codec and the bond energy audit (no physics needed)."""

import numpy as np
import pytest

from windtwin.bag.cdr import decode, encode
from windtwin.cosim.bonds import BondAudit, energy_residual
from windtwin.cosim.codec import TopicCodec
from windtwin.cosim.config import RunConfig, load_config, step_ns_from_rate
from windtwin.cosim.wiring import TWIN_WIRING, Bond
from windtwin.errors import InputError


def test_energy_residual_by_hand():
    # e: 1 -> 2, f: 3 -> 5, h = 0.1: |1*(5-3) - 3*(2-1)| * 0.1 / 2 = 0.05
    assert energy_residual(1.0, 2.0, 3.0, 5.0, 0.1) == pytest.approx(0.05)
    # both sides constant: no coupling error
    assert energy_residual([2.0, 1.0], [2.0, 1.0], [4.0, -1.0], [4.0, -1.0], 0.01) == 0.0


def test_bond_audit_accumulates_and_each_side_energy():
    audit = BondAudit(Bond("b", ("a", "e"), ("b", "f")), h=0.5)
    assert audit.update([1.0], [3.0]) == 0.0
    assert audit.update([2.0], [5.0]) == pytest.approx(0.25)
    # flow side: e held 1 times trapezoid of f (3, 5) over 0.5 s = 2; effort side: 3 * 1.5 * 0.5 = 2.25
    assert audit.energy_flow_side == pytest.approx(2.0)
    assert audit.energy_effort_side == pytest.approx(2.25)
    assert audit.energy_residual == pytest.approx(abs(2.0 - 2.25))


def test_every_bond_names_nodes_of_the_table():
    nodes = set(TWIN_WIRING.node_names)
    for bond in TWIN_WIRING.bonds:
        assert bond.effort[0] in nodes and bond.flow[0] in nodes


def test_rates_must_be_whole_nanoseconds():
    assert step_ns_from_rate(100) == 10_000_000
    assert step_ns_from_rate(1000) == 1_000_000
    with pytest.raises(InputError, match="rate_hz"):
        step_ns_from_rate(3.0)
    with pytest.raises(InputError):
        step_ns_from_rate(float("nan"))


@pytest.mark.parametrize(
    "override, key",
    [
        ({"duraton_s": 5}, "duraton_s"),
        ({"rate_hz": 7}, "rate_hz"),
        ({"elements": "three"}, "elements"),
        ({"duration_s": -1.0}, "duration_s"),
        ({"namespace": "wt-1"}, "namespace"),
        ({"controller": {"type": "magic"}}, "controller.type"),
        ({"initial": {"trimm": True}}, "initial.trimm"),
        ({"outputs": {"bag": 3}}, "outputs.bag"),
    ],
)
def test_bad_configuration_names_the_key(override, key):
    with pytest.raises(InputError) as info:
        load_config(override)
    assert str(info.value).startswith(key)


def test_config_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "run.yaml"
    bad.write_text("duration_s: 5\nwindd: {}\n")
    with pytest.raises(InputError, match="run.yaml: windd"):
        load_config(bad)
    broken = tmp_path / "broken.yaml"
    broken.write_text("duration_s: [5\n")
    with pytest.raises(InputError, match="line"):
        load_config(broken)


def test_defaults_are_valid_and_steps_whole():
    cfg = load_config({})
    assert cfg == RunConfig() and cfg.turbine == "nrel5mw" and cfg.wind.type == "ntm"
    assert load_config({"duration_s": 2.0, "rate_hz": 50}).n_steps == 100


class _Ports:
    """Just the input ports of a unit (what the codec needs to decode a node's inputs)."""

    def __init__(self, sizes):
        from windtwin.cosim.subsystem import Port

        self.input_ports = tuple(Port(name, "signal", "-", size) for name, size in sizes.items())


OUTPUTS = {
    "aero": {"element_force": np.arange(6.0), "rotor_torque": np.array([7.0]), "thrust": np.array([8.0])},
    "rotor": {
        "element_position": np.linspace(0, 1, 6), "element_velocity": np.linspace(1, 2, 6),
        "element_load": np.arange(6.0), "root_force": np.array([1.0, 2.0, 3.5]),
        "hub_force": np.array([6.5]), "hub_velocity": np.array([0.25]),
    },
    "drivetrain": {
        "rotor_speed": np.array([1.2]), "generator_speed": np.array([116.0]), "rotor_angle": np.array([0.1]),
        "generator_angle": np.array([9.7]), "lss_torque": np.array([4e6]), "hss_torque": np.array([4e4]),
    },
    "tower": {"top_velocity": np.array([0.25]), "top_displacement": np.array([0.3]), "top_force": np.array([6.5])},
    "controller": {
        "pitch": np.array([0.05]), "pitch_rate": np.array([0.0]), "generator_torque": np.array([4.1e4]),
        "measured_generator_speed": np.array([116.0]), "electrical_power": np.array([4.5e6]),
    },
    "wind": {"wind_speed": np.array([11.4])},
}
INPUT_SIZES = {
    "wind": {}, "controller": {"generator_speed": 1},
    "aero": {"wind_speed": 1, "rotor_speed": 1, "pitch": 1, "element_velocity": 6},
    "rotor": {"element_force": 6, "hub_velocity": 1}, "drivetrain": {"aero_torque": 1, "generator_torque": 1},
    "tower": {"top_force": 1},
}


def _codec():
    units = {n: _Ports(sizes) for n, sizes in INPUT_SIZES.items()}
    return TopicCodec(TWIN_WIRING, {"blades": 3, "elements": 2}, "/wt1", units)


def test_template_bytes_equal_the_cdr_encoder_of_the_message():
    codec = _codec()
    rng = np.random.default_rng(5)
    for node in TWIN_WIRING.node_names:
        topic = TWIN_WIRING.topic_of(node)
        y = {p: rng.normal(size=np.shape(v)) for p, v in OUTPUTS[node].items()}
        stamp = 1_230_000_000 + int(rng.integers(0, 10**6)) * 10_000_000
        payload = codec.encode(node, y, stamp)
        msg = decode(topic.type, payload)
        assert encode(topic.type, msg) == payload  # the template is the CDR encoder's byte for byte
        assert msg["header"]["stamp"] == {"sec": stamp // 10**9, "nanosec": stamp % 10**9}
        assert msg["header"]["frame_id"] == ("wt1/tower_top" if node == "tower" else "wt1/hub")


def test_codec_round_trip_through_cdr():
    codec = _codec()
    payloads = {TWIN_WIRING.topic_of(n).name: codec.encode(n, OUTPUTS[n], 1_230_000_000)
                for n in TWIN_WIRING.node_names}
    rotor = decode(TWIN_WIRING.topic("rotor/state").type, payloads["rotor/state"])
    assert rotor["name"][-3:] == ["blade1_root", "blade2_root", "blade3_root"]
    assert rotor["velocity"][-3:] == [0.25, 0.25, 0.25]  # the size-1 hub velocity on every root entry
    assert rotor["position"][-3:] == [0.0, 0.0, 0.0]
    aero = decode(TWIN_WIRING.topic("aero/loads").type, payloads["aero/loads"])
    assert aero["position"] == [] and aero["velocity"] == []  # fields nobody fills stay empty
    u = {n: codec.inputs(n, {t: payloads[t] for t in TWIN_WIRING.waits(n)}) for n in TWIN_WIRING.node_names}
    assert u["wind"] == {}
    assert u["rotor"]["element_force"].tolist() == list(range(6))
    assert u["rotor"]["hub_velocity"][0] == 0.25
    assert u["tower"]["top_force"][0] == 6.5  # the sum of the root forces
    assert u["aero"]["pitch"][0] == 0.05 and u["aero"]["rotor_speed"][0] == 1.2
    assert u["aero"]["element_velocity"].tolist() == np.linspace(1, 2, 6).tolist()
    assert u["drivetrain"]["aero_torque"][0] == 7.0 and u["drivetrain"]["generator_torque"][0] == 4.1e4
    assert u["controller"]["generator_speed"][0] == 116.0


def test_a_payload_of_another_layout_is_read_by_entry_name():
    """A producer that orders its entries differently (another tool) is still understood."""
    codec = _codec()
    msg = decode("sensor_msgs/msg/JointState", codec.encode("drivetrain", OUTPUTS["drivetrain"], 0))
    for key in ("name", "position", "velocity", "effort"):
        msg[key] = list(reversed(msg[key]))
    swapped = encode("sensor_msgs/msg/JointState", msg)
    u = codec.inputs("controller", {"drivetrain/state": swapped})
    assert u["generator_speed"][0] == 116.0
    msg["name"] = ["generator_x", "rotor"]
    with pytest.raises(InputError, match="generator"):
        codec.inputs("controller", {"drivetrain/state": encode("sensor_msgs/msg/JointState", msg)})
