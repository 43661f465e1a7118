"""Equations linear in states and inputs, modulated by a rotor's azimuth, pitch and speed.

The modal rotor's bond graph (windtwin.models.modal_turbine.modal_rotor_graph) is linear in
its states x and its source inputs u once its modulating signals are held: blade b's azimuth
psi_b = psi + 2 pi (b - 1) / N, its pitch theta_b = theta (collective) and the rotor speed
Omega. Its moduli are products of cos and sin of psi_b and theta_b and powers of Omega, so

    [x'; y] = sum_m c_m(psi, theta, Omega) (K_m [x; u; 1]),
    c_m = cos(psi)^a sin(psi)^b cos(theta)^c sin(theta)^d Omega^e

exactly (expand_trig turns psi_b into psi). `modulated_form(equations, ...)` finds the
monomials and their matrices K_m from the symbolic equations (sympy, at plan time);
`ModulatedLinear` evaluates and integrates them with numpy, or with the same loops compiled
(`windtwin.linear.jitted`, under `WINDTWIN_KERNEL=numba`, the default where numba is installed:
windtwin.compiled), with the signals held over a step; a node process imports no sympy.
Integration: classical Runge-Kutta of order 4 in `substeps` equal parts of the step,
deterministic; the plan picks the substeps so that the fastest mode's omega h stays below
MAX_OMEGA_H (the RK4 amplification error per step there is below 1e-4 of the mode's amplitude).
"""

from __future__ import annotations

import math

import numpy as np

from windtwin import compiled
from windtwin.errors import InputError

BASE_SIGNALS = ("psi", "pitch", "Omega")
MAX_OMEGA_H = 0.5


def modulated_form(eq, signal_map: dict, values: dict | None = None) -> dict:
    """The monomials and matrices of `eq` (StateEquations with numeric parameters).

    signal_map: input name of a modulating signal -> (base signal name, offset in rad), e.g.
    {"psi2": ("psi", 2.094...), "pitch2": ("pitch", 0.0), "Omega": ("Omega", 0.0)}. values:
    numbers for any parameter still symbolic. Returns a spec: states, inputs (the linear
    inputs), outputs, exponents (n_mono, 5) over (cos psi, sin psi, cos theta, sin theta,
    Omega) and blocks (n_mono, n + p, n + m + 1).
    """
    import sympy as sp

    cp, s_p, ct, st = sp.symbols("cpsi spsi cth sth")
    base = {name: sp.Symbol(name) for name in BASE_SIGNALS}
    inputs = [str(u) for u in eq.u]
    missing = [name for name in signal_map if name not in inputs]
    if missing:
        raise InputError("signal_map", missing, f"inputs of the equations ({inputs})")
    subs = {}
    for name, (signal, offset) in signal_map.items():
        subs[sp.Symbol(name)] = base[signal] + offset if offset else base[signal]
    linear = [u for u in eq.u if str(u) not in signal_map]
    if values:
        params = {sp.Symbol(k): sp.Float(float(v)) for k, v in values.items()}
        subs.update(params)
    z = list(eq.x) + linear
    rows = list(eq.f) + list(eq.g)
    gens = (cp, s_p, ct, st, base["Omega"])
    trig = {sp.cos(base["psi"]): cp, sp.sin(base["psi"]): s_p, sp.cos(base["pitch"]): ct,
            sp.sin(base["pitch"]): st}
    terms: dict[tuple, np.ndarray] = {}
    n_cols = len(z) + 1
    for r, row in enumerate(rows):
        row = sp.expand(sp.expand_trig(row.xreplace(subs))).xreplace(trig)
        leftover = row.free_symbols - set(gens) - set(z)
        if leftover:
            raise InputError("equations", sorted(map(str, leftover)), "numbers for every parameter")
        if row == 0:
            continue
        for monomial, coefficient in sp.Poly(row, *z, *gens).terms():
            powers, signal = monomial[:len(z)], monomial[len(z):]
            if sum(powers) > 1:
                raise InputError("equations", str(row)[:80], "equations linear in the states and inputs")
            c = powers.index(1) if sum(powers) else n_cols - 1
            block = terms.setdefault(tuple(signal), np.zeros((len(rows), n_cols)))
            block[r, c] += float(coefficient)
    exponents = sorted(terms)
    return {"states": [str(s) for s in eq.states], "inputs": [str(u) for u in linear],
            "outputs": [str(o) for o in eq.outputs],
            "exponents": np.array(exponents, dtype=np.int64).reshape(-1, 5),
            "blocks": np.array([terms[e] for e in exponents]).reshape(-1, len(rows), n_cols)}


