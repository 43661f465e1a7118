"""Deterministic CDR encoding and decoding of ROS 2 messages, driven by their `.msg` files.

rclpy's `serialize_message` leaves the alignment padding (and a few trailing bytes it reserves
for empty sequences) uninitialised, so the same message gives different bytes from run to run.
windtwin encodes every payload here instead, with all padding zero, and publishes the bytes
(rclpy's `Publisher.publish` accepts bytes). The wire format is the one rmw_fastrtps and
rosbag2 use (OMG XCDR version 1, plain CDR, as Fast CDR writes it):

- 4-byte encapsulation header `00 01 00 00` (CDR, little endian), alignment counted from the
  byte after it;
- each primitive aligned to its own size (1, 2, 4 or 8 bytes), bool as one byte;
- string: uint32 length including the terminating NUL, the UTF-8 bytes, the NUL;
- sequence (T[] and T[<=N]): uint32 element count, then the elements; the elements of an empty
  sequence are not aligned (Fast CDR aligns only when it writes an element);
- fixed array T[N]: the N elements, no count;
- nested message: its fields in order, with no alignment of its own; a message without
  fields is one zero byte (rosidl's `structure_needs_at_least_one_member`).

For speed each type gets a Python function generated once from its definition (cached), with
alignment resolved at generation time wherever the offset's residue is known. Missing fields
take the .msg default value or zero/empty. Decoding gives dicts: nested messages as dicts,
numeric arrays as lists, byte/uint8/char arrays as bytes.
"""

from __future__ import annotations

import struct
from typing import Any, Callable

from windtwin.bag.msgdefs import PRIMITIVES, FieldDef, get_msgdef, normalize_type_name
from windtwin.errors import InputError, shown

ENCAPSULATION_HEADER = b"\x00\x01\x00\x00"

_ZEROS = tuple(bytes(n) for n in range(8))
_BYTE_TYPES = ("byte", "uint8", "char")
_STRING_SEQUENCE_CACHE_LIMIT = 512

try:  # numpy arrays are accepted as numeric sequences (their bytes are used directly)
    import numpy as _np
    _NDARRAY: type = _np.ndarray
except ImportError:  # pragma: no cover - numpy is a core dependency
    _NDARRAY = type(None)


class _Alignment:
    """What is known at generation time about the offset: offset = phase (mod known)."""

    def __init__(self, known: int = 8, phase: int = 0):
        self.known, self.phase = known, phase

    def align(self, size: int, emit: Callable[[str], None], length_expr: str) -> None:
        if size == 1:
            return
        if self.known >= size:
            pad = (-self.phase) % size
            if pad:
                emit(f"buf += {bytes(pad)!r}" if length_expr == "buf" else f"off += {pad}")
            self.phase = (self.phase + pad) % self.known
        else:
            # offset relative to the end of the 4-byte header: pad = (4 - len) mod size
            if length_expr == "buf":
                emit(f"buf += _ZEROS[(4 - len(buf)) & {size - 1}]")
            else:
                emit(f"off += (4 - off) & {size - 1}")
            self.known, self.phase = size, 0

    def advance(self, nbytes: int) -> None:
        self.phase = (self.phase + nbytes) % self.known

    def unknown(self, known: int = 1) -> None:
        self.known, self.phase = known, 0


