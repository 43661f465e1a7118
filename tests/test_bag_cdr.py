"""windtwin.bag.cdr against two independent CDR implementations.

- rosbags' serializer (pure Python, its own Jazzy type store): our bytes must be identical.
- rclpy (Fast CDR through rmw_fastrtps): `deserialize_message(our bytes)` must give back the
  fields, and `serialize_message` must give our bytes except where it leaves padding (and the
  bytes it reserves for empty sequences) uninitialised.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from windtwin.bag import cdr
from windtwin.errors import InputError

rosbags_typesys = pytest.importorskip("rosbags.typesys")
STORE = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)

JOINT_STATE = {
    "header": {"stamp": {"sec": 12, "nanosec": 345_000_000}, "frame_id": "/wt1/hub"},
    "name": ["blade1_elem1", "blade1_elem2", "rotor", "x"],
    "position": [0.1, -0.25, 3.0, 1e-300],
    "velocity": [1.5, 2.5, -3.5, 0.0],
    "effort": [],
}
VECTOR3_STAMPED = {
    "header": {"stamp": {"sec": 1, "nanosec": 2}, "frame_id": "/wt1/hub"},
    "vector": {"x": 11.4, "y": 0.0, "z": -1.25},
}
CLOCK = {"clock": {"sec": 100, "nanosec": 999_999_999}}
KEY_VALUE = {"key": "step_rate", "value": "998.7"}
DIAGNOSTIC_STATUS = {"level": 1, "name": "aero", "message": "slow", "hardware_id": "",
                     "values": [KEY_VALUE, {"key": "energy_residual", "value": "1e-9"}]}
DIAGNOSTIC_ARRAY = {
    "header": {"stamp": {"sec": 3, "nanosec": 0}, "frame_id": ""},
    "status": [DIAGNOSTIC_STATUS, {"level": 0, "name": "rotor", "message": "OK",
                                   "hardware_id": "hw1", "values": []}],
}
POSE_COV = {
    "header": {"stamp": {"sec": 5, "nanosec": 6}, "frame_id": "map"},
    "pose": {"pose": {"position": {"x": 1.0, "y": 2.0, "z": 3.0},
                      "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
             "covariance": [float(i) for i in range(36)]},
}
IMAGE = {"header": {"stamp": {"sec": 0, "nanosec": 1}, "frame_id": "cam"}, "height": 1,
         "width": 3, "encoding": "mono8", "is_bigendian": 0, "step": 3, "data": b"\x01\x02\x03"}

# what the view publishes on {ns}/markers (windtwin.outputs.scene): nested poses, points, text
MARKER_ARRAY = {"markers": [
    {"header": {"stamp": {"sec": 12, "nanosec": 5}, "frame_id": "wt1/ground"}, "ns": "windtwin", "id": 10,
     "type": 4, "action": 0,
     "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
     "scale": {"x": 1.5, "y": 0.0, "z": 0.0}, "color": {"r": 0.875, "g": 0.25, "b": 0.1875, "a": 1.0},  # float32-exact
     "lifetime": {"sec": 0, "nanosec": 0}, "frame_locked": False,
     "points": [{"x": -5.0, "y": 0.0, "z": 90.0}, {"x": -4.2, "y": 0.1, "z": 152.5}],
     "colors": [], "texture_resource": "",
     "texture": {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "format": "", "data": b""},
     "uv_coordinates": [], "text": "", "mesh_resource": "", "mesh_file": {"filename": "", "data": b""},
     "mesh_use_embedded_materials": False},
    {"header": {"stamp": {"sec": 12, "nanosec": 5}, "frame_id": "wt1/ground"}, "ns": "windtwin", "id": 3,
     "type": 9, "action": 0,
     "pose": {"position": {"x": 0.0, "y": 0.0, "z": 170.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
     "scale": {"x": 0.0, "y": 0.0, "z": 7.9}, "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0},
     "lifetime": {"sec": 0, "nanosec": 0}, "frame_locked": False, "points": [], "colors": [],
     "texture_resource": "",
     "texture": {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "format": "", "data": b""},
     "uv_coordinates": [], "text": "RotSpeed 11.46 rpm", "mesh_resource": "",
     "mesh_file": {"filename": "", "data": b""}, "mesh_use_embedded_materials": False},
]}

CASES = [
    ("sensor_msgs/msg/JointState", JOINT_STATE),
    ("geometry_msgs/msg/Vector3Stamped", VECTOR3_STAMPED),
    ("rosgraph_msgs/msg/Clock", CLOCK),
    ("diagnostic_msgs/msg/KeyValue", KEY_VALUE),
    ("diagnostic_msgs/msg/DiagnosticStatus", DIAGNOSTIC_STATUS),
    ("diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTIC_ARRAY),
    ("geometry_msgs/msg/PoseWithCovarianceStamped", POSE_COV),
    ("sensor_msgs/msg/Image", IMAGE),
    ("std_msgs/msg/Empty", {}),
    ("visualization_msgs/msg/MarkerArray", MARKER_ARRAY),
]


def to_rosbags(type_name, value):
    """Build a rosbags message object from our dict, through rosbags' own field list."""
    cls = STORE.types[type_name]
    kwargs = {}
    for name, (kind, detail) in STORE.fielddefs[type_name][1]:
        if name == "structure_needs_at_least_one_member":  # rosbags' member of empty messages
            kwargs[name] = 0
            continue
        item = value[name]
        if kind == rosbags_typesys.base.Nodetype.NAME:
            item = to_rosbags(detail, item)
        elif kind in (rosbags_typesys.base.Nodetype.ARRAY, rosbags_typesys.base.Nodetype.SEQUENCE):
            (sub_kind, sub_detail), _ = detail
            if sub_kind == rosbags_typesys.base.Nodetype.NAME:
                item = [to_rosbags(sub_detail, v) for v in item]
            elif sub_detail[0] != "string":
                dtype = {"float64": np.float64, "float32": np.float32, "uint8": np.uint8,
                         "octet": np.uint8}[sub_detail[0]]
                item = np.frombuffer(item, dtype) if isinstance(item, bytes) else np.array(item, dtype)
        kwargs[name] = item
    return cls(**kwargs)


