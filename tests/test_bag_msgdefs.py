"""windtwin.bag.msgdefs: .msg parsing, rosbag2 schema text and RIHS01 hashes.

Cross-checks: rosbags' own .msg parser (rosbags.typesys.get_types_from_msg) must read our
schema text into the same field lists as its bundled Jazzy type store, and rosbags' RIHS01
implementation, plus the hashes rosidl wrote into the installed `.json` files, must match
ours.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from windtwin.bag import msgdefs
from windtwin.errors import InputError

rosbags_typesys = pytest.importorskip("rosbags.typesys")

TYPES = [
    "sensor_msgs/msg/JointState",
    "geometry_msgs/msg/Vector3Stamped",
    "rosgraph_msgs/msg/Clock",
    "diagnostic_msgs/msg/DiagnosticArray",
    "diagnostic_msgs/msg/DiagnosticStatus",
    "diagnostic_msgs/msg/KeyValue",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "sensor_msgs/msg/Image",
    "visualization_msgs/msg/MarkerArray",
]


def test_joint_state_fields():
    msgdef = msgdefs.get_msgdef("sensor_msgs/JointState")
    assert msgdef.name == "sensor_msgs/msg/JointState"
    assert [(f.name, f.type, f.array) for f in msgdef.fields] == [
        ("header", "std_msgs/msg/Header", None),
        ("name", "string", "sequence"),
        ("position", "float64", "sequence"),
        ("velocity", "float64", "sequence"),
        ("effort", "float64", "sequence"),
    ]


def test_constants_and_same_package_reference():
    msgdef = msgdefs.get_msgdef("diagnostic_msgs/msg/DiagnosticStatus")
    assert [(c.name, c.type, c.value) for c in msgdef.constants] == [
        ("OK", "byte", 0), ("WARN", "byte", 1), ("ERROR", "byte", 2), ("STALE", "byte", 3)]
    values = msgdef.fields[-1]
    assert (values.name, values.type, values.array) == (
        "values", "diagnostic_msgs/msg/KeyValue", "sequence")


def test_parse_defaults_bounds_arrays_comments():
    text = "\n".join([
        "# a comment line",
        "int32 A_CONST=-7  # trailing comment",
        "string GREETING=hello # not a comment in a string constant",
        "float64 gain 2.5   # default with comment",
        "string<=8 label \"ab#c\"",
        "uint8[4] fixed [1, 2, 3, 4]",
        "float32[<=3] bounded",
        "Other[] others",
        "bool flag true",
    ])
    msgdef = msgdefs.parse_msg(text, "pkg/Thing")
    assert [(c.name, c.value) for c in msgdef.constants] == [
        ("A_CONST", -7), ("GREETING", "hello # not a comment in a string constant")]
    fields = {f.name: f for f in msgdef.fields}
    assert fields["gain"].default == 2.5 and fields["gain"].comment == "default with comment"
    assert (fields["label"].type, fields["label"].string_bound, fields["label"].default) == (
        "string", 8, "ab#c")
    assert (fields["fixed"].array, fields["fixed"].array_size, fields["fixed"].default) == (
        "fixed", 4, [1, 2, 3, 4])
    assert (fields["bounded"].array, fields["bounded"].array_size) == ("bounded", 3)
    assert fields["others"].type == "pkg/msg/Other"
    assert fields["flag"].default is True


@pytest.mark.parametrize("line", ["float64", "float64 BadName", "int32 x abc", "int32 lower=1"])
def test_parse_errors_name_the_line(line):
    with pytest.raises(InputError) as info:
        msgdefs.parse_msg(line, "pkg/Bad")
    assert "pkg/msg/Bad:1" in str(info.value)


def test_unknown_type_names_type_and_searched_paths():
    with pytest.raises(msgdefs.MessageTypeNotFound) as info:
        msgdefs.get_msgdef("nosuch_msgs/msg/Thing")
    message = str(info.value)
    assert "nosuch_msgs/msg/Thing" in message
    assert str(Path(msgdefs.sys.prefix) / "share" / "nosuch_msgs" / "msg") in message
    with pytest.raises(InputError):
        msgdefs.normalize_type_name("not a type")


def test_schema_text_layout_follows_rosbag2():
    text = msgdefs.schema_text("diagnostic_msgs/msg/DiagnosticArray")
    delimiter = "\n" + "=" * 80 + "\n"
    parts = text.split(delimiter)
    assert parts[0] == msgdefs.get_msgdef("diagnostic_msgs/msg/DiagnosticArray").text
    # rosbag2: dependencies of each text sorted, depth first, each type once
    assert [p.splitlines()[0] for p in parts[1:]] == [
        "MSG: diagnostic_msgs/DiagnosticStatus",
        "MSG: diagnostic_msgs/KeyValue",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    header_text = msgdefs.get_msgdef("std_msgs/msg/Header").text
    assert parts[3] == "MSG: std_msgs/Header\n" + header_text


@pytest.mark.parametrize("type_name", TYPES)
def test_schema_text_parses_like_rosbags_store(type_name):
    store = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
    parsed = {}
    parts = msgdefs.schema_text(type_name).split("\n" + "=" * 80 + "\n")
    parsed.update(rosbags_typesys.get_types_from_msg(parts[0], type_name))
    for part in parts[1:]:
        first, _, body = part.partition("\n")
        name = first.removeprefix("MSG: ")
        parsed.update(rosbags_typesys.get_types_from_msg(body, name))
    for name, (_, fields) in parsed.items():
        assert fields == store.fielddefs[name][1], name


@pytest.mark.parametrize("type_name", TYPES)
def test_type_hash_matches_json_rosbags_and_computation(type_name):
    store = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
    from_json = msgdefs.type_hash(type_name)
    assert from_json.startswith("RIHS01_") and len(from_json) == 7 + 64
    assert msgdefs.compute_type_hash(type_name) == from_json
    assert store.hash_rihs01(type_name) == from_json


def test_computed_hash_of_every_installed_message_matches_its_json():
    share = Path(msgdefs.sys.prefix) / "share"
    checked = 0
    for path in sorted(share.glob("*/msg/*.json")):
        type_name = f"{path.parent.parent.name}/msg/{path.stem}"
        if not path.with_suffix(".msg").exists():
            continue
        assert msgdefs.compute_type_hash(type_name) == msgdefs.type_hash(type_name), type_name
        checked += 1
    assert checked > 100
