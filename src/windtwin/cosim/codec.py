"""The topic codec: a node's outputs to CDR bytes and received bytes to its inputs.

Everything here follows from the wiring table (`windtwin.cosim.wiring`): which port fills which
JointState entry and field, and which output feeds which input. The offline master and the ROS
nodes both use it, so the payloads of an offline run and of a live run are the same bytes.

The layout of a twin message never changes during a run (the entry names are fixed), only the
stamp and the float64 values do. So each topic's bytes are produced from a template: the
message is encoded once by `windtwin.bag.cdr` (the one CDR encoder, padding zeroed), the
byte offset of every value is found in that encoding, and each step only the stamp and the
values are written (pre-built payload templates: no dicts, no per-entry Python). Decoding reads
the float64 values at those offsets with numpy when the payload has the template's layout, and
falls back to the full CDR decoder (entries looked up by name) when it does not.
"""

from __future__ import annotations

import struct
from typing import Mapping

import numpy as np

from windtwin.bag import cdr
from windtwin.cosim.wiring import CLOCK, JOINT_FIELDS, JOINT_STATE, VECTOR_AXES, Topic, Wiring

_F8 = np.dtype("<f8")
_STAMP = struct.Struct("<iI")
STAMP_OFFSET = 4  # after the encapsulation header: int32 sec, uint32 nanosec


def split_stamp(stamp_ns: int) -> tuple[int, int]:
    return divmod(int(stamp_ns), 1_000_000_000)


def frame_id(namespace: str, frame: str) -> str:
    ns = namespace.strip("/")
    return f"{ns}/{frame}" if ns else frame


def clock_payload(stamp_ns: int) -> bytes:
    sec, nanosec = split_stamp(stamp_ns)
    return cdr.encode(CLOCK, {"clock": {"sec": sec, "nanosec": nanosec}})


def _sentinel(k: int) -> float:
    """A float64 (about 1.0) whose bytes A5 A5 k k 00 5A F0 3F are distinct for each slot k."""
    return struct.unpack("<d", struct.pack("<Q", 0x3FF0_5A00_0000_A5A5 | ((k & 0xFFFF) << 16)))[0]


class TopicLayout:
    """One topic's template: its static bytes and where each value goes."""

    def __init__(self, topic: Topic, dims: Mapping[str, int], namespace: str):
        self.topic = topic
        self.type = topic.type
        self.frame = frame_id(namespace, topic.frame)
        if topic.type == JOINT_STATE:
            self.names = [name for g in topic.entries for name in g.expand(dims)]
            self.group_names = [g.expand(dims) for g in topic.entries]
            self.fields = [f for f in JOINT_FIELDS if any(getattr(g, f) is not None for g in topic.entries)]
            probe = self._joint_message(lambda k: _sentinel(k))
            zero = self._joint_message(lambda k: 0.0)
        else:
            self.names, self.group_names, self.fields = [], [], list(VECTOR_AXES)
            probe = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": self.frame},
                     "vector": {a: _sentinel(i) for i, a in enumerate(VECTOR_AXES)}}
            zero = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": self.frame},
                    "vector": {a: 0.0 for a in VECTOR_AXES}}
        self.template = cdr.encode(self.type, zero)
        probe_bytes = cdr.encode(self.type, probe)
        self.value_offsets = self._find_offsets(probe_bytes)
        # static pieces between the stamp and the value runs (for a byte-exact join)
        self._static_check = self._static_regions()

    # -- building the template ------------------------------------------------------------------
    def _joint_message(self, value) -> dict:
        n = len(self.names)
        arrays = {}
        k = 0
        for f in JOINT_FIELDS:
            if f in self.fields:
                arrays[f] = [value(k + j) for j in range(n)]
                k += n
            else:
                arrays[f] = []
        return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": self.frame}, "name": self.names,
                **arrays}

    def _find_offsets(self, probe: bytes) -> np.ndarray:
        """Byte offset of every value slot, in order (fields in order, entries in order)."""
        count = len(self.fields) * (len(self.names) if self.type == JOINT_STATE else 1)
        offsets = []
        for k in range(count):
            pattern = struct.pack("<d", _sentinel(k))
            at = probe.find(pattern)
            if at < 0 or probe.find(pattern, at + 1) >= 0:
                raise RuntimeError(f"codec: cannot place value {k} of {self.topic.name} in its CDR template")
            offsets.append(at)
        offsets = np.array(offsets, dtype=np.int64)
        self.field_start: dict[str, int] = {}  # field or axis -> byte offset of its first value
        if self.type == JOINT_STATE:
            n = len(self.names)
            for i, f in enumerate(self.fields):
                run = offsets[i * n:(i + 1) * n]
                if np.any(np.diff(run) != 8):
                    raise RuntimeError(f"codec: the {f} values of {self.topic.name} are not contiguous")
                self.field_start[f] = int(run[0])
        else:
            self.field_start = {a: int(offsets[i]) for i, a in enumerate(VECTOR_AXES)}
        return offsets

    def _static_regions(self) -> list[tuple[int, int]]:
        """(start, end) byte ranges that carry neither the stamp nor a value."""
        dynamic = np.zeros(len(self.template), dtype=bool)
        dynamic[STAMP_OFFSET:STAMP_OFFSET + 8] = True
        for off in self.value_offsets:
            dynamic[off:off + 8] = True
        regions, start = [], None
        for i, d in enumerate(dynamic):
            if not d and start is None:
                start = i
            elif d and start is not None:
                regions.append((start, i))
                start = None
        if start is not None:
            regions.append((start, len(dynamic)))
        return regions

    # -- use --------------------------------------------------------------------------------------
    def matches(self, payload: bytes) -> bool:
        """The payload has this template's layout (same length and static bytes)."""
        if len(payload) != len(self.template):
            return False
        t = self.template
        return all(payload[a:b] == t[a:b] for a, b in self._static_check)


