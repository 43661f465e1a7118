"""A rosbag2-compatible MCAP writer for CDR payloads (no ROS needed).

`BagWriter` lays a file out the way rosbag2's MCAP storage plugin (Jazzy) does, so that
`ros2 bag info/play`, rosbags and Foxglove read it: header profile `ros2`, one schema per
message type (name `pkg/msg/Type`, encoding `ros2msg`, the type's full .msg text, see
`windtwin.bag.msgdefs.schema_text`), one channel per topic (message encoding `cdr`, metadata
`offered_qos_profiles` in rosbag2's YAML form and `topic_type_hash` RIHS01), chunked messages
with message indexes, chunk indexes, statistics and summary offsets (written by the `mcap`
package's Writer on `close()`). The Message records and their index entries are packed here, one
`struct` call each (`BagWriter._append`): the bytes mcap's `add_message` writes, at about a
third of its cost (tests/test_bag_writer.py holds the two to the same file).

Crash safety: a chunk is closed and handed to the operating system as soon as it holds
`chunk_interval_s` of log time or `chunk_size` bytes (or `max_unflushed_wall_s` of wall time,
when given), so a writer killed with SIGKILL loses at most the messages of its open chunk; the
unfinished file (no summary, no footer) is made whole again by `windtwin.bag.repair`. Chunk
boundaries depend only on the data (log time and size) unless `max_unflushed_wall_s` is set,
so the same messages give a byte-identical file.

rosbag2 sources followed: rosbag2_storage_mcap/src/mcap_storage.cpp (`create_topic`, `write`),
rosbag2_storage/src/rosbag2_storage/qos.cpp (QoS YAML: string policy names, durations as
{sec, nsec}), rmw/qos_string_conversions (policy names).
"""

from __future__ import annotations

import copy
import itertools
import numbers
import os
import signal
import struct
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer

import windtwin
from windtwin.bag import cdr, msgdefs
from windtwin.errors import InputError, RecordingError

try:
    from mcap import __version__ as _MCAP_VERSION
except ImportError:  # pragma: no cover
    _MCAP_VERSION = "?"

PROFILE = "ros2"
LIBRARY = f"windtwin {windtwin.__version__} (mcap-python {_MCAP_VERSION})"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"

# RMW_DURATION_INFINITE {sec, nsec}: what Fast DDS reports for an unset deadline/lifespan/lease.
DURATION_INFINITE = (9223372036, 854775807)

HISTORY = ("keep_last", "keep_all", "system_default", "unknown")
RELIABILITY = ("reliable", "best_effort", "system_default", "best_available", "unknown")
DURABILITY = ("volatile", "transient_local", "system_default", "best_available", "unknown")
LIVELINESS = ("automatic", "manual_by_topic", "system_default", "best_available", "unknown")

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE, "": CompressionType.NONE}
# The head a Message record adds to its payload inside a chunk: opcode 1, record length 8,
# channel id 2, sequence 4, log time 8, publish time 8 bytes (MCAP specification, Message record).
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_RECORD_OVERHEAD = _MESSAGE_HEAD.size     # 31
_MESSAGE, _MESSAGE_INDEX = int(Opcode.MESSAGE), int(Opcode.MESSAGE_INDEX)


class _PackedMessageIndex(MessageIndex):
    """A chunk's Message Index record for one channel (channel id, byte length of the entries,
    then log time and offset of each message), written in one pack instead of mcap's two
    packs an entry; the same bytes."""

    def write(self, stream) -> None:
        n = len(self.records)
        stream.write(struct.pack(f"<BQHI{2 * n}Q", _MESSAGE_INDEX, 6 + 16 * n, self.channel_id,
                                 16 * n, *itertools.chain.from_iterable(self.records)))


