"""OpenFAST's output file formats, written from a `ChannelData`: `.outb`, `.out` and `.csv`.

Binary `.outb`, as OpenFAST's NWTC library writes it (NWTC_IO.f90, WrBinFAST; the readers
are openfast_io's and welib's FASTOutputFile): a little-endian stream of
- int16 FileID: 1 with time, 2 without time, 3 without time and uncompressed,
  4 without time and with the name length in the file (OpenFAST's own choice);
- FileID 4 only: int16 LenName, the length of every name and unit (longest of them);
  otherwise LenName is 10;
- int32 number of channels without Time, int32 number of steps NT;
- FileID 1: float64 TimeScl, TimeOff; else float64 first time, time increment;
- FileID 1, 2, 4: float32 ColScl[channels], ColOff[channels];
- int32 LenDesc and LenDesc ASCII bytes of description;
- (1 + channels) names, then (1 + channels) units, each space padded to LenName;
- FileID 1: int32 packed time[NT];
- the data, step-major: int16 packed values (float64 for FileID 3).
Packing maps each channel's [min, max] linearly onto the int16 range in single precision:
ColScl = 65535 / (max - min) (65535 / sqrt(eps32) for a constant channel), ColOff = -32768 -
ColScl min, packed = nint(ColScl x + ColOff); a reader takes x = (packed - ColOff) / ColScl, so
a value comes back within (max - min) / 131070 of itself. Time (FileID 1) packs the same way
onto [-65536, 65535] in int32, as WrBinFAST does.

Text `.out`, as OpenFAST's glue code writes it (FAST_Subs.f90): a blank line, "Predictions
were generated ...", a second line, a blank line, the description, a blank line, the
tab-separated channel names (padded to 10 characters), their units, then one line per step.
`.csv`: channel names in the first row, units in the second (OpenFAST's unit strings), then
the steps. Text values carry 9 significant digits (single precision round trips exactly).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

import windtwin
from windtwin.errors import InputError
from windtwin.outputs.channels import ChannelData

FORMATS = ("outb", "out", "csv")
FILE_FMT_WITH_TIME = 1
FILE_FMT_WITHOUT_TIME = 2
FILE_FMT_NO_COMPRESS_WITHOUT_TIME = 3
FILE_FMT_CHANLEN_IN = 4
OUTB_FILE_IDS = (FILE_FMT_WITH_TIME, FILE_FMT_WITHOUT_TIME, FILE_FMT_NO_COMPRESS_WITHOUT_TIME, FILE_FMT_CHANLEN_IN)

FIXED_NAME_LENGTH = 10  # LenName of FileIDs 1-3 (ChanLen of OpenFAST before v3)
INT16_MIN, INT16_MAX = -32768.0, 32767.0
TIME_PACK_MIN, TIME_PACK_MAX = -65536.0, 65535.0  # WrBinFAST's Int32Min/Int32Max
TEXT_FORMAT = "{:.9g}"


def _check(channels: ChannelData) -> None:
    if channels.values.ndim != 2 or channels.values.shape[1] != len(channels.names) or channels.names[0] != "Time":
        raise InputError("channels", channels.names, "Time first and one column per channel name")
    if len(channels.values) == 0:
        raise InputError("channels", channels.description or "run", "at least one step")
    bad = [n for n, ok in zip(channels.names, np.isfinite(channels.values).all(axis=0)) if not ok]
    if bad:
        raise InputError("channels", bad, "finite values in every step")


def _nint(x: np.ndarray) -> np.ndarray:
    """Fortran NINT: round half away from zero."""
    return np.sign(x) * np.floor(np.abs(x) + 0.5)


def pack_int16(data: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ColScl, ColOff, packed int16) of data[steps, channels], in single precision as WrBinFAST."""
    x = data.astype(np.float32)
    lo, hi = x.min(axis=0), x.max(axis=0)
    rng = np.float32(INT16_MAX - INT16_MIN)
    span = np.where(hi == lo, np.sqrt(np.finfo(np.float32).eps), hi - lo).astype(np.float32)
    scale = (rng / span).astype(np.float32)
    offset = (np.float32(INT16_MIN) - scale * lo).astype(np.float32)
    packed = _nint(np.clip(scale * x + offset, INT16_MIN, INT16_MAX)).astype("<i2")
    return scale, offset, packed


def _pack_time(time: np.ndarray) -> tuple[float, float, np.ndarray]:
    lo, hi = float(time.min()), float(time.max())
    scale = 1.0 if hi == lo else (TIME_PACK_MAX - TIME_PACK_MIN) / (hi - lo)
    offset = TIME_PACK_MIN - scale * lo
    return scale, offset, _nint(np.clip(scale * time + offset, TIME_PACK_MIN, TIME_PACK_MAX)).astype("<i4")


