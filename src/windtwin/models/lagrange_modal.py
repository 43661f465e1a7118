"""Independent derivations of the modal (assumed-modes) models from their energies.

Nothing here reads a bond graph. Each model is written as kinetic energy T, potential energy
V and Rayleigh dissipation D in generalized coordinates, with prescribed base velocities as
inputs where the model has a base (the blade's root), and turned into first-order equations in
canonical form (Hamilton's equations from the Lagrangian by the Legendre transform; Goldstein,
Classical Mechanics, 3rd ed., sec. 8.1, with dissipation and generalized forces):

    p = dT/dq'   (= M q' + G u_base),   q' = M^-1 (p - G u_base)
    p' = dT/dq - dV/dq - dD/dq' + Q(u)

States are (q, p). Unlike windtwin.models.lagrange (states q, q'), momenta as states allow a
base moving with a prescribed velocity without its acceleration. Outputs are expressions of
q, q', the inputs and p' (a momentum rate: the inertial reaction); `base accelerations`, where
an output's physical definition needs them, are set to zero (documented per output).

The kinetic energy of a blade is written from its velocity field v(r) = v_base(r) +
sum_k phi_k(r) d_k q_k' by expanding 1/2 int m |v|^2 with the integral symbols of the blade
(`BLADE_INTEGRALS`): the bond graph uses participation factors and absolute modal velocities
instead, so the two routes share only the parameter names. Stiffnesses (with the centrifugal
and gravity terms), modal damping and generalized loads are written as the physics gives them
(V = 1/2 sum K q^2 - work of the constant loads, D = 1/2 sum B q'^2, Q = sum_i phi_k(r_i) d_k.F_i).

`blade(n_points)` (a frozen azimuth, pitch and rotor speed: parameters psi, pitch, Omega),
`tower(tower_modes)` and `turbine(...)` give a `CanonicalModel`; `.matrices()` symbolic
(A, B, C, D) where M is small or diagonal, `.numeric(values)` numeric ones for any size.
`windtwin.models.lagrange_compare.compare(bond_graph_state_space, model, meaning)` proves the
identity symbolically; `numeric_comparison` does it at parameter values.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from windtwin.errors import InputError
from windtwin.models.modal_blade import BLADE_MODES, blade_gravity, check_points, mode_direction


@dataclass
class CanonicalModel:
    """A linear mechanical model in canonical form (see module docstring).

    coordinates: names of the generalized coordinates (their position symbols are x_<name>,
    velocities v_<name>); T, V, D in those plain symbols and the base-velocity inputs;
    forces: coordinate -> generalized force (in the inputs); inputs: symbols in order;
    outputs: (name, expression in x_*, v_*, inputs and pd_<name> = p'); params: name -> symbol;
    inertias: bond-graph inertia name -> (parameter, velocity expression in v_* and inputs);
    compliances: bond-graph compliance name -> coordinate whose position it stores.
    """

    name: str
    coordinates: list
    T: sp.Expr
    V: sp.Expr
    D: sp.Expr
    forces: dict
    inputs: list
    outputs: list
    params: dict
    inertias: dict = field(default_factory=dict)
    compliances: dict = field(default_factory=dict)

    def __post_init__(self):
        self.x = [sp.Symbol(f"x_{c}") for c in self.coordinates]
        self.v = [sp.Symbol(f"v_{c}") for c in self.coordinates]
        self.pd = [sp.Symbol(f"pd_{c}") for c in self.coordinates]
        self._symbolic = None

    # -- the pieces of the canonical equations ------------------------------------------
    def pieces(self):
        """M, G (T = v'Mv/2 + v'G u + ...), the linear maps of p' and of the outputs."""
        vv, u = sp.Matrix(self.v), sp.Matrix(self.inputs)
        Tv = sp.Matrix([sp.diff(self.T, s) for s in self.v])
        if any(sp.diff(self.T, s) != 0 for s in self.x):
            raise InputError(self.name, "T", "a kinetic energy independent of the coordinates (frozen geometry)")
        M = Tv.jacobian(vv).applyfunc(sp.trigsimp)  # a mode's |d|^2 = cos^2 + sin^2 = 1
        G = Tv.jacobian(u) if self.inputs else sp.zeros(len(self.v), 0)
        rhs = sp.Matrix([-sp.diff(self.V, x) - sp.diff(self.D, v) + self.forces.get(c, 0)
                         for c, x, v in zip(self.coordinates, self.x, self.v)])
        return M, G, rhs

    def _linear(self, expr, names):
        """Coefficient rows of a linear expression in `names`; raises if not linear."""
        expr = sp.expand(expr)
        coefs = [sp.diff(expr, s) for s in names]
        rest = sp.expand(expr - sum(c * s for c, s in zip(coefs, names)))
        if any(s in rest.free_symbols for s in names):
            raise InputError(self.name, str(expr)[:80], "an expression linear in states, velocities and inputs")
        return coefs, rest

    def _assemble(self, M, G, rhs, inv):
        """A, B, C, D of the states (x, p) from the pieces; `inv` inverts M. Constant terms
        (the body loads, the weight in the root loads) are the affine part: `offsets()`."""
        n, m = len(self.coordinates), len(self.inputs)
        Minv = inv(M)
        # v = Minv p - Minv G u
        Vp, Vu = Minv, -Minv * G
        # p' = R_x x + R_v v + R_u u
        Rx = rhs.jacobian(sp.Matrix(self.x))
        Rv = rhs.jacobian(sp.Matrix(self.v))
        Ru = rhs.jacobian(sp.Matrix(self.inputs)) if m else sp.zeros(n, 0)
        A = sp.zeros(2 * n, 2 * n)
        B = sp.zeros(2 * n, m)
        A[:n, n:] = Vp
        B[:n, :] = Vu
        A[n:, :n] = Rx
        A[n:, n:] = Rv * Vp
        B[n:, :] = Ru + Rv * Vu
        rows_c, rows_d = [], []
        for _, expr in self.outputs:
            expr = sp.sympify(expr)
            cx = sp.Matrix([[sp.diff(expr, s) for s in self.x]])
            cv = sp.Matrix([[sp.diff(expr, s) for s in self.v]])
            cp = sp.Matrix([[sp.diff(expr, s) for s in self.pd]])
            cu = sp.Matrix([[sp.diff(expr, s) for s in self.inputs]]) if m else sp.zeros(1, 0)
            rest = sp.expand(expr - (cx * sp.Matrix(self.x))[0] - (cv * sp.Matrix(self.v))[0]
                             - (cp * sp.Matrix(self.pd))[0] - ((cu * sp.Matrix(self.inputs))[0] if m else 0))
            variables = set(self.x) | set(self.v) | set(self.pd) | set(self.inputs)
            if rest.free_symbols & variables:
                raise InputError(f"{self.name} output", str(rest)[:80], "an output linear in the model's variables")
            c_row = sp.zeros(1, 2 * n)
            c_row[0, :n] = cx + cp * A[n:, :n]
            c_row[0, n:] = cv * Vp + cp * A[n:, n:]
            d_row = (cu + cv * Vu + cp * B[n:, :]) if m else sp.zeros(1, 0)
            rows_c.append(c_row)
            rows_d.append(d_row)
        C = sp.Matrix.vstack(*rows_c) if rows_c else sp.zeros(0, 2 * n)
        D = sp.Matrix.vstack(*rows_d) if rows_d else sp.zeros(0, m)
        return A, B, C, D, Vp, Vu

    # -- results --------------------------------------------------------------------------
    @property
    def states(self) -> list[str]:
        return [f"q_{c}" for c in self.coordinates] + [f"p_{c}" for c in self.coordinates]

    @property
    def input_names(self) -> list[str]:
        return [str(u) for u in self.inputs]

    @property
    def output_names(self) -> list[str]:
        return [name for name, _ in self.outputs]

    def matrices(self):
        """Symbolic (A, B, C, D); M is inverted symbolically (use for small or diagonal M)."""
        if self._symbolic is None:
            M, G, rhs = self.pieces()
            A, B, C, D, Vp, Vu = self._assemble(M, G, rhs, lambda m: m.inv())
            simp = lambda X: X.applyfunc(sp.cancel)  # noqa: E731
            self._symbolic = (simp(A), simp(B), simp(C), simp(D), Vp, Vu)
        return self._symbolic[:4]

    def numeric(self, values: dict):
        """(A, B, C, D) as numpy arrays: parameters substituted before M is inverted."""
        subs = {sym: sp.Float(float(values[name])) for name, sym in self.params.items()}
        M, G, rhs = (X.xreplace(subs) for X in self.pieces())
        outputs = [(n, sp.sympify(e).xreplace(subs)) for n, e in self.outputs]
        saved, self.outputs = self.outputs, outputs
        try:
            M_num = np.array(M.evalf(), dtype=float)
            inv = lambda m: sp.Matrix(np.linalg.inv(M_num))  # noqa: E731, ARG005
            A, B, C, D, Vp, Vu = self._assemble(M, G, rhs, inv)
        finally:
            self.outputs = saved
        as_np = lambda X: np.array(X.evalf(), dtype=float).reshape(X.shape)  # noqa: E731
        self._numeric_maps = (as_np(Vp), as_np(Vu))
        return tuple(as_np(X) for X in (A, B, C, D))

    def offsets(self):
        """Constant parts (x' and y at zero states and inputs): body loads and weights."""
        M, G, rhs = self.pieces()
        zero = {s: 0 for s in self.x + self.v + list(self.inputs)}
        f0 = sp.zeros(len(self.coordinates), 1).col_join(rhs.xreplace(zero))
        Minv = M.inv()
        pd0 = rhs.xreplace(zero)
        y0 = []
        for _, expr in self.outputs:
            expr = sp.sympify(expr)
            y0.append(expr.xreplace(zero).xreplace(dict(zip(self.pd, pd0))))
        del Minv
        return f0.applyfunc(sp.expand), sp.Matrix(y0).applyfunc(sp.expand)

    def bond_graph_state(self, kind: str, element: str) -> sp.Expr:
        """A bond-graph energy variable in this model's states: momentum of an inertia
        (parameter times its velocity, the velocity written with v = M^-1 (p - G u)), or the
        position stored by a compliance. Symbolic; for a velocity that depends on the inputs
        (the base) the input part is dropped: states map to states."""
        n = len(self.coordinates)
        states = sp.Matrix(sp.symbols(self.states))
        if kind == "C":
            return states[self.coordinates.index(self.compliances[element])]
        if kind == "I":
            param, velocity = self.inertias[element]
            self.matrices()
            Vp = self._symbolic[4]
            v_of_p = Vp * states[n:, :]
            sub = {v: v_of_p[i] for i, v in enumerate(self.v)}
            expr = sp.expand(param * sp.sympify(velocity).xreplace(sub))
            return expr.xreplace({u: 0 for u in self.inputs})
        raise KeyError(kind)

    def state_map_numeric(self, values: dict, bg_states: list, meaning) -> np.ndarray:
        """x_bg = T x_model at parameter values (numeric; for the large models)."""
        n = len(self.coordinates)
        subs = {sym: sp.Float(float(values[name])) for name, sym in self.params.items()}
        self.numeric(values)
        Vp, _ = self._numeric_maps
        rows = []
        for name in bg_states:
            kind, element, sign = meaning(name)
            row = np.zeros(2 * n)
            if kind == "C":
                row[self.coordinates.index(self.compliances[element])] = sign
            else:
                param, velocity = self.inertias[element]
                expr = sp.expand(sp.sympify(param * velocity).xreplace(subs))
                coef = np.array([float(expr.coeff(v)) for v in self.v])
                row[n:] = sign * coef @ Vp
            rows.append(row)
        return np.array(rows)


# -----------------------------------------------------------------------------------------
# blade

BLADE_INTEGRALS = "int m = m_b, int m r = s_b, int m r^2 = j_b, int m phi_k = L_k, int m r phi_k = S_k, " \
                  "int m phi_k phi_l = M_k delta_kl (Ritz modes; flap and edge directions are orthogonal)"


def _integral(a: str, b: str, modes) -> sp.Expr:
    """int m f_a f_b dr for the blade functions '1', 'r' and the mode shapes."""
    table = {("1", "1"): "m_b", ("1", "r"): "s_b", ("r", "r"): "j_b"}
    for k in modes:
        table[("1", k)] = f"L_{k}"
        table[("r", k)] = f"S_{k}"
    key = (a, b) if (a, b) in table else (b, a)
    if key in table:
        return sp.Symbol(table[key])
    if a == b and a in modes:
        return sp.Symbol(f"M_{a}")
    if a in modes and b in modes:
        same_family = a.split("_")[0] == b.split("_")[0]
        if same_family:
            return sp.Integer(0)  # Ritz modes of one direction are mass-orthogonal
        return sp.Integer(0)  # flap-edge: only met with orthogonal directions, or neglected (spin softening)
    raise KeyError((a, b))


def _blade_energy(modes, velocity_terms) -> sp.Expr:
    """1/2 int m |v|^2 for v = sum_a f_a c_a (c_a: 2-vectors in (e_s, e_t))."""
    T = sp.Integer(0)
    for a, ca in velocity_terms:
        for b, cb in velocity_terms:
            T += sp.Rational(1, 2) * (ca[0] * cb[0] + ca[1] * cb[1]) * _integral(a, b, modes)
    return sp.expand(T)


def blade_parts(n_points: int, modes=BLADE_MODES, tag: str = "", base=None):
    """Energies and loads of one blade (frozen psi, pitch, Omega, all parameters).

    `base`: (v_oop, v_ip, w_oop, w_ip) expressions of the root motion (default: the input
    symbols v_root_oop ...). Returns a dict of the pieces for a CanonicalModel.
    """
    n = check_points(n_points)
    psi, theta, omega = sp.symbols("psi pitch Omega")
    g, tilt, cone = sp.symbols("g tilt cone")
    if base is None:
        base = sp.symbols("v_root_oop v_root_ip w_root_oop w_root_ip")
    v_oop, v_ip, w_oop, w_ip = base
    g_oop, g_ip, g_r = blade_gravity(psi, g, tilt)
    coords = [f"{tag}{k}" for k in modes]
    qd = {k: sp.Symbol(f"v_{tag}{k}") for k in modes}
    qx = {k: sp.Symbol(f"x_{tag}{k}") for k in modes}
    d = {k: mode_direction(k, theta) for k in modes}
    terms = [("1", (v_oop, v_ip)), ("r", (w_oop, w_ip))] + [(k, (d[k][0] * qd[k], d[k][1] * qd[k])) for k in modes]
    T = _blade_energy(modes, terms)
    sym = lambda name, k: sp.Symbol(f"{name}_{k}")  # noqa: E731
    # in-plane displacement field u_ip = sum phi_k d_ip q_k: spin softening -Omega^2/2 int m u_ip^2
    spin = _blade_energy(modes, [(k, (0, d[k][1] * qx[k])) for k in modes])
    V = sum((sym("K", k) + omega**2 * sym("KO", k) + g_r * sym("KG", k)) * qx[k] ** 2 / 2 for k in modes)
    V += -omega**2 * spin
    body = {k: sym("L", k) * (d[k][0] * g_oop + d[k][1] * g_ip)
            - omega**2 * sp.sin(cone) * sp.cos(cone) * sym("S", k) * d[k][0] for k in modes}
    V += -sum(body[k] * qx[k] for k in modes)
    D = sum(sym("B", k) * qd[k] ** 2 / 2 for k in modes)
    F = {(axis, i): sp.Symbol(f"{tag}F{axis}{i}") for axis in ("oop", "ip") for i in range(1, n + 1)}
    forces = {f"{tag}{k}": sum(sp.Symbol(f"phi_{k}_{i}") * (d[k][0] * F["oop", i] + d[k][1] * F["ip", i])
                                for i in range(1, n + 1)) for k in modes}
    return dict(coords=coords, T=T, V=V, D=D, forces=forces, loads=F, d=d, qx=qx, qd=qd, base=base,
                gravity=(g_oop, g_ip, g_r), omega=omega, cone=cone)


def blade(n_points: int = 3, modes=BLADE_MODES) -> CanonicalModel:
    """One blade on a root moving with prescribed velocities (see blade_parts).

    Outputs: point velocities from the velocity field; tip deflections; root loads from the
    base's generalized forces, force_j = Q_j - d/dt dT/du_j at zero base acceleration
    (d/dt dT/du_j = sum_k G_kj q_k'' with q'' = M^-1 p'), plus the weight, the precone's
    centrifugal load and the relief of the radial forces on the deflected blade.
    """
    parts = blade_parts(n_points, modes)
    n, d, qx, qd = check_points(n_points), parts["d"], parts["qx"], parts["qd"]
    v_oop, v_ip, w_oop, w_ip = parts["base"]
    inputs = list(parts["base"]) + [parts["loads"][axis, i] for i in range(1, n + 1) for axis in ("oop", "ip")]
    outputs = []
    for i in range(1, n + 1):
        r_i = sp.Symbol(f"r_{i}")
        for axis, v0, w0, j in (("oop", v_oop, w_oop, 0), ("ip", v_ip, w_ip, 1)):
            outputs.append((f"v{axis}{i}", v0 + r_i * w0 + sum(sp.Symbol(f"phi_{k}_{i}") * d[k][j] * qd[k]
                                                               for k in modes)))
    outputs.append(("OoPDefl", sum(d[k][0] * qx[k] for k in modes)))
    outputs.append(("IPDefl", -sum(d[k][1] * qx[k] for k in modes)))
    model = CanonicalModel("modal_blade", parts["coords"], parts["T"], parts["V"], parts["D"], parts["forces"],
                           inputs, [], _params(parts["T"], parts["V"], parts["D"], parts["forces"]))
    outputs += _root_outputs(model, parts, n, modes)
    model.outputs = outputs
    model.params = _params(parts["T"], parts["V"], parts["D"], parts["forces"],
                           *[e for _, e in outputs])
    model.inertias = {f"M_{k}": (sp.Symbol(f"M_{k}"), sp.diff(parts["T"], qd[k]) / sp.Symbol(f"M_{k}"))
                      for k in modes}
    model.compliances = {f"K_{k}": k for k in modes}
    return model


def _root_outputs(model: CanonicalModel, parts, n, modes):
    """Root loads from the base's virtual work (see `blade`)."""
    M, G, _ = model.pieces()
    pd = sp.Matrix(model.pd)
    qdd = M.inv() * pd  # zero base acceleration
    base = list(parts["base"])
    d, qx = parts["d"], parts["qx"]
    g_oop, g_ip, g_r = parts["gravity"]
    omega, cone = parts["omega"], parts["cone"]
    m_b, s_b, j_b, r_hub = sp.symbols("m_b s_b j_b r_hub")
    cone_load = -omega**2 * sp.sin(cone) * sp.cos(cone)
    loads = []
    for j, u in enumerate(base):
        inertia = sum(G[k, model.inputs.index(u)] * qdd[k] for k in range(len(modes)))
        axis = "oop" if j in (0, 2) else "ip"
        lever = (lambda i: 1) if j < 2 else (lambda i: sp.Symbol(f"r_{i}"))
        applied = sum(lever(i) * parts["loads"][axis, i] for i in range(1, n + 1))
        g_axis, extra = (g_oop, cone_load) if axis == "oop" else (g_ip, 0)
        body = (m_b * g_axis + s_b * extra) if j < 2 else (s_b * g_axis + j_b * extra)
        loads.append(applied + body - inertia)
    f_oop, f_ip, m_oop, m_ip = loads
    sym = lambda name, k: sp.Symbol(f"{name}_{k}")  # noqa: E731
    f_ip += omega**2 * sum(sym("L", k) * d[k][1] * qx[k] for k in modes)
    relief = -sum(qx[k] * d[k][0] * (omega**2 * sym("S", k) + g_r * sym("L", k)) for k in modes)
    return [("RootFxc", f_oop), ("RootFyc", -f_ip), ("RootMyc", m_oop - r_hub * f_oop + relief),
            ("RootMxc", m_ip - r_hub * f_ip)]


def _params(*exprs) -> dict:
    names = {}
    for e in exprs:
        for s in sp.sympify(e).free_symbols:
            if not (s.name.startswith(("x_", "v_", "pd_")) or s.name in _INPUT_NAMES or s.name.startswith("F")):
                names[s.name] = s
    return names


_INPUT_NAMES = {"v_root_oop", "v_root_ip", "w_root_oop", "w_root_ip"}
