"""The monitor's pure parts, without a ROS graph: messages -> dashboard, diagnostics parsing,
the stamp read from CDR bytes, rates, namespace checks, text rendering, the Foxglove layout."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from windtwin.bag import cdr
from windtwin.cosim.codec import TopicCodec
from windtwin.cosim.wiring import TWIN_WIRING
from windtwin.errors import InputError
from windtwin_ros import monitor, topics
from windtwin_ros.foxglove_bridge import build_layout, is_twin_topic, layout_json

REPO = Path(__file__).resolve().parents[1]


def _joint(names, position=(), velocity=(), effort=(), stamp_ns=0):
    return {"header": {"stamp": cdr.stamp(stamp_ns), "frame_id": "wt1/hub"}, "name": list(names),
            "position": list(position), "velocity": list(velocity), "effort": list(effort)}


def _latest():
    dims = {"blades": 3, "elements": 2}
    rotor_names = TWIN_WIRING.topic("rotor/state").names(dims)
    return {
        "drivetrain/state": _joint(["rotor", "generator"], [0, 0], [math.pi, 97.0 * math.pi], [0, 0]),
        "control/command": _joint(["pitch", "generator_torque", "electrical_power"],
                                  [math.pi / 36, 0, 0], [0, 0, 0], [0, 43_093.55, 5.0e6]),
        "tower/state": _joint(["tower_top_fa"], [0.42], [0.0], [0.0]),
        "rotor/state": _joint(rotor_names, [0.1, 0.7, 0.1, 0.8, 0.1, 0.9, 0, 0, 0]),
        "aero/loads": _joint(TWIN_WIRING.topic("aero/loads").names(dims),
                             effort=[0] * 12 + [4.0e6, 6.5e5]),
        "wind/inflow": {"header": {"stamp": cdr.stamp(0), "frame_id": ""},
                        "vector": {"x": 11.4, "y": 0.0, "z": 0.0}},
        "/clock": {"clock": cdr.stamp(12_340_000_000)},
    }


def test_summarize_reads_the_modal_structure_s_tips_and_tower_top():
    """The modal twin (the default on real turbines) has no element positions and no
    tower_top_fa: the tips are `blade{b}_tip` (OoPDefl), the tower top `TTDspFA`."""
    from windtwin.cosim.wiring import MODAL_WIRING

    dims = {"blades": 3, "elements": 2, "tower_modes": 3}
    rotor_names = MODAL_WIRING.topic("rotor/state").names(dims)
    position = [0.0] * len(rotor_names)
    for b, tip in enumerate((3.1, 3.2, 3.0), start=1):
        position[rotor_names.index(f"blade{b}_tip")] = tip
    tower_names = MODAL_WIRING.topic("tower/state").names(dims)
    tower = [0.5 if n == "TTDspFA" else 0.01 for n in tower_names]
    latest = dict(_latest(), **{"rotor/state": _joint(rotor_names, position),
                                "tower/state": _joint(tower_names, tower)})
    dash = monitor.summarize(latest, arrivals=[])
    assert dash["blade_tip_flap_m"] == {"blade1": 3.1, "blade2": 3.2, "blade3": 3.0}
    assert dash["tower_top_fa_m"] == 0.5


def test_summarize_converts_units_and_picks_entries_by_name():
    dash = monitor.summarize(_latest(), arrivals=[])
    # pi rad/s = 30 rpm exactly (1 rpm = 2 pi / 60 rad/s).
    assert dash["rotor_speed_rpm"] == pytest.approx(30.0)
    assert dash["generator_speed_rpm"] == pytest.approx(97.0 * 30.0)
    assert dash["pitch_deg"] == pytest.approx(5.0)
    assert dash["electrical_power_kw"] == pytest.approx(5000.0)
    assert dash["generator_torque_knm"] == pytest.approx(43.09355)
    assert dash["aero_torque_knm"] == pytest.approx(4000.0)
    assert dash["thrust_kn"] == pytest.approx(650.0)
    assert dash["tower_top_fa_m"] == 0.42
    assert dash["blade_tip_flap_m"] == {"blade1": 0.7, "blade2": 0.8, "blade3": 0.9}
    assert dash["wind_speed_m_s"] == 11.4
    assert dash["sim_time_s"] == pytest.approx(12.34)
    assert dash["missing"] == ["diagnostics"]
    assert dash["step_rate_hz"] is None and dash["real_time_factor"] is None


def test_summarize_survives_messages_decoded_by_the_cdr_codec():
    # The dashboard takes the dicts of windtwin.bag.cdr as well as those of rclpy messages.
    latest = {rel: cdr.decode(t, cdr.encode(t, _latest()[rel]))
              for rel, t in topics.TWIN_TOPICS if rel in _latest()}
    assert monitor.summarize(latest, [])["blade_tip_flap_m"]["blade3"] == 0.9


def test_step_rate_and_real_time_factor_from_arrivals():
    # 21 arrivals 0.01 s apart in wall time, 0.05 s apart in sim time: 100 Hz, 5x real time.
    arrivals = [(100.0 + 0.01 * k, 50_000_000 * k) for k in range(21)]
    dash = monitor.summarize({}, arrivals)
    assert dash["step_rate_hz"] == pytest.approx(100.0)
    assert dash["real_time_factor"] == pytest.approx(5.0)
    assert dash["sim_time_s"] is None
    assert len(dash["missing"]) == len(topics.TWIN_TOPICS)


def test_monitor_state_keeps_a_sliding_window_of_coupling_arrivals():
    state = monitor.MonitorState("/wt1", window_s=1.0)
    for k in range(300):
        payload = cdr.joint_state(k * 10_000_000, "hub", ["rotor"], [0.0], [1.0], [0.0])
        # 1/128 s apart: exact in binary, so the 1 s window holds exactly 129 arrivals.
        state.on_payload("drivetrain/state", payload, wall=k / 128)
        state.on_payload("tower/state", payload, wall=k / 128)
    assert state.counts == {"drivetrain/state": 300, "tower/state": 300}
    walls = [w for w, _ in state.arrivals]
    assert walls[-1] - walls[0] == 1.0 and len(walls) == 129
    assert state.arrivals[-1][1] == 299 * 10_000_000


def test_diagnostics_levels_residuals_and_staleness():
    statuses = {
        "wt1/aero": (10.0, {"level": b"\x00", "name": "wt1/aero", "message": "ok",
                            "hardware_id": "", "values": [
                                {"key": "energy_residual_J/aero-rotor", "value": "1e-3"},
                                {"key": "energy_residual_J[aero-drivetrain]", "value": "2e-3"},
                                {"key": "step_rate", "value": "812.5"}]}),
        "wt1/rotor": (10.0, {"level": 2, "name": "wt1/rotor", "message": "NaN on aero/loads",
                             "hardware_id": "", "values": [
                                 {"key": "energy_residual_j/aero-rotor", "value": "1.5e-3"}]}),
        "wt1/tower": (5.0, {"level": 0, "name": "wt1/tower", "message": "ok", "hardware_id": "",
                            "values": [{"key": "energy_residual_J", "value": "not a number"}]}),
    }
    dash = monitor.summarize({}, [], statuses, now=10.5, stale_after_s=3.0)
    assert dash["nodes"]["wt1/aero"]["level"] == "OK"
    assert dash["nodes"]["wt1/rotor"]["level"] == "ERROR"
    assert dash["nodes"]["wt1/tower"]["level"] == "STALE"  # last heard 5.5 s before now
    # Both ends of aero-rotor report it: the larger is kept, not the sum.
    assert dash["energy_residual_j"]["bonds"] == {"aero-drivetrain": 2e-3, "aero-rotor": 1.5e-3}
    assert dash["energy_residual_j"]["total"] == pytest.approx(3.5e-3)


def test_stamp_read_from_cdr_matches_rclpy_serializer():
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec = 1234
    msg.header.stamp.nanosec = 567_890_123
    msg.name = ["rotor"]
    assert topics.stamp_ns_from_cdr(serialize_message(msg)) == 1_234_567_890_123
    big_endian = b"\x00\x00\x00\x00" + (7).to_bytes(4, "big") + (9).to_bytes(4, "big")
    assert topics.stamp_ns_from_cdr(big_endian) == 7_000_000_009
    assert topics.stamp_ns_from_cdr(b"\x00\x01") is None


def test_message_to_dict_of_an_rclpy_message():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    array = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name="n",
                                                     values=[KeyValue(key="k", value="v")])])
    as_dict = monitor.message_to_dict(array)
    assert as_dict["status"][0]["values"] == [{"key": "k", "value": "v"}]
    nodes, _ = monitor.parse_diagnostics(as_dict["status"])
    assert nodes["n"]["level"] == "WARN"


def test_rate_from_arrivals_is_the_mean_rate():
    assert topics.rate_from_arrivals([0.0, 0.1, 0.3, 0.4]) == pytest.approx(7.5)
    assert topics.rate_from_arrivals([1.0]) is None


@pytest.mark.parametrize("given, expected, topic", [("wt1", "/wt1", "/wt1/drivetrain/state"),
                                                    ("/wt1/", "/wt1", "/wt1/drivetrain/state"),
                                                    ("/farm/wt2", "/farm/wt2", "/farm/wt2/drivetrain/state"),
                                                    ("/", "/", "/drivetrain/state")])
def test_namespace_normalization(given, expected, topic):
    assert topics.option_namespace(given) == expected
    assert topics.resolve(expected, "drivetrain/state") == topic
    assert topics.resolve(expected, "/clock") == "/clock"


@pytest.mark.parametrize("bad", ["/1wt", "/wt-1", "/wt 1"])
def test_bad_namespace_is_an_input_error(bad):
    with pytest.raises(InputError, match="--namespace"):
        topics.option_namespace(bad)


def test_unknown_message_type_is_an_input_error():
    with pytest.raises(InputError, match="type"):
        topics.message_class("no_such_pkg/msg/Nothing")
    assert topics.message_class("sensor_msgs/JointState").__name__ == "JointState"


def test_render_lines_show_every_quantity():
    dash = monitor.summarize(_latest(), [(0.0, 0), (1.0, 2_000_000_000)])
    text = "\n".join(monitor.render_lines(dash))
    for expected in ("30.000 rpm", "2910.00 rpm", "5000.0 kW", "5.000 deg", "0.4200 m",
                     "blade3 0.9000 m", "RTF 2.00", "step rate 1.0 Hz", "waiting for: diagnostics"):
        assert expected in text


def test_table_formatting():
    rows = [topics.TopicRow("/wt1/drivetrain/state", ["sensor_msgs/msg/JointState"], 1, 2, 200, 100.0),
            topics.TopicRow("/rosout", ["rcl_interfaces/msg/Log"], 3, 0, 0, None)]
    lines = topics.format_table(rows, 2.0)
    assert lines[0].split() == ["topic", "type", "pub", "sub", "msgs/2s", "rate", "Hz"]
    assert lines[1].split() == ["/wt1/drivetrain/state", "sensor_msgs/msg/JointState", "1", "2", "200", "100.0"]
    assert lines[2].split()[-1] == "-"


def test_bridge_topic_selection():
    assert is_twin_topic("/wt1/aero/loads", "/wt1")
    assert is_twin_topic("/clock", "/wt1")
    assert not is_twin_topic("/wt10/aero/loads", "/wt1")
    assert not is_twin_topic("/rosout", "/wt1")


def _resolve_path(layout_path: str, messages: dict) -> float:
    """Evaluate a Foxglove message path of the form /topic.field[i] on message dicts."""
    topic, rest = layout_path.rsplit(".", 1)
    field, index = rest.rstrip("]").split("[")
    return messages[topic][field][int(index)]


def test_layout_paths_point_at_the_right_quantities_in_openfast_units():
    """Each plotted path, evaluated on the channels message the view builds from the twin
    codec's messages, gives the quantity its label names in its unit, computed here by hand from
    the SI outputs (so a reordering of the channels or a wrong factor breaks this test, not the
    plot)."""
    from windtwin.turbine import load
    from windtwin_ros.view import ViewBuilder

    codec = TopicCodec(TWIN_WIRING, {"blades": 3, "elements": 3}, "/wt1")
    y = {
        "wind": {"wind_speed": np.array([11.4])},
        "controller": {"pitch": np.array([0.11]), "pitch_rate": np.array([0.0]),
                       "measured_generator_speed": np.array([0.0]),
                       "generator_torque": np.array([43.0e3]), "electrical_power": np.array([5e6])},
        "aero": {"element_force": np.zeros((3, 3)), "element_force_ip": np.zeros((3, 3)), "rotor_torque": np.array([4e6]), "thrust": np.array([7.5e5])},
        "rotor": {"element_position": np.arange(9.0).reshape(3, 3),
                  "element_velocity": np.zeros((3, 3)), "element_load": np.zeros((3, 3)),
                  "hub_velocity": np.array([0.0]), "root_force": np.zeros(3)},
        "drivetrain": {"rotor_angle": np.array([0.0]), "generator_angle": np.array([0.0]),
                       "rotor_speed": np.array([1.2]), "generator_speed": np.array([116.0]),
                       "lss_torque": np.array([0.0]), "hss_torque": np.array([0.0])},
        "tower": {"top_displacement": np.array([0.3]), "top_velocity": np.array([0.0]),
                  "top_force": np.array([0.0])},
    }
    messages = {TWIN_WIRING.topic_of(n).name: codec.message(n, v, 0) for n, v in y.items()}
    channels, _ = ViewBuilder(load("nrel5mw"), "/wt1").step(0, messages)
    on_topics = {"/wt1/channels": cdr.decode("sensor_msgs/msg/JointState", channels)}
    rpm = 60.0 / (2.0 * math.pi)
    expected = {"RotSpeed (rpm)": 1.2 * rpm, "GenSpeed (rpm)": 116.0 * rpm, "GenPwr (kW)": 5000.0,
                "GenTq (kN-m)": 43.0, "BldPitch1 (deg)": 0.11 * 180.0 / math.pi, "Wind1VelX (m/s)": 11.4,
                "RotThrust (kN)": 750.0, "TTDspFA (m)": 0.3,
                "OoPDefl1 (m)": 2.0, "OoPDefl2 (m)": 5.0, "OoPDefl3 (m)": 8.0}
    layout = build_layout("/wt1")
    seen = {}
    for key, config in layout["configById"].items():
        for series in config.get("paths", []):
            seen[series["label"]] = _resolve_path(series["value"], on_topics)
            assert series["timestampMethod"] == "headerStamp"
        if key.startswith("Plot!"):  # the title's unit is the unit of every series in it
            unit = config["title"].rsplit("(", 1)[1].rstrip(")")
            assert all(s["label"].endswith(f"({unit})") for s in config["paths"]), key
    assert seen == pytest.approx(expected)
    assert layout["configById"]["RawMessages!wtdiag"]["topicPath"] == "/wt1/diagnostics"
    three_d = layout["configById"]["3D!wtview"]
    assert three_d["topics"] == {"/wt1/markers": {"visible": True}}
    assert three_d["followTf"] == ViewBuilder(load("nrel5mw"), "/wt1").frame == "wt1/ground"


def test_layout_file_is_the_generated_layout_and_references_every_panel():
    text = (REPO / "foxglove" / "windtwin_layout.json").read_text()
    assert text == layout_json("/wt1")
    layout = json.loads(text)

    def leaves(node):
        if isinstance(node, str):
            return [node]
        assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
        return leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])
    assert {k.split("!")[0] for k in layout["configById"]} == {"Plot", "RawMessages", "3D"}
