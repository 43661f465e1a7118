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
        self.qdd = [sp.Symbol(f"qdd_{c}") for c in self.coordinates]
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
        # accelerations in outputs: q'' = M^-1 p' (at zero base acceleration)
        accel = dict(zip(self.qdd, Minv * sp.Matrix(self.pd)))
        for _, expr in self.outputs:
            expr = sp.sympify(expr).xreplace(accel)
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
        """(A, B, C, D) as numpy arrays: parameters substituted (in T, V, D, Q and the outputs)
        before the derivatives are taken and M is inverted."""
        subs = {sym: sp.Float(float(values[name])) for name, sym in self.params.items()}
        saved = (self.T, self.V, self.D, self.forces, self.outputs)
        self.T, self.V, self.D = (sp.expand(sp.sympify(e).xreplace(subs)) for e in saved[:3])
        self.forces = {c: sp.sympify(f).xreplace(subs) for c, f in saved[3].items()}
        self.outputs = [(n, sp.sympify(e).xreplace(subs)) for n, e in saved[4]]
        try:
            M, G, rhs = self.pieces()
            M_num = np.array(M.evalf(), dtype=float)
            inv = lambda m: sp.Matrix(np.linalg.inv(M_num))  # noqa: E731, ARG005
            A, B, C, D, Vp, Vu = self._assemble(M, G, rhs, inv)
            zero = {s: sp.Integer(0) for s in self.x + self.v + list(self.inputs)}
            pd0 = np.array(rhs.xreplace(zero).evalf(), dtype=float).ravel()
            rates = {s: sp.Float(v) for s, v in zip(self.pd, pd0)}
            rates.update({s: sp.Float(v) for s, v in zip(self.qdd, np.linalg.solve(M_num, pd0))})
            y0 = [float(sp.sympify(e).xreplace(zero).xreplace(rates)) for _, e in self.outputs]
            self._numeric_offsets = (np.concatenate([np.zeros(len(self.x)), pd0]), np.array(y0))
        finally:
            self.T, self.V, self.D, self.forces, self.outputs = saved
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

    def _stored(self, element: str) -> sp.Expr:
        """The position a compliance stores, in the position symbols x_<c>."""
        target = self.compliances[element]
        return sp.Symbol(f"x_{target}") if isinstance(target, str) else sp.sympify(target)

    def bond_graph_state(self, kind: str, element: str) -> sp.Expr:
        """A bond-graph energy variable in this model's states: momentum of an inertia
        (parameter times its velocity, the velocity written with v = M^-1 (p - G u)), or the
        position stored by a compliance. Symbolic; for a velocity that depends on the inputs
        (the base) the input part is dropped: states map to states."""
        n = len(self.coordinates)
        states = sp.Matrix(sp.symbols(self.states))
        if kind == "C":
            return self._stored(element).xreplace(dict(zip(self.x, states[:n, :])))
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
        self.numeric(values)
        Vp, _ = self._numeric_maps
        rows = []
        for name in bg_states:
            kind, element, sign = meaning(name)
            row = np.zeros(2 * n)
            if kind == "C":
                stored = self._stored(element)
                stored = stored.xreplace({s: sp.Float(float(values[s.name])) for s in stored.free_symbols
                                          if s.name in values})
                row[:n] = [sign * float(stored.coeff(x)) for x in self.x]
            else:
                param, velocity = self.inertias[element]
                expr = sp.expand(sp.sympify(param * velocity))
                expr = expr.xreplace({s: sp.Float(float(values[s.name])) for s in expr.free_symbols
                                      if s.name in values})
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
    """Parameter symbols of the expressions (of a mapping: of its values, not its keys)."""
    names = {}
    exprs = [v for e in exprs for v in (e.values() if isinstance(e, dict) else [e])]
    for e in exprs:
        for s in sp.sympify(e).free_symbols:
            if not (s.name.startswith(("x_", "v_", "pd_")) or s.name in _INPUT_NAMES or s.name.startswith("F")):
                names[s.name] = s
    return names