@dataclass(frozen=True)
class QosProfile:
    """An offered QoS profile as rosbag2 stores it (policy names as rmw spells them)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = DURATION_INFINITE
    lifespan: tuple[int, int] = DURATION_INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = DURATION_INFINITE
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (("history", HISTORY), ("reliability", RELIABILITY),
                              ("durability", DURABILITY), ("liveliness", LIVELINESS)):
            if getattr(self, name) not in allowed:
                raise InputError(f"qos.{name}", getattr(self, name), " | ".join(allowed))
        if not isinstance(self.depth, int) or self.depth < 0:
            raise InputError("qos.depth", self.depth, "an integer >= 0")
        for name in ("deadline", "lifespan", "liveliness_lease_duration"):
            value = getattr(self, name)
            if (not isinstance(value, (tuple, list)) or len(value) != 2
                    or not all(isinstance(v, int) and v >= 0 for v in value)):
                raise InputError(f"qos.{name}", value, "(sec, nsec), two integers >= 0")

    @classmethod
    def from_dict(cls, values: Mapping) -> "QosProfile":
        known = set(cls.__dataclass_fields__)
        unknown = set(values) - known
        if unknown:
            raise InputError("qos", sorted(unknown), f"keys among {sorted(known)}")
        fixed = dict(values)
        for name in ("deadline", "lifespan", "liveliness_lease_duration"):
            if isinstance(fixed.get(name), Mapping):
                fixed[name] = (fixed[name]["sec"], fixed[name]["nsec"])
        return cls(**fixed)

    def yaml_item(self) -> str:
        """This profile as one item of rosbag2's `offered_qos_profiles` YAML list."""
        def duration(name: str, value: tuple[int, int]) -> str:
            return f"  {name}:\n    sec: {value[0]}\n    nsec: {value[1]}"
        return "\n".join([
            f"- history: {self.history}",
            f"  depth: {self.depth}",
            f"  reliability: {self.reliability}",
            f"  durability: {self.durability}",
            duration("deadline", self.deadline),
            duration("lifespan", self.lifespan),
            f"  liveliness: {self.liveliness}",
            duration("liveliness_lease_duration", self.liveliness_lease_duration),
            f"  avoid_ros_namespace_conventions: {'true' if self.avoid_ros_namespace_conventions else 'false'}",
        ])


def qos_profiles_yaml(qos: "QosProfile | Mapping | str | Iterable | None") -> str:
    """rosbag2's `offered_qos_profiles` text: a YAML list, one item per publisher's profile.

    `None` gives one default profile (keep_last 10, reliable, volatile, as rclpy's default);
    a string is taken as already-serialized YAML (for instance copied from another bag).
    """
    if qos is None:
        profiles = [QosProfile()]
    elif isinstance(qos, str):
        return qos
    elif isinstance(qos, QosProfile):
        profiles = [qos]
    elif isinstance(qos, Mapping):
        profiles = [QosProfile.from_dict(qos)]
    else:
        profiles = [p if isinstance(p, QosProfile) else QosProfile.from_dict(p) for p in qos]
    if not profiles:
        return "[]"
    return "\n".join(p.yaml_item() for p in profiles)