class _Generator:
    """Writes the source of the encode and decode functions of one type and its nested types."""

    def __init__(self) -> None:
        self.namespace: dict[str, Any] = {
            "_ZEROS": _ZEROS, "_NDARRAY": _NDARRAY, "_pack": struct.pack,
            "_unpack_from": struct.unpack_from, "InputError": InputError,
        }
        self.lines: list[str] = []
        self.functions: set[str] = set()
        self.counter = 0

    def fresh(self, stem: str) -> str:
        self.counter += 1
        return f"{stem}{self.counter}"

    def constant(self, value: object) -> str:
        name = self.fresh("_K")
        self.namespace[name] = value
        return name

    def struct_pack(self, fmt: str) -> str:
        name = f"_P_{fmt.strip('<').replace('?', 'bool')}"
        self.namespace.setdefault(name, struct.Struct(fmt).pack)
        return name

    def struct_unpack(self, fmt: str) -> str:
        name = f"_U_{fmt.strip('<').replace('?', 'bool')}"
        self.namespace.setdefault(name, struct.Struct(fmt).unpack_from)
        return name

    @staticmethod
    def function_name(kind: str, type_name: str) -> str:
        return f"_{kind}_" + type_name.replace("/", "_")

    # ----- encoding -------------------------------------------------------------------------

    def encoder(self, type_name: str) -> str:
        """Generate (once) `_enc_<type>(buf, m)` for a start offset of unknown alignment."""
        fname = self.function_name("enc", type_name)
        if fname not in self.functions:
            self.functions.add(fname)
            body: list[str] = []
            self.encode_fields(type_name, "m", body, "    ", _Alignment(1, 0))
            self.lines += [f"def {fname}(buf, m):", *(body or ["    pass"])]
        return fname

    def encode_fields(self, type_name: str, var: str, out: list[str], indent: str,
                      alignment: _Alignment) -> None:
        fields = get_msgdef(type_name).fields
        if not fields:
            # rosidl gives an empty message one uint8 member (structure_needs_at_least_one_member)
            out.append(f"{indent}buf.append(0)")
            alignment.advance(1)
        for fdef in fields:
            self.encode_field(type_name, fdef, var, out, indent, alignment)

    def encode_field(self, type_name: str, fdef: FieldDef, var: str, out: list[str],
                     indent: str, al: _Alignment) -> None:
        def emit(line: str, extra: str = "") -> None:
            out.append(indent + extra + line)

        where = f"{type_name}.{fdef.name}"
        value = self.fresh("v")
        if fdef.is_nested and fdef.array is None:
            emit(f"{value} = {var}.get({fdef.name!r})")
            emit(f"if {value} is None: {value} = {{}}")
            self.encode_fields(fdef.type, value, out, indent, al)
            return
        default = fdef.default
        if default is None:
            default = _zero_value(fdef)
        emit(f"{value} = {var}.get({fdef.name!r}, {self.constant(default)})")
        if fdef.array is None:
            if fdef.type in PRIMITIVES:
                size, code = PRIMITIVES[fdef.type]
                al.align(size, emit, "buf")
                emit(f"buf += {self.struct_pack('<' + code)}({value})")
                al.advance(size)
            else:
                self.encode_string(fdef, value, where, emit, al)
            return
        count = self.fresh("n")
        emit(f"{count} = len({value})")
        if fdef.array == "fixed":
            emit(f"if {count} != {fdef.array_size}: raise InputError({where!r}, {count}, "
                 f"'an array of exactly {fdef.array_size} elements')")
        else:
            if fdef.array == "bounded":
                emit(f"if {count} > {fdef.array_size}: raise InputError({where!r}, {count}, "
                     f"'at most {fdef.array_size} elements')")
            al.align(4, emit, "buf")
            emit(f"buf += {self.struct_pack('<I')}({count})")
            al.advance(4)
        if fdef.type in PRIMITIVES:
            size, code = PRIMITIVES[fdef.type]
            if fdef.array == "fixed":
                al.align(size, emit, "buf")
                self.encode_primitive_array(fdef, value, count, emit, "")
                al.advance(size * fdef.array_size)
            else:
                emit(f"if {count}:")
                if size > 1:
                    inner = _Alignment(al.known, al.phase)
                    inner.align(size, lambda line: emit(line, "    "), "buf")
                self.encode_primitive_array(fdef, value, count, emit, "    ")
                al.unknown(min(size, 4))
        elif fdef.is_nested:
            element = self.fresh("e")
            emit(f"for {element} in {value}:")
            emit(f"    {self.encoder(fdef.type)}(buf, {element})")
            al.unknown()
        elif fdef.type == "string" and fdef.string_bound == 0 and fdef.array != "fixed":
            self.encode_string_sequence(value, count, emit, al)
        else:
            element = self.fresh("e")
            emit(f"for {element} in {value}:")
            self.encode_string(fdef, element, where, lambda line: emit(line, "    "),
                               _Alignment(1, 0))
            al.unknown()

    def encode_string(self, fdef: FieldDef, value: str, where: str,
                      emit: Callable[[str], None], al: _Alignment) -> None:
        if fdef.type != "string":
            raise InputError("field type", f"{where}: {fdef.type}",
                             "a type windtwin's CDR encoder supports (wstring is not)")
        raw = self.fresh("s")
        emit(f"{raw} = {value}.encode('utf-8')")
        if fdef.string_bound:
            emit(f"if len({raw}) > {fdef.string_bound}: raise InputError({where!r}, {value}, "
                 f"'at most {fdef.string_bound} bytes')")
        al.align(4, emit, "buf")
        emit(f"buf += {self.struct_pack('<I')}(len({raw}) + 1)")
        emit(f"buf += {raw}")
        emit("buf.append(0)")
        al.unknown()

    def encode_string_sequence(self, value: str, count: str, emit: Callable[[str], None],
                               al: _Alignment) -> None:
        """A string[] block starts 4-aligned, so its bytes do not depend on where it sits:
        they are cached per tuple of strings (JointState names repeat every step)."""
        self.namespace.setdefault("_STRING_BLOCKS", {})
        self.namespace["_string_block"] = _string_block
        self.namespace["_STRING_LIMIT"] = _STRING_SEQUENCE_CACHE_LIMIT
        key, block = self.fresh("key"), self.fresh("blk")
        # the count was already written 4-aligned; the block holds the strings after it
        emit(f"{key} = tuple({value})")
        emit(f"{block} = _STRING_BLOCKS.get({key})")
        emit(f"if {block} is None:")
        emit(f"    {block} = _string_block({key})")
        emit("    if len(_STRING_BLOCKS) >= _STRING_LIMIT: _STRING_BLOCKS.clear()")
        emit(f"    _STRING_BLOCKS[{key}] = {block}")
        emit(f"buf += {block}")
        al.unknown()

    def encode_primitive_array(self, fdef: FieldDef, value: str, count: str,
                               emit: Callable[[str], None], extra: str) -> None:
        size, code = PRIMITIVES[fdef.type]
        if fdef.type in _BYTE_TYPES:
            emit(f"buf += {value} if isinstance({value}, (bytes, bytearray)) else bytes({value})",
                 extra)
            return
        dtype = self.constant("<" + {"?": "b1"}.get(code, code))
        emit(f"if type({value}) is _NDARRAY: buf += {value}.astype({dtype}, copy=False).tobytes()",
             extra)
        emit(f"else: buf += _pack('<%d{code}' % {count}, *{value})", extra)

    # ----- decoding -------------------------------------------------------------------------

    def decoder(self, type_name: str) -> str:
        """Generate (once) `_dec_<type>(data, off) -> (dict, off)`, start alignment unknown."""
        fname = self.function_name("dec", type_name)
        if fname not in self.functions:
            self.functions.add(fname)
            body: list[str] = []
            result = self.decode_fields(type_name, body, "    ", _Alignment(1, 0))
            self.lines += [f"def {fname}(data, off):", *body, f"    return {result}, off"]
        return fname

    def decode_fields(self, type_name: str, out: list[str], indent: str,
                      al: _Alignment) -> str:
        entries = []
        fields = get_msgdef(type_name).fields
        if not fields:
            out.append(f"{indent}{self.struct_unpack('<B')}(data, off)")
            out.append(f"{indent}off += 1")
            al.advance(1)
        for fdef in fields:
            entries.append(f"{fdef.name!r}: {self.decode_field(type_name, fdef, out, indent, al)}")
        result = self.fresh("r")
        out.append(f"{indent}{result} = {{{', '.join(entries)}}}")
        return result

    def decode_field(self, type_name: str, fdef: FieldDef, out: list[str], indent: str,
                     al: _Alignment) -> str:
        def emit(line: str, extra: str = "") -> None:
            out.append(indent + extra + line)

        value = self.fresh("v")
        if fdef.is_nested and fdef.array is None:
            return self.decode_fields(fdef.type, out, indent, al)
        if fdef.array is None:
            if fdef.type in PRIMITIVES:
                size, code = PRIMITIVES[fdef.type]
                al.align(size, emit, "off")
                emit(f"{value}, = {self.struct_unpack('<' + code)}(data, off)")
                emit(f"off += {size}")
                al.advance(size)
            else:
                self.decode_string(fdef, value, emit, al, type_name)
            return value
        count = self.fresh("n")
        if fdef.array == "fixed":
            emit(f"{count} = {fdef.array_size}")
        else:
            al.align(4, emit, "off")
            emit(f"{count}, = {self.struct_unpack('<I')}(data, off)")
            emit("off += 4")
            al.advance(4)
        if fdef.type in PRIMITIVES:
            size, code = PRIMITIVES[fdef.type]
            extra = ""
            if fdef.array != "fixed":
                emit(f"if {count} == 0: {value} = {self.constant(b'') if fdef.type in _BYTE_TYPES else '[]'}")
                emit("else:")
                extra = "    "
                inner = _Alignment(al.known, al.phase)
                inner.align(size, lambda line: emit(line, extra), "off")
            else:
                al.align(size, emit, "off")
            if fdef.type in _BYTE_TYPES:
                emit(f"{value} = bytes(data[off:off + {count}])", extra)
                emit(f"if len({value}) != {count}: raise IndexError", extra)
            else:
                emit(f"{value} = list(_unpack_from('<%d{code}' % {count}, data, off))", extra)
            emit(f"off += {count} * {size}", extra)
            if fdef.array == "fixed":
                al.advance(size * fdef.array_size)
            else:
                al.unknown(min(size, 4))
            return value
        element = self.fresh("e")
        emit(f"{value} = []")
        emit(f"for _ in range({count}):")
        if fdef.is_nested:
            emit(f"    {element}, off = {self.decoder(fdef.type)}(data, off)")
        else:
            self.decode_string(fdef, element, lambda line: emit(line, "    "), _Alignment(1, 0),
                               type_name)
        emit(f"    {value}.append({element})")
        al.unknown()
        return value

    def decode_string(self, fdef: FieldDef, value: str, emit: Callable[[str], None],
                      al: _Alignment, type_name: str) -> None:
        if fdef.type != "string":
            raise InputError("field type", f"{type_name}.{fdef.name}: {fdef.type}",
                             "a type windtwin's CDR decoder supports (wstring is not)")
        length = self.fresh("L")
        al.align(4, emit, "off")
        emit(f"{length}, = {self.struct_unpack('<I')}(data, off)")
        emit(f"if {length} == 0 or off + 4 + {length} > len(data): raise IndexError")
        emit(f"{value} = bytes(data[off + 4:off + 3 + {length}]).decode('utf-8')")
        emit(f"off += 4 + {length}")
        al.unknown()