_INPUT_NAMES = {"v_root_oop", "v_root_ip", "w_root_oop", "w_root_ip"}


# -----------------------------------------------------------------------------------------
# assembled turbine

def _vector_energy(modes, terms) -> sp.Expr:
    """1/2 int m |v|^2 for v = sum_a f_a c_a with 3-vector coefficients (blade integrals)."""
    T = sp.Integer(0)
    for a, ca in terms:
        for b, cb in terms:
            T += sp.Rational(1, 2) * ca.dot(cb) * _integral(a, b, modes)
    return T


def turbine(n_blades: int = 3, n_points: int = 3, tower_modes=("fa_1", "fa_2", "ss_1"),
            generator: str = "free") -> CanonicalModel:
    """The assembled turbine from its whole kinetic energy (frozen azimuths psi<b>, pitches
    pitch<b> and stiffening speed Omega).

    T: the tower's own mass in its Ritz coordinates (Mt_<i>_<j>), the yaw bearing, nacelle and
    hub as points moving with the tower top (v_top + omega x p), the hub's spin inertia J_hub on
    the absolute spin rate Omega_abs = rot' + omega . e_s, and every blade's whole velocity field
    v(r) = v_apex + r (omega_perp x e_r) + r Omega_abs e_t + sum_k phi_k d_k q_k' expanded with
    the blade integrals (m_b, s_b, j_b, L_k, S_k, M_k); the drivetrain's gear and generator on
    nacelle-relative rates. V: the tower's own stiffness Kt_<i>_<j> (elastic less its gravity
    softening), the first- and second-order (pendulum) gravity of the top points and the blades
    as the nacelle turns, the blade modes as in `blade`, the shafts. D: modal dampers, B_r,
    shafts, R_g, B_g. Q: virtual work of the element forces at their points and of T_em.
    Outputs with the bond graph's names: point velocities, tip deflections, root loads
    (Q - d/dt dT_b/dU_b for blade b's base rates U_b, plus the same body and relief terms),
    tower-top displacements, tower-base moments (moments of the element forces, the weights'
    moments, less dH/dt with H = dT/dw for a virtual rotation w about the base axis), rotor
    and generator speeds and shaft torques.
    """
    from windtwin.models.modal_turbine import check_modal_turbine, rotor_vectors, tower_motion

    tower_modes = check_modal_turbine(n_blades, n_points, tower_modes, generator)
    n = n_points
    modes = BLADE_MODES
    g, tilt, cone, r_hub, height = sp.symbols("g tilt cone r_hub H_tower")
    omega_s = sp.Symbol("Omega")
    x_apex, z_apex, x_nac, z_nac = sp.symbols("x_apex z_apex x_nac z_nac")
    w_virtual = sp.Symbol("w_virtual")
    axes = {"y": sp.Matrix([0, 1, 0]), "x": sp.Matrix([1, 0, 0])}
    zhat = sp.Matrix([0, 0, 1])

    coords = list(tower_modes) + ["rot"] + (["G1", "gen"] if generator == "free" else [])
    blade_coords = {(b, k): f"b{b}_{k}" for b in range(1, n_blades + 1) for k in modes}
    coords += list(blade_coords.values())
    X = {c: sp.Symbol(f"x_{c}") for c in coords}
    Vv = {c: sp.Symbol(f"v_{c}") for c in coords}

    def nacelle_motion(use_velocity=True):
        s = Vv if use_velocity else X
        v_top, omega = sp.zeros(3, 1), sp.zeros(3, 1)
        for j in tower_modes:
            vt, om = tower_motion(j)
            v_top += vt * s[j]
            omega += om * s[j]
        return v_top, omega

    def with_virtual(label):
        """Tower-top velocity and nacelle rotation rate with a virtual rotation about the base."""
        v_top, omega = nacelle_motion()
        if label is None:
            return v_top, omega
        a = axes[label]
        return v_top + w_virtual * a.cross(height * zhat), omega + w_virtual * a

    e_s = rotor_vectors(0, tilt)[0]
    apex_rel = sp.Matrix([x_apex, 0, z_apex])
    top_points = [(sp.Symbol("m_yb"), sp.zeros(3, 1)), (sp.Symbol("m_nac"), sp.Matrix([x_nac, 0, z_nac])),
                  (sp.Symbol("m_hub"), apex_rel)]

    def kinetic(label=None):
        v_top, omega = with_virtual(label)
        T = sp.Integer(0)
        # tower sections in their Ritz coordinates (+ the virtual rotation: int m z phi_j)
        for i in tower_modes:
            for j in tower_modes:
                if i[:2] == j[:2]:
                    T += sp.Rational(1, 2) * sp.Symbol(f"Mt_{i}_{j}") * Vv[i] * Vv[j]
            if label is not None:
                lateral = axes[label].cross(zhat)[0 if i.startswith("fa") else 1]
                T += w_virtual * lateral * sp.Symbol(f"Zt_{i}") * Vv[i]
        for mass, p in top_points:
            v = v_top + omega.cross(p)
            T += sp.Rational(1, 2) * mass * v.dot(v)
        spin = Vv["rot"] + omega.dot(e_s)
        T += sp.Rational(1, 2) * sp.Symbol("J_hub") * spin**2
        omega_perp = omega - omega.dot(e_s) * e_s
        v_apex = v_top + omega.cross(apex_rel)
        for b in range(1, n_blades + 1):
            _, e_r, e_t = rotor_vectors(sp.Symbol(f"psi{b}"), tilt)
            d = {k: mode_direction(k, sp.Symbol(f"pitch{b}")) for k in modes}
            terms = [("1", v_apex), ("r", omega_perp.cross(e_r) + spin * e_t)]
            terms += [(k, Vv[blade_coords[b, k]] * (d[k][0] * e_s + d[k][1] * e_t)) for k in modes]
            T += _vector_energy(modes, terms)
        if generator == "free":
            n_g = sp.Symbol("n_g")
            T += (sp.Symbol("J_G1") * Vv["G1"] ** 2 + sp.Symbol("J_G2") * (n_g * Vv["G1"]) ** 2
                  + sp.Symbol("J_g") * Vv["gen"] ** 2) / 2
        return sp.expand(T)

    T = kinetic()
    # potential energy
    v_top_x, theta = nacelle_motion(use_velocity=False)
    V = sp.Integer(0)
    for i in tower_modes:
        for j in tower_modes:
            if i[:2] == j[:2]:
                V += sp.Rational(1, 2) * sp.Symbol(f"Kt_{i}_{j}") * X[i] * X[j]
    gravity_points = list(top_points)
    for b in range(1, n_blades + 1):
        _, e_r, _ = rotor_vectors(sp.Symbol(f"psi{b}"), tilt)
        gravity_points.append((sp.Symbol("m_b"), apex_rel))  # the blade's mass at the apex ...
        # ... and its first moment along its coned axis cos(cone) e_r + sin(cone) e_s
        gravity_points.append((sp.Symbol("s_b") * sp.cos(cone), e_r))
        gravity_points.append((sp.Symbol("s_b") * sp.sin(cone), e_s))
    for mass, p in gravity_points:
        # height change of a point turning with the nacelle: first order (theta x p)_z,
        # second order -|theta|^2 p_z / 2 (theta has no z part: no yaw)
        V += g * mass * (theta.cross(p)[2] - theta.dot(theta) * p[2] / 2)
    for b in range(1, n_blades + 1):
        parts = blade_parts(n, modes, tag=f"b{b}_")
        sub = {sp.Symbol("psi"): sp.Symbol(f"psi{b}"), sp.Symbol("pitch"): sp.Symbol(f"pitch{b}")}
        V += parts["V"].xreplace(sub)
    if generator == "free":
        n_g = sp.Symbol("n_g")
        V += (sp.Symbol("K_ls") * (X["rot"] - X["G1"]) ** 2 + sp.Symbol("K_hs") * (n_g * X["G1"] - X["gen"]) ** 2) / 2
    else:
        V += sp.Symbol("K_ls") * X["rot"] ** 2 / 2
    V = sp.expand(V)
    # dissipation
    D = sum(sp.Symbol(f"B_{j}") * Vv[j] ** 2 for j in tower_modes) / 2
    D += sum(sp.Symbol(f"B_{k}") * Vv[blade_coords[b, k]] ** 2 for (b, k) in blade_coords) / 2
    D += sp.Symbol("B_r") * Vv["rot"] ** 2 / 2
    if generator == "free":
        n_g = sp.Symbol("n_g")
        D += (sp.Symbol("B_ls") * (Vv["rot"] - Vv["G1"]) ** 2 + sp.Symbol("R_g") * (n_g * Vv["G1"]) ** 2
              + sp.Symbol("B_hs") * (n_g * Vv["G1"] - Vv["gen"]) ** 2 + sp.Symbol("B_g") * Vv["gen"] ** 2) / 2
    else:
        D += sp.Symbol("B_ls") * Vv["rot"] ** 2 / 2
    # generalized forces: virtual work of the element forces at their points
    v_top, omega = nacelle_motion()
    spin = Vv["rot"] + omega.dot(e_s)
    omega_perp = omega - omega.dot(e_s) * e_s
    v_apex = v_top + omega.cross(apex_rel)
    point_velocity, loads, inputs = {}, {}, []
    power = sp.Integer(0)
    for b in range(1, n_blades + 1):
        _, e_r, e_t = rotor_vectors(sp.Symbol(f"psi{b}"), tilt)
        d = {k: mode_direction(k, sp.Symbol(f"pitch{b}")) for k in modes}
        for i in range(1, n + 1):
            r_i = sp.Symbol(f"r_{i}")
            v = v_apex + r_i * omega_perp.cross(e_r) + r_i * spin * e_t + sum(
                (sp.Symbol(f"phi_{k}_{i}") * Vv[blade_coords[b, k]] * (d[k][0] * e_s + d[k][1] * e_t) for k in modes),
                sp.zeros(3, 1))
            point_velocity[b, i] = v
            for axis, unit in (("oop", e_s), ("ip", e_t)):
                F = sp.Symbol(f"blade{b}.F{axis}{i}")
                loads[b, axis, i] = F
                inputs.append(F)
                power += F * unit.dot(v)
    forces = {c: sp.expand(sp.diff(power, Vv[c])) for c in coords}
    if generator == "free":
        t_em = sp.Symbol("T_em")
        inputs.append(t_em)
        forces["gen"] = forces["gen"] - t_em
    model = CanonicalModel("modal_turbine", coords, T, V, sp.expand(D), forces, inputs, [], {})
    model.outputs = _turbine_outputs(model, locals())
    symbols = set()
    for expr in [T, V, D, *forces.values(), *[e for _, e in model.outputs]]:
        symbols |= sp.sympify(expr).free_symbols
    variables = set(model.x) | set(model.v) | set(model.pd) | set(model.qdd) | set(inputs) | {w_virtual}
    model.params = {s.name: s for s in symbols - variables}
    model.inertias = {f"I_{j}": (sp.Symbol(f"I_{j}"), Vv[j]) for j in tower_modes}
    model.inertias["J_rot"] = (sp.Symbol("J_rot"), spin)
    for (b, k), c in blade_coords.items():
        model.inertias[f"blade{b}.M_{k}"] = (sp.Symbol(f"M_{k}"), sp.diff(T, Vv[c]) / sp.Symbol(f"M_{k}"))
    model.compliances = {f"K_{j}": X[j] for j in tower_modes}
    model.compliances.update({f"blade{b}.K_{k}": X[c] for (b, k), c in blade_coords.items()})
    if generator == "free":
        model.inertias["J_G1"] = (sp.Symbol("J_G1"), Vv["G1"])
        model.inertias["J_g"] = (sp.Symbol("J_g"), Vv["gen"])
        model.compliances["K_ls"] = X["rot"] - X["G1"]
        model.compliances["K_hs"] = sp.Symbol("n_g") * X["G1"] - X["gen"]
    else:
        model.compliances["K_ls"] = X["rot"]
    return model


