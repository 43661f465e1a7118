"""Which aero path runs (numpy or numba), the loader of the compiled one, and its packed tables.

The aero step is about a thousand numpy calls on arrays of 51 numbers (operating point, inflow,
two warm-solver iterations of forty calls each, the flow, Oye's update, the loads), so the numpy
path spends its time in call overhead, not in arithmetic (docs/performance.md). The compiled
path (`aero.jitted`) evaluates the same equations station by station in numba: the whole
default aero step (`UnsteadyBEM.step` with Oye's dynamic inflow and static polars) is ONE
compiled call, `jitted.aero_step`, and the station wind (shear, tower potential) one more,
`jitted.station_wind`; the warm solver's other callers get its whole stencil loop in one call
(`jitted.warm_solve`) and the cold search the residual (`jitted.residual_2d`). The cold search
itself, the unsteady airfoil model and TurbSim fields stay numpy (rare, or not per step).
The two paths agree to round-off: the same operations in the same order, except where libm's
sin, cos, exp, acos, atan2, hypot round differently from numpy's SIMD loops and where numpy's
matmul sums in another order (docs/performance.md gives the effect on a run).

Which path runs (`windtwin.compiled.kernel_choice`, which the modal structure's compiled
loops follow too): `WINDTWIN_KERNEL=numba` (the default wherever numba is installed, as
`requirements.lock` installs it; extra `fast`, numba==0.68.1) or `numpy` (the reference, and the
default without numba: its runs are byte-identical to main's digests, which
`tests/test_regression_digests.py` pins it for). The choice is part of the plan digest
(`cosim.plan.Plan.digest`), so nodes on hosts with different kernels refuse to start together
instead of drifting apart at round-off. Measured on the
shared 2-core VM (docs/performance.md, "The compiled aero step"): the aero unit's step 1478 ->
267 us of CPU (5.5x), the offline twin 410-440 -> 1070-1120 steps per CPU s (2.5x), `windtwin
simulate --duration 60` start to exit 19.8 -> 12.2 s CPU and 29.8 -> 16.6 s wall, start-up
included. The start-up: `import numba` (0.5 s CPU) and the cache load (about 0.3 s more than
numpy's first step) in every process; the first compilation, with an empty cache or after
`aero/jitted.py` changed, costs about 26 s of CPU once. The compiled code is cached on disk
(`cache=True`) under `NUMBA_CACHE_DIR`, by default ~/.cache/windtwin/numba, so one compilation
serves every later process: the ROS twin's nodes load it instead of compiling it each;
`python -m windtwin.cosim.warm_kernel` (run by the Makefile's install step) fills that cache, so no
user run and no test pays the compilation.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from windtwin import compiled as _compiled
from windtwin.compiled import CACHE_DIR, KERNELS, kernel_choice  # noqa: F401  (this module's API)


def load():
    """The compiled aero functions (the module `aero.jitted`, built or loaded from the cache on
    first use), or None without numba."""
    return _compiled.load("windtwin.aero.jitted")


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

    station: np.ndarray         # (7, M), rows in the order of jitted.ST_*
    offset: np.ndarray          # (M,) polar segment-table offsets
    rotor: np.ndarray           # (21,) scalars
    span: np.ndarray            # (4, S)
    quad: np.ndarray            # (4, S, E)


def rotor_tables(kernel, oye) -> RotorTables:
    """The constants of `kernel` (a `StationKernel`) and `oye` (an `OyeInflow`, or None)."""
    from windtwin.aero import cold, dynamic_inflow as di, kernel as k

    j = load()
    rotor = kernel.rotor
    station = np.stack([kernel.sig4, kernel._sig4x, kernel.ntip, kernel.nhub, kernel.twist, kernel.chord,
                        kernel._vy_r])
    n_loss = int(kernel.tip_loss) + int(kernel.hub_loss)
    values = {j.RO_TIP_LOSS: kernel.tip_loss, j.RO_HUB_LOSS: kernel.hub_loss, j.RO_LOSS_SCALE: (2.0 / np.pi) ** n_loss,
              j.RO_MOMENTUM_LIMIT: k.MOMENTUM_LIMIT, j.RO_ZERO_VELOCITY: k.ZERO_VELOCITY, j.RO_PHI_EPS: cold.PHI_EPS,
              j.RO_TILT: rotor.tilt, j.RO_CONE: rotor.cone, j.RO_VX_GAIN: kernel._vx_gain, j.RO_R_DISK: rotor.r_disk,
              j.RO_AREA: rotor.area, j.RO_OYE_K: oye.k if oye else 0.0, j.RO_OYE_RADIUS: oye.radius if oye else 0.0,
              j.RO_A_DISK_MAX: di.A_DISK_MAX, j.RO_U_DISK_MIN: di.U_DISK_MIN, j.RO_TAU1_MAX: di.TAU1_MAX,
              j.RO_V_MIN: di.V_MIN, j.RO_A_MIN: di.A_BOUNDS[0], j.RO_A_MAX: di.A_BOUNDS[1],
              j.RO_AP_MIN: di.AP_BOUNDS[0], j.RO_AP_MAX: di.AP_BOUNDS[1]}
    scalars = np.zeros(j.N_ROTOR)
    scalars[list(values)] = list(values.values())
    ones = np.ones(rotor.n_stations)
    span = np.empty((4, rotor.n_stations))
    span[j.SP_DISC_WEIGHT] = rotor._disc_weights
    span[j.SP_TAU2_RATIO] = oye.tau2_ratio if oye else ones
    span[j.SP_OYE_GAIN] = oye._gain if oye else ones
    span[j.SP_OYE_WEIGHT] = oye.disc_weights if oye else ones
    quad = np.empty((4, rotor.n_stations, rotor.n_elements))
    quad[j.QU_ELEM_TO_STATION] = rotor._elem_to_station
    quad[j.QU_W_ELEM_T] = rotor._w_elem_t
    quad[j.QU_W_TORQUE] = rotor._w_torque
    quad[j.QU_STATION_TO_ELEM_T] = rotor._station_to_elem.T
    return RotorTables(station, kernel.offset.astype(np.intp), scalars, span, quad)