def _time_increment(time: np.ndarray) -> float:
    if len(time) < 2:
        return 0.0
    step = (time[-1] - time[0]) / (len(time) - 1)
    if not np.allclose(np.diff(time), step, rtol=1e-6, atol=1e-12):
        raise InputError("Time", "uneven steps", "a constant time step for an .outb without time (or FileID 1)")
    return float(step)


def _ascii_block(strings, length: int, field: str) -> bytes:
    too_long = [s for s in strings if len(s) > length]
    if too_long:
        raise InputError(field, too_long, f"at most {length} characters (FileID 4 stores longer names)")
    return b"".join(s.ljust(length).encode("ascii") for s in strings)


def outb_bytes(channels: ChannelData, file_id: int = FILE_FMT_CHANLEN_IN) -> bytes:
    """The .outb file of `channels` as bytes (see the module docstring for the layout)."""
    _check(channels)
    if file_id not in OUTB_FILE_IDS:
        raise InputError("--outb-id", file_id, "one of " + ", ".join(map(str, OUTB_FILE_IDS)))
    time, data = channels.values[:, 0], channels.values[:, 1:]
    n_steps, n_channels = data.shape
    if file_id == FILE_FMT_CHANLEN_IN:
        name_length = max(1, *(len(s) for s in channels.names + channels.units))
    else:
        name_length = FIXED_NAME_LENGTH
    parts = [struct.pack("<h", file_id)]
    if file_id == FILE_FMT_CHANLEN_IN:
        parts.append(struct.pack("<h", name_length))
    parts.append(struct.pack("<ii", n_channels, n_steps))
    if file_id == FILE_FMT_WITH_TIME:
        time_scale, time_offset, packed_time = _pack_time(time)
        parts.append(struct.pack("<dd", time_scale, time_offset))
    else:
        parts.append(struct.pack("<dd", float(time[0]), _time_increment(time)))
    if file_id != FILE_FMT_NO_COMPRESS_WITHOUT_TIME:
        scale, offset, packed = pack_int16(data)
        parts += [scale.astype("<f4").tobytes(), offset.astype("<f4").tobytes()]
    description = _description(channels).encode("ascii", "replace")
    parts += [struct.pack("<i", len(description)), description,
              _ascii_block(channels.names, name_length, "channel names"),
              _ascii_block(channels.units, name_length, "channel units")]
    if file_id == FILE_FMT_WITH_TIME:
        parts.append(packed_time.tobytes())
    if file_id == FILE_FMT_NO_COMPRESS_WITHOUT_TIME:
        parts.append(data.astype("<f8").tobytes())  # row-major: step by step, as WrBinFAST
    else:
        parts.append(packed.tobytes())
    return b"".join(parts)


def _description(channels: ChannelData) -> str:
    return f"Predictions were generated by windtwin {windtwin.__version__}: {channels.description}".strip()


def _text_rows(channels: ChannelData, delimiter: str) -> list[str]:
    return [delimiter.join(TEXT_FORMAT.format(v) for v in row) for row in channels.values.tolist()]


def out_text(channels: ChannelData) -> str:
    """The .out text of `channels` (OpenFAST's header, tab-separated columns)."""
    _check(channels)
    width = max(FIXED_NAME_LENGTH, *(len(s) for s in channels.names + channels.units))
    header = [
        "",
        _description(channels),
        f" linked with windtwin {windtwin.__version__} (OpenFAST channel names and units)",
        "",
        f"Description from the windtwin run: {channels.description}",
        "",
        "\t".join(n.ljust(width) for n in channels.names),
        "\t".join(u.ljust(width) for u in channels.units),
    ]
    return "\n".join(header + _text_rows(channels, "\t")) + "\n"


def csv_text(channels: ChannelData) -> str:
    """CSV: channel names, units (OpenFAST's strings), then one row per step."""
    _check(channels)
    return "\n".join([",".join(channels.names), ",".join(channels.units)] + _text_rows(channels, ",")) + "\n"


def format_of(path: str | Path, format: str | None = None) -> str:
    """The output format: `format` if given, else the file's suffix."""
    chosen = format or Path(path).suffix.lstrip(".").lower()
    if chosen not in FORMATS:
        raise InputError("--format", chosen or str(path), "one of " + ", ".join(FORMATS))
    return chosen


def write_channels(path: str | Path, channels: ChannelData, format: str | None = None,
                   outb_id: int = FILE_FMT_CHANLEN_IN) -> Path:
    """Write `channels` to `path` as outb, out or csv (default: from the suffix); the path."""
    chosen = format_of(path, format)
    path = Path(path)
    if chosen == "outb":
        content: bytes = outb_bytes(channels, outb_id)
    else:
        content = (out_text(channels) if chosen == "out" else csv_text(channels)).encode("ascii", "replace")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(content)
    return path