def _turbine_outputs(model: CanonicalModel, scope: dict) -> list:
    """The assembled turbine's outputs from its energies (see `turbine`)."""
    from windtwin.models.modal_turbine import rotor_vectors

    n_blades, n, modes = scope["n_blades"], scope["n"], scope["modes"]
    tower_modes, generator = scope["tower_modes"], scope["generator"]
    X, Vv, blade_coords = scope["X"], scope["Vv"], scope["blade_coords"]
    g, tilt, cone, r_hub, height = (scope[k] for k in ("g", "tilt", "cone", "r_hub", "height"))
    omega_s, w_virtual, axes = scope["omega_s"], scope["w_virtual"], scope["axes"]
    zhat, e_s, apex_rel = scope["zhat"], scope["e_s"], scope["apex_rel"]
    loads, point_velocity, kinetic = scope["loads"], scope["point_velocity"], scope["kinetic"]
    def rate(expr):
        """d/dt of an expression linear in the velocities: sum_c d(expr)/dv_c q_c''."""
        return sum(sp.diff(expr, Vv[c]) * sp.Symbol(f"qdd_{c}") for c in model.coordinates)

    outputs = []
    for b in range(1, n_blades + 1):
        for i in range(1, n + 1):
            _, e_r, e_t = rotor_vectors(sp.Symbol(f"psi{b}"), tilt)
            outputs.append((f"blade{b}.voop{i}", e_s.dot(point_velocity[b, i])))
            outputs.append((f"blade{b}.vip{i}", e_t.dot(point_velocity[b, i])))
    # blade b's energy as a function of its base rates U_b (velocity field of `turbine`)
    U = sp.symbols("U_v_oop U_v_ip U_w_oop U_w_ip")
    v_rad = sp.Symbol("U_v_rad")
    for b in range(1, n_blades + 1):
        psi, theta = sp.Symbol(f"psi{b}"), sp.Symbol(f"pitch{b}")
        _, e_r, e_t = rotor_vectors(psi, tilt)
        d = {k: mode_direction(k, theta) for k in modes}
        terms = [("1", U[0] * e_s + U[1] * e_t + v_rad * e_r), ("r", U[2] * e_s + U[3] * e_t)]
        terms += [(k, Vv[blade_coords[b, k]] * (d[k][0] * e_s + d[k][1] * e_t)) for k in modes]
        Tb = _vector_energy(modes, terms)
        v_top, omega = scope["nacelle_motion"]()
        v_apex = v_top + omega.cross(apex_rel)
        spin = Vv["rot"] + omega.dot(e_s)
        actual = {U[0]: e_s.dot(v_apex), U[1]: e_t.dot(v_apex), U[2]: -omega.dot(e_t), U[3]: spin,
                  v_rad: e_r.dot(v_apex)}
        g_oop, g_ip, g_r = blade_gravity(psi, g, tilt)
        cone_load = -omega_s**2 * sp.sin(cone) * sp.cos(cone)
        m_b, s_b, j_b = sp.symbols("m_b s_b j_b")
        reactions = []
        for j, u in enumerate(U):
            axis = "oop" if j in (0, 2) else "ip"
            lever = (lambda i: 1) if j < 2 else (lambda i: sp.Symbol(f"r_{i}"))
            applied = sum(lever(i) * loads[b, axis, i] for i in range(1, n + 1))
            g_axis, extra = (g_oop, cone_load) if axis == "oop" else (g_ip, 0)
            body = (m_b * g_axis + s_b * extra) if j < 2 else (s_b * g_axis + j_b * extra)
            momentum = sp.diff(Tb, u).xreplace(actual)
            reactions.append(applied + body - rate(momentum))
        f_oop, f_ip, m_oop, m_ip = reactions
        qx = {k: X[blade_coords[b, k]] for k in modes}
        sym = lambda name, k: sp.Symbol(f"{name}_{k}")  # noqa: E731
        f_ip += omega_s**2 * sum(sym("L", k) * d[k][1] * qx[k] for k in modes)
        relief = -sum(qx[k] * d[k][0] * (omega_s**2 * sym("S", k) + g_r * sym("L", k)) for k in modes)
        outputs += [(f"OoPDefl{b}", sum(d[k][0] * qx[k] for k in modes)),
                    (f"IPDefl{b}", -sum(d[k][1] * qx[k] for k in modes)),
                    (f"RootFxc{b}", f_oop), (f"RootFyc{b}", -f_ip),
                    (f"RootMyc{b}", m_oop - r_hub * f_oop + relief), (f"RootMxc{b}", m_ip - r_hub * f_ip)]
    outputs.append(("TTDspFA", sum(X[j] for j in tower_modes if j.startswith("fa"))))
    outputs.append(("TTDspSS", sum(X[j] for j in tower_modes if j.startswith("ss"))))
    # tower base: applied moments, weights' moments, dH/dt
    v_top_x, theta = scope["nacelle_motion"](use_velocity=False)
    apex_base = apex_rel + height * zhat
    for label in ("y", "x"):
        a = axes[label]
        applied = sp.Integer(0)
        for b in range(1, n_blades + 1):
            _, e_r, e_t = rotor_vectors(sp.Symbol(f"psi{b}"), tilt)
            for i in range(1, n + 1):
                p = apex_base + sp.Symbol(f"r_{i}") * e_r
                f_vec = loads[b, "oop", i] * e_s + loads[b, "ip", i] * e_t
                applied += p.cross(f_vec).dot(a)
        weight = sp.Integer(0)
        lever = -g * zhat.cross(a)
        for mass, p in scope["top_points"]:
            weight += mass * lever.dot(p + height * zhat + v_top_x + theta.cross(p))
        for i in tower_modes:
            lateral = 0 if i.startswith("fa") else 1
            weight += lever[lateral] * sp.Symbol(f"Ft_{i}") * X[i]
        for b in range(1, n_blades + 1):
            _, e_r, e_t = rotor_vectors(sp.Symbol(f"psi{b}"), tilt)
            d = {k: mode_direction(k, sp.Symbol(f"pitch{b}")) for k in modes}
            m_b, s_b = sp.symbols("m_b s_b")
            coned = sp.cos(cone) * e_r + sp.sin(cone) * e_s
            shift = m_b * (apex_rel + height * zhat + v_top_x + theta.cross(apex_rel)) + s_b * (coned + theta.cross(coned))
            shift += sum((sp.Symbol(f"L_{k}") * X[blade_coords[b, k]] * (d[k][0] * e_s + d[k][1] * e_t)
                          for k in modes), sp.zeros(3, 1))
            weight += lever.dot(shift)
        H = sp.diff(kinetic(label), w_virtual).xreplace({w_virtual: 0})
        name = "TwrBsMyt" if label == "y" else "TwrBsMxt"
        outputs.append((name, applied + weight - rate(H)))
    outputs.append(("omega_r", Vv["rot"]))
    if generator == "free":
        n_g = sp.Symbol("n_g")
        outputs += [("omega_g", Vv["gen"]),
                    ("T_ls", sp.Symbol("K_ls") * (X["rot"] - X["G1"]) + sp.Symbol("B_ls") * (Vv["rot"] - Vv["G1"])),
                    ("T_hs", sp.Symbol("K_hs") * (n_g * X["G1"] - X["gen"])
                     + sp.Symbol("B_hs") * (n_g * Vv["G1"] - Vv["gen"]))]
    return outputs