class TopicCodec:
    """Encodes the outputs of any node of the table; decodes the inputs of the nodes whose units
    it is given (their input port sizes say how many entries each input takes).

    wiring: the table; dims: {"blades": nb, "elements": ne}; namespace: the turbine's (frame
    ids carry it); units: node -> Subsystem (a node process passes only its own unit).
    """

    def __init__(self, wiring: Wiring, dims: Mapping[str, int], namespace: str,
                 units: Mapping[str, object] | None = None):
        self.wiring = wiring
        self.dims = dict(dims)
        self.namespace = namespace
        self.layouts = {t.name: TopicLayout(t, dims, namespace) for t in wiring.topics}
        self._encoders = {node: self._encoder(node) for node in wiring.node_names}
        self._decoders = {node: self._decoder(node, unit) for node, unit in (units or {}).items()}

    # -- encoding ---------------------------------------------------------------------------
    def _encoder(self, node: str):
        topic = self.wiring.topic_of(node)
        layout = self.layouts[topic.name]
        pieces = []  # (port, size of the port, field-block position, entries count)
        if topic.type == JOINT_STATE:
            n = len(layout.names)
            total = len(layout.fields) * n
            start = 0
            for g, names in zip(topic.entries, layout.group_names):
                for fi, f in enumerate(layout.fields):
                    port = getattr(g, f)
                    if port is not None:
                        pieces.append((port, fi * n + start, len(names)))
                start += len(names)
        else:
            total = 3
            for i, axis in enumerate(VECTOR_AXES):
                if axis in topic.axes:
                    pieces.append((topic.axes[axis], i, 1))
        offsets = layout.value_offsets
        # contiguous runs of value slots, to write with one slice each
        runs = []
        begin = 0
        for k in range(1, total + 1):
            if k == total or offsets[k] != offsets[k - 1] + 8:
                runs.append((int(offsets[begin]), begin, k))
                begin = k
        return layout, pieces, total, runs

    def encode(self, node: str, outputs: Mapping[str, np.ndarray], stamp_ns: int) -> bytes:
        """CDR bytes of the topic `node` publishes for its outputs at stamp_ns."""
        layout, pieces, total, runs = self._encoders[node]
        values = np.zeros(total, dtype=_F8)
        for port, at, count in pieces:
            values[at:at + count] = np.asarray(outputs[port], dtype=float).ravel()
        buf = bytearray(layout.template)
        _STAMP.pack_into(buf, STAMP_OFFSET, *split_stamp(stamp_ns))
        raw = values.tobytes()
        for offset, lo, hi in runs:
            buf[offset:offset + 8 * (hi - lo)] = raw[8 * lo:8 * hi]
        return bytes(buf)

    def message(self, node: str, outputs: Mapping[str, np.ndarray], stamp_ns: int) -> dict:
        """The same message as a dict (for tools and tests)."""
        topic = self.wiring.topic_of(node)
        return cdr.decode(topic.type, self.encode(node, outputs, stamp_ns))

    # -- decoding ---------------------------------------------------------------------------
    def _decoder(self, node: str, unit):
        plan = []  # (input port, topic, kind, offsets or (names, field), reduce, size)
        for port in unit.input_ports:
            c = self.wiring.input_source(node, port.name)
            topic = self.wiring.topic_of(c.source[0])
            layout = self.layouts[topic.name]
            places = topic.port_fields().get(c.source[1])
            group, fld = places[0]
            if group is None:
                first = layout.field_start[fld]
                names = None
                count = 1
            else:
                gi = topic.entries.index(group)
                before = sum(len(n) for n in layout.group_names[:gi])
                names = layout.group_names[gi]
                first = layout.field_start[fld] + 8 * before
                count = len(names)
            take = count if (c.reduce == "sum" or port.size == count) else 1
            plan.append((port.name, topic.name, fld, first, take, names, c.reduce))
        return plan

    def inputs(self, node: str, payloads: Mapping[str, bytes]) -> dict[str, np.ndarray]:
        """Input ports of `node` from the payloads (topic -> bytes) of the topics it reads."""
        u = {}
        fallback: dict[str, dict] = {}
        for port, topic, fld, first, take, names, reduce in self._decoders[node]:
            payload = payloads[topic]
            layout = self.layouts[topic]
            if layout.matches(payload):
                values = np.frombuffer(payload, dtype=_F8, count=take, offset=first).astype(float)
            else:
                values = self._by_name(topic, payload, fld, names, take, fallback)
            u[port] = np.array([float(np.sum(values))]) if reduce == "sum" else values
        return u

    def _by_name(self, topic: str, payload: bytes, fld: str, names, take: int, cache: dict) -> np.ndarray:
        """Values of a payload whose layout is not the template's, looked up by entry name."""
        from windtwin.errors import InputError

        layout = self.layouts[topic]
        msg = cache.get(topic)
        if msg is None:
            msg = cache[topic] = cdr.decode(layout.type, payload)
        if names is None:
            return np.array([float(msg["vector"][fld])])
        have = list(msg["name"])
        values = msg[fld]
        out = []
        for name in names[:take]:
            if name not in have or have.index(name) >= len(values):
                raise InputError(f"{topic} entry", name, f"an entry with a {fld} value (entries: {have[:8]})")
            out.append(float(values[have.index(name)]))
        return np.array(out)