def _string_block(strings: tuple) -> bytes:
    """Bytes of the strings of a string[] after its count, the block starting 4-aligned."""
    parts = bytearray()
    for text in strings:
        parts += _ZEROS[(-len(parts)) & 3]
        raw = text.encode("utf-8")
        parts += struct.pack("<I", len(raw) + 1)
        parts += raw
        parts.append(0)
    return bytes(parts)


def _zero_value(fdef: FieldDef) -> object:
    if fdef.array == "fixed":
        element = _zero_value(FieldDef(fdef.name, fdef.type))
        if fdef.type in _BYTE_TYPES:
            return bytes(fdef.array_size)
        return tuple(element for _ in range(fdef.array_size))
    if fdef.array is not None:
        return b"" if fdef.type in _BYTE_TYPES else ()
    if fdef.type in ("string", "wstring"):
        return ""
    if fdef.type == "bool":
        return False
    if fdef.type in ("float32", "float64"):
        return 0.0
    return 0


class _Codec:
    __slots__ = ("type_name", "encode_into", "decode_from")

    def __init__(self, type_name: str):
        generator = _Generator()
        self.type_name = type_name
        top_enc = generator.function_name("top_enc", type_name)
        body: list[str] = []
        generator.encode_fields(type_name, "m", body, "    ", _Alignment(8, 0))
        top_dec = generator.function_name("top_dec", type_name)
        dec_body: list[str] = []
        result = generator.decode_fields(type_name, dec_body, "    ", _Alignment(8, 0))
        source = "\n".join([
            *generator.lines,
            f"def {top_enc}(buf, m):", *(body or ["    pass"]),
            f"def {top_dec}(data, off):", *dec_body, f"    return {result}, off",
        ])
        exec(compile(source, f"<windtwin.bag.cdr {type_name}>", "exec"), generator.namespace)
        self.encode_into = generator.namespace[top_enc]
        self.decode_from = generator.namespace[top_dec]


