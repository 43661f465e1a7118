"""The topic codec: a node's outputs to CDR bytes and received bytes to its inputs.

Everything here follows from the wiring table (`windtwin.cosim.wiring`): which port fills which
JointState entry and field, and which output feeds which input. The offline master and the ROS
nodes both use it, so the payloads of an offline run and of a live run are the same bytes.

The layout of a twin message never changes during a run (the entry names are fixed), only the
stamp and the float64 values do. So each topic's bytes are produced from a template: the
message is encoded once by `windtwin.bag.cdr` (the one CDR encoder, padding zeroed), the
byte offset of every value is found in that encoding, and each step only the stamp and the
values are written (pre-built payload templates: no dicts, no per-entry Python). All the
templates sit in one buffer placed so that every value is a slot of one float64 view of it:
a port's values are written through a view of its slots, and one finiteness check over the
value slots covers every topic (`all_finite`). Decoding views the payload after its header as
float64 slots when it has the template's layout (a payload the codec made itself has it
without a comparison) and takes each input as a slice, and falls back to the full CDR
decoder (entries looked up by name) when it does not.
"""

from __future__ import annotations

import math
import struct
from typing import Mapping

import numpy as np

from windtwin.bag import cdr
from windtwin.cosim.subsystem import CheckedInputs, entries_finite
from windtwin.cosim.wiring import CLOCK, JOINT_FIELDS, JOINT_STATE, VECTOR_AXES, Topic, Wiring

_F8 = np.dtype("<f8")
_STAMP = struct.Struct("<iI")
STAMP_OFFSET = 4  # after the encapsulation header: int32 sec, uint32 nanosec


def split_stamp(stamp_ns: int) -> tuple[int, int]:
    return divmod(int(stamp_ns), 1_000_000_000)


def frame_id(namespace: str, frame: str) -> str:
    ns = namespace.strip("/")
    return f"{ns}/{frame}" if ns else frame


_CLOCK_PAYLOAD = struct.Struct("<4siI")