class ModulatedLinear:
    """x' = A(s) x + B(s) u + f(s), y = C(s) x + D(s) u + g(s) (see module docstring)."""

    def __init__(self, states, inputs, outputs, exponents, blocks, h: float, substeps: int = 1, x0=None):
        self.states, self.inputs, self.outputs = list(states), list(inputs), list(outputs)
        self.exponents = np.asarray(exponents, dtype=np.int64).reshape(-1, 5)
        self.blocks = np.asarray(blocks, dtype=float)
        self.n, self.m = len(self.states), len(self.inputs)
        self.h, self.substeps = float(h), int(substeps)
        self.x = np.zeros(self.n) if x0 is None else np.array(x0, dtype=float)
        # K is summed over the entries some monomial reaches (797 of 2501 for the NREL 5-MW
        # rotor): one matrix-vector product, in the order np.tensordot over all entries sums
        n_mono, rows, cols = self.blocks.shape
        flat = self.blocks.reshape(n_mono, rows * cols)
        self._shape = (rows, cols)
        nonzero = flat != 0.0
        self._used = np.flatnonzero(np.any(nonzero, axis=0))
        self._reached = np.ascontiguousarray(flat[:, self._used])
        # a model with no signals (the tower) steps in closed form on numpy (step_unmodulated):
        # no compiled code, so its node never imports numba
        self.modulated = bool(np.any(self.exponents))
        numba = self.modulated and compiled.kernel_choice() == "numba"
        self._jit = compiled.load("windtwin.linear.jitted") if numba else None
        self._propagators = None
        if self._jit is not None:                       # the compressed table of linear.jitted.matrix
            start = np.concatenate([[0], np.cumsum(np.count_nonzero(nonzero, axis=1))]).astype(np.int64)
            entry = np.nonzero(nonzero)[1].astype(np.int64)
            self._table = (self.exponents, start, entry, flat[nonzero], rows, cols)
            self._load_compiled()

    def _load_compiled(self) -> None:
        """Load the compiled step and output now, with the argument types a run passes. numba
        loads a function from its cache at its first call, and the first compiled call in a
        process also sets up numba's typing of the CPU target: 0.63 s in a rotor node.
        Paid at its first step, that came after the start barrier, and the other five nodes
        waited for it. The calls compute at zero signals and inputs and change nothing."""
        zeros = np.zeros(self.m)
        self._jit.output_at(*self._table, 0.0, 0.0, 0.0, self.x, zeros, self.n, self.m)
        self._jit.step_at(*self._table, 0.0, 0.0, 0.0, self.x, zeros, zeros, self.n, self.m, self.h, self.substeps)

    def on_numpy(self) -> "ModulatedLinear":
        """This model on the numpy path whatever the kernel (a plan's trim uses it, so that the
        plan's bytes do not depend on the kernel)."""
        self._jit = None
        return self

    def spec(self) -> dict:
        return {"states": self.states, "inputs": self.inputs, "outputs": self.outputs,
                "exponents": self.exponents, "blocks": self.blocks, "h": self.h, "substeps": self.substeps,
                "x0": self.x.copy()}

    def matrix(self, psi: float, pitch: float, omega: float) -> np.ndarray:
        """[[A B f]; [C D g]] at the signals."""
        if self._jit is not None:
            return self._jit.matrix(*self._table, psi, pitch, omega)
        features = np.array([math.cos(psi), math.sin(psi), math.cos(pitch), math.sin(pitch), omega])
        weights = np.prod(features ** self.exponents, axis=1)
        K = np.zeros(self._shape)
        K.flat[self._used] = weights @ self._reached
        return K

    def rates(self, K: np.ndarray, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        n = self.n
        return K[:n, :n] @ x + K[:n, n:n + self.m] @ u + K[:n, -1]

    def step(self, K: np.ndarray, u: np.ndarray, du: np.ndarray | None = None) -> None:
        """Advance x over one step with the signals (K) held and the inputs u held (RK4), or,
        with du, the inputs moving linearly from u to u + du over the step. The inputs' part
        of the rates, B u + f, moves linearly too, so it is formed once per substep."""
        if self._jit is not None:
            self.x = self._jit.step(K, self.x, u, np.zeros(self.m) if du is None else du, self.n, self.m,
                                    self.h, self.substeps)
            return
        n, dt = self.n, self.h / self.substeps
        A = K[:n, :n]
        B = K[:n, n:n + self.m]
        forced = B @ u + K[:n, -1]
        drift = np.zeros(n) if du is None else B @ (du / self.substeps)
        x = self.x
        for s in range(self.substeps):
            start = forced + s * drift
            middle = start + 0.5 * drift
            k1 = A @ x + start
            k2 = A @ (x + 0.5 * dt * k1) + middle
            k3 = A @ (x + 0.5 * dt * k2) + middle
            k4 = A @ (x + dt * k3) + (start + drift)
            x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.x = x

    def output(self, K: np.ndarray, u: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
        n = self.n
        x = self.x if x is None else x
        if self._jit is not None:
            return self._jit.output(K, x, u, n, self.m)
        return K[n:, :n] @ x + K[n:, n:n + self.m] @ u + K[n:, -1]

    def step_unmodulated(self, u: np.ndarray) -> None:
        """`step` of a model without signals (one matrix K) with the inputs held, in closed
        form: for x' = A x + c with c = B u + f constant, RK4's four stages give
        x <- P x + R c, P = I + M + M^2/2 + M^3/6 + M^4/24, R = dt (I + M/2 + M^2/6 + M^3/24),
        M = A dt (the same update as `step`, to round-off); over s substeps
        x <- P^s x + (I + P + ... + P^(s-1)) R c. Two matrix-vector products a step."""
        if self._propagators is None:
            self._propagators = self._unmodulated_propagators()
        P, R, B, f = self._propagators[:4]
        self.x = P @ self.x + R @ (B @ u + f)

    def output_unmodulated(self, u: np.ndarray) -> np.ndarray:
        """`output` of a model without signals: y = C x + D u + g."""
        if self._propagators is None:
            self._propagators = self._unmodulated_propagators()
        C, D, g = self._propagators[4:]
        return C @ self.x + D @ u + g

    def _unmodulated_propagators(self):
        """P^s, the sum of P^j R, and the contiguous B, f, C, D, g (`step_unmodulated`)."""
        if self.modulated:
            raise InputError("step_unmodulated", self.exponents.tolist(), "a model without signals")
        n, dt = self.n, self.h / self.substeps
        K = self.matrix(0.0, 0.0, 0.0)
        M = K[:n, :n] * dt
        eye = np.eye(n)
        M2 = M @ M
        M3 = M2 @ M
        P1 = eye + M + M2 / 2.0 + M3 / 6.0 + M3 @ M / 24.0
        R1 = dt * (eye + M / 2.0 + M2 / 6.0 + M3 / 24.0)
        P, S = eye, np.zeros((n, n))
        for _ in range(self.substeps):
            S = S + P
            P = P @ P1
        contiguous = np.ascontiguousarray
        return (contiguous(P), contiguous(S @ R1), contiguous(K[:n, n:n + self.m]), K[:n, -1].copy(),
                contiguous(K[n:, :n]), contiguous(K[n:, n:n + self.m]), K[n:, -1].copy())

    def step_at(self, psi: float, pitch: float, omega: float, u: np.ndarray, du: np.ndarray | None = None) -> None:
        """`step` with the matrix at the signals (one compiled call under numba)."""
        if self._jit is None:
            return self.step(self.matrix(psi, pitch, omega), u, du)
        self.x = self._jit.step_at(*self._table, psi, pitch, omega, self.x, u,
                                   np.zeros(self.m) if du is None else du, self.n, self.m, self.h, self.substeps)

    def output_at(self, psi: float, pitch: float, omega: float, u: np.ndarray) -> np.ndarray:
        """`output` with the matrix at the signals (one compiled call under numba)."""
        if self._jit is None:
            return self.output(self.matrix(psi, pitch, omega), u)
        return self._jit.output_at(*self._table, psi, pitch, omega, self.x, u, self.n, self.m)

    def equilibrium(self, K: np.ndarray, u: np.ndarray) -> np.ndarray:
        """x with x' = 0 at these signals and inputs (least squares where A is singular)."""
        n = self.n
        rhs = -(K[:n, n:n + self.m] @ u + K[:n, -1])
        self.x = np.linalg.lstsq(K[:n, :n], rhs, rcond=None)[0]
        return self.x


def substeps_for(A: np.ndarray, h: float) -> int:
    """RK4 substeps so that the largest |eigenvalue| of A times the substep <= MAX_OMEGA_H."""
    fastest = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0
    return max(1, int(math.ceil(fastest * h / MAX_OMEGA_H)))