def rclpy_class(type_name):
    pytest.importorskip("rclpy")
    import importlib
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def rclpy_to_dict(msg):
    """A generated rclpy message as nested dicts and lists (rosidl_runtime_py is not installed)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: (getattr(msg, name)[0] if kind == "octet" else rclpy_to_dict(getattr(msg, name)))
                for name, kind in msg.get_fields_and_field_types().items()}
    if isinstance(msg, (bytes, bytearray)):
        return list(msg)
    if isinstance(msg, str):
        return msg
    if hasattr(msg, "__len__") and not isinstance(msg, dict):
        return [rclpy_to_dict(v) for v in msg]
    return msg


def normalized(value):
    """Our dict in the shape rosidl_runtime_py's message_to_ordereddict gives."""
    if isinstance(value, dict):
        return {k: normalized(v) for k, v in value.items()}
    if isinstance(value, bytes):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [normalized(v) for v in value]
    return value


@pytest.mark.parametrize("type_name,value", CASES)
def test_bytes_equal_rosbags_serializer(type_name, value):
    ours = cdr.encode(type_name, value)
    theirs = bytes(STORE.serialize_cdr(to_rosbags(type_name, value), type_name))
    assert ours == theirs


@pytest.mark.parametrize("type_name,value", CASES)
def test_round_trip(type_name, value):
    assert cdr.decode(type_name, cdr.encode(type_name, value)) == value


@pytest.mark.parametrize("type_name,value", CASES)
def test_rclpy_deserializes_our_bytes(type_name, value):
    from rclpy.serialization import deserialize_message
    msg = deserialize_message(cdr.encode(type_name, value), rclpy_class(type_name))
    assert normalized(rclpy_to_dict(msg)) == normalized(value)


@pytest.mark.parametrize("type_name,value", CASES)
def test_rclpy_bytes_differ_only_in_padding(type_name, value):
    from rclpy.serialization import deserialize_message, serialize_message
    cls = rclpy_class(type_name)
    ours = cdr.encode(type_name, value)
    msg = deserialize_message(ours, cls)
    theirs = serialize_message(msg)
    # rclpy may reserve alignment bytes for empty sequences at the end: never fewer bytes
    assert len(theirs) >= len(ours) and len(theirs) - len(ours) <= 8 * 4
    differing = [i for i in range(len(ours)) if ours[i] != theirs[i]]
    assert all(ours[i] == 0 for i in differing)
    # and what rclpy wrote decodes to the same message with our decoder
    assert cdr.decode(type_name, theirs) == cdr.decode(type_name, ours)


