"""TurbSim full-field binary files (.bts): a validating reader and a small writer.

The format is the one TurbSim writes and InflowWind reads as WindType 3 (TurbSim User's
Guide, B. J. Jonkman, NREL/TP-500-46198, Appendix D, "TurbSim binary full-field files"; the
v2.00 guide keeps it). Every number is little-endian:

    int16    ID           7 (the field is not periodic) or 8 (periodic in time)
    int32    nz, ny       grid points vertically and laterally
    int32    n_tower      points on the tower line below the grid (0 if none)
    int32    n_steps      time steps
    float32  dz, dy, dt   grid spacings (m) and time step (s)
    float32  u_hub        mean wind speed at hub height (m/s), the advection speed
    float32  z_hub        hub height (m)
    float32  z_bottom     height of the lowest grid row (m)
    float32  slope, offset for u, then v, then w (6 numbers)
    int32    n_char       length of the description, then n_char ASCII bytes
    int16    velocities: for each step, the grid (z slowest, then y, then the component
             u, v, w fastest), then the tower points (top first, component fastest)

A stored integer n stands for (n - offset) / slope m/s. The grid is centred on the tower
axis: y_j = -(ny - 1) dy / 2 + j dy, z_i = z_bottom + i dz; tower point k is on the axis
(y = 0) at z_bottom - k dz, so the first one is level with the lowest grid row.

`read_bts(path)` checks every field and the file size before it keeps anything: a truncated,
inconsistent or hostile file raises one InputError naming the field (`bts.<field>`) and the
file. `write_bts` / `encode_bts` write a field with TurbSim's scaling (the full int16 range
over each component's span) or with a given one.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from windtwin.errors import InputError

INT16_MIN, INT16_SPAN = -32768, 65535
COMPONENTS = ("u", "v", "w")
# (field name, struct code) of the fixed header, in file order: 70 bytes
HEADER = (("id", "<h"), ("nz", "<i"), ("ny", "<i"), ("n_tower", "<i"), ("n_steps", "<i"),
          ("dz", "<f"), ("dy", "<f"), ("dt", "<f"), ("u_hub", "<f"), ("z_hub", "<f"),
          ("z_bottom", "<f"), ("slope_u", "<f"), ("offset_u", "<f"), ("slope_v", "<f"),
          ("offset_v", "<f"), ("slope_w", "<f"), ("offset_w", "<f"), ("n_char", "<i"))
IDS = {7: False, 8: True}  # file identifier -> periodic


@dataclass(frozen=True)
class BtsFile:
    """The content of a .bts file: header values and the stored integers.

    grid_counts: int16 (n_steps, nz, ny, 3); tower_counts: int16 (n_steps, n_tower, 3);
    slopes, offsets: (3,) for u, v, w. `grid_velocity` and `tower_velocity` decode them.
    """

    periodic: bool
    dz: float
    dy: float
    dt: float
    mean_speed: float
    hub_height: float
    z_bottom: float
    slopes: np.ndarray
    offsets: np.ndarray
    grid_counts: np.ndarray
    tower_counts: np.ndarray
    description: str = ""
    source: str = ""

    @property
    def n_steps(self) -> int:
        return int(self.grid_counts.shape[0])

    @property
    def nz(self) -> int:
        return int(self.grid_counts.shape[1])

    @property
    def ny(self) -> int:
        return int(self.grid_counts.shape[2])

    @property
    def n_tower(self) -> int:
        return int(self.tower_counts.shape[1])

    @property
    def y(self) -> np.ndarray:
        """Lateral grid coordinates (m), centred on the tower axis."""
        return (np.arange(self.ny) - 0.5 * (self.ny - 1)) * self.dy

    @property
    def z(self) -> np.ndarray:
        """Heights of the grid rows (m)."""
        return self.z_bottom + np.arange(self.nz) * self.dz

    @property
    def tower_z(self) -> np.ndarray:
        """Heights of the tower points (m), top first."""
        return self.z_bottom - np.arange(self.n_tower) * self.dz

    @property
    def times(self) -> np.ndarray:
        """Times of the stored steps (s) from the first."""
        return np.arange(self.n_steps) * self.dt

    def decode(self, counts: np.ndarray) -> np.ndarray:
        """Velocities (m/s) of stored integers whose last axis is the component."""
        return (np.asarray(counts, dtype=float) - self.offsets) / self.slopes

    def grid_velocity(self, steps: object = slice(None)) -> np.ndarray:
        """Decoded grid velocities (m/s) of the given steps: (..., nz, ny, 3)."""
        return self.decode(self.grid_counts[steps])

    def tower_velocity(self, steps: object = slice(None)) -> np.ndarray:
        """Decoded tower velocities (m/s) of the given steps: (..., n_tower, 3)."""
        return self.decode(self.tower_counts[steps])


def _unpack_header(data: bytes, where: str) -> dict[str, float]:
    values: dict[str, float] = {}
    offset = 0
    for name, code in HEADER:
        size = struct.calcsize(code)
        if offset + size > len(data):
            raise InputError(f"bts.{name}", None,
                             f"{size} bytes at byte {offset}, but the file ends at byte "
                             f"{len(data)} (truncated)", where=where)
        values[name] = struct.unpack_from(code, data, offset)[0]
        offset += size
    return values


def _check_header(h: dict[str, float], where: str) -> None:
    if h["id"] not in IDS:
        raise InputError("bts.id", h["id"], "7 (TurbSim field) or 8 (periodic TurbSim field); "
                         "this is not a TurbSim binary file", where=where)
    for name, least in (("nz", 2), ("ny", 2), ("n_tower", 0), ("n_steps", 2), ("n_char", 0)):
        if h[name] < least:
            raise InputError(f"bts.{name}", h[name], f"an integer >= {least}", where=where)
    for name in ("dz", "dy", "dt", "u_hub", "z_hub", "z_bottom"):
        if not np.isfinite(h[name]) or h[name] <= 0.0:
            raise InputError(f"bts.{name}", h[name], "a finite number > 0", where=where)
    lowest = h["z_bottom"] - (h["n_tower"] - 1) * h["dz"]
    if h["n_tower"] > 0 and lowest < -1e-3 * h["dz"]:
        raise InputError("bts.n_tower", h["n_tower"],
                         f"at most {int(h['z_bottom'] / h['dz'] + 1e-3) + 1} tower points "
                         f"(spaced dz = {h['dz']:g} m below z_bottom = {h['z_bottom']:g} m, "
                         "none below the ground)", where=where)
    for c in COMPONENTS:
        if not np.isfinite(h[f"slope_{c}"]) or h[f"slope_{c}"] == 0.0:
            raise InputError(f"bts.slope_{c}", h[f"slope_{c}"], "a finite, non-zero scale",
                             where=where)
        if not np.isfinite(h[f"offset_{c}"]):
            raise InputError(f"bts.offset_{c}", h[f"offset_{c}"], "a finite offset",
                             where=where)


def decode_bts(data: bytes, source: str = "<bytes>") -> BtsFile:
    """Parse the bytes of a .bts file (see the module docstring); InputError if malformed."""
    h = _unpack_header(data, source)
    _check_header(h, source)
    start = 70 + h["n_char"]
    if start > len(data):
        raise InputError("bts.n_char", h["n_char"],
                         f"at most {len(data) - 70} (the bytes left after the header)",
                         where=source)
    description = data[70:start].decode("ascii", errors="replace")
    per_step = (h["nz"] * h["ny"] + h["n_tower"]) * 3
    expected = h["n_steps"] * per_step * 2
    found = len(data) - start
    if found != expected:
        shape = (f"{h['n_steps']} steps of {h['nz']} x {h['ny']} grid points and "
                 f"{h['n_tower']} tower points")
        why = "the file is truncated" if found < expected else "the file is longer than that"
        raise InputError("bts.data", f"{found} bytes", f"{expected} bytes for {shape} ({why})",
                         where=source)
    counts = np.frombuffer(data, dtype="<i2", offset=start).reshape(h["n_steps"], per_step)
    n_grid = h["nz"] * h["ny"] * 3
    return BtsFile(
        periodic=IDS[h["id"]], dz=float(h["dz"]), dy=float(h["dy"]), dt=float(h["dt"]),
        mean_speed=float(h["u_hub"]), hub_height=float(h["z_hub"]),
        z_bottom=float(h["z_bottom"]),
        slopes=np.array([h[f"slope_{c}"] for c in COMPONENTS], dtype=float),
        offsets=np.array([h[f"offset_{c}"] for c in COMPONENTS], dtype=float),
        grid_counts=counts[:, :n_grid].reshape(h["n_steps"], h["nz"], h["ny"], 3),
        tower_counts=counts[:, n_grid:].reshape(h["n_steps"], h["n_tower"], 3),
        description=description, source=source)


def read_bts(path: str | Path) -> BtsFile:
    """Read and check a TurbSim .bts file."""
    path = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError("wind.path", path, f"a readable .bts file ({exc.strerror})") from None
    return decode_bts(data, path)


def turbsim_scaling(grid: np.ndarray, tower: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """TurbSim's scaling: each component's span over grid and tower onto the int16 range.

    slope = 65535 / (max - min), offset = -32768 - slope min (slope 1 for a constant
    component), rounded to float32 as the file stores them."""
    slopes, offsets = np.ones(3), np.zeros(3)
    for c in range(3):
        values = np.concatenate([grid[..., c].ravel(), tower[..., c].ravel()])
        low, high = float(values.min()), float(values.max())
        slope = INT16_SPAN / (high - low) if high > low else 1.0
        slopes[c] = np.float32(slope)
        offsets[c] = np.float32(INT16_MIN - slopes[c] * low)
    return slopes, offsets


def encode_bts(grid: object, *, dz: float, dy: float, dt: float, mean_speed: float,
               hub_height: float, z_bottom: float, tower: object = None,
               periodic: bool = False, description: str = "written by windtwin",
               scaling: tuple[object, object] | None = None) -> bytes:
    """The bytes of a .bts file holding `grid` (n_steps, nz, ny, 3) m/s and `tower`
    (n_steps, n_tower, 3) m/s; `scaling` = (slopes, offsets) per component, or TurbSim's."""
    grid = np.asarray(grid, dtype=float)
    if grid.ndim != 4 or grid.shape[3] != 3:
        raise InputError("grid", grid.shape, "an array (n_steps, nz, ny, 3) of velocities")
    n_steps, nz, ny, _ = grid.shape
    tower = (np.zeros((n_steps, 0, 3)) if tower is None else np.asarray(tower, dtype=float))
    if tower.ndim != 3 or tower.shape[0] != n_steps or tower.shape[2] != 3:
        raise InputError("tower", tower.shape, f"an array ({n_steps}, n_tower, 3)")
    if scaling is None:
        slopes, offsets = turbsim_scaling(grid, tower)
    else:
        slopes = np.asarray(scaling[0], dtype=np.float32).astype(float).reshape(3)
        offsets = np.asarray(scaling[1], dtype=np.float32).astype(float).reshape(3)

    def counts(values: np.ndarray) -> np.ndarray:
        stored = np.rint(values * slopes + offsets)
        return np.clip(stored, INT16_MIN, INT16_MIN + INT16_SPAN).astype("<i2")

    text = description.encode("ascii", errors="replace")
    header = struct.pack("<h4i", 8 if periodic else 7, nz, ny, tower.shape[1], n_steps)
    header += struct.pack("<6f", dz, dy, dt, mean_speed, hub_height, z_bottom)
    header += struct.pack("<6f", *np.column_stack([slopes, offsets]).ravel())
    header += struct.pack("<i", len(text)) + text
    body = np.concatenate([counts(grid).reshape(n_steps, -1),
                           counts(tower).reshape(n_steps, -1)], axis=1)
    return header + body.tobytes()


def write_bts(path: str | Path, grid: object, **options) -> None:
    """Write a .bts file (see `encode_bts` for the options)."""
    Path(path).write_bytes(encode_bts(grid, **options))
