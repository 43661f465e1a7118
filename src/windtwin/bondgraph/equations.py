"""State equations of a causal bond graph: dx/dt = f(x, u), y = g(x, u).

After the SCAP every bond variable has exactly one defining relation (the element at the
end that outputs it: Karnopp, Margolis and Rosenberg, sec. 5.3). The relations are written
with the into-element sign convention (sigma = +1 when the half-arrow points into the
element) and solved in dependency order (Tarjan's strongly connected components):

- a single relation is substituted;
- a cycle is an *algebraic loop*: its relations are linear in the bond variables, so they
  are solved together (sympy `linear_eq_to_matrix` + LU); a singular loop raises InputError;
- a storage element in *derivative* causality outputs an unknown D (I: e = I d(sigma f)/dt,
  C: f = sigma C de/dt). Its input w is a function G(x) of the independent states, so
  D = k dG/dx . f(x, u, D), a linear equation in the D's, solved and substituted: the
  dependent inertia's (or compliance's) energy is folded into the independent states (two
  inertias joined rigidly give dv/dt = F / (I1 + I2)).

States are p of each I and q of each C in integral causality, named `p_<I>` / `q_<C>`
(with the component prefix); inputs are the sources and the modulating signals; outputs
are the detectors and the named output expressions.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from windtwin.bondgraph import elements as el
from windtwin.errors import InputError
from windtwin.linear.statespace import NumericStateSpace, StateSpace, parameter_values


def state_name(element_name: str, kind: str) -> str:
    prefix, _, local = element_name.rpartition(".")
    return (prefix + "." if prefix else "") + ("p_" if kind == "I" else "q_") + local


def E(k):
    return sp.Symbol(f"e[{k + 1}]")


def F(k):
    return sp.Symbol(f"f[{k + 1}]")


@dataclass
class StateEquations:
    """Symbolic state equations with names; `f`, `g` are sympy column matrices."""

    states: list
    inputs: list
    outputs: list
    x: list
    u: list
    f: sp.Matrix
    g: sp.Matrix
    params: dict
    rules: dict
    derivative: list = field(default_factory=list)
    algebraic_loops: list = field(default_factory=list)
    bond_values: dict = field(default_factory=dict)
    relations: dict = field(default_factory=dict)
    definer: dict = field(default_factory=dict)
    state_rates: dict = field(default_factory=dict)
    storage_state: dict = field(default_factory=dict)
    dependent_inputs: dict = field(default_factory=dict)
    output_exprs: dict = field(default_factory=dict)

    def is_linear(self) -> bool:
        z = list(self.x) + list(self.u)
        if not z:
            return True
        J = sp.Matrix.vstack(self.f, self.g).jacobian(z) if (self.f.shape[0] + self.g.shape[0]) else sp.Matrix()
        return not (J.free_symbols & set(z))

    def state_space(self) -> StateSpace:
        if not self.is_linear():
            raise InputError("state space", "nonlinear graph",
                             "a linear graph (modulated elements make f(x, u) nonlinear: use "
                             "linearize(values, x0, u0) or lambdify(values))")
        A, B, C, D = self._jacobians()
        simp = lambda M: M.applyfunc(sp.cancel)  # noqa: E731
        return StateSpace(list(self.states), list(self.inputs), list(self.outputs), simp(A), simp(B),
                          simp(C), simp(D), dict(self.params), dict(self.rules))

    def _jacobians(self):
        n, m, p = len(self.x), len(self.u), len(self.outputs)

        def jac(V, z, rows):
            if rows == 0 or not z:
                return sp.zeros(rows, len(z))
            return V.jacobian(z)
        return (jac(self.f, self.x, n), jac(self.f, self.u, n), jac(self.g, self.x, p), jac(self.g, self.u, p))

    def lambdify(self, values: dict) -> "NumericEquations":
        """Fast numpy callables f(x, u) and g(x, u) with the parameter values substituted."""
        subs = parameter_values(self.params, values, self.rules)
        fs = self.f.xreplace({s: sp.Float(v) for s, v in subs.items()})
        gs = self.g.xreplace({s: sp.Float(v) for s, v in subs.items()})
        args = list(self.x) + list(self.u)
        ff = sp.lambdify(args, list(fs), modules="numpy", cse=True)
        gg = sp.lambdify(args, list(gs), modules="numpy", cse=True)
        return NumericEquations(self, ff, gg)

    def linearize(self, values: dict, x0=None, u0=None) -> NumericStateSpace:
        """Jacobians at (x0, u0) (zeros by default) with the parameter values substituted."""
        subs = parameter_values(self.params, values, self.rules)
        x0 = np.zeros(len(self.x)) if x0 is None else np.asarray(x0, float)
        u0 = np.zeros(len(self.u)) if u0 is None else np.asarray(u0, float)
        point = dict(subs)
        point.update(dict(zip(self.x, x0)))
        point.update(dict(zip(self.u, u0)))
        mats = []
        for M in self._jacobians():
            mats.append(np.array(M.xreplace({s: sp.Float(v) for s, v in point.items()}).evalf(), dtype=float)
                        .reshape(M.shape))
        return NumericStateSpace(list(self.states), list(self.inputs), list(self.outputs), *mats)

    def pretty(self) -> str:
        lines = [f"d{s}/dt = {sp.simplify(e)}" for s, e in zip(self.states, self.f)]
        lines += [f"{o} = {sp.simplify(e)}" for o, e in zip(self.outputs, self.g)]
        return "\n".join(lines)


class NumericEquations:
    """Numeric f(x, u) -> dx/dt and g(x, u) -> y (numpy arrays)."""

    def __init__(self, eqs: StateEquations, ff, gg):
        self.states, self.inputs, self.outputs = eqs.states, eqs.inputs, eqs.outputs
        self._f, self._g = ff, gg
        self._n = len(eqs.states)

    def f(self, x, u) -> np.ndarray:
        return np.array(self._f(*np.asarray(x, float), *np.asarray(u, float)), dtype=float).reshape(self._n)

    def g(self, x, u) -> np.ndarray:
        return np.array(self._g(*np.asarray(x, float), *np.asarray(u, float)), dtype=float).reshape(len(self.outputs))


def _tarjan(nodes, deps):
    """Strongly connected components, each emitted after the components it depends on."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(nodes) + 1000))

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in deps[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(comp)
    try:
        for v in nodes:
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    return out


def _port(flat, name, k):
    t, h = flat.bonds[k]
    return h[1] if h[0] == name else t[1]


def derive(flat, cz, cancel: bool = True) -> StateEquations:
    sig = lambda name, k: 1 if flat.side(name, k) == "head" else -1  # noqa: E731
    defs, definer = {}, {}
    deriv, states, x_of = {}, [], {}
    dependent = []
    inputs, params, rules = [], {}, {}
    rank = {"positive": 3, "nonzero": 2, "nonnegative": 1, "": 0}

    def define(var, expr, name):
        defs[var] = sp.sympify(expr)
        definer[var] = name

    def add_input(sym_name):
        if sym_name not in inputs:
            inputs.append(sym_name)

    for name, e in flat.elements.items():
        bonds = flat.bonds_of(name)
        kind = e.kind
        for s in e.parameter_symbols() if kind not in ("Se", "Sf") else ():
            params[s.name] = s
            old = rules.get(s.name, ("", ""))
            # an element's sign rule names its parameter when that is a plain symbol; the
            # symbols of an expression (a modulated stiffness K + Omega^2 K_O ...) carry none
            if e.param == s and rank[e.rule] > rank[old[0]]:
                rules[s.name] = (e.rule, name)
        if kind in ("Se", "Sf"):
            add_input(name)
        for s in e.signals:
            add_input(s)
        if kind in ("Se", "MSe"):
            define(E(bonds[0]), e.param, name)
        elif kind == "Df":
            define(E(bonds[0]), 0, name)
        elif kind in ("Sf", "MSf"):
            define(F(bonds[0]), e.param, name)
        elif kind == "De":
            define(F(bonds[0]), 0, name)
        elif kind == "I":
            k, s = bonds[0], sig(name, bonds[0])
            if cz.element[name] == "integral":
                x = sp.Symbol(state_name(name, "I"))
                states.append(x)
                x_of[name] = x
                define(F(k), s * x / e.param, name)
                deriv[x] = E(k)
            else:
                D = sp.Symbol(f"D[{name}]")
                define(E(k), D, name)
                dependent.append((D, s * e.param, F(k), name))
        elif kind == "C":
            k, s = bonds[0], sig(name, bonds[0])
            comp = e.compliance
            if cz.element[name] == "integral":
                x = sp.Symbol(state_name(name, "C"))
                states.append(x)
                x_of[name] = x
                define(E(k), x / comp, name)
                deriv[x] = s * F(k)
            else:
                if e.signals:
                    raise InputError(f"derivative causality at {name!r}", list(e.signals),
                                     "a modulated C in integral causality (its rate would need the "
                                     "signals' derivatives)")
                D = sp.Symbol(f"D[{name}]")
                define(F(k), D, name)
                dependent.append((D, s * comp, E(k), name))
        elif kind == "R":
            k, s = bonds[0], sig(name, bonds[0])
            if cz.element[name] == "resistive-impedance":
                define(E(k), s * e.param * F(k), name)
            else:
                define(F(k), s * E(k) / e.param, name)
        elif kind in el.JUNCTIONS:
            eff_in = [cz.effort_in(flat, name, k) for k in bonds]
            strong = [k for k, ei in zip(bonds, eff_in) if ei is (kind == "0")][0]
            common, summed = (E, F) if kind == "0" else (F, E)
            ss = sig(name, strong)
            for k in bonds:
                if k != strong:
                    define(common(k), common(strong), name)
            define(summed(strong), -ss * sum(sig(name, k) * summed(k) for k in bonds if k != strong), name)
        elif kind in el.TWO_PORTS:
            b0, b1 = sorted(bonds, key=lambda k: _port(flat, name, k))
            s0, s1 = sig(name, b0), sig(name, b1)
            m = e.param
            if kind == "TF":
                if cz.effort_in(flat, name, b0):
                    define(E(b1), E(b0) / m, name)
                    define(F(b0), -s0 * s1 * F(b1) / m, name)
                else:
                    define(E(b0), m * E(b1), name)
                    define(F(b1), -s0 * s1 * m * F(b0), name)
            else:
                if cz.effort_in(flat, name, b0):
                    define(F(b1), -s1 * E(b0) / m, name)
                    define(F(b0), s0 * E(b1) / m, name)
                else:
                    define(E(b0), -m * s1 * F(b1), name)
                    define(E(b1), m * s0 * F(b0), name)
        else:  # pragma: no cover - kinds are checked when elements are made
            raise InputError("element type", kind, "a known bond graph element")

    names = {s.name for s in states} | set(inputs)
    clash = names & set(params)
    if clash:
        raise InputError("parameter names", sorted(clash), "parameter names distinct from input and state names")
    n_bonds = len(flat.bonds)
    for k in range(n_bonds):
        for var in (E(k), F(k)):
            if var not in defs:  # pragma: no cover - guaranteed by a complete causality
                raise InputError(f"bond {k + 1}", str(var), "a variable fixed by the causality")

    bond_vars = set(defs)
    deps = {v: [w for w in defs[v].free_symbols if w in bond_vars] for v in defs}
    resolved, loops = {}, []
    for comp in _tarjan(list(defs), deps):
        if len(comp) == 1 and comp[0] not in deps[comp[0]]:
            v = comp[0]
            resolved[v] = defs[v].xreplace(resolved)
            continue
        eqs = [v - defs[v].xreplace(resolved) for v in comp]
        M, b = sp.linear_eq_to_matrix(eqs, comp)
        members = sorted({definer[v] for v in comp}, key=list(flat.elements).index)
        if M.free_symbols & set(comp):
            raise InputError("algebraic loop", members, "a loop linear in the bond variables")
        det = sp.cancel(M.det())
        if det == 0:
            raise InputError("algebraic loop", members,
                             "a solvable loop (its linear equations are singular)")
        sol = M.LUsolve(b)
        for v, s in zip(comp, sol):
            resolved[v] = sp.cancel(s)
        loops.append(members)

    xdot = [deriv[x].xreplace(resolved) for x in states]
    if dependent:
        Ds = [d[0] for d in dependent]
        eqs = []
        for D, k, w, name in dependent:
            G = resolved[w]
            bad = G.free_symbols & (set(Ds) | {sp.Symbol(u) for u in inputs})
            if bad:
                raise InputError(f"derivative causality at {name!r}", sorted(str(s) for s in bad),
                                 "a storage element whose variable depends on states only (not on the "
                                 "derivative of an input or of another dependent storage element)")
            dG = sum(sp.diff(G, x) * fx for x, fx in zip(states, xdot))
            eqs.append(D - k * dG)
        M, b = sp.linear_eq_to_matrix(eqs, Ds)
        if sp.cancel(M.det()) == 0:
            raise InputError("derivative causality", [d[3] for d in dependent], "a solvable set of dependent storage")
        sol = {D: sp.cancel(s) for D, s in zip(Ds, M.LUsolve(b))}
        xdot = [sp.cancel(fx.xreplace(sol)) for fx in xdot]
        resolved = {v: ex.xreplace(sol) for v, ex in resolved.items()}

    # outputs
    def placeholder(sym):
        target, what = sym.name[1:].rsplit(":", 1)
        if target not in flat.elements:
            raise InputError("output placeholder", target, "an element of the graph")
        e = flat.elements[target]
        bonds = flat.bonds_of(target)
        if what == "x":
            if target in x_of:
                return x_of[target]
            if e.kind == "I":
                return e.param * sig(target, bonds[0]) * resolved[F(bonds[0])]
            if e.kind == "C":
                return e.compliance * resolved[E(bonds[0])]
            raise InputError(f"state of {target!r}", e.kind, "a storage element (I or C)")
        if e.n_ports == 1:
            return resolved[(E if what == "e" else F)(bonds[0])]
        if e.kind == ("0" if what == "e" else "1"):
            return resolved[(E if what == "e" else F)(bonds[0])]
        raise InputError(f"{'effort' if what == 'e' else 'flow'} of {target!r}", e.kind,
                         "a one-port element, the effort of a 0-junction or the flow of a 1-junction")

    out_names, g = [], []
    for name, expr in flat.outputs.items():
        sub = {s: placeholder(s) for s in expr.free_symbols if s.name.startswith("@")}
        val = expr.xreplace(sub)
        for s in val.free_symbols:
            if not s.name.startswith("@") and s.name not in names and s.name not in params:
                params[s.name] = s
        out_names.append(name)
        g.append(sp.cancel(val) if cancel else val)
    return StateEquations([s.name for s in states], list(inputs), out_names, states,
                          [sp.Symbol(u) for u in inputs], sp.Matrix(xdot) if xdot else sp.zeros(0, 1),
                          sp.Matrix(g) if g else sp.zeros(0, 1), params, rules,
                          list(cz.derivative), loops, resolved, dict(defs), dict(definer), dict(deriv),
                          dict(x_of), {d[0]: d[2] for d in dependent}, dict(flat.outputs))