def test_joint_state_padding_positions_are_the_cdr_ones():
    # body offsets (after the 4-byte header): sec 0-3, nanosec 4-7, frame_id length 8-11,
    # "a\0" 12-13, pad 14-15, name count 16-19, length 20-23, "abcde\0" 24-29, pad 30-31,
    # position count 32-35, pad 36-39 (float64 aligned to 8), data 40-55, then the counts of
    # the empty velocity (56-59) and effort (60-63), whose elements are not aligned
    data = cdr.encode("sensor_msgs/msg/JointState", {
        "header": {"frame_id": "a"}, "name": ["abcde"], "position": [1.0, 2.0]})
    body = data[4:]
    assert data[:4] == b"\x00\x01\x00\x00"
    assert body[12:14] == b"a\x00" and body[24:30] == b"abcde\x00"
    assert body[32:36] == (2).to_bytes(4, "little")
    for start, stop in ((14, 16), (30, 32), (36, 40)):
        assert body[start:stop] == bytes(stop - start)
    assert np.frombuffer(body[40:56], "<f8").tolist() == [1.0, 2.0]
    assert body[56:] == bytes(8) and len(body) == 64


def test_encoding_is_deterministic_and_numpy_equals_lists():
    a = cdr.encode("sensor_msgs/msg/JointState", JOINT_STATE)
    arrays = dict(JOINT_STATE, position=np.array(JOINT_STATE["position"]),
                  velocity=np.array(JOINT_STATE["velocity"]), effort=np.zeros(0))
    assert cdr.encode("sensor_msgs/msg/JointState", arrays) == a
    assert cdr.encode("sensor_msgs/JointState", JOINT_STATE) == a
    assert cdr.joint_state(12_345_000_000, "/wt1/hub", JOINT_STATE["name"],
                           JOINT_STATE["position"], JOINT_STATE["velocity"]) == a


def test_missing_fields_take_defaults():
    decoded = cdr.decode("geometry_msgs/msg/Vector3Stamped",
                         cdr.encode("geometry_msgs/msg/Vector3Stamped", {}))
    assert decoded == {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                       "vector": {"x": 0.0, "y": 0.0, "z": 0.0}}
    # geometry_msgs/Quaternion declares w default 1.0
    quaternion = cdr.decode("geometry_msgs/msg/Quaternion",
                            cdr.encode("geometry_msgs/msg/Quaternion", {}))
    assert quaternion == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def test_special_floats_survive():
    value = {"x": math.inf, "y": -0.0, "z": 5e-324}
    out = cdr.decode("geometry_msgs/msg/Vector3", cdr.encode("geometry_msgs/msg/Vector3", value))
    assert out["x"] == math.inf and math.copysign(1, out["y"]) < 0 and out["z"] == 5e-324


def test_bad_input_raises_input_error():
    with pytest.raises(InputError, match="exactly 36"):
        cdr.encode("geometry_msgs/msg/PoseWithCovariance", {"covariance": [0.0] * 35})
    with pytest.raises(InputError, match="JointState"):
        cdr.encode("sensor_msgs/msg/JointState", {"position": ["not a number"]})
    with pytest.raises(InputError, match="JointState"):
        cdr.encode("sensor_msgs/msg/JointState", {"header": 5})
    with pytest.raises(InputError, match="encapsulation"):
        cdr.decode("rosgraph_msgs/msg/Clock", b"\x00\x00\x00\x00" + bytes(8))
    whole = cdr.encode("sensor_msgs/msg/JointState", JOINT_STATE)
    with pytest.raises(InputError, match="complete sensor_msgs/msg/JointState"):
        cdr.decode("sensor_msgs/msg/JointState", whole[:-9])
    with pytest.raises(InputError, match="message type"):
        cdr.encode("nosuch_msgs/msg/X", {})


def test_every_installed_message_type_round_trips_through_rclpy():
    """Default-constructed message of every installed type: rclpy's bytes decode with ours,
    our re-encoding deserializes in rclpy to an equal message, and differs from rclpy's bytes
    only where ours are zero (padding)."""
    pytest.importorskip("rclpy")
    import importlib
    from pathlib import Path

    from rclpy.serialization import deserialize_message, serialize_message

    from windtwin.bag import msgdefs

    checked = 0
    for path in sorted((Path(msgdefs.sys.prefix) / "share").glob("*/msg/*.msg")):
        package, name = path.parent.parent.name, path.stem
        try:
            cls = getattr(importlib.import_module(f"{package}.msg"), name)
        except (ImportError, AttributeError):
            continue
        type_name = f"{package}/msg/{name}"
        original = cls()
        theirs = serialize_message(original)
        ours = cdr.encode(type_name, cdr.decode(type_name, theirs))
        assert deserialize_message(ours, cls) == original, type_name
        assert len(theirs) >= len(ours), type_name
        assert all(o == t or o == 0 for o, t in zip(ours, theirs)), type_name
        checked += 1
    assert checked > 100