def turbine_values(structure) -> dict:
    """Parameter values of `turbine` from a windtwin.turbine.modes.ModalStructure: the bond
    graph's parameters plus the tower's own Ritz matrices and the top points."""
    values = structure.parameters()
    for section in structure.tower_sections.values():
        names = section["names"]
        for a, i in enumerate(names):
            values[f"Ft_{i}"] = float(section["first"][a])
            values[f"Zt_{i}"] = float(section["zfirst"][a])
            for b_, j in enumerate(names):
                values[f"Mt_{i}_{j}"] = float(section["mass"][a, b_])
                values[f"Kt_{i}_{j}"] = float(section["stiffness"][a, b_])
    top, geometry = structure.top, structure.geometry
    values.update({"m_yb": top["yaw_bearing"], "m_nac": top["nacelle"], "m_hub": top["hub"],
                   "x_nac": geometry["nacelle_x"], "z_nac": geometry["nacelle_z"]})
    return values


def numeric_comparison(equations, model: CanonicalModel, values: dict, meaning=None) -> dict:
    """Compare a bond graph's equations (windtwin.bondgraph StateEquations of a frozen graph)
    with `model` at parameter values: relative residuals of the similarity (when the state
    map x_bg = T x_model is square and invertible), of the transfer functions at four complex
    frequencies and of the nonzero eigenvalues. Inputs and outputs are matched by name."""
    from windtwin.models.lagrange_compare import bond_graph_meaning

    meaning = meaning or bond_graph_meaning
    num = {equations.params[k]: sp.Float(float(v)) for k, v in values.items() if k in equations.params}
    f, g = equations.f.xreplace(num), equations.g.xreplace(num)
    jac = lambda M, z: np.array(M.jacobian(z).evalf(), dtype=float).reshape(M.shape[0], len(z))  # noqa: E731
    bg = dict(A=jac(f, equations.x), B=jac(f, equations.u), C=jac(g, equations.x), D=jac(g, equations.u))
    A, B, C, D = model.numeric(values)
    iu = [model.input_names.index(u) for u in equations.inputs]
    io = [model.output_names.index(o) for o in equations.outputs]
    lag = dict(A=A, B=B[:, iu], C=C[io, :], D=D[io][:, iu])
    rel = lambda a, b: float(np.linalg.norm(a - b) / max(np.linalg.norm(a), np.linalg.norm(b), 1e-300))  # noqa: E731
    out = {}
    if len(equations.states) == A.shape[0]:
        T = model.state_map_numeric(values, equations.states, meaning)
        if np.linalg.matrix_rank(T) == T.shape[0]:
            Ti = np.linalg.inv(T)
            out.update(A=rel(bg["A"], T @ lag["A"] @ Ti), B=rel(bg["B"], T @ lag["B"]),
                       C=rel(bg["C"], lag["C"] @ Ti), D=rel(bg["D"], lag["D"]))
    poles = lambda M: np.sort_complex(np.array([z for z in np.linalg.eigvals(M) if abs(z) > 1e-8]))  # noqa: E731
    pb, pl = poles(bg["A"]), poles(lag["A"])
    out["eigenvalues"] = rel(pb, pl) if pb.shape == pl.shape else float("inf")
    scale = float(np.median(np.abs(pl)))
    worst = 0.0
    for s in scale * np.array([0.3j, 1.0j, 0.1 + 2.0j, 5.0 + 0.5j]):
        gb = bg["C"] @ np.linalg.solve(s * np.eye(bg["A"].shape[0]) - bg["A"], bg["B"]) + bg["D"]
        gl = lag["C"] @ np.linalg.solve(s * np.eye(lag["A"].shape[0]) - lag["A"], lag["B"]) + lag["D"]
        worst = max(worst, rel(gb, gl))
    out["transfer"] = worst
    if "A" in out:  # constant parts: body loads, weights
        zero = {v: sp.Integer(0) for v in list(equations.x) + list(equations.u)}
        f0 = np.array(f.xreplace(zero).evalf(), dtype=float).ravel()
        g0 = np.array(g.xreplace(zero).evalf(), dtype=float).ravel()
        lag_f0, lag_y0 = model._numeric_offsets
        out["offsets"] = max(rel(f0, T @ lag_f0), rel(g0, lag_y0[io]))
    return out
