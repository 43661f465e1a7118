"""Wind speed time series read from a file: CSV, or OpenFAST InflowWind uniform wind (.hh).

CSV: a header line naming the columns, then one row per instant, comma separated. The time
column (s) is found by the name `time` (or `time_s`, `t`), the speed column (m/s) by `speed`
(or `wind_speed`, `v`, `u`), unless the caller names them. Lines starting with `#` are
comments.

`.hh` (also `.wnd` written in the same layout): OpenFAST InflowWind "uniform wind" file
(InflowWind WindType = 2). Lines starting with `!` are comments; each data line holds at
least 8 numbers: time (s), horizontal wind speed (m/s), wind direction (deg), vertical speed
(m/s), horizontal linear shear (-), vertical power-law shear exponent (-), vertical linear
shear (-), gust speed (m/s); a 9th column (upflow, deg) in newer files is read and ignored.
As InflowWind does at the reference point, the speed is the horizontal speed plus the gust
speed; the direction is returned in rad. Shears and the vertical speed do not enter the
uniform, rotor-effective speed (linear shears average to zero over the rotor; the hub
height is the reference for the power law); the field over the rotor
(`windtwin.wind.field.UniformWindFileField`) applies every column as InflowWind does.

Between samples the speed is linearly interpolated; before the first and after the last
sample it is held at the end value (clamped), as InflowWind does for uniform wind.
A gap (missing value), a non-number or NaN, a time that does not increase or a negative
speed raises InputError naming the file and the line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from windtwin.errors import InputError
from windtwin.wind.base import WindInput

TIME_NAMES = ("time", "time_s", "t")
SPEED_NAMES = ("speed", "wind_speed", "v", "u")
HH_COLUMNS = ("time", "wind_speed", "wind_dir", "vert_speed", "horiz_shear", "vert_shear",
              "linv_shear", "gust_speed")


def _number(text: str, column: str, where: str) -> float:
    text = text.strip()
    if text == "":
        raise InputError(column, "", "a number (the value is missing)", where=where)
    try:
        value = float(text)
    except ValueError:
        raise InputError(column, text, "a number", where=where) from None
    if not np.isfinite(value):
        raise InputError(column, text, "a finite number", where=where)
    return value


def _check_series(path: str, lines: list[int], time: np.ndarray, speed: np.ndarray) -> None:
    if time.size == 0:
        raise InputError("data", None, "at least one data row", where=path)
    for i in range(1, time.size):
        if time[i] <= time[i - 1]:
            raise InputError("time", time[i], f"greater than the previous time {time[i - 1]:g}",
                             where=f"{path}:{lines[i]}")
    bad = np.flatnonzero(speed < 0.0)
    if bad.size:
        raise InputError("speed", float(speed[bad[0]]), "a speed >= 0",
                         where=f"{path}:{lines[bad[0]]}")


def read_csv(path: str | Path, time_column: str | None = None,
             speed_column: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read (time, speed) arrays from a CSV file with a header line."""
    path = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError("path", path, f"a readable wind file ({exc.strerror})") from None
    header: list[str] | None = None
    rows: list[tuple[int, list[str]]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = [field.strip() for field in stripped.split(",")]
        if header is None:
            header = [field.lower() for field in fields]
            header_line = number
        else:
            rows.append((number, fields))
    if header is None:
        raise InputError("header", None, "a header line naming the time and speed columns",
                         where=path)

    def find(wanted: str | None, names: tuple[str, ...], role: str) -> int:
        candidates = (wanted.lower(),) if wanted else names
        for name in candidates:
            if name in header:
                return header.index(name)
        raise InputError(f"{role} column", ",".join(header),
                         f"a column named {' or '.join(candidates)}",
                         where=f"{path}:{header_line}")

    i_time = find(time_column, TIME_NAMES, "time")
    i_speed = find(speed_column, SPEED_NAMES, "speed")
    times, speeds, lines = [], [], []
    for number, fields in rows:
        where = f"{path}:{number}"
        if len(fields) != len(header):
            raise InputError("row", ",".join(fields),
                             f"{len(header)} comma-separated values like the header "
                             f"(found {len(fields)})", where=where)
        times.append(_number(fields[i_time], header[i_time], where))
        speeds.append(_number(fields[i_speed], header[i_speed], where))
        lines.append(number)
    time, speed = np.asarray(times), np.asarray(speeds)
    _check_series(path, lines, time, speed)
    return time, speed


def read_hh_columns(path: str | Path) -> dict[str, np.ndarray]:
    """Read every column of an InflowWind uniform wind file (SI units, angles in rad).

    Keys: the names of HH_COLUMNS plus `upflow` (zero where the file has 8 columns); the
    direction and upflow are converted to rad."""
    path = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputError("path", path, f"a readable wind file ({exc.strerror})") from None
    names = HH_COLUMNS + ("upflow",)
    rows, lines = [], []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("!"):
            continue
        fields = stripped.replace(",", " ").split()
        where = f"{path}:{number}"
        if len(fields) < len(HH_COLUMNS):
            raise InputError("row", stripped,
                             f"{len(HH_COLUMNS)} columns ({', '.join(HH_COLUMNS)}); "
                             f"found {len(fields)} (a value is missing)", where=where)
        values = [_number(field, names[i], where) for i, field in enumerate(fields[:9])]
        if values[1] < 0.0:
            raise InputError("wind_speed", values[1], "a speed >= 0", where=where)
        rows.append(values + [0.0] * (9 - len(values)))
        lines.append(number)
    table = np.asarray(rows, dtype=float).reshape(-1, 9)
    columns = {name: table[:, i] for i, name in enumerate(names)}
    _check_series(path, lines, columns["time"], columns["wind_speed"] + columns["gust_speed"])
    columns["wind_dir"] = np.radians(columns["wind_dir"])
    columns["upflow"] = np.radians(columns["upflow"])
    return columns


def read_hh(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read an InflowWind uniform wind file: (time, speed incl. gust, direction rad)."""
    columns = read_hh_columns(path)
    return (columns["time"], columns["wind_speed"] + columns["gust_speed"],
            columns["wind_dir"])


class FileWind(WindInput):
    """A tabulated wind speed (and direction), linearly interpolated, clamped beyond the ends."""

    def __init__(self, time: np.ndarray, speed: np.ndarray, direction: np.ndarray | None = None,
                 source: str = "", hh_columns: dict[str, np.ndarray] | None = None):
        self.time = np.asarray(time, dtype=float)
        self.hh_columns = hh_columns  # every column of a .hh file, for the field over the rotor
        self.speed_table = np.asarray(speed, dtype=float)
        self.direction_table = (np.zeros_like(self.time) if direction is None
                                else np.asarray(direction, dtype=float))
        self.source = source

    @classmethod
    def from_file(cls, path: str | Path, file_format: str | None = None,
                  time_column: str | None = None, speed_column: str | None = None) -> FileWind:
        """Read a CSV or .hh file; the format follows the extension unless given."""
        path = str(path)
        fmt = (file_format or Path(path).suffix.lstrip(".")).lower()
        if fmt == "csv":
            time, speed = read_csv(path, time_column, speed_column)
            return cls(time, speed, source=path)
        if fmt in ("hh", "wnd"):
            columns = read_hh_columns(path)
            return cls(columns["time"], columns["wind_speed"] + columns["gust_speed"],
                       columns["wind_dir"], source=path, hh_columns=columns)
        raise InputError("format", fmt or path, "'csv' or 'hh' (from the file extension or the "
                         "'format' key)")

    def speeds(self, t: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(t, dtype=float), self.time, self.speed_table)

    def directions(self, t: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(t, dtype=float), self.time, self.direction_table)

    def profile_speeds(self, t: np.ndarray) -> np.ndarray:
        """A .hh file's horizontal speed without the gust column (InflowWind shears only that
        part); a CSV file's whole speed."""
        if self.hh_columns is None:
            return self.speeds(t)
        return np.interp(np.asarray(t, dtype=float), self.time, self.hh_columns["wind_speed"])

    def describe(self) -> dict[str, object]:
        return {"type": "file", "path": self.source, "samples": int(self.time.size),
                "t_first": float(self.time[0]), "t_last": float(self.time[-1])}
