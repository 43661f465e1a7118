"""BagWriter and the reader, checked with independent readers (rosbags AnyReader, mcap)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import Writer

from windtwin.bag import BagWriter, QosProfile, cdr, msgdefs, reader
from windtwin.errors import InputError

rosbags_highlevel = pytest.importorskip("rosbags.highlevel")

STEP_NS = 10_000_000  # 100 Hz
TOPICS = {
    "/wt1/rotor/state": "sensor_msgs/msg/JointState",
    "/wt1/wind/inflow": "geometry_msgs/msg/Vector3Stamped",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/wt1/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}


def messages_at(k: int) -> dict[str, dict]:
    t_ns = k * STEP_NS
    header = {"stamp": cdr.stamp(t_ns), "frame_id": "/wt1/hub"}
    return {
        "/wt1/rotor/state": {"header": header, "name": ["blade1_elem1", "blade1_root"],
                             "position": [0.01 * k, 0.0], "velocity": [0.5, 1.0 * k],
                             "effort": [100.0 + k, -3.0]},
        "/wt1/wind/inflow": {"header": header, "vector": {"x": 11.4 + 0.001 * k, "y": 0.0, "z": 0.0}},
        "/clock": {"clock": cdr.stamp(t_ns)},
        "/wt1/diagnostics": {"header": header, "status": [
            {"level": k % 3, "name": "aero", "message": f"step {k}", "hardware_id": "",
             "values": [{"key": "step_rate", "value": str(100 - k)}]}]},
    }


def write_bag(path: Path, steps: int = 250, **options) -> Path:
    with BagWriter(path, overwrite=True, **options) as bag:
        for topic, type_name in TOPICS.items():
            qos = QosProfile(reliability="best_effort", depth=1) if topic == "/clock" else None
            bag.add_topic(topic, type_name, qos=qos)
        for k in range(steps):
            for topic, msg in messages_at(k).items():
                bag.write_message(topic, msg, k * STEP_NS)
    return path


def test_rosbags_anyreader_reads_every_message(tmp_path):
    path = write_bag(tmp_path / "run.mcap")
    seen = {topic: 0 for topic in TOPICS}
    with rosbags_highlevel.AnyReader([path]) as bag:
        assert {c.topic: c.msgtype for c in bag.connections} == TOPICS
        for connection, timestamp, raw in bag.messages():
            k = timestamp // STEP_NS
            expected = messages_at(k)[connection.topic]
            msg = bag.deserialize(raw, connection.msgtype)
            assert msg.__msgtype__ == TOPICS[connection.topic]
            if connection.topic == "/wt1/rotor/state":
                assert list(msg.name) == expected["name"]
                assert msg.effort.tolist() == expected["effort"]
                assert msg.velocity.tolist() == expected["velocity"]
                assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (
                    expected["header"]["stamp"]["sec"], expected["header"]["stamp"]["nanosec"])
            elif connection.topic == "/wt1/wind/inflow":
                assert msg.vector.x == expected["vector"]["x"]
            elif connection.topic == "/clock":
                assert msg.clock.nanosec == expected["clock"]["nanosec"]
            else:
                status = msg.status[0]
                assert (status.level, status.message, status.values[0].value) == (
                    k % 3, f"step {k}", str(100 - k))
            seen[connection.topic] += 1
    assert seen == {topic: 250 for topic in TOPICS}


def test_mcap_summary_schemas_channels_statistics(tmp_path):
    path = write_bag(tmp_path / "run.mcap", chunk_interval_s=0.5)
    with open(path, "rb") as handle:
        mcap_reader = make_reader(handle)
        header = mcap_reader.get_header()
        summary = mcap_reader.get_summary()
    assert header.profile == "ros2" and header.library.startswith("windtwin ")
    stats = summary.statistics
    assert stats.message_count == 4 * 250 and stats.channel_count == 4 and stats.schema_count == 4
    assert (stats.message_start_time, stats.message_end_time) == (0, 249 * STEP_NS)
    # 2.49 s of log time in chunks of 0.5 s: 5 chunks, zstd, each with message indexes
    assert stats.chunk_count == len(summary.chunk_indexes) == 5
    assert all(ci.compression == "zstd" and ci.message_index_offsets for ci in summary.chunk_indexes)
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert schema.name == TOPICS[channel.topic] and schema.encoding == "ros2msg"
        assert schema.data.decode() == msgdefs.schema_text(schema.name)
        assert channel.message_encoding == "cdr"
        assert channel.metadata["topic_type_hash"] == msgdefs.type_hash(schema.name)
        qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert isinstance(qos, list) and len(qos) == 1
        assert set(qos[0]) == {"history", "depth", "reliability", "durability", "deadline",
                               "lifespan", "liveliness", "liveliness_lease_duration",
                               "avoid_ros_namespace_conventions"}
        assert qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
        assert qos[0]["reliability"] == ("best_effort" if channel.topic == "/clock" else "reliable")


def test_qos_yaml_is_rosbag2_text():
    assert QosProfile(depth=5).yaml_item().splitlines() == [
        "- history: keep_last", "  depth: 5", "  reliability: reliable", "  durability: volatile",
        "  deadline:", "    sec: 9223372036", "    nsec: 854775807",
        "  lifespan:", "    sec: 9223372036", "    nsec: 854775807",
        "  liveliness: automatic",
        "  liveliness_lease_duration:", "    sec: 9223372036", "    nsec: 854775807",
        "  avoid_ros_namespace_conventions: false"]
    with pytest.raises(InputError, match="qos.reliability"):
        QosProfile(reliability="sometimes")


def test_same_messages_give_identical_files_and_digests(tmp_path):
    a = write_bag(tmp_path / "a.mcap", steps=60)
    b = write_bag(tmp_path / "b.mcap", steps=60)
    assert hashlib.sha256(a.read_bytes()).digest() == hashlib.sha256(b.read_bytes()).digest()
    # the digest does not depend on chunking or compression, only on the message stream
    c = write_bag(tmp_path / "c.mcap", steps=60, chunk_interval_s=0.05, compression="lz4")
    assert a.read_bytes() != c.read_bytes()
    assert reader.payload_digest(a) == reader.payload_digest(c)
    d = write_bag(tmp_path / "d.mcap", steps=61)
    assert reader.payload_digest(a) != reader.payload_digest(d)
    assert reader.payload_digest(a, topics=["/clock"]) != reader.payload_digest(d, topics=["/clock"])


class LibraryPathWriter(BagWriter):
    """A BagWriter whose messages go through the mcap Writer's own add_message."""

    def _append(self, channel_id, sequence, log_time_ns, publish_time_ns, payload):
        self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=payload,
                                 publish_time=publish_time_ns, sequence=sequence)


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_messages_are_laid_out_as_the_mcap_writer_lays_them_out(tmp_path, compression):
    """BagWriter packs its Message records, message indexes and statistics itself; the file is
    byte for byte the one mcap's Writer.add_message makes of the same calls, log times out of
    order, explicit publish times and sequences included."""
    def write(cls, path):
        with cls(path, chunk_interval_s=0.05, compression=compression) as bag:
            for topic, type_name in TOPICS.items():
                bag.add_topic(topic, type_name)
            for k in range(40):
                for i, (topic, msg) in enumerate(messages_at(k).items()):
                    t = (k * STEP_NS + 5 * STEP_NS) if i == 1 and k % 7 == 0 else k * STEP_NS
                    if i == 2:
                        bag.write(topic, cdr.encode(TOPICS[topic], msg), t,
                                  publish_time_ns=t + 5, sequence=1000 - k)
                    else:
                        bag.write_message(topic, msg, t)
        return path.read_bytes()

    ours = write(BagWriter, tmp_path / "ours.mcap")
    theirs = write(LibraryPathWriter, tmp_path / "theirs.mcap")
    assert ours == theirs
    with open(tmp_path / "ours.mcap", "rb") as handle:
        stats = make_reader(handle).get_summary().statistics
    assert stats.message_count == 160 and stats.message_end_time == 40 * STEP_NS
    assert stats.chunk_count >= 8


