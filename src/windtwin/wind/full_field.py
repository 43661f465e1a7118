"""A TurbSim full field (.bts) sampled at any points and time, as InflowWind samples it.

The file holds the velocity on a vertical y-z grid, one slice per time step. InflowWind turns
the slices into a volume with Taylor's frozen-turbulence hypothesis (InflowWind User's Guide,
Platt, Jonkman and Jonkman 2016: the planes are advected downwind at the mean wind speed U of
the file). A point at x (ground frame, see `windtwin.wind.field`) at time t sees the slice of
file time

    tau = t + (x_0 - x) / U,

with x_0 = half the grid width, (ny - 1) dy / 2, for a field that is not periodic (at t = 0
the first slice stands that far downwind of the tower, so every point of a rotor inside the
grid has a slice), and x_0 = 0 for a periodic one, whose file time wraps around its period
n_steps dt. Between slices the velocity is linear in tau; a tau before the first slice or
after the last one (beyond a tolerance of 1e-3 steps) is outside the field and raises
InputError (InflowWind also extrapolates up to one step beyond the last slice; we refuse).

In space, inside the grid the velocity is bilinear in y and z over the grid cell (InflowWind's
interpolation), with the same 1e-3-cell tolerance at the edges. Below the grid, if the file
has tower points, the velocity is linear in z along the tower line (y is ignored, as
InflowWind does for blade and tower points), and linear from the lowest tower point to zero
at the ground; without tower points, and beside or above the grid, the point is outside the
field and raises InputError. Points at or below the ground get zero velocity. The velocities
include the mean: TurbSim stores the full wind, profile and all, so no shear is added.
"""

from __future__ import annotations

import numpy as np

from windtwin.errors import InputError
from windtwin.wind.bts import BtsFile, read_bts
from windtwin.wind.field import WindField, as_points, disc_quadrature

TOLERANCE = 1e-3  # grid cells or time steps a point may lie outside the field (InflowWind's)


