"""`ModulatedLinear`'s evaluation and integration compiled with numba.

Imported only under `WINDTWIN_KERNEL=numba` (`windtwin.compiled.load`). Each function is the
loop form of a `ModulatedLinear` method (windtwin.linear.modulated, the reference and the
documentation of the equations): the same monomials, the same RK4 stages, summed in loop order
instead of BLAS's, so the two paths agree to round-off. The modal rotor's step is two numpy
matrix-vector products of a (64, 797) table and about fifty numpy calls on vectors of 18 to 43
numbers; compiled it is two calls (`step_at`, `output_at`), one per use.

Arguments: `exponents` (n_mono, 5) over (cos psi, sin psi, cos theta, sin theta, Omega); the
monomials' matrices as one compressed table (`start`, `entry`, `coefficient`: monomial k's
non-zeros and their flat indices in the (rows, cols) matrix [[A B f]; [C D g]]); n states, m
inputs.
"""

from __future__ import annotations

import math

import numba
import numpy as np

jit = numba.njit(cache=True, error_model="numpy", nogil=True)


@jit
def matrix(exponents, start, entry, coefficient, rows, cols, psi, pitch, omega):
    """`ModulatedLinear.matrix`: [[A B f]; [C D g]] at the signals, the sum over the monomials k
    of weight_k times K_k, taken over K_k's non-zeros only: K_k's are coefficient[start[k]:
    start[k + 1]] at the flat entries entry[start[k]:start[k + 1]] (3912 of 64 x 2501 for the
    NREL 5-MW rotor). Every entry sums its monomials in increasing k, as the dense sum does
    without its exact zeros."""
    features = np.array([math.cos(psi), math.sin(psi), math.cos(pitch), math.sin(pitch), omega])
    n_mono = exponents.shape[0]
    top = 0
    for k in range(n_mono):
        for j in range(5):
            top = max(top, exponents[k, j])
    powers = np.ones((5, top + 1))          # powers[j, e] = features[j] ** e, by products
    for j in range(5):
        for e in range(1, top + 1):
            powers[j, e] = powers[j, e - 1] * features[j]
    K = np.zeros(rows * cols)
    for k in range(n_mono):
        weight = 1.0
        for j in range(5):
            weight *= powers[j, exponents[k, j]]
        for e in range(start[k], start[k + 1]):
            K[entry[e]] += weight * coefficient[e]
    return K.reshape((rows, cols))


@jit
def _rates(K, n, x, forced, out):
    """out = A x + forced."""
    for r in range(n):
        total = forced[r]
        for c in range(n):
            total += K[r, c] * x[c]
        out[r] = total


@jit
def step(K, x, u, du, n, m, h, substeps):
    """`ModulatedLinear.step` with du (zeros for inputs held): x after one step of RK4 in
    `substeps` parts, B u + f formed once per substep and moved linearly by B du."""
    dt = h / substeps
    forced = np.empty(n)
    drift = np.empty(n)
    for r in range(n):
        f = K[r, n + m]
        d = 0.0
        for c in range(m):
            f += K[r, n + c] * u[c]
            d += K[r, n + c] * (du[c] / substeps)
        forced[r] = f
        drift[r] = d
    x = x.copy()
    start, middle, end = np.empty(n), np.empty(n), np.empty(n)
    k1, k2, k3, k4, trial = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for s in range(substeps):
        for r in range(n):
            start[r] = forced[r] + s * drift[r]
            middle[r] = start[r] + 0.5 * drift[r]
            end[r] = start[r] + drift[r]
        _rates(K, n, x, start, k1)
        for r in range(n):
            trial[r] = x[r] + 0.5 * dt * k1[r]
        _rates(K, n, trial, middle, k2)
        for r in range(n):
            trial[r] = x[r] + 0.5 * dt * k2[r]
        _rates(K, n, trial, middle, k3)
        for r in range(n):
            trial[r] = x[r] + dt * k3[r]
        _rates(K, n, trial, end, k4)
        for r in range(n):
            x[r] = x[r] + dt / 6.0 * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r])
    return x


@jit
def output(K, x, u, n, m):
    """`ModulatedLinear.output`: y = C x + D u + g."""
    p = K.shape[0] - n
    y = np.empty(p)
    for r in range(p):
        total = K[n + r, n + m]
        for c in range(n):
            total += K[n + r, c] * x[c]
        for c in range(m):
            total += K[n + r, n + c] * u[c]
        y[r] = total
    return y


@jit
def step_at(exponents, start, entry, coefficient, rows, cols, psi, pitch, omega, x, u, du, n, m, h,
            substeps):
    """`step` with the matrix at the signals."""
    K = matrix(exponents, start, entry, coefficient, rows, cols, psi, pitch, omega)
    return step(K, x, u, du, n, m, h, substeps)


@jit
def output_at(exponents, start, entry, coefficient, rows, cols, psi, pitch, omega, x, u, n, m):
    """`output` with the matrix at the signals."""
    K = matrix(exponents, start, entry, coefficient, rows, cols, psi, pitch, omega)
    return output(K, x, u, n, m)