def test_read_messages_in_log_time_order(tmp_path):
    path = write_bag(tmp_path / "run.mcap", steps=30)
    items = list(reader.read_messages(path, topics=["/clock", "/wt1/wind/inflow"]))
    assert len(items) == 60
    assert [m.log_time_ns for m in items] == sorted(m.log_time_ns for m in items)
    topic, type_name, log_time_ns, payload = items[-1]
    assert type_name == TOPICS[topic] and log_time_ns == 29 * STEP_NS
    assert cdr.decode(type_name, payload) == messages_at(29)[topic]
    info = reader.bag_info(path)
    assert info.message_count == 120 and [t.message_count for t in info.topics] == [30] * 4
    assert "Count: 30" in info.format()
    with pytest.raises(InputError, match="/nope"):
        list(reader.read_messages(path, topics=["/nope"]))


def test_writer_finishes_the_file_when_the_body_raises(tmp_path):
    path = tmp_path / "interrupted.mcap"
    with pytest.raises(RuntimeError):
        with BagWriter(path) as bag:
            bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
            for k in range(10):
                bag.write_message("/clock", {"clock": cdr.stamp(k)}, k)
            raise RuntimeError("simulated failure")
    assert bag.closed
    assert len(list(reader.read_messages(path))) == 10


def test_writer_input_errors(tmp_path):
    path = tmp_path / "x.mcap"
    with BagWriter(path) as bag:
        with pytest.raises(InputError, match="fully qualified"):
            bag.add_topic("clock", "rosgraph_msgs/msg/Clock")
        with pytest.raises(msgdefs.MessageTypeNotFound, match="nosuch_msgs/msg/T"):
            bag.add_topic("/x", "nosuch_msgs/msg/T")
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        with pytest.raises(InputError, match="rosgraph_msgs/msg/Clock"):
            bag.add_topic("/clock", "std_msgs/msg/String")
        with pytest.raises(InputError, match="add_topic"):
            bag.write("/other", b"\x00\x01\x00\x00", 0)
        with pytest.raises(InputError, match="log_time_ns"):
            bag.write("/clock", cdr.encode("rosgraph_msgs/msg/Clock", {}), -1)
        with pytest.raises(InputError, match="payload"):
            bag.write("/clock", "text", 0)
    with pytest.raises(InputError, match="does not exist yet"):
        BagWriter(path)
    with pytest.raises(InputError, match="compression"):
        BagWriter(tmp_path / "y.mcap", compression="gzip")
    with pytest.raises(InputError, match="closed"):
        bag.add_topic("/clock2", "rosgraph_msgs/msg/Clock")


