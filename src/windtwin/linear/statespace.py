"""Linear state-space models: symbolic `StateSpace` and numeric `NumericStateSpace`.

dx/dt = A x + B u, y = C x + D u, with named states, inputs and outputs (docs/design.md,
"Bond graph and state-space contract"). The symbolic form comes from the bond graph engine;
`numeric(values)` substitutes parameter values after checking them (missing parameter, a
non-positive mass/compliance/ratio) so a user's mistake is an `InputError`, not a NaN.
Controllability and observability use the Kalman rank test and, beside it, the
Popov-Belevitch-Hautus eigenvalue test, which is better conditioned for stiff models
(Kailath, *Linear Systems*, 1980, sec. 2.4 and 6.2).

sympy is imported where a symbolic matrix is evaluated, not with the module: a twin built from
its cached plan runs on the numeric side only, and importing sympy cost every command and node
process 0.38 s of start-up.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from windtwin.errors import InputError

if TYPE_CHECKING:
    import sympy as sp

_RULE_TEXT = {"positive": "a value > 0", "nonnegative": "a value >= 0", "nonzero": "a value != 0"}


def parameter_values(params: dict, values, rules: dict | None = None, where: str = "") -> dict:
    """Map parameter symbols to floats from `values` (name -> number or (number, unit, note)).

    Raises InputError for a missing parameter, a non-finite value or a value breaking the
    element's rule (rules: name -> (rule, element name)).
    """
    if not isinstance(values, dict):
        raise InputError("parameter values", type(values).__name__, "a dict name -> value", where)
    rules = rules or {}
    out = {}
    for name, sym in params.items():
        if name not in values:
            elem = rules.get(name, ("", name))[1]
            raise InputError(f"parameter {name!r}", None,
                             f"a value (used by element {elem!r}); given: {sorted(values)}", where)
        v = values[name]
        if isinstance(v, (tuple, list)):
            v = v[0]
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise InputError(f"parameter {name!r}", values[name], "a number", where) from None
        if not np.isfinite(v):
            raise InputError(f"parameter {name!r}", v, "a finite number", where)
        rule, elem = rules.get(name, ("", ""))
        if (rule == "positive" and not v > 0) or (rule == "nonnegative" and not v >= 0) \
                or (rule == "nonzero" and v == 0):
            raise InputError(f"parameter {name!r}", v, f"{_RULE_TEXT[rule]} (element {elem!r})", where)
        out[sym] = v
    return out


def _evaluate(M, subs: dict) -> np.ndarray:
    """A sympy matrix M with its symbols replaced by the floats of `subs`."""
    import sympy as sp

    if M.shape[0] == 0 or M.shape[1] == 0:
        return np.zeros(M.shape)
    syms = list(subs)
    fn = sp.lambdify(syms, M, modules="numpy")
    return np.array(fn(*[subs[s] for s in syms]), dtype=float).reshape(M.shape)


@dataclass
class StateSpace:
    """Symbolic linear model: sympy A, B, C, D; names of states, inputs and outputs."""

    states: list
    inputs: list
    outputs: list
    A: sp.Matrix
    B: sp.Matrix
    C: sp.Matrix
    D: sp.Matrix
    params: dict
    rules: dict = field(default_factory=dict)

    def numeric(self, values: dict) -> "NumericStateSpace":
        subs = parameter_values(self.params, values, self.rules)
        return NumericStateSpace(list(self.states), list(self.inputs), list(self.outputs),
                                 _evaluate(self.A, subs), _evaluate(self.B, subs),
                                 _evaluate(self.C, subs), _evaluate(self.D, subs))

    def __repr__(self):
        return (f"StateSpace(states={self.states}, inputs={self.inputs}, outputs={self.outputs}, "
                f"params={sorted(self.params)})")


@dataclass
class NumericStateSpace:
    """Numeric linear model with numpy A, B, C, D and the names of the symbolic one."""

    states: list
    inputs: list
    outputs: list
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def __post_init__(self):
        n, m, p = len(self.states), len(self.inputs), len(self.outputs)
        for name, M, shape in (("A", self.A, (n, n)), ("B", self.B, (n, m)),
                               ("C", self.C, (p, n)), ("D", self.D, (p, m))):
            if np.shape(M) != shape:
                raise InputError(f"state space {name}", np.shape(M), f"shape {shape}")

    def index(self, kind: str, name: str) -> int:
        names = {"state": self.states, "input": self.inputs, "output": self.outputs}[kind]
        if name not in names:
            raise InputError(f"{kind} name", name, f"one of {names}")
        return names.index(name)

    def derivative(self, x, u) -> np.ndarray:
        return self.A @ np.asarray(x, float) + self.B @ np.asarray(u, float)

    def output(self, x, u) -> np.ndarray:
        return self.C @ np.asarray(x, float) + self.D @ np.asarray(u, float)

    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def natural_frequencies_hz(self) -> np.ndarray:
        """Undamped natural frequencies |lambda| / 2 pi of the oscillatory poles, ascending."""
        lam = self.poles()
        osc = lam[np.abs(lam.imag) > 1e-9 * max(1.0, np.abs(lam).max())]
        return np.unique(np.round(np.sort(np.abs(osc[osc.imag > 0])) / (2 * np.pi), 12))

    def controllability_matrix(self) -> np.ndarray:
        n = self.A.shape[0]
        blocks, M = [], self.B
        for _ in range(n):
            blocks.append(M)
            M = self.A @ M
        return np.hstack(blocks) if blocks else np.zeros((0, 0))

    def observability_matrix(self) -> np.ndarray:
        n = self.A.shape[0]
        blocks, M = [], self.C
        for _ in range(n):
            blocks.append(M)
            M = M @ self.A
        return np.vstack(blocks) if blocks else np.zeros((0, 0))

    def balanced(self) -> "NumericStateSpace":
        """Similar model T A T^-1, T B, C T^-1 with T diagonal (LAPACK gebal balancing) so that
        rank tests are not fooled by states of very different magnitude (q ~ 1e-9 m, p ~ 1e3)."""
        from scipy.linalg import matrix_balance
        if self.A.shape[0] == 0:
            return self
        _, (scale, _) = matrix_balance(self.A, permute=False, separate=True)
        d = 1.0 / scale
        T, Ti = np.diag(d), np.diag(scale)
        return NumericStateSpace(self.states, self.inputs, self.outputs, T @ self.A @ Ti, T @ self.B,
                                 self.C @ Ti, self.D)

    def kalman_controllable_rank(self, tol: float = 1e-9) -> int:
        """Rank of [B, AB, ..., A^(n-1) B] of the balanced model, columns normalised."""
        Mc = self.balanced().controllability_matrix()
        if not Mc.size:
            return 0
        Mc = Mc / np.maximum(np.linalg.norm(Mc, axis=0), 1e-300)
        return int(np.linalg.matrix_rank(Mc, tol=tol * np.sqrt(Mc.shape[1])))

    def kalman_observable_rank(self, tol: float = 1e-9) -> int:
        """Rank of [C; CA; ...; C A^(n-1)] of the balanced model, rows normalised."""
        Mo = self.balanced().observability_matrix()
        if not Mo.size:
            return 0
        Mo = Mo / np.maximum(np.linalg.norm(Mo, axis=1, keepdims=True), 1e-300)
        return int(np.linalg.matrix_rank(Mo, tol=tol * np.sqrt(Mo.shape[0])))

    def pbh_uncontrollable_modes(self, tol: float = 1e-9) -> list:
        """Distinct eigenvalues lambda with rank [A - lambda I, B] < n (PBH test, balanced model)."""
        b = self.balanced()
        return self._pbh(b.A, b.B, tol)

    def pbh_unobservable_modes(self, tol: float = 1e-9) -> list:
        b = self.balanced()
        return self._pbh(b.A.T, b.C.T, tol)

    @staticmethod
    def _pbh(A, B, tol):
        n = A.shape[0]
        bad = []
        scale = max(np.linalg.norm(A), 1e-300)
        Bs = B * (scale / max(np.linalg.norm(B), 1e-300))
        for lam in np.linalg.eigvals(A):
            s = np.linalg.svd(np.hstack([A - lam * np.eye(n), Bs]), compute_uv=False)
            if s[-1] <= tol * s[0] and not any(abs(lam - b) <= 1e-9 * scale for b in bad):
                bad.append(complex(lam))
        return bad

    def is_controllable(self) -> bool:
        return not self.pbh_uncontrollable_modes()

    def is_observable(self) -> bool:
        return not self.pbh_unobservable_modes()
