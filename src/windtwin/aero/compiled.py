"""The BEM residual compiled with numba: the same arithmetic as `StationKernel.residual`, one
loop over the stations instead of about forty numpy calls.

The solvers call the residual once per iteration on a few dozen stations, so the numpy path
spends most of its time in call overhead, not in arithmetic (docs/performance.md). This module
evaluates the equations of `aero.kernel` (module docstring, step 3: Prandtl's loss, Ning 2014
eqs. 13, 15, 20, 22; Buhl 2005) and the polar's segment lookup (`StationPolars.segment_lookup`)
station by station, operation for operation in the numpy path's order, so the two differ only
where libm's sin, cos, exp and acos round differently from numpy's SIMD ones (one unit in
the last place, docs/performance.md gives the effect on a run).

Which path runs: `WINDTWIN_KERNEL=numpy` (the default and the reference: its runs are
byte-identical to main's digests) or `numba`. numba is not the default because its start-up
(import and cache load, about 1 s of CPU per process) eats what it saves in a 60 s run
(docs/performance.md). The compiled code is cached on disk (`cache=True`) under
`NUMBA_CACHE_DIR`, by default ~/.cache/windtwin/numba, so one compilation serves every later
process: the ROS twin's nodes load it instead of compiling it each.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

import numpy as np

from windtwin.errors import InputError

KERNELS = ("numba", "numpy")
CACHE_DIR = Path.home() / ".cache" / "windtwin" / "numba"


def kernel_choice() -> str:
    """The kernel WINDTWIN_KERNEL names ("numpy" or "numba"); unset: numpy."""
    value = os.environ.get("WINDTWIN_KERNEL", "").strip().lower() or "numpy"
    if value not in KERNELS:
        raise InputError("WINDTWIN_KERNEL", value, f"one of {', '.join(KERNELS)} (or unset: numpy)")
    if value == "numba" and load() is None:
        raise InputError("WINDTWIN_KERNEL", value, "numba installed (pip install numba==0.68.1), or numpy")
    return value


_jitted = None


def load():
    """The compiled functions (the module `aero.jitted`, built or loaded from the cache on
    first use), or None without numba."""
    global _jitted
    if _jitted is None:
        os.environ.setdefault("NUMBA_CACHE_DIR", str(CACHE_DIR))
        try:
            import numba
        except ImportError:
            _jitted = False
            return None
        if not numba.config.CACHE_DIR:      # numba imported before us, without NUMBA_CACHE_DIR
            numba.config.CACHE_DIR = str(CACHE_DIR)
        from windtwin.aero import jitted

        _jitted = jitted
    return _jitted or None


def as_2d(x: np.ndarray) -> np.ndarray:
    """x as a 2-D array for `jitted.residual_2d`: a scalar (1, 1), a row (1, n)."""
    if x.ndim == 2:
        return x
    return x.reshape((1, -1)) if x.ndim == 1 else x.reshape((1, 1))


class PolarTables(NamedTuple):
    """A `StationPolars`' segment tables as the compiled functions take them."""

    ext_grid: np.ndarray        # the grid repeated over three periods (segment starts and ends)
    inv_h: float                # 1 / bucket width
    bucket_segment: np.ndarray
    bucket_next: np.ndarray
    polar: np.ndarray           # (4, N): cl, dcl/dalpha, cd, dcd/dalpha per flat segment


def polar_tables(polars) -> PolarTables | None:
    """The tables of `polars`, or None when they have no bucket table (binary-search lookup) or
    several Reynolds-number tables (re-blended every call): those stay on the numpy path."""
    if polars._bucket_segment is None or polars.multi_re:
        return None
    table = np.stack([polars._seg_cl, polars._seg_dcl, polars._seg_cd, polars._seg_dcd])
    return PolarTables(polars._ext_grid, float(polars._inv_h), polars._bucket_segment, polars._bucket_next, table)


class RotorTables(NamedTuple):
    """A rotor's constants packed for `jitted.aero_step` (row names in `aero.jitted`)."""

    station: np.ndarray         # (7, M)
    offset: np.ndarray          # (M,) polar segment-table offsets
    rotor: np.ndarray           # (21,) scalars
    span: np.ndarray            # (4, S)
    quad: np.ndarray            # (4, S, E)


def rotor_tables(kernel, oye) -> RotorTables:
    """The constants of `kernel` (a `StationKernel`) and `oye` (an `OyeInflow`, or None)."""
    from windtwin.aero import cold, dynamic_inflow as di, kernel as k

    rotor = kernel.rotor
    station = np.stack([kernel.sig4, kernel._sig4x, kernel.ntip, kernel.nhub, kernel.twist, kernel.chord,
                        kernel._vy_r])
    n_loss = int(kernel.tip_loss) + int(kernel.hub_loss)
    scalars = [kernel.tip_loss, kernel.hub_loss, (2.0 / np.pi) ** n_loss, k.MOMENTUM_LIMIT, k.ZERO_VELOCITY,
               cold.PHI_EPS, rotor.tilt, rotor.cone, kernel._vx_gain, rotor.r_disk, rotor.area,
               oye.k if oye else 0.0, oye.radius if oye else 0.0, di.A_DISK_MAX, di.U_DISK_MIN, di.TAU1_MAX,
               di.V_MIN, *di.A_BOUNDS, *di.AP_BOUNDS]
    S = rotor.n_stations
    ones = np.ones(S)
    span = np.stack([rotor._disc_weights, oye.tau2_ratio if oye else ones, oye._gain if oye else ones,
                     oye.disc_weights if oye else ones])
    quad = np.stack([rotor._elem_to_station, rotor._w_elem_t, rotor._w_torque, rotor._station_to_elem.T])
    return RotorTables(station, kernel.offset.astype(np.intp), np.array(scalars, float), span,
                       np.ascontiguousarray(quad))