def test_reader_refuses_malformed_bags(tmp_path):
    with pytest.raises(InputError, match="existing"):
        reader.open_bag(tmp_path / "missing.mcap")
    text = tmp_path / "text.mcap"
    text.write_text("not a bag")
    with pytest.raises(InputError, match="MCAP magic"):
        reader.open_bag(text)

    other_profile = tmp_path / "profile.mcap"
    with open(other_profile, "wb") as handle:
        writer = Writer(handle)
        writer.start(profile="ros1", library="test")
        writer.finish()
    with pytest.raises(InputError, match="profile 'ros2'"):
        reader.open_bag(other_profile)

    schemaless = tmp_path / "schemaless.mcap"
    with open(schemaless, "wb") as handle:
        writer = Writer(handle)
        writer.start(profile="ros2", library="test")
        channel = writer.register_channel("/clock", "cdr", 0)
        writer.add_message(channel, 0, cdr.encode("rosgraph_msgs/msg/Clock", {}), 0)
        writer.finish()
    with pytest.raises(InputError, match="schema for every channel"):
        reader.open_bag(schemaless)

    unfinished = tmp_path / "unfinished.mcap"
    whole = write_bag(tmp_path / "whole.mcap", steps=20).read_bytes()
    unfinished.write_bytes(whole[: len(whole) // 2])
    with pytest.raises(InputError, match="bag-repair"):
        reader.open_bag(unfinished)
