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

import math
import os
from pathlib import Path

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


_compiled = None


def load():
    """The compiled residual, built (or loaded from the cache) on first use; None without numba."""
    global _compiled
    if _compiled is None:
        os.environ.setdefault("NUMBA_CACHE_DIR", str(CACHE_DIR))
        try:
            import numba
        except ImportError:
            _compiled = False
            return None
        if not numba.config.CACHE_DIR:      # numba imported before us, without NUMBA_CACHE_DIR
            numba.config.CACHE_DIR = str(CACHE_DIR)
        _compiled = numba.njit(cache=True, error_model="numpy", nogil=True)(_residual_2d)
    return _compiled or None


def _residual_2d(phi, vx, vy, theta, sig4, sig4x, offset, ntip, nhub, segment, use_segment,
                 ext0, inv_h, bucket_segment, bucket_next, ext_start, seg_cl, seg_dcl, seg_cd, seg_dcd,
                 tip_loss, hub_loss, loss_scale, momentum_limit):
    """R and the kernel terms on a (rows, cols) grid; every argument is 2-D with each of its
    dimensions either the grid's or 1 (broadcast). Returns the terms R, s, c, cl, cd, cn, ct,
    F, k, k' cos phi, 1 / (1 - a), Buhl's a stacked (12, rows, cols) (one array to hand back
    to Python, not twelve), the segment index and whether any k > momentum_limit."""
    rows, cols = phi.shape
    shapes = (vx.shape, vy.shape, theta.shape, sig4.shape, sig4x.shape, offset.shape, ntip.shape,
              nhub.shape, segment.shape)
    for shape in shapes:
        if (shape[0] != 1 and shape[0] != rows) or (shape[1] != 1 and shape[1] != cols):
            raise ValueError("an argument does not broadcast to phi's shape")
    terms = np.empty((12, rows, cols))     # R, s, c, cl, cd, cn, ct, F, k, kp, 1/(1-a), a_buhl
    seg_ = np.empty((rows, cols), dtype=np.intp)
    any_big = False
    for i in range(rows):
        for j in range(cols):
            p = phi[i, j]
            alpha = p - theta[i if theta.shape[0] > 1 else 0, j if theta.shape[1] > 1 else 0]
            if use_segment:
                jj = segment[i if segment.shape[0] > 1 else 0, j if segment.shape[1] > 1 else 0]
            else:
                b = int((alpha - ext0) * inv_h)
                jj = bucket_segment[b]
                if alpha >= bucket_next[b]:
                    jj += 1
            flat = jj + offset[i if offset.shape[0] > 1 else 0, j if offset.shape[1] > 1 else 0]
            d = alpha - ext_start[jj]
            cl = seg_dcl[flat] * d + seg_cl[flat]
            cd = seg_dcd[flat] * d + seg_cd[flat]
            s = math.sin(p)
            c = math.cos(p)
            cn = cl * c + cd * s
            ct = cl * s - cd * c
            abs_s = abs(s)
            F = 1.0
            n_loss = 0
            if tip_loss:
                F = math.acos(math.exp(ntip[i if ntip.shape[0] > 1 else 0, j if ntip.shape[1] > 1 else 0] / abs_s))
                n_loss = 1
            if hub_loss:
                f = math.acos(math.exp(nhub[i if nhub.shape[0] > 1 else 0, j if nhub.shape[1] > 1 else 0] / abs_s))
                F = f if n_loss == 0 else F * f
                n_loss += 1
            if n_loss > 0:
                F *= loss_scale
                if F < 1e-300:
                    F = 1e-300
            Fs = F * s
            k = cn / (Fs * abs_s) * sig4[i if sig4.shape[0] > 1 else 0, j if sig4.shape[1] > 1 else 0]
            kp = ct / Fs * sig4x[i if sig4x.shape[0] > 1 else 0, j if sig4x.shape[1] > 1 else 0]
            # Buhl's relation, evaluated everywhere as the numpy path does (buhl_induction)
            two_fk = F * k * 2.0
            g1 = two_fk + F - 10.0 / 9.0
            g2 = two_fk - (4.0 / 3.0 - F) * F
            if g2 < 0.0:
                g2 = 0.0
            sq = math.sqrt(g2)
            den = g1 + sq
            a_buhl = (two_fk - 4.0 / 9.0) / den
            if abs(den) <= 1e-9:
                a_buhl = (g1 - sq) / (2 * F * k - (25.0 / 9.0 - 2 * F))
            if k > momentum_limit:
                any_big = True
                one_m_a = 1.0 - a_buhl
                if one_m_a < 1e-300:
                    one_m_a = 1e-300
                inv1ma = 1.0 / one_m_a
            else:
                inv1ma = 1.0 + k
            vyv = vy[i if vy.shape[0] > 1 else 0, j if vy.shape[1] > 1 else 0]
            vxv = vx[i if vx.shape[0] > 1 else 0, j if vx.shape[1] > 1 else 0]
            terms[0, i, j] = vyv * s * inv1ma - vxv * (c - kp)
            terms[1, i, j], terms[2, i, j], terms[3, i, j], terms[4, i, j] = s, c, cl, cd
            terms[5, i, j], terms[6, i, j], terms[7, i, j], terms[8, i, j] = cn, ct, F, k
            terms[9, i, j], terms[10, i, j], terms[11, i, j] = kp, inv1ma, a_buhl
            seg_[i, j] = jj
    return terms, seg_, any_big


def as_2d(x: np.ndarray) -> np.ndarray:
    """x as a 2-D array for `_residual_2d`: a scalar (1, 1), a row (1, n)."""
    if x.ndim == 2:
        return x
    return x.reshape((1, -1)) if x.ndim == 1 else x.reshape((1, 1))