_CODECS: dict[str, _Codec] = {}


def _codec(type_name: str) -> _Codec:
    codec = _CODECS.get(type_name)
    if codec is None:
        normalized = normalize_type_name(type_name)
        codec = _CODECS.get(normalized) or _Codec(normalized)
        _CODECS[normalized] = codec
        _CODECS[type_name] = codec
    return codec


def encode(type_name: str, msg: dict) -> bytes:
    """CDR bytes (with the encapsulation header, zero padding) of a message given as a dict."""
    codec = _codec(type_name)
    buf = bytearray(ENCAPSULATION_HEADER)
    try:
        codec.encode_into(buf, msg)
    except InputError:
        raise
    except (struct.error, TypeError, AttributeError, ValueError, OverflowError) as exc:
        raise InputError("message", shown(msg, 80), f"a {codec.type_name} as a dict ({exc})") from None
    return bytes(buf)


def decode(type_name: str, data: bytes | bytearray | memoryview) -> dict:
    """The dict of a CDR payload (as `encode` takes it); trailing bytes after it are ignored."""
    codec = _codec(type_name)
    if len(data) < 4 or bytes(data[:2]) != b"\x00\x01":
        raise InputError("CDR payload", bytes(data[:4]).hex(),
                         "a little-endian CDR encapsulation header 00 01 00 00")
    try:
        msg, _ = codec.decode_from(data, 4)
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise InputError("CDR payload", f"{len(data)} bytes",
                         f"a complete {codec.type_name} ({type(exc).__name__})") from None
    return msg


