"""The view's pure parts without a ROS graph: the live channels of one step (the export's table,
against hand conversions), the join of the newest common step, the 3-D scene against the
geometry written out by hand, and the Foxglove layout's paths against the channels message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from windtwin.bag import cdr
from windtwin.cosim.codec import TopicCodec
from windtwin.cosim.wiring import TWIN_WIRING
from windtwin.errors import InputError
from windtwin.outputs.channels import LIVE_CHANNELS, read_channels, step_values
from windtwin.outputs.scene import (FIRST_BLADE_ID, HUB_ID, MARKER_ARRAY, NACELLE_ID, TOWER_ID, TurbineGeometry,
                                    blade_points, element_deflections, scene, tower_points)
from windtwin.turbine import load
from windtwin_ros.view import CHANNEL_NAMES, StepJoin, ViewBuilder

DIMS = {"blades": 3, "elements": 3}
ROTOR_SPEED, GENERATOR_SPEED, PITCH, POWER, TORQUE = 1.2, 116.0, 0.11, 4.2e6, 43.0e3
AZIMUTH, TOWER_TOP, WIND, THRUST = 7.0, 0.31, 11.4, 7.0e5
FLAP = np.array([[0.1, 0.4, 0.9], [0.1, 0.5, 1.0], [0.2, 0.6, 1.1]])


def outputs() -> dict:
    """One step of every unit's outputs, SI (what the twin's codec turns into messages)."""
    return {
        "wind": {"wind_speed": np.array([WIND])},
        "controller": {"pitch": np.array([PITCH]), "pitch_rate": np.array([0.0]),
                       "measured_generator_speed": np.array([GENERATOR_SPEED]),
                       "generator_torque": np.array([TORQUE]), "electrical_power": np.array([POWER])},
        "aero": {"element_force": np.ones((3, 3)), "element_force_ip": np.zeros((3, 3)), "rotor_torque": np.array([3.9e6]), "thrust": np.array([THRUST])},
        "rotor": {"element_position": FLAP, "element_velocity": np.zeros((3, 3)),
                  "element_load": np.ones((3, 3)), "hub_velocity": np.array([0.0]),
                  "root_force": np.array([1e3, 2e3, 3e3])},
        "drivetrain": {"rotor_angle": np.array([AZIMUTH]), "generator_angle": np.array([0.0]),
                       "rotor_speed": np.array([ROTOR_SPEED]), "generator_speed": np.array([GENERATOR_SPEED]),
                       "lss_torque": np.array([3.8e6]), "hss_torque": np.array([4.0e4])},
        "tower": {"top_displacement": np.array([TOWER_TOP]), "top_velocity": np.array([0.0]),
                  "top_force": np.array([6.0e5])},
    }


def step_messages(stamp_ns: int = 12_340_000_000) -> dict[str, dict]:
    codec = TopicCodec(TWIN_WIRING, DIMS, "/wt1")
    return {TWIN_WIRING.topic_of(n).name: codec.message(n, y, stamp_ns) for n, y in outputs().items()}


def step_payloads(stamp_ns: int) -> dict[str, bytes]:
    codec = TopicCodec(TWIN_WIRING, DIMS, "/wt1")
    return {TWIN_WIRING.topic_of(n).name: codec.encode(n, y, stamp_ns) for n, y in outputs().items()}


@pytest.fixture(scope="module")
def nrel():
    return load("nrel5mw")


def test_step_values_in_openfast_units_by_hand():
    values = step_values(step_messages())
    assert list(values) == CHANNEL_NAMES == [c.name for c in LIVE_CHANNELS]
    assert values["RotSpeed"] == pytest.approx(1.2 * 60 / (2 * math.pi))      # 11.459 rpm
    assert values["GenSpeed"] == pytest.approx(116.0 * 60 / (2 * math.pi))
    assert values["BldPitch1"] == values["BldPitch3"] == pytest.approx(6.3025357)  # 0.11 rad in deg
    assert values["GenPwr"] == pytest.approx(4200.0)                            # kW
    assert values["GenTq"] == pytest.approx(43.0)                               # kN-m
    assert values["RotThrust"] == pytest.approx(700.0)                          # kN
    assert values["Azimuth"] == pytest.approx(math.degrees(7.0) - 360.0)        # 41.07 deg
    assert values["TTDspFA"] == pytest.approx(0.31)
    assert values["Wind1VelX"] == pytest.approx(11.4)
    assert [values[f"OoPDefl{b}"] for b in (1, 2, 3)] == pytest.approx([0.9, 1.0, 1.1])  # outer elements
    assert [values[f"RootFxc{b}"] for b in (1, 2, 3)] == pytest.approx([1.0, 2.0, 3.0])


def test_step_values_equal_the_export_of_the_same_messages(tmp_path):
    """The live topic and `windtwin export` read one table: a bag of these messages gives the
    same numbers through read_channels."""
    from windtwin.bag.writer import BagWriter

    bag = tmp_path / "one.mcap"
    with BagWriter(bag) as writer:
        for topic in TWIN_WIRING.topics:
            writer.add_topic(f"/wt1/{topic.name}", topic.type)
        for k in (1, 2):
            for topic, payload in step_payloads(k * 10_000_000).items():
                writer.write(f"/wt1/{topic}", payload, k * 10_000_000)
    exported = read_channels(bag)
    live = step_values(step_messages(20_000_000))
    for name in CHANNEL_NAMES:
        if name in exported.missing:  # the modal structure's own channels: NaN live, left out of the export
            assert math.isnan(live[name]), name
        else:
            assert exported.column(name)[-1] == pytest.approx(live[name]), name


def test_step_values_missing_topic_is_nan_and_mixed_stamps_refused():
    messages = step_messages()
    del messages["aero/loads"]
    values = step_values(messages)
    assert math.isnan(values["RotThrust"]) and values["RotSpeed"] == pytest.approx(11.459156)
    mixed = step_messages()
    mixed["tower/state"] = step_messages(99)["tower/state"]
    with pytest.raises(InputError, match="one step"):
        step_values(mixed)


def test_join_gives_the_newest_common_step_once_and_keeps_a_bounded_history():
    join = StepJoin({t.name: t.type for t in TWIN_WIRING.topics}, depth=4)
    later = {k: step_payloads(k * 10) for k in range(1, 8)}
    for k in range(1, 8):
        for topic, payload in later[k].items():
            if topic == "tower/state" and k >= 6:
                continue  # the tower is two steps behind
            join.offer(topic, payload)
    assert all(len(kept) <= 4 for kept in join.payloads.values())
    stamp, messages = join.newest()
    assert stamp == 50 and set(messages) == {t.name for t in TWIN_WIRING.topics}
    assert messages["drivetrain/state"]["velocity"] == [ROTOR_SPEED, GENERATOR_SPEED]
    assert join.newest() is None  # nothing newer yet
    for topic, payload in later[7].items():
        join.offer(topic, payload)
    assert join.newest()[0] == 70


def test_geometry_of_the_nrel_5mw(nrel):
    g = TurbineGeometry.from_turbine(nrel, 3)
    assert (g.hub_height, g.tip_radius, g.hub_radius, g.tower_height) == pytest.approx((90.0, 63.0, 1.5, 87.6))
    assert (g.tilt, g.cone) == pytest.approx((math.radians(5.0), math.radians(2.5)))  # nose up, upwind cone
    # apex 5.0191 m upwind along the tilted shaft from the yaw axis (x = 0), 90 m up
    assert g.apex == pytest.approx([-5.0191 * math.cos(math.radians(5)), 0.0, 90.0])
    assert g.yaw_point == pytest.approx([0.0, 0.0, 90.0 - 5.0191 * math.sin(math.radians(5))])
    # element mass centres, from the root: inside their thirds of the 61.5 m blade, outer ones heavier-biased inwards
    spans = np.array(g.element_radius) - 1.5
    assert np.all((spans > [0, 20.5, 41.0]) & (spans < [20.5, 41.0, 61.5]))
    assert spans[2] == pytest.approx(49.0, abs=0.2)  # the channel table's note: about 49 m


def test_blade_points_follow_azimuth_cone_flap_and_reach_the_tip(nrel):
    g = TurbineGeometry.from_turbine(nrel, 3)
    s = g.shaft
    straight = blade_points(g, 0.0, np.zeros(3))
    tip = straight[-1] - g.apex
    assert np.linalg.norm(tip) == pytest.approx(63.0)
    assert tip @ s == pytest.approx(-63.0 * math.sin(math.radians(2.5)))  # coned upwind
    assert tip[2] > 60.0 and tip[1] == pytest.approx(0.0)                  # blade 1 up at azimuth 0
    # azimuth 90 deg: right-handed about the downwind shaft = clockwise seen from upwind:
    # blade 1 points to -y (the right of someone looking downwind)
    quarter = blade_points(g, math.pi / 2, np.zeros(3))[-1] - g.apex
    assert quarter[1] == pytest.approx(-63.0 * math.cos(math.radians(2.5)))
    # a flap deflection q moves a point by q along the shaft
    flap = np.array([0.3, 0.7, 1.2])
    moved = blade_points(g, 0.0, flap)
    assert (moved - straight)[1:4] == pytest.approx(flap[:, None] * s[None, :])
    # deflection linear in r: the straight continuation puts the tip on the same line
    slope = 0.02
    linear = slope * (np.array(g.element_radius) - g.hub_radius)
    assert (blade_points(g, 0.0, linear) - straight)[-1] @ s == pytest.approx(slope * (63.0 - 1.5))


def test_tower_line_and_the_iea15_base(nrel):
    g = TurbineGeometry.from_turbine(nrel, 3)
    line = tower_points(g, 0.5)
    assert line[-1] == pytest.approx([0.5, 0.0, g.tower_top])
    assert line[0] == pytest.approx([0.0, 0.0, g.tower_top - 87.6])
    assert line[len(line) // 2 + 1, 0] < 0.5 * 0.5 + 0.05  # a cantilever bends most near the top
    iea = TurbineGeometry.from_turbine(load("iea15mw"), 3)
    assert iea.tower_top - iea.tower_height == pytest.approx(15.0, abs=0.5)  # the monopile's transition piece


def test_scene_moves_with_the_tower_top_and_round_trips_through_cdr(nrel):
    g = TurbineGeometry.from_turbine(nrel, 3)
    rotor = step_messages()["rotor/state"]
    values = step_values(step_messages())
    still = scene(g, {**values, "TTDspFA": 0.0}, rotor, "wt1/ground", 5)
    moved = scene(g, values, rotor, "wt1/ground", 5)
    by_id = lambda m: {x["id"]: x for x in m["markers"]}  # noqa: E731
    a, b = by_id(still), by_id(moved)
    hub_shift = b[HUB_ID]["pose"]["position"]["x"] - a[HUB_ID]["pose"]["position"]["x"]
    assert hub_shift == pytest.approx(TOWER_TOP)
    assert b[NACELLE_ID]["pose"]["position"]["x"] - a[NACELLE_ID]["pose"]["position"]["x"] == pytest.approx(TOWER_TOP)
    assert b[TOWER_ID]["points"][-1]["x"] == pytest.approx(TOWER_TOP) and b[TOWER_ID]["points"][0]["x"] == 0.0
    blade = np.array([[p["x"], p["y"], p["z"]] for p in b[FIRST_BLADE_ID + 1]["points"]])
    expected = blade_points(g, math.radians(values["Azimuth"]) + 2 * math.pi / 3, FLAP[1]) + [TOWER_TOP, 0, 0]
    assert blade == pytest.approx(expected)
    assert all(m["header"]["frame_id"] == "wt1/ground" for m in moved["markers"])
    assert "RotSpeed 11.46 rpm" in b[3]["text"] and "GenPwr 4200 kW" in b[3]["text"]
    decoded = cdr.decode(MARKER_ARRAY, cdr.encode(MARKER_ARRAY, moved))
    assert [m["id"] for m in decoded["markers"]] == [m["id"] for m in moved["markers"]]
    assert decoded["markers"][HUB_ID]["type"] == 2  # SPHERE in visualization_msgs/Marker
    with pytest.raises(InputError, match="deflection-scale"):
        scene(g, values, rotor, "wt1/ground", 5, deflection_scale=float("nan"))


def test_scene_draws_the_modal_structure_s_tips(nrel):
    """The modal rotor/state has tips (OoPDefl), no element positions: each blade ends at its
    tip's deflection along the shaft, between them a tip-loaded cantilever's shape."""
    g = TurbineGeometry.from_turbine(nrel, 3)
    names = [f"blade{b}_elem{i}" for b in (1, 2, 3) for i in (1, 2, 3)] + [f"blade{b}_tip" for b in (1, 2, 3)]
    rotor = {"name": names, "position": [0.0] * 9 + [3.0, 3.5, 4.0]}
    values = {"TTDspFA": 0.0, "Azimuth": 0.0}
    blades = {m["id"]: np.array([[p["x"], p["y"], p["z"]] for p in m["points"]])
              for m in scene(g, values, rotor, "wt1/ground", 0)["markers"] if m["id"] >= FIRST_BLADE_ID}
    for b, tip in enumerate((3.0, 3.5, 4.0)):
        straight = blade_points(g, 2 * math.pi * b / 3, np.zeros(3))
        flap = (blades[FIRST_BLADE_ID + b] - straight) @ g.shaft
        assert flap[0] == pytest.approx(0.0, abs=1e-12) and flap[-1] == pytest.approx(tip)
        xi = (np.array(g.element_radius) - g.hub_radius) / (g.tip_radius - g.hub_radius)
        assert flap[1:-1] == pytest.approx(tip * xi**2 * (3 - xi) / 2)
        assert np.all(np.diff(flap) > 0)


def test_element_deflections_by_name_not_position():
    rotor = {"name": ["blade2_elem1", "blade1_elem2", "blade1_root"], "position": [0.5, 0.25, 9.0]}
    got = element_deflections(rotor, 2, 2)
    assert got[1, 0] == 0.5 and got[0, 1] == 0.25 and np.isnan(got[0, 0])


def test_view_builder_publishes_every_channel_and_the_markers(nrel):
    builder = ViewBuilder(nrel, "/wt1")
    channels, markers = builder.step(12_340_000_000, step_messages())
    message = cdr.decode("sensor_msgs/msg/JointState", channels)
    assert message["name"] == CHANNEL_NAMES and message["velocity"] == [] and message["effort"] == []
    assert message["header"]["stamp"] == {"sec": 12, "nanosec": 340_000_000}
    assert message["position"][CHANNEL_NAMES.index("GenPwr")] == pytest.approx(4200.0)
    assert len(cdr.decode(MARKER_ARRAY, markers)["markers"]) == 4 + 3
    with pytest.raises(InputError, match="deflection-scale"):
        ViewBuilder(nrel, "/wt1", deflection_scale=-1.0)