class FullField(WindField):
    """A TurbSim .bts field with Taylor's frozen turbulence (see the module docstring)."""

    def __init__(self, bts: BtsFile):
        self.bts = bts
        self.half_width = 0.5 * (bts.ny - 1) * bts.dy
        self.x_start = 0.0 if bts.periodic else self.half_width
        self.period = bts.n_steps * bts.dt if bts.periodic else (bts.n_steps - 1) * bts.dt
        self._disc_means: dict[tuple[float, ...], np.ndarray] = {}
        # grid integers as rows (step, z, y) -> (u, v, w), for one gather of all cell corners
        self._rows = np.ascontiguousarray(bts.grid_counts).reshape(-1, 3)
        self._corner_z = np.array([0, 1])[None, :, None, None]   # broadcast over (k, z, y, n)
        self._corner_y = np.array([0, 1])[None, None, :, None]

    @classmethod
    def from_file(cls, path: str) -> FullField:
        return cls(read_bts(path))

    @property
    def mean_speed(self) -> float:
        """Advection speed U (m/s): the file's mean wind speed at hub height."""
        return self.bts.mean_speed

    def file_time(self, t: object, x: object) -> np.ndarray:
        """File time tau (s) that a point at x (m) sees at time t (s), wrapped if periodic."""
        tau = (np.asarray(t, dtype=float)
               + (self.x_start - np.asarray(x, dtype=float)) / self.mean_speed)
        return np.mod(tau, self.period) if self.bts.periodic else tau

    def time_range(self, x: float = 0.0) -> tuple[float, float]:
        """Times (s) at which a point at x can be sampled (all of them if periodic)."""
        if self.bts.periodic:
            return -np.inf, np.inf
        t_first = (x - self.x_start) / self.mean_speed
        return t_first, t_first + self.period

    def _time_cells(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Bounding slices k0, k1 and the weight of k1 for each file time."""
        n = self.bts.n_steps
        position = tau / self.bts.dt
        if not self.bts.periodic:
            if position.min() < -TOLERANCE or position.max() > n - 1 + TOLERANCE:
                bad = (position < -TOLERANCE) | (position > n - 1 + TOLERANCE)
                tau_bad = float(np.asarray(tau)[bad].ravel()[0])
                raise InputError("wind.path", self.bts.source,
                                 f"a field long enough: file time {tau_bad:.4f} s is outside "
                                 f"its 0 .. {self.period:g} s")
            position = np.minimum(np.maximum(position, 0.0), n - 1)
            k0 = np.minimum(position.astype(np.int64), n - 2)
            return k0, k0 + 1, position - k0
        k0 = np.floor(position).astype(np.int64) % n
        return k0, (k0 + 1) % n, position - np.floor(position)

    def _outside(self, y: float, z: float, why: str) -> InputError:
        b = self.bts
        return InputError("wind.path", b.source,
                          f"a field that covers the point (y = {y:.3f} m, z = {z:.3f} m) "
                          f"({why}; grid y {-self.half_width:g} .. {self.half_width:g} m, "
                          f"z {b.z_bottom:g} .. {b.z_bottom + (b.nz - 1) * b.dz:g} m, "
                          f"{b.n_tower} tower points)")

    def velocity(self, t: float, points: np.ndarray) -> np.ndarray:
        p = as_points(points)
        flat = p.reshape(-1, 3)
        x, y, z = flat[:, 0], flat[:, 1], flat[:, 2]
        gz = (z - self.bts.z_bottom) / self.bts.dz
        if np.all(gz >= -TOLERANCE) and np.all(z > 0.0):   # all in or above the grid
            k0, k1, weight = self._time_cells(self.file_time(t, x))
            return self._grid_values(k0, k1, weight, y, gz, z).reshape(p.shape)
        out = np.zeros_like(flat)
        above_ground = z > 0.0
        if not np.any(above_ground):
            return out.reshape(p.shape)
        x, y, z, gz = x[above_ground], y[above_ground], z[above_ground], gz[above_ground]
        k0, k1, weight = self._time_cells(self.file_time(t, x))
        in_grid = gz >= -TOLERANCE
        values = np.empty((x.size, 3))
        if np.any(in_grid):
            values[in_grid] = self._grid_values(k0[in_grid], k1[in_grid], weight[in_grid],
                                                y[in_grid], gz[in_grid], z[in_grid])
        below = ~in_grid
        if np.any(below):
            values[below] = self._tower_values(k0[below], k1[below], weight[below],
                                               y[below], z[below])
        out[above_ground] = values
        return out.reshape(p.shape)

    def _grid_values(self, k0, k1, weight, y, gz, z) -> np.ndarray:
        b = self.bts
        gy = (y + self.half_width) / b.dy
        if gy.min() < -TOLERANCE or gy.max() > b.ny - 1 + TOLERANCE or gz.max() > b.nz - 1 + TOLERANCE:
            bad = (gy < -TOLERANCE) | (gy > b.ny - 1 + TOLERANCE) | (gz > b.nz - 1 + TOLERANCE)
            i = int(np.flatnonzero(bad)[0])
            raise self._outside(float(y[i]), float(z[i]), "beside or above the grid")
        iy = np.minimum(gy.astype(np.int64), b.ny - 2)     # gy > -1: truncation is floor here
        iz = np.minimum(gz.astype(np.int64), b.nz - 2)
        fy = np.minimum(np.maximum(gy - iy, 0.0), 1.0)
        fz = np.minimum(np.maximum(gz - iz, 0.0), 1.0)
        # rows of the 8 corners: (slice k0 | k1) x (row iz | iz + 1) x (column iy | iy + 1)
        slices = np.stack([k0, k1])[:, None, None, :] * (b.nz * b.ny)
        rows = slices + ((iz + self._corner_z) * b.ny + iy + self._corner_y)
        weights = (np.stack([1.0 - weight, weight])[:, None, None, :]
                   * np.stack([1.0 - fz, fz])[None, :, None, :]
                   * np.stack([1.0 - fy, fy])[None, None, :, :])
        # the weights add up to 1, so interpolating the stored integers and decoding once
        # equals decoding the corners first: (n - offset) / slope is affine
        counts = np.einsum("abcn,abcnk->nk", weights, self._rows[rows], dtype=float)
        return b.decode(counts)

    def _tower_values(self, k0, k1, weight, y, z) -> np.ndarray:
        b = self.bts
        if b.n_tower == 0:
            raise self._outside(float(y[0]), float(z[0]), "below the grid, no tower points")
        gt = (b.z_bottom - z) / b.dz             # tower index, 0 at the lowest grid row
        last = b.n_tower - 1
        on_tower = gt <= last
        i0 = np.clip(np.floor(gt).astype(np.int64), 0, max(last - 1, 0))
        i1 = np.minimum(i0 + 1, last)
        f = np.clip(gt - i0, 0.0, 1.0)[:, None]
        lowest_z = max(float(b.tower_z[last]), 1e-9)       # a last point on the ground is 0
        ground_fraction = np.minimum(z / lowest_z, 1.0)[:, None]  # below it: linear to zero

        def along(k: np.ndarray) -> np.ndarray:
            top, bottom = b.decode(b.tower_counts[k, i0]), b.decode(b.tower_counts[k, i1])
            lowest = b.decode(b.tower_counts[k, last])
            return np.where(on_tower[:, None], (1.0 - f) * top + f * bottom,
                            ground_fraction * lowest)

        w = weight[:, None]
        return (1.0 - w) * along(k0) + w * along(k1)

    def disc_series(self, centre: np.ndarray, radius: float) -> np.ndarray:
        """Disc-mean velocity (n_steps, 3) of every slice over the disc (`disc_quadrature`)
        centred at `centre`, from the bilinear weights of its quadrature points on the grid
        nodes (the mean of bilinear interpolants is that weighted sum of node values).
        InputError if the disc leaves the grid."""
        key = tuple(centre.tolist()) + (float(radius),)
        if key not in self._disc_means:
            b = self.bts
            points, weights = disc_quadrature(centre, radius)
            gy = (points[:, 1] + self.half_width) / b.dy
            gz = (points[:, 2] - b.z_bottom) / b.dz
            bad = ((gy < -TOLERANCE) | (gy > b.ny - 1 + TOLERANCE) | (gz < -TOLERANCE)
                   | (gz > b.nz - 1 + TOLERANCE))
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                raise self._outside(float(points[i, 1]), float(points[i, 2]),
                                    "the rotor disc leaves the grid")
            iy = np.clip(np.floor(gy).astype(np.int64), 0, b.ny - 2)
            iz = np.clip(np.floor(gz).astype(np.int64), 0, b.nz - 2)
            fy, fz = np.clip(gy - iy, 0.0, 1.0), np.clip(gz - iz, 0.0, 1.0)
            node_weights = np.zeros((b.nz, b.ny))
            for dz_, wz in ((0, 1.0 - fz), (1, fz)):
                for dy_, wy in ((0, 1.0 - fy), (1, fy)):
                    np.add.at(node_weights, (iz + dz_, iy + dy_), weights * wz * wy)
            flat_counts = b.grid_counts.reshape(b.n_steps, b.nz * b.ny, 3)
            mean_counts = np.einsum("n,tnc->tc", node_weights.ravel(), flat_counts,
                                    dtype=float)
            self._disc_means[key] = (mean_counts - b.offsets * node_weights.sum()) / b.slopes
        return self._disc_means[key]

    def disc_averages(self, t: np.ndarray, centre: object, radius: float) -> np.ndarray:
        centre = np.asarray(centre, dtype=float).reshape(3)
        series = self.disc_series(centre, radius)
        times = np.asarray(t, dtype=float)
        k0, k1, weight = self._time_cells(self.file_time(times.ravel(), centre[0]))
        w = weight[:, None]
        means = (1.0 - w) * series[k0] + w * series[k1]
        return means.reshape(times.shape + (3,))

    def describe(self) -> dict[str, object]:
        b = self.bts
        return {"type": "file", "format": "bts", "path": b.source, "periodic": b.periodic,
                "grid": [b.nz, b.ny], "dy": b.dy, "dz": b.dz, "z_bottom": b.z_bottom,
                "dt": b.dt, "steps": b.n_steps, "mean_speed": b.mean_speed,
                "hub_height": b.hub_height, "tower_points": b.n_tower}
