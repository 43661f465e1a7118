"""Airfoil polars for the BEM solver: extension to +-180 deg and fast station-wise lookup.

A BEM station needs cl(alpha) and cd(alpha) for any angle of attack, since the inflow angle is
searched over all four quadrants (reverse flow, parked rotor, 90 deg pitch). This module holds:

- `extend_polar`: a polar whose table stops short of +-180 deg is extended with the Viterna
  and Corrigan flat-plate model (Viterna & Corrigan 1982, "Fixed pitch rotor performance of
  large horizontal axis wind turbines", NASA CP-2230; the same construction as NREL's
  AirfoilPrep and CCBlade's Polar.extrapolate). AirfoilInfo polars of the NREL 5-MW deck
  already span +-180 deg and pass through unchanged.
- `StationPolars`: every station's polar resampled onto one shared, sorted grid of angles that
  holds every breakpoint of every table, so linear interpolation on the shared grid is exactly
  the linear interpolation of each original table (AeroDyn's InterpOrd = 1). A lookup for all
  stations at once is one `searchsorted` and two gathers. Stations between two airfoils are a
  linear blend of the neighbouring tables (weight by span, as linear interpolation between
  AeroDyn nodes); airfoils with several tables are interpolated linearly in Reynolds number
  (clamped to the table range, as AeroDyn's AFTabMod = 2 in its Re direction).
- `StationPolars.segment_lookup`: the same interpolant evaluated without a binary search, for
  the solver's inner loop. The shared grid is repeated over three periods (-3 pi..3 pi, so any
  alpha = phi - theta with |phi| <= pi, |theta| < 3 pi / 2 needs no wrapping), and a uniform
  bucket table of width h < the smallest grid spacing maps alpha to its grid segment with one
  correction (a bucket holds at most one breakpoint):
      b = floor((alpha - alpha_0) / h),  j = j_b + [alpha >= alpha_{j_b + 1}],
      cl = cl_j + (alpha - alpha_j) (cl_{j+1} - cl_j) / (alpha_{j+1} - alpha_j)   (same for cd),
  with the segment slopes precomputed per station. It equals `lookup` to rounding (1e-15).
"""

from __future__ import annotations

import numpy as np

from windtwin.errors import InputError
from windtwin.turbine.model import Airfoil, Polar

FULL_CIRCLE_TOL = 1e-6
MAX_BUCKETS = 2_000_000  # bucket table entries (8 bytes each) before falling back to a binary search