class BagWriter:
    """Writes one rosbag2-style `.mcap` file; use as a context manager or call `close()`.

    Parameters: `chunk_interval_s` (log time a chunk may span before it is written),
    `chunk_size` (uncompressed bytes a chunk may hold), `compression` ('zstd', 'lz4' or
    'none'), `max_unflushed_wall_s` (optional wall-clock bound on unwritten data, for live
    recording; makes chunk boundaries, not payloads, depend on timing), `fsync` (fsync after
    each chunk, to survive power loss and not only a killed process), `overwrite`.
    """

    def __init__(self, path: str | os.PathLike, *, chunk_interval_s: float = 1.0,
                 chunk_size: int = 1 << 20, compression: str = "zstd",
                 max_unflushed_wall_s: float | None = None, fsync: bool = False,
                 overwrite: bool = False, library: str = LIBRARY, profile: str = PROFILE):
        self.path = Path(path)
        if compression not in _COMPRESSION:
            raise InputError("compression", compression, "zstd, lz4 or none")
        if not chunk_interval_s > 0:
            raise InputError("chunk_interval_s", chunk_interval_s, "a time > 0 s")
        if not (isinstance(chunk_size, int) and chunk_size > 0):
            raise InputError("chunk_size", chunk_size, "a byte count > 0")
        if max_unflushed_wall_s is not None and not max_unflushed_wall_s > 0:
            raise InputError("max_unflushed_wall_s", max_unflushed_wall_s, "a time > 0 s or None")
        if self.path.is_dir():
            raise InputError("bag path", str(self.path), "a file path (it is a directory)")
        if self.path.exists() and not overwrite:
            raise InputError("bag path", str(self.path), "a path that does not exist yet "
                             "(or overwrite=True)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._interval_ns = int(round(chunk_interval_s * 1e9))
        self._chunk_size = chunk_size
        self._max_wall = max_unflushed_wall_s
        self._fsync = fsync
        self.failure: RecordingError | None = None
        try:
            self._file = open(self.path, "wb")
            self._writer = Writer(self._file, chunk_size=1 << 62,
                                  compression=_COMPRESSION[compression])
            self._writer.start(profile=profile, library=library)
            self._file.flush()
        except OSError as exc:
            raise InputError("bag path", str(self.path), f"a file that can be written ({exc.strerror})") from None
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._sequence: dict[int, int] = {}
        self._chunk_bytes = 0
        self._chunk_first_log = 0
        self._chunk_first_wall = 0.0
        self._chunk_messages = 0
        self.message_count = 0
        self.chunks_written = 0
        self._closed = False
        self._last_log_ns = 0
        self._mark_good()

    # ----- topics -----------------------------------------------------------------------------

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema once per name (re-registering the same name returns its id)."""
        if name in self._schemas:
            return self._schemas[name]
        schema_id = self._writer.register_schema(name=name, encoding=encoding, data=data)
        self._schemas[name] = schema_id
        return schema_id

    def add_channel(self, topic: str, schema_name: str, schema_id: int,
                    message_encoding: str = MESSAGE_ENCODING,
                    metadata: Mapping[str, str] | None = None) -> int:
        """Register a channel for a topic with a registered schema; returns the channel id."""
        self._check_open()
        if topic in self._channels:
            channel_id, existing = self._channels[topic]
            if existing != schema_name:
                raise InputError(f"topic {topic} type", schema_name,
                                 f"{existing}, the type it was added with")
            return channel_id
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=message_encoding, schema_id=schema_id,
            metadata=dict(metadata or {}))
        self._channels[topic] = (channel_id, schema_name)
        self._sequence[channel_id] = 0
        return channel_id

    def add_topic(self, topic: str, type_name: str, qos=None, type_hash: str | None = None) -> int:
        """Add a topic of an installed ROS type ('pkg/msg/Type'); returns its channel id.

        `qos`: a `QosProfile`, a dict of its fields, a list of those (one per publisher), a
        YAML string, or None (rclpy's default profile). `type_hash`: RIHS01 string, by default
        read from the type's `.json` description (or computed from the .msg files).
        """
        self._check_open()
        if not isinstance(topic, str) or not topic.startswith("/") or len(topic) < 2:
            raise InputError("topic", topic, "a fully qualified topic name such as /wt1/aero/loads")
        name = msgdefs.normalize_type_name(type_name)
        if topic in self._channels:
            return self.add_channel(topic, name, 0)
        schema_id = self._schemas.get(name)
        if schema_id is None:
            text = msgdefs.schema_text(name)
            schema_id = self.add_schema(name, SCHEMA_ENCODING, text.encode("utf-8"))
        metadata = {
            "offered_qos_profiles": qos_profiles_yaml(qos),
            "topic_type_hash": type_hash or msgdefs.type_hash_or_computed(name),
        }
        return self.add_channel(topic, name, schema_id, MESSAGE_ENCODING, metadata)

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> type name of the topics added so far."""
        return {topic: type_name for topic, (_, type_name) in self._channels.items()}

    # ----- messages ---------------------------------------------------------------------------

    def write(self, topic: str, payload: bytes, log_time_ns: int,
              publish_time_ns: int | None = None, sequence: int | None = None) -> None:
        """Append one serialized (CDR) message; `log_time_ns` orders playback."""
        entry = self._channels.get(topic)
        if entry is None:
            self._check_open()
            raise InputError("topic", topic, f"a topic added with add_topic ({sorted(self._channels)})")
        if self._closed:
            self._check_open()
        if type(payload) is not bytes:
            if not isinstance(payload, (bytearray, memoryview)):
                raise InputError(f"payload on {topic}", type(payload).__name__, "bytes")
            payload = bytes(payload)
        if type(log_time_ns) is not int:
            if not isinstance(log_time_ns, numbers.Integral):
                raise InputError(f"log_time_ns on {topic}", log_time_ns, "an integer >= 0 (ns)")
            log_time_ns = int(log_time_ns)
        if log_time_ns < 0:
            raise InputError(f"log_time_ns on {topic}", log_time_ns, "an integer >= 0 (ns)")
        channel_id = entry[0]
        if sequence is None:
            sequence = self._sequence[channel_id]
            self._sequence[channel_id] = (sequence + 1) & 0xFFFFFFFF
        if self._chunk_messages == 0:
            self._chunk_first_log = log_time_ns
            if self._max_wall is not None:
                self._chunk_first_wall = time.monotonic()
        self._append(channel_id, sequence, log_time_ns,
                     log_time_ns if publish_time_ns is None else publish_time_ns, payload)
        self._last_log_ns = log_time_ns
        self.message_count += 1
        self._chunk_messages += 1
        self._chunk_bytes += _MESSAGE_RECORD_OVERHEAD + len(payload)
        if (self._chunk_bytes >= self._chunk_size
                or log_time_ns - self._chunk_first_log >= self._interval_ns
                or (self._max_wall is not None
                    and time.monotonic() - self._chunk_first_wall >= self._max_wall)):
            self.flush()

    def _append(self, channel_id: int, sequence: int, log_time_ns: int, publish_time_ns: int,
                payload: bytes) -> None:
        """Add one Message record to the open chunk: the bytes, the message index entry and the
        statistics the mcap Writer's `add_message` makes (mcap 1.6.0, pinned), in one pack of
        the record's head instead of a record object and seven packs. The writer's chunk never
        closes itself (its chunk_size is 2**62): `write` decides when a chunk is written."""
        w = self._writer
        chunk = w._Writer__chunk_builder
        out = chunk.record_writer._buffer
        index = chunk.message_indices.get(channel_id)
        if index is None:
            index = chunk.message_indices[channel_id] = _PackedMessageIndex(channel_id=channel_id,
                                                                                records=[])
        index.records.append((log_time_ns, out.tell()))
        if chunk.num_messages == 0 or log_time_ns < chunk.message_start_time:
            chunk.message_start_time = log_time_ns
        if log_time_ns > chunk.message_end_time:
            chunk.message_end_time = log_time_ns
        chunk.num_messages += 1
        out.write(_MESSAGE_HEAD.pack(_MESSAGE, 22 + len(payload), channel_id, sequence,
                                     log_time_ns, publish_time_ns))
        out.write(payload)
        stats = w._Writer__statistics
        if stats.message_count == 0 or log_time_ns < stats.message_start_time:
            stats.message_start_time = log_time_ns
        if log_time_ns > stats.message_end_time:
            stats.message_end_time = log_time_ns
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1

    def write_message(self, topic: str, msg: dict, log_time_ns: int,
                      publish_time_ns: int | None = None) -> None:
        """Encode a message dict with `windtwin.bag.cdr` and write it."""
        entry = self._channels.get(topic)
        if entry is None:
            raise InputError("topic", topic, f"a topic added with add_topic ({sorted(self._channels)})")
        self.write(topic, cdr.encode(entry[1], msg), log_time_ns, publish_time_ns)

    def flush(self) -> None:
        """Close the open chunk (if it holds messages) and hand the bytes to the OS."""
        if self._closed:
            return
        try:
            self._writer.flush()
            if self._fsync:
                os.fsync(self._file.fileno())
        except OSError as exc:
            self._salvage(exc)
        if self._chunk_messages:
            self.chunks_written += 1
        self._chunk_messages = 0
        self._chunk_bytes = 0
        self._mark_good()

    def close(self) -> None:
        """Write the last chunk, indexes, statistics, summary and footer; idempotent."""
        if self._closed:
            return
        try:
            self._writer.finish()
            self._file.flush()
            if self._fsync:
                os.fsync(self._file.fileno())
        except OSError as exc:
            self._salvage(exc)
        if self._chunk_messages:
            self.chunks_written += 1
        self._closed = True
        self._file.close()

    # ----- a full disk or a file-size limit ----------------------------------------------------
    # The mcap Writer (pinned, 1.6.0) keeps its chunk indexes and statistics in memory and writes
    # them on finish(). After every chunk that reached the OS the writer's state is noted; when
    # a write fails, the file is cut back to the end of that chunk (which frees the space the
    # failed chunk took), the writer's state is set back to the note, and finish() is tried
    # once: the footer is small, so it often fits. If it does not, the file is cut back again
    # and left unfinished but complete up to that chunk, which `bag-repair` recovers.

    def _mark_good(self) -> None:
        w = self._writer
        self._good = (self._file.tell(), len(w._Writer__chunk_indices), copy.deepcopy(w._Writer__statistics),
                      self.message_count, self._last_log_ns)

    def _salvage(self, exc: OSError) -> None:
        from mcap.data_stream import RecordBuilder

        offset, chunks, statistics, messages, t_ns = self._good
        old = self._file
        try:
            os.ftruncate(old.fileno(), offset)
        except OSError:
            pass
        try:
            old.raw.close()  # drops the buffer that holds the bytes that did not fit
            old.close()
        except (OSError, ValueError):
            pass
        self._file = open(self.path, "r+b")
        self._file.seek(offset)
        w = self._writer
        w._Writer__stream = self._file
        del w._Writer__chunk_indices[chunks:]
        w._Writer__statistics = statistics
        w._Writer__record_builder = RecordBuilder()
        w._Writer__chunk_builder.reset()
        self.message_count, self._chunk_messages = messages, 0
        finished = True
        try:
            w.finish()
            self._file.flush()
        except OSError:
            finished = False
            try:
                self._file.raw.close()
                self._file.close()
            except (OSError, ValueError):
                pass
            os.truncate(self.path, offset)
        if not self._file.closed:
            self._file.close()
        self._closed = True
        self.failure = RecordingError(str(self.path), t_ns, exc.strerror or str(exc), finished, messages)
        raise self.failure

    @property
    def closed(self) -> bool:
        return self._closed

    def _check_open(self) -> None:
        if self.failure is not None:
            raise self.failure
        if self._closed:
            raise InputError("bag writer", str(self.path), "an open writer (it was closed)")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def exit_on_sigterm() -> None:
    """Turn SIGTERM into SystemExit(143) so that `with BagWriter(...)` blocks finish the file.

    Python's default SIGTERM action ends the process without unwinding; SIGINT already raises
    KeyboardInterrupt. Call from the main thread of a recording process.
    """
    def _raise(signum, frame):  # noqa: ARG001 - signal handler signature
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, _raise)