def joint_state(stamp_ns: int, frame_id: str, names, position=(), velocity=(), effort=()) -> bytes:
    """CDR bytes of a sensor_msgs/msg/JointState (the twin's common case), stamp in ns."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return encode("sensor_msgs/msg/JointState", {
        "header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame_id},
        "name": names, "position": position, "velocity": velocity, "effort": effort,
    })


def stamp(t_ns: int) -> dict:
    """builtin_interfaces/msg/Time dict of a time in integer nanoseconds (floor division)."""
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


def stamp_ns(time_msg: dict) -> int:
    """Integer nanoseconds of a builtin_interfaces/msg/Time dict."""
    return int(time_msg["sec"]) * 1_000_000_000 + int(time_msg["nanosec"])


def header_stamp_ns(payload: bytes | bytearray | memoryview) -> int:
    """Stamp (ns) of a CDR message whose first field is a builtin_interfaces/Time.

    Holds for messages that start with a std_msgs/Header (JointState, Vector3Stamped,
    DiagnosticArray) and for rosgraph_msgs/Clock. After the 4-byte encapsulation header (byte 1:
    0 big-endian, 1 little-endian; OMG DDS-XTypes 1.3, 7.6.3.1.2) come int32 sec and uint32
    nanosec. Raises InputError for a payload too short or with an unknown encapsulation.
    """
    if len(payload) < 12:
        raise InputError("CDR payload", f"{len(payload)} bytes", "at least 12 bytes of a stamped message")
    if payload[0] == 0 and payload[1] == 1:
        sec, nanosec = _STAMP_LE.unpack_from(payload, 4)
    elif payload[0] == 0 and payload[1] == 0:
        sec, nanosec = _STAMP_BE.unpack_from(payload, 4)
    else:
        raise InputError("CDR payload", bytes(payload[:2]).hex(), "a CDR encapsulation header 00 00 or 00 01")
    return sec * 1_000_000_000 + nanosec


_STAMP_LE, _STAMP_BE = struct.Struct("<iI"), struct.Struct(">iI")