def _viterna_branch(alpha_s: float, cl_s: float, cd_s: float, cd_max: float,
                    alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Viterna-Corrigan post-stall model from the stall point (alpha_s, cl_s, cd_s), alpha in
    (alpha_s, pi/2]:

        cd = B1 sin^2(a) + B2 cos(a),           B1 = cd_max,
        B2 = (cd_s - cd_max sin^2(a_s)) / cos(a_s)
        cl = A1 sin(2a) + A2 cos^2(a) / sin(a), A1 = cd_max / 2,
        A2 = (cl_s - cd_max sin(a_s) cos(a_s)) sin(a_s) / cos^2(a_s)

    (Viterna & Corrigan 1982, eqs. for the flat-plate post-stall regime).
    """
    b2 = (cd_s - cd_max * np.sin(alpha_s) ** 2) / np.cos(alpha_s)
    a2 = (cl_s - cd_max * np.sin(alpha_s) * np.cos(alpha_s)) * np.sin(alpha_s) / np.cos(alpha_s) ** 2
    cd = cd_max * np.sin(alpha) ** 2 + b2 * np.cos(alpha)
    cl = 0.5 * cd_max * np.sin(2 * alpha) + a2 * np.cos(alpha) ** 2 / np.sin(alpha)
    return cl, cd


def _positive_extension(alpha_s: float, cl_s: float, cd_s: float, cd_max: float,
                        cd_back: float, cl_adjust: float, n: int):
    """Extension from the stall point alpha_s (0 < alpha_s < pi/2) to pi.

    alpha_s..pi/2: Viterna; pi/2..pi-alpha_s: the Viterna curve mirrored about 90 deg with
    lift scaled by -cl_adjust (the airfoil flying backwards, AirfoilPrep's 0.7 factor);
    pi-alpha_s..pi: linear to cl = 0, cd = cd_back at 180 deg (trailing edge first).
    """
    a1 = np.linspace(alpha_s, np.pi / 2, n)[1:]
    cl1, cd1 = _viterna_branch(alpha_s, cl_s, cd_s, cd_max, a1)
    a2 = np.linspace(np.pi / 2, np.pi - alpha_s, n)[1:]
    cl2, cd2 = _viterna_branch(alpha_s, cl_s, cd_s, cd_max, np.pi - a2)
    cl2 = -cl_adjust * cl2
    a3 = np.linspace(np.pi - alpha_s, np.pi, n)[1:]
    frac = (a3 - (np.pi - alpha_s)) / alpha_s
    cl3 = cl2[-1] * (1 - frac)
    cd3 = cd2[-1] + (cd_back - cd2[-1]) * frac
    return (np.concatenate([a1, a2, a3]), np.concatenate([cl1, cl2, cl3]),
            np.concatenate([cd1, cd2, cd3]))


def extend_polar(polar: Polar, cd_max: float = 1.3, cl_adjust: float = 0.7,
                 n_points: int = 30) -> Polar:
    """Return `polar` extended to alpha in [-pi, pi] (unchanged if it already spans it).

    cd_max: drag of the section at 90 deg (Viterna's B1; 1.11 + 0.018 AR for aspect ratio AR,
    about 1.3 for AR = 10; 2.0 for an infinite flat plate). The table end points are the stall
    points of each side; the negative side is the positive construction mirrored (cl odd,
    cd even about the end point). cd at +-180 deg is the table's minimum drag. cm is extended
    with zeros (the BEM does not use it).
    """
    alpha = np.asarray(polar.alpha, float)
    cl = np.asarray(polar.cl, float)
    cd = np.asarray(polar.cd, float)
    if alpha[0] <= -np.pi + FULL_CIRCLE_TOL and alpha[-1] >= np.pi - FULL_CIRCLE_TOL:
        return polar
    if not (-np.pi / 2 < alpha[0] < alpha[-1] < np.pi / 2) or alpha[0] >= 0 or alpha[-1] <= 0:
        raise InputError("polar.alpha", (float(np.degrees(alpha[0])), float(np.degrees(alpha[-1]))),
                         "a table spanning -180..180 deg, or one that contains 0 deg and "
                         "stays within +-90 deg so that it can be extended (Viterna)")
    cd_back = float(np.min(cd))
    a_hi, cl_hi, cd_hi = _positive_extension(alpha[-1], cl[-1], cd[-1], cd_max, cd_back,
                                             cl_adjust, n_points)
    a_lo, cl_lo, cd_lo = _positive_extension(-alpha[0], -cl[0], cd[0], cd_max, cd_back,
                                             cl_adjust, n_points)
    a_new = np.concatenate([-a_lo[::-1], alpha, a_hi])
    cl_new = np.concatenate([-cl_lo[::-1], cl, cl_hi])
    cd_new = np.concatenate([cd_lo[::-1], cd, cd_hi])
    cm_src = np.asarray(polar.cm, float) if len(polar.cm) == len(alpha) else np.zeros_like(alpha)
    cm_new = np.concatenate([np.zeros(len(a_lo)), cm_src, np.zeros(len(a_hi))])
    return Polar(alpha=a_new, cl=cl_new, cd=cd_new, cm=cm_new, re=polar.re)


def check_polar(polar: Polar, where: str) -> None:
    """Raise InputError unless the table is finite, non-empty and alpha strictly increases."""
    alpha = np.asarray(polar.alpha, float)
    for name in ("alpha", "cl", "cd"):
        values = np.asarray(getattr(polar, name), float)
        if values.ndim != 1 or len(values) != len(alpha) or len(values) < 2:
            raise InputError(f"{where}.{name}", f"shape {values.shape}",
                             f"a 1-D table of the same length as alpha ({len(alpha)}), >= 2 rows")
        if not np.all(np.isfinite(values)):
            raise InputError(f"{where}.{name}", "non-finite entry", "finite numbers")
    if np.any(np.diff(alpha) <= 0):
        raise InputError(f"{where}.alpha", "not increasing", "strictly increasing angles (rad)")
    if alpha[0] < -np.pi - FULL_CIRCLE_TOL or alpha[-1] > np.pi + FULL_CIRCLE_TOL:
        raise InputError(f"{where}.alpha", (float(alpha[0]), float(alpha[-1])),
                         "angles of attack in radians within [-pi, pi]")


class StationPolars:
    """cl, cd of every BEM station on one shared angle grid (see module docstring).

    stations: for station s, a list of (weight, Airfoil) whose weights sum to 1.
    After `set_reynolds(re)` (one Reynolds number per station, or None for the first table of
    each airfoil), `lookup(station_index, alpha)` gives cl, cd by linear interpolation.
    """

    def __init__(self, stations: list[list[tuple[float, Airfoil]]], cd_max: float = 1.3):
        self.n_stations = len(stations)
        extended: dict[int, list[Polar]] = {}
        for blend in stations:
            for _, airfoil in blend:
                if id(airfoil) in extended:
                    continue
                if not airfoil.polars:
                    raise InputError(f"airfoils[{airfoil.name!r}].polars", 0, "at least one polar")
                tables = []
                for k, polar in enumerate(airfoil.polars):
                    check_polar(polar, f"airfoils[{airfoil.name!r}].polars[{k}]")
                    tables.append(extend_polar(polar, cd_max=cd_max))
                tables.sort(key=lambda p: p.re)
                extended[id(airfoil)] = tables
        grid = np.unique(np.concatenate(
            [p.alpha for tables in extended.values() for p in tables] + [np.array([-np.pi, np.pi])]))
        self.grid = grid
        self._n_grid = len(grid)
        # per station: blend terms of (weight, re values (K,), cl (K, G), cd (K, G))
        self._terms = []
        self.multi_re = False
        for blend in stations:
            terms = []
            for weight, airfoil in blend:
                tables = extended[id(airfoil)]
                res = np.array([p.re for p in tables], float)
                cls = np.array([np.interp(grid, p.alpha, p.cl) for p in tables])
                cds = np.array([np.interp(grid, p.alpha, p.cd) for p in tables])
                if len(tables) > 1 and len(np.unique(res)) == len(res):
                    self.multi_re = True
                terms.append((float(weight), res, cls, cds))
            self._terms.append(terms)
        self.set_reynolds(None)

    def set_reynolds(self, re: np.ndarray | None) -> None:
        """Fix the tables for one Reynolds number per station (None: each airfoil's first)."""
        cl = np.zeros((self.n_stations, self._n_grid))
        cd = np.zeros((self.n_stations, self._n_grid))
        for s, terms in enumerate(self._terms):
            for weight, res, cls, cds in terms:
                if re is None or len(res) == 1 or len(np.unique(res)) != len(res):
                    k0, k1, w = 0, 0, 0.0
                else:
                    value = float(np.clip(re[s], res[0], res[-1]))
                    k1 = int(np.clip(np.searchsorted(res, value, side="right"), 1, len(res) - 1))
                    k0 = k1 - 1
                    w = (value - res[k0]) / (res[k1] - res[k0])
                cl[s] += weight * ((1 - w) * cls[k0] + w * cls[k1])
                cd[s] += weight * ((1 - w) * cds[k0] + w * cds[k1])
        self._cl_flat = cl.ravel()
        self._cd_flat = cd.ravel()
        self._offsets = np.arange(self.n_stations) * self._n_grid
        self._build_segments(cl, cd)

    def _build_segments(self, cl: np.ndarray, cd: np.ndarray) -> None:
        """Per-station segment tables on the grid repeated over three periods (see module
        docstring): value at each segment's start and its slope, flattened station-major."""
        grid = self.grid
        if not hasattr(self, "_ext_grid"):
            period = 2 * np.pi
            ext = np.concatenate([grid[:-1] - period, grid[:-1], grid[:-1] + period, [grid[-1] + period]])
            self._ext_grid = ext
            self._ext_start = ext[:-1].copy()
            self.n_segments = len(ext) - 1
            spacing = np.diff(ext)
            h = float(spacing.min()) * (1.0 - 1e-6)
            n_buckets = int(np.ceil((ext[-1] - ext[0]) / h)) + 2
            if n_buckets <= MAX_BUCKETS:
                starts = ext[0] + h * np.arange(n_buckets)
                seg = np.clip(np.searchsorted(ext, starts, side="right") - 1, 0, self.n_segments - 1)
                self._bucket_segment = seg.astype(np.intp)
                nxt = np.full(n_buckets, np.inf)
                inner = seg < self.n_segments - 1
                nxt[inner] = ext[seg[inner] + 1]
                self._bucket_next = nxt
                self._inv_h = 1.0 / h
            else:  # a table with extremely fine spacing: binary search instead of buckets
                self._bucket_segment = None
            self.segment_offsets = np.arange(self.n_stations, dtype=np.intp) * self.n_segments
        ext = self._ext_grid
        width = np.diff(ext)
        n = len(grid) - 1
        cl_ext = np.concatenate([cl[:, :n], cl[:, :n], cl[:, :n], cl[:, -1:]], axis=1)
        cd_ext = np.concatenate([cd[:, :n], cd[:, :n], cd[:, :n], cd[:, -1:]], axis=1)
        self._seg_cl = cl_ext[:, :-1].ravel()
        self._seg_cd = cd_ext[:, :-1].ravel()
        self._seg_dcl = (np.diff(cl_ext, axis=1) / width).ravel()
        self._seg_dcd = (np.diff(cd_ext, axis=1) / width).ravel()

    def segment_bounds(self, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Angles of attack (start, end) of the repeated-grid segments j."""
        return self._ext_grid[j], self._ext_grid[j + 1]

    def segment_index(self, alpha: np.ndarray) -> np.ndarray:
        """Index j of the repeated-grid segment holding alpha (|alpha| < 3 pi)."""
        if self._bucket_segment is None:
            j = np.searchsorted(self._ext_grid, alpha, side="right") - 1
            np.clip(j, 0, self.n_segments - 1, out=j)
            return j
        u = alpha - self._ext_grid[0]
        u *= self._inv_h
        b = u.astype(np.intp)
        j = self._bucket_segment[b]
        j += alpha >= self._bucket_next[b]
        return j

    def segment_lookup(self, offset: np.ndarray, alpha: np.ndarray, segment: np.ndarray | None = None):
        """cl, cd and the segment index j at alpha (rad, |alpha| < 3 pi, no wrapping) for
        the stations whose `segment_offsets` are `offset` (broadcast with alpha). With
        `segment` given, the line of that segment is used whatever alpha is (the polar's
        linear piece j extended), which is smooth in alpha; it is the table's value whenever
        alpha lies in the segment, `segment_bounds(j)`."""
        j = self.segment_index(alpha) if segment is None else segment
        d = alpha - self._ext_start[j]
        flat = j + offset
        cl = self._seg_dcl[flat]
        cl *= d
        cl += self._seg_cl[flat]
        cd = self._seg_dcd[flat]
        cd *= d
        cd += self._seg_cd[flat]
        return cl, cd, j

    def segment_slopes(self, offset: np.ndarray, segment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """dcl/dalpha, dcd/dalpha (1/rad) of the linear pieces `segment` of the stations whose
        `segment_offsets` are `offset` (the slopes `segment_lookup` interpolates with)."""
        flat = segment + offset
        return self._seg_dcl[flat], self._seg_dcd[flat]

    def lookup(self, station: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """cl, cd at angle of attack alpha (rad, any value: wrapped to [-pi, pi)) for the
        stations `station` (integer array broadcastable with alpha)."""
        wrapped = np.mod(alpha + np.pi, 2 * np.pi) - np.pi
        grid = self.grid
        idx = np.searchsorted(grid, wrapped, side="right") - 1
        np.clip(idx, 0, self._n_grid - 2, out=idx)
        lo = grid[idx]
        w = (wrapped - lo) / (grid[idx + 1] - lo)
        flat = self._offsets[station] + idx
        cl0 = self._cl_flat[flat]
        cd0 = self._cd_flat[flat]
        cl = cl0 + w * (self._cl_flat[flat + 1] - cl0)
        cd = cd0 + w * (self._cd_flat[flat + 1] - cd0)
        return cl, cd