def clock_payload(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock at stamp_ns as CDR: the encapsulation header, int32 sec, uint32
    nanosec (the bytes `cdr.encode` makes, in one pack; a stamp out of int32 seconds is left to
    `cdr.encode`, which names it)."""
    sec, nanosec = split_stamp(stamp_ns)
    try:
        return _CLOCK_PAYLOAD.pack(cdr.ENCAPSULATION_HEADER, sec, nanosec)
    except struct.error:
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
        self._static_pieces = [(a, b, self.template[a:b]) for a, b in self._static_regions()]
        self._length = len(self.template)
        self._matched = (None, None)   # the last payload that matched, its slots (None: not viewed yet)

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
        if np.any((offsets - STAMP_OFFSET) % 8 != 0):   # CDR aligns a float64 to 8 after the header
            raise RuntimeError(f"codec: a value of {self.topic.name} is not 8-aligned in its CDR template")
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
        """The payload has this template's layout (same length and static bytes). The last
        payload that matched is remembered, so the several inputs read from one message
        compare it once."""
        matched, _ = self._matched    # one attribute: read and replaced whole
        if payload is matched:
            return True
        if len(payload) != self._length:
            return False
        for a, b, static in self._static_pieces:
            if payload[a:b] != static:
                return False
        if type(payload) is bytes:      # immutable: the same object keeps matching
            self._matched = (payload, None)
        return True

    def slots(self, payload: bytes) -> np.ndarray | None:
        """The payload after its header as float64 slots (a read-only view: the value at byte
        offset o is slot (o - 4) // 8) when it has the template's layout, else None."""
        if not self.matches(payload):
            return None
        matched, slots = self._matched
        if matched is payload and slots is not None:
            return slots
        slots = self._view(payload)
        if type(payload) is bytes:
            self._matched = (payload, slots)
        return slots

    def made(self, payload: bytes) -> None:
        """`payload` was made from this template (the codec's own encoding): it matches without
        a comparison, its slots viewed when first read."""
        self._matched = (payload, None)

    @staticmethod
    def _view(payload: bytes) -> np.ndarray:
        return np.frombuffer(payload, dtype=_F8, count=(len(payload) - STAMP_OFFSET) // 8, offset=STAMP_OFFSET)


class _Encoder:
    """One node's payload, written in place: its bytes (a span of the codec's buffer of every
    template), where its stamp goes, a float64 view of the value slots of each port it carries
    and the indices of all its value slots in the buffer's float64 slots."""

    def __init__(self, layout: TopicLayout, span: memoryview, stamp_at: int, pieces: list,
                 value_slots: np.ndarray):
        self.layout, self.span, self.stamp_at = layout, span, stamp_at
        self.pieces, self.value_slots = pieces, value_slots


class _Decoder:
    """One node's inputs from the payloads it reads. `plan` has a row per input port (port, topic,
    layout, field, first slot, slot end, entry names, reduce); `unit` is the node's unit when every
    input has its port's size (else None: the unit's own check says which does not).

    The inputs taken as they are (no sum) are the bytes of their values joined into one new
    array per call, a run of consecutive values of a payload at a time (`gathers`: topic, layout,
    byte start and end of the run), and each such input is a view of that array (`views`: port,
    start, end).
    An input that sums entries (`sums`) is an array of its own. None of `gathers` when an input
    takes one entry of a group of several (its port's size is wrong; the one-by-one path serves it).
    """

    def __init__(self, plan: list, unit):
        self.plan, self.unit = plan, unit
        self.views, self.sums, runs = [], [], []
        size = 0
        for port, topic, layout, _fld, lo, hi, _names, reduce in plan:
            if reduce == "sum":
                self.sums.append((port, topic, layout, lo, hi))
                continue
            start, end = STAMP_OFFSET + 8 * lo, STAMP_OFFSET + 8 * hi     # the input's bytes in the payload
            if runs and runs[-1][0] == topic and runs[-1][3] == start:     # continues the last run
                runs[-1][3] = end
            else:
                runs.append([topic, layout, start, end])
            self.views.append((port, size, size + hi - lo))
            size += hi - lo
        self.size = size
        self.gathers = [tuple(r) for r in runs] if unit is not None else None
        self.from_buffer = None     # `TopicCodec.encoded_inputs`'s plan, made at its first call

    def finite(self, values: np.ndarray, u: Mapping[str, np.ndarray]) -> bool:
        """Every decoded value finite. A finite sum says so at once (an infinity or a NaN among
        the addends makes the sum infinite or NaN); a sum that is not finite is looked at entry
        by entry, since finite values can overflow to infinity together."""
        # Python floats: a sum that overflows is an infinity, without numpy's overflow warning
        total = sum(values.tolist()) + sum(float(u[port][0]) for port, *_ in self.sums)
        return math.isfinite(total) or (bool(np.isfinite(values).all()) and self.sums_finite(u))

    def sums_finite(self, u: Mapping[str, np.ndarray]) -> bool:
        """Every summed input finite (a sum of finite entries can overflow)."""
        return all(math.isfinite(u[port][0]) for port, *_ in self.sums)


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
        self._encoders = self._place_templates()
        self._decoders = {node: self._decoder(node, unit) for node, unit in (units or {}).items()}

    # -- encoding ---------------------------------------------------------------------------
    def _place_templates(self) -> dict[str, _Encoder]:
        """Every node's template in one buffer, each starting 4 bytes before an 8-byte boundary,
        so that all values (8-aligned after the 4-byte header) are slots of one float64 view
        of it: a port's values are written through a view, and one finiteness check over the
        value slots covers every topic (`all_finite`)."""
        starts, end = {}, 0
        for node in self.wiring.node_names:
            start = end + (4 - end) % 8
            starts[node] = start
            end = start + len(self.layouts[self.wiring.topic_of(node).name].template)
        buffer = np.zeros(end + (-end) % 8, dtype=np.uint8)
        self._buffer, self._slots = memoryview(buffer), buffer.view(_F8)
        encoders = {}
        for node, start in starts.items():
            template, pieces, offsets = self._encoder_plan(node)
            buffer[start:start + len(template)] = np.frombuffer(template, dtype=np.uint8)
            slots = (start + offsets) // 8
            views = [(port, self._slots[slots[lo]:slots[lo] + hi - lo]) for port, lo, hi in pieces]
            encoders[node] = _Encoder(self.layouts[self.wiring.topic_of(node).name],
                                      self._buffer[start:start + len(template)], start + STAMP_OFFSET, views, slots)
        self._value_slots = np.concatenate([e.value_slots for e in encoders.values()])
        return encoders

    def _encoder_plan(self, node: str):
        """(template, port pieces (port, first value slot, slot end), byte offset of every value
        slot) of the topic `node` publishes; a port's slots are contiguous bytes."""
        topic = self.wiring.topic_of(node)
        layout = self.layouts[topic.name]
        pieces = []  # (port, first value slot, entries count)
        if topic.type == JOINT_STATE:
            n = len(layout.names)
            start = 0
            for g, names in zip(topic.entries, layout.group_names):
                for fi, f in enumerate(layout.fields):
                    port = getattr(g, f)
                    if port is not None:
                        pieces.append((port, fi * n + start, len(names)))
                start += len(names)
        else:
            for i, axis in enumerate(VECTOR_AXES):
                if axis in topic.axes:
                    pieces.append((topic.axes[axis], i, 1))
        return layout.template, [(port, at, at + count) for port, at, count in pieces], layout.value_offsets

    def encoded_ports(self, node: str) -> set[str]:
        """The output ports of `node` its topic carries."""
        return {port for port, _ in self._encoders[node].pieces}

    def encode(self, node: str, outputs: Mapping[str, np.ndarray], stamp_ns: int) -> bytes:
        """CDR bytes of the topic `node` publishes for its outputs at stamp_ns. The stamp and the
        values are written into the node's template in place, kept from call to call
        (`last_values`); the bytes returned are a copy."""
        enc = self._encoders[node]
        for port, view in enc.pieces:
            value = outputs[port]
            view[...] = value.ravel() if type(value) is np.ndarray else np.ravel(value)
        _STAMP.pack_into(self._buffer, enc.stamp_at, *split_stamp(stamp_ns))
        payload = bytes(enc.span)
        enc.layout.made(payload)
        return payload

    def last_values(self, node: str) -> np.ndarray:
        """The float64 values of the last payload `encode` made for `node` (a copy, slot order)."""
        return self._slots[self._encoders[node].value_slots]

    def all_finite(self) -> bool:
        """The values of the last payload of every topic are all finite (one check of them all)."""
        return bool(np.isfinite(self._slots[self._value_slots]).all())

    def message(self, node: str, outputs: Mapping[str, np.ndarray], stamp_ns: int) -> dict:
        """The same message as a dict (for tools and tests)."""
        topic = self.wiring.topic_of(node)
        return cdr.decode(topic.type, self.encode(node, outputs, stamp_ns))

    # -- decoding ---------------------------------------------------------------------------
    def _decoder(self, node: str, unit) -> "_Decoder":
        """Where each input of `node` is in the float64 slots of the payloads it reads
        (`TopicLayout.slots`), and where it goes in the one array its inputs are views of."""
        plan = []
        for port in unit.input_ports:
            c = self.wiring.input_source(node, port.name)
            topic = self.wiring.topic_of(c.source[0])
            layout = self.layouts[topic.name]
            group, fld = topic.port_fields()[c.source[1]][0]
            if group is None:
                first, names, count = layout.field_start[fld], None, 1
            else:
                gi = topic.entries.index(group)
                before = sum(len(n) for n in layout.group_names[:gi])
                names = layout.group_names[gi]
                first, count = layout.field_start[fld] + 8 * before, len(names)
            take = count if (c.reduce == "sum" or port.size == count) else 1
            slot = (first - STAMP_OFFSET) // 8
            plan.append((port.name, topic.name, layout, fld, slot, slot + take, names, c.reduce))
        sized = all(p.size == (1 if reduce == "sum" else hi - lo)
                    for (_, _, _, _, lo, hi, _, reduce), p in zip(plan, unit.input_ports))
        return _Decoder(plan, unit if sized else None)

    def inputs(self, node: str, payloads: Mapping[str, bytes], checked: bool = False,
               verify_for=None) -> dict[str, np.ndarray]:
        """Input ports of `node` from the payloads (topic -> bytes) of the topics it reads: each
        a float64 array of its own (views of one new array, which nothing else holds).

        checked=True: the caller vouches that the payloads are this codec's own encodings of
        values it found finite (`all_finite`; the offline master does). The inputs then come
        back as `CheckedInputs`, which the unit's `check_inputs` passes at once; a sum that
        overflowed to infinity, or an input whose size is not its port's, leaves them a plain
        dict, which the unit checks as usual.

        verify_for=unit: payloads from outside (a ROS node's). The codec checks what it decoded
        (one sum over all of it, `_Decoder.finite`); when every value is finite and every input
        has its port's size, the inputs come back as `CheckedInputs` for `unit`. Otherwise they
        come back as a plain dict, and the unit's own check names the port and the entry.
        """
        dec = self._decoders[node]
        mark = None     # the unit the inputs come back checked for
        if dec.unit is not None:    # (None: some input's size is not its port's; the unit's check says which)
            mark = verify_for if verify_for is not None else dec.unit if checked else None
        u = CheckedInputs(mark) if mark is not None else {}
        if not dec.plan:
            return u
        if dec.gathers is not None:
            pieces = []
            for topic, layout, start, end in dec.gathers:
                payload = payloads[topic]
                if not layout.matches(payload):     # not the template's layout: entries looked up by name
                    return self._inputs_by_name(dec, payloads, u)
                pieces.append(payload[start:end])
            values = np.frombuffer(bytearray().join(pieces), dtype=_F8)     # one new (writable) array
            for port, at, end in dec.views:
                u[port] = values[at:end]
            for port, topic, layout, lo, hi in dec.sums:
                slots = layout.slots(payloads[topic])
                if slots is None:
                    return self._inputs_by_name(dec, payloads, u)
                u[port] = np.array([float(np.add.reduce(slots[lo:hi]))])
            if mark is None:
                return u
            if verify_for is not None:
                finite = dec.finite(values, u)
            else:   # the payloads' values are known finite: only a sum can have overflowed
                finite = dec.sums_finite(u)
            return u if finite else dict(u)
        return self._inputs_by_name(dec, payloads, u)

    def encoded_inputs(self, node: str) -> dict[str, np.ndarray]:
        """The inputs of `node` from the values the last `encode` of every topic wrote, read
        from the codec's own buffer: the same values `inputs(node, payloads, checked=True)` gives
        for those payloads, without their bytes (the offline master, whose every topic was just
        encoded and found finite by `all_finite`). Each input is a view of one new array; a sum
        is an array of its own. Marked checked like `inputs(..., checked=True)`."""
        dec = self._decoders[node]
        read = dec.from_buffer
        if read is None:
            read = dec.from_buffer = self._buffer_plan(dec)
        index, views, sums = read
        u = CheckedInputs(dec.unit) if dec.unit is not None else {}
        slots = self._slots
        if index is not None:
            values = slots[index]       # one new array (a copy)
            for port, at, end in views:
                u[port] = values[at:end]
        for port, lo, hi in sums:
            u[port] = np.array([float(np.add.reduce(slots[lo:hi]))])
        if dec.unit is None or not sums or dec.sums_finite(u):
            return u
        return dict(u)

    def _buffer_plan(self, dec: "_Decoder"):
        """(buffer slots of the inputs taken as they are, in the order of `dec.views`, or None
        for none; dec.views; the sums as (port, first buffer slot, slot end)). Slot j of a
        topic's payload view (`TopicLayout.slots`) is buffer slot base + j, base the slot of its
        stamp."""
        base = {self.wiring.topic_of(n).name: e.stamp_at // 8 for n, e in self._encoders.items()}
        index, sums = [], []
        for port, topic, _layout, _fld, lo, hi, _names, reduce in dec.plan:
            if reduce == "sum":
                sums.append((port, base[topic] + lo, base[topic] + hi))
            else:
                index.extend(range(base[topic] + lo, base[topic] + hi))
        return (np.array(index, dtype=np.intp) if index else None), dec.views, sums

    def _inputs_by_name(self, dec: "_Decoder", payloads: Mapping[str, bytes], u: dict) -> dict[str, np.ndarray]:
        """The inputs one by one, each a copy: a payload whose layout is not the template's has
        its entries looked up by name (`_by_name`), the others are sliced."""
        fallback: dict[str, dict] = {}
        for port, topic, layout, fld, lo, hi, names, reduce in dec.plan:
            payload = payloads[topic]
            slots = layout.slots(payload)
            values = slots[lo:hi] if slots is not None else self._by_name(topic, payload, fld, names, hi - lo,
                                                                           fallback)
            if reduce == "sum":
                u[port] = np.array([float(np.add.reduce(values))])   # np.sum without its wrapper
            else:
                u[port] = values.copy()
        if type(u) is CheckedInputs and not entries_finite(list(u.values())):
            u = dict(u)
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
