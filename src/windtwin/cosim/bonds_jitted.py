"""One step of a vector bond's energy audit compiled with numba (`windtwin.cosim.bonds`).

Imported only under `WINDTWIN_KERNEL=numba` (`windtwin.compiled.load`). The formula is the one
of `windtwin.cosim.bonds` (Sadjina et al. 2017's ECCO residual with the trapezoidal powers):
the three products of an effort and a flow are summed entry by entry in index order, where the
numpy kernel's `np.dot` sums them in BLAS's order, so the two kernels agree to round-off. numpy
took eight calls and two copies a step for a bond of 51 entries (7 us on a quiet machine);
this is one call.
"""

from __future__ import annotations

import numba

jit = numba.njit(cache=True, error_model="numpy", nogil=True)


@jit
def bond_step(e, f, last, sums, h, first):
    """Add the step from the effort and flow held in `last` ((2, n): e_k, f_k) to e, f (the
    samples of step k + 1; f of one entry is repeated over the effort's n) into `sums`
    (residual, energy the flow side saw, energy the effort side saw, steps), then hold e, f in
    `last`. first: no sample is held yet (nothing is added). Returns this step's residual."""
    n = e.shape[0]
    repeat = f.shape[0] == 1 and n > 1
    residual = 0.0
    if not first:
        a = 0.0     # e_k . (f_k+1 - f_k)
        b = 0.0     # f_k . (e_k+1 - e_k)
        flow = 0.0  # e_k . (f_k + f_k+1)
        effort = 0.0  # f_k . (e_k + e_k+1)
        for i in range(n):
            e0, f0 = last[0, i], last[1, i]
            f1 = f[0] if repeat else f[i]
            a += e0 * (f1 - f0)
            b += f0 * (e[i] - e0)
            flow += e0 * (f0 + f1)
            effort += f0 * (e0 + e[i])
        residual = abs(a - b) * h / 2.0
        sums[0] += residual
        sums[1] += flow * h / 2.0
        sums[2] += effort * h / 2.0
        sums[3] += 1.0
    for i in range(n):
        last[0, i] = e[i]
        last[1, i] = f[0] if repeat else f[i]
    return residual
