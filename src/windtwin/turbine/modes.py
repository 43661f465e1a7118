"""Assumed-modes reduction of a Turbine: ElastoDyn-like blade and tower modes and their
generalized properties, the parameters of the modal bond graphs (windtwin.models.modal).

`modal_structure(turbine, load_points=None, tower_modes=("fa_1", "fa_2", "ss_1")) ->
ModalStructure`. Degrees of freedom as in ElastoDyn (Jonkman and Buhl 2005, FAST User's Guide,
NREL/EL-500-38230, ch. 5; OpenFAST ElastoDyn documentation): per blade the first and second
flapwise and the first edgewise mode, the tower's first (and second) fore-aft and first
side-to-side modes, carrying the rotor-nacelle as a rigid body.

Mode shapes (the Rayleigh-Ritz basis):
- turbine from an OpenFAST deck (its ElastoDyn mode-shape polynomials are given): ElastoDyn's
  own polynomials, S(x) = sum c_p x^p, p = 2..6, x = span / length. They are what OpenFAST
  integrates, so they give OpenFAST's frequencies: Jonkman et al. 2009 (NREL/TP-500-38060)
  Table 9-1 is FAST's. (They are not exact beam modes: the NREL 5-MW fore-aft polynomial with a
  350 t point mass gives 0.341 Hz where the exact cantilever gives 0.331 Hz.)
- otherwise: the turbine's own cantilever modes (windtwin.turbine.reduction.cantilever_modes:
  the exact modes of a 240-mass flexibility model; the tower's with the whole top mass at its
  free end, without gravity), shapes recovered from their inertia loads by integrating the
  curvature M(s) / EI(s) twice.

The basis of each direction (blade flap: two shapes; blade edge: one; tower fore-aft: one or
two; side-to-side: one or two) is turned into orthogonal Ritz modes by solving K v = w^2 M v
in it (Meirovitch, Fundamentals of Vibrations, 2001, sec. 8.5), each normalised to 1 at the
tip (blade) or the tower top (translation). Same subspace as ElastoDyn's, hence the same
undamped dynamics, but with diagonal generalized masses and stiffnesses, so each mode is one
1-junction with I, C and R in the bond graph.

Generalized properties (integrals over the span r from the root, radius R_h + r from the
rotor axis; tip-normalised shapes phi):
- blade: M = int m phi^2, K = int EI phi''^2 (flapwise EI for flap modes, edgewise for edge:
  no structural twist, the principal axes lie in and out of the pitched blade's chord plane),
  L = int m phi, S = int m (R_h + r) phi (the coupling to hub translation and rotation),
  centrifugal stiffening K_O = int N_O phi'^2 with N_O(r) = int_r^tip m (R_h + s) ds (ElastoDyn's
  KBFCent / FMomAbvNd per unit rotor speed squared; the spin softening Omega^2 M of the in-plane
  part is applied in the bond graph), gravity stiffening K_G = int N_G phi'^2 with N_G(r) =
  int_r^tip m ds per unit of gravity along the blade axis (outward). Cross-couplings of K_O and
  K_G between the two Ritz flap modes are left out (their size is in `notes`).
- tower: Ritz masses with the tower's own int m phi_i phi_j plus the rigid top: yaw bearing at
  the top, nacelle mass at its CM, hub mass at the apex and the blades' rigid-body remainder
  (blade inertia minus what the blade modes carry, summed over the rotor: azimuth-independent
  for three or more equally spaced blades); stiffness int EI phi_i'' phi_j'' less the gravity
  softening g int N(z) phi_i' phi_j' (N: weight above z, ElastoDyn's KTFAGrav) and the
  pendulum term of the top masses above the tower top.

Damping, as ElastoDyn interprets a deck's ratios (ElastoDyn.f90, SUBROUTINE Coeff): in the
polynomial basis C_IL = zeta_L K_IL / (pi f_L) with f_L the frequency of basis shape L alone,
without tip or tower-top mass and without gravity (FreqBF(..,1), FreqTFA(..,1)), so the tower's
1 % becomes about 0.35 % of the tower carrying its 350 t top (the OpenFAST still-air decays of
../shared/reference/openfast-nrel5mw: 0.35-0.55 %). Turbines not from a deck get the
windtwin reading of reduction.py instead: the ratio applied to the mode as it is (B = 2 zeta
sqrt(K M)). Each Ritz mode keeps the diagonal of the transformed damping matrix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from windtwin.errors import InputError
from windtwin.turbine.model import Turbine
from windtwin.turbine.reduction import GRAVITY, cantilever_modes, drivetrain_parameters

GRID_POINTS = 4001
BLADE_MODES = ("flap_1", "flap_2", "edge_1")
TOWER_MODES = ("fa_1", "fa_2", "ss_1", "ss_2")
DEFAULT_TOWER_MODES = ("fa_1", "fa_2", "ss_1")
AZIMUTH_INVARIANCE_TOLERANCE = 1e-9


@dataclass
class Shape:
    """A shape on a grid: value, slope and curvature (per m, per m^2)."""

    grid: np.ndarray
    value: np.ndarray
    slope: np.ndarray
    curvature: np.ndarray

    def combine(self, others: list["Shape"], weights) -> "Shape":
        parts = [self] + others
        w = np.asarray(weights, dtype=float)
        return Shape(self.grid, *(sum(wi * getattr(p, a) for wi, p in zip(w, parts))
                                  for a in ("value", "slope", "curvature")))

    def at(self, points) -> np.ndarray:
        return np.interp(np.asarray(points, dtype=float), self.grid, self.value)


@dataclass
class BladeMode:
    """One blade mode (tip-normalised): generalized mass M (kg), stiffness K (N/m), damping B
    (N s/m), centrifugal and gravity stiffening coefficients (K_O in kg, per (rad/s)^2; K_G in
    kg/m, per m/s^2 of gravity along the blade), first and second moments L (kg), S (kg m),
    its clamped non-rotating frequency and its shape."""

    name: str
    direction: str  # "flap" or "edge"
    mass: float
    stiffness: float
    damping: float
    centrifugal: float
    gravity: float
    first_moment: float
    second_moment: float
    frequency_hz: float
    shape: Shape


@dataclass
class TowerMode:
    """One tower Ritz mode normalised to 1 m at the top: generalized mass (kg, with the rigid
    rotor-nacelle), stiffness (N/m, with gravity), damping (N s/m), top rotation (rad per m),
    gravity force (N, from the top masses' overhang) and frequency."""

    name: str
    direction: str  # "fa" or "ss"
    mass: float
    stiffness: float
    damping: float
    top_rotation: float
    gravity_force: float
    frequency_hz: float
    shape: Shape


@dataclass
class ModalStructure:
    """Everything the modal bond graphs need, in SI units (see module docstring).

    geometry: apex (x downwind, z up) and nacelle CM from the tower top (m), tower height H,
    hub radius, shaft tilt and precone (rad, ElastoDyn signs). blade: rigid-body integrals
    m_b = int m, s_b = int m (R_h + r), j_b = int m (R_h + r)^2. spin_inertia: the rotor's
    rigid inertia about the shaft less what the edge modes carry (hub included).
    """

    turbine: str
    shapes_from: str  # "elastodyn" (deck polynomials) or "reference" (windtwin cantilever modes)
    damping_rule: str  # "elastodyn" or "modal"
    n_blades: int
    blade_modes: dict[str, BladeMode]
    tower_modes: dict[str, TowerMode]
    load_points: np.ndarray  # span from the blade root, m
    geometry: dict[str, float]
    blade: dict[str, float]
    top: dict[str, float]
    spin_inertia: float
    drivetrain: dict[str, float]
    gravity: float
    tower_base: dict[str, dict[str, float]] = field(default_factory=dict)
    tower_sections: dict = field(default_factory=dict)
    gravity_moment: tuple[float, float] = (0.0, 0.0)  # weights about the tower base (y, x), undeflected, N m
    notes: list[str] = field(default_factory=list)

    def frequencies(self) -> dict[str, float]:
        """Isolated frequencies (Hz): blade modes clamped and non-rotating, tower modes with the
        rotor-nacelle rigid (blades rigid)."""
        out = {f"blade_{k}": m.frequency_hz for k, m in self.blade_modes.items()}
        out.update({f"tower_{k}": m.frequency_hz for k, m in self.tower_modes.items()})
        return out

    def parameters(self) -> dict[str, float]:
        """Parameter values of the modal bond graphs, keyed by their symbol names."""
        p: dict[str, float] = {}
        for k, m in self.blade_modes.items():
            p.update({f"M_{k}": m.mass, f"K_{k}": m.stiffness, f"B_{k}": m.damping,
                      f"KO_{k}": m.centrifugal, f"KG_{k}": m.gravity, f"L_{k}": m.first_moment,
                      f"S_{k}": m.second_moment})
            for i, value in enumerate(m.shape.at(self.load_points), start=1):
                p[f"phi_{k}_{i}"] = float(value)
        for i, r in enumerate(self.load_points, start=1):
            p[f"r_{i}"] = float(self.geometry["hub_radius"] + r)
        for j, t in self.tower_modes.items():
            p.update({f"I_{j}": t.mass, f"K_{j}": t.stiffness, f"B_{j}": t.damping,
                      f"th_{j}": t.top_rotation, f"Qg_{j}": t.gravity_force})
        g = self.geometry
        p.update({"x_apex": g["x_apex"], "z_apex": g["z_apex"], "tilt": g["tilt"], "cone": g["cone"],
                  "r_hub": g["hub_radius"], "g": self.gravity, "J_rot": self.spin_inertia,
                  "J_hub": self.top["hub_inertia"], "m_hub": self.top["hub"],
                  "m_b": self.blade["m_b"], "s_b": self.blade["s_b"], "j_b": self.blade["j_b"]})
        p.update(self.drivetrain)
        for j, coef in self.tower_base.items():
            p.update({f"{name}_{j}": value for name, value in coef.items()})
        p.update({"H_tower": g["tower_height"], "Mg0_y": self.gravity_moment[0], "Mg0_x": self.gravity_moment[1]})
        return p


# ------------------------------------------------------------------------------------------
# shapes

def _grid(length: float, stations: np.ndarray) -> np.ndarray:
    return np.union1d(np.linspace(0.0, length, GRID_POINTS), np.clip(stations, 0.0, length))


def _cumulative(values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    out = np.zeros_like(values)
    out[1:] = np.cumsum(0.5 * (values[1:] + values[:-1]) * np.diff(grid))
    return out


def polynomial_shape(coefficients, grid: np.ndarray, length: float) -> Shape:
    """ElastoDyn's mode shape sum_p c_p x^p (p = 2..6, x = s / length) and its derivatives
    (ElastoDyn's SHP function)."""
    x = grid / length
    value, slope, curvature = (np.zeros_like(grid) for _ in range(3))
    for p, c in enumerate(coefficients, start=2):
        value += c * x**p
        slope += c * p * x ** (p - 1) / length
        curvature += c * p * (p - 1) * x ** (p - 2) / length**2
    return Shape(grid, value, slope, curvature)


def reference_shapes(station, mass, stiffness, grid: np.ndarray, count: int, tip_mass: float = 0.0) -> list[Shape]:
    """The first `count` cantilever modes of windtwin's reference model
    (reduction.cantilever_modes), each shape recovered from its inertia loads: curvature
    M(s) / EI(s), integrated twice, normalised to 1 at the free end."""
    ref = cantilever_modes(station, mass, stiffness, tip_mass=tip_mass, n_modes=count)
    arm = np.clip(ref.x[None, :] - grid[:, None], 0.0, None)
    ei = np.interp(grid, station, stiffness)
    shapes = []
    for mode in range(count):
        curvature = (arm @ (ref.omega[mode] ** 2 * ref.masses * ref.shapes[:, mode])) / ei
        slope = _cumulative(curvature, grid)
        value = _cumulative(slope, grid)
        scale = value[-1]
        shapes.append(Shape(grid, value / scale, slope / scale, curvature / scale))
    return shapes


def _ritz(basis: list[Shape], mass_matrix: np.ndarray, stiffness_matrix: np.ndarray, tip_index: int = -1):
    """Ritz vectors of K v = w^2 M v in the basis, each scaled to 1 at the tip, ascending."""
    values, vectors = linalg.eigh(stiffness_matrix, mass_matrix)
    if np.any(values <= 0):
        raise InputError("structure", "mode", "modes with positive stiffness (the tower buckles under its top)")
    tips = np.array([b.value[tip_index] for b in basis])
    vectors = vectors / (tips @ vectors)[None, :]
    return values, vectors


def _elastodyn_damping(ratios, stiffness_elastic: np.ndarray, mass_own: np.ndarray) -> np.ndarray:
    """ElastoDyn's damping matrix in its basis: C_IL = zeta_L K_IL / (pi f_L), f_L the basis
    shape's own frequency without tip/top mass and gravity (ElastoDyn.f90, Coeff)."""
    omega_own = np.sqrt(np.diag(stiffness_elastic) / np.diag(mass_own))
    return 2.0 * stiffness_elastic * (np.asarray(ratios) / omega_own)[None, :]


# ------------------------------------------------------------------------------------------
# blade

def _blade_modes(turbine: Turbine, from_deck: bool):
    bs = turbine.blade_structure
    length = float(bs.span[-1])
    grid = _grid(length, bs.span)
    m = np.interp(grid, bs.span, bs.mass)
    radius = turbine.hub_radius + grid
    n_centrifugal = _cumulative((m * radius)[::-1], -grid[::-1])[::-1]
    n_gravity = _cumulative(m[::-1], -grid[::-1])[::-1]
    ratio = lambda name: bs.mode_damping.get(name, bs.damping_ratio)  # noqa: E731
    modes, notes = {}, []
    for direction, names, stiffness in (("flap", ("flap_1", "flap_2"), bs.flap_stiffness),
                                        ("edge", ("edge_1",), bs.edge_stiffness)):
        ei = np.interp(grid, bs.span, stiffness)
        if from_deck:
            basis = [polynomial_shape(bs.mode_shapes[n], grid, length) for n in names]
        else:
            basis = reference_shapes(bs.span, bs.mass, stiffness, grid, len(names))
        integ = lambda f: np.trapezoid(f, grid)  # noqa: E731
        mass_m = np.array([[integ(m * a.value * b.value) for b in basis] for a in basis])
        stiff_m = np.array([[integ(ei * a.curvature * b.curvature) for b in basis] for a in basis])
        values, vectors = _ritz(basis, mass_m, stiff_m)
        if from_deck:
            damping_m = _elastodyn_damping([ratio(n) for n in names], stiff_m, mass_m)
        shapes = [basis[0].combine(basis[1:], vectors[:, k]) for k in range(len(names))]
        cross_o = cross_g = 0.0
        for k, (name, shape) in enumerate(zip(names, shapes)):
            M = float(vectors[:, k] @ mass_m @ vectors[:, k])
            K = float(vectors[:, k] @ stiff_m @ vectors[:, k])
            B = (float(vectors[:, k] @ damping_m @ vectors[:, k]) if from_deck
                 else 2.0 * ratio(name) * math.sqrt(K * M))
            modes[name] = BladeMode(
                name=name, direction=direction, mass=M, stiffness=K, damping=B,
                centrifugal=float(integ(n_centrifugal * shape.slope**2)),
                gravity=float(integ(n_gravity * shape.slope**2)),
                first_moment=float(integ(m * shape.value)), second_moment=float(integ(m * radius * shape.value)),
                frequency_hz=math.sqrt(values[k]) / (2 * math.pi), shape=shape)
        if len(shapes) == 2:
            a, b = shapes
            for label, n_axial in (("centrifugal", n_centrifugal), ("gravity", n_gravity)):
                c12 = integ(n_axial * a.slope * b.slope)
                rel = abs(c12) / math.sqrt(integ(n_axial * a.slope**2) * integ(n_axial * b.slope**2))
                cross_o, cross_g = (rel, cross_g) if label == "centrifugal" else (cross_o, rel)
            notes.append(f"blade flap_1-flap_2 stiffening cross terms left out: centrifugal {cross_o:.3f}, "
                         f"gravity {cross_g:.3f} of the geometric mean of the diagonal terms")
    rigid = {"m_b": float(np.trapezoid(m, grid)), "s_b": float(np.trapezoid(m * radius, grid)),
             "j_b": float(np.trapezoid(m * radius**2, grid))}
    return modes, rigid, grid, m, notes


# ------------------------------------------------------------------------------------------
# rotor-nacelle rigid body at the tower top

def rotor_frame(tilt: float, azimuth: float):
    """Unit vectors (fixed frame: x downwind, y left looking downwind, z up) of the shaft axis
    e_s (downwind along the shaft; ElastoDyn's ShftTilt < 0 lifts the upwind end), and for a
    blade at `azimuth` (0: up, positive about e_s) its axis e_r and its in-plane direction of
    motion e_t = e_s x e_r."""
    e_s = np.array([math.cos(tilt), 0.0, math.sin(tilt)])
    up = np.array([-math.sin(tilt), 0.0, math.cos(tilt)])
    side = np.cross(e_s, up)
    e_r = up * math.cos(azimuth) + side * math.sin(azimuth)
    return e_s, e_r, np.cross(e_s, e_r)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _point_jacobian(position: np.ndarray) -> np.ndarray:
    """Velocity of a point fixed to the nacelle at `position` (from the tower top) as a linear
    map of (v_top, omega): v = v_top + omega x p = [I, -[p]x] (v_top, omega)."""
    return np.hstack([np.eye(3), -_skew(position)])


def blade_base_rates(tilt: float, azimuth: float, apex: np.ndarray) -> np.ndarray:
    """The blade model's base rates (v_oop, v_ip, w_oop) as a 3x6 map of the tower top's
    (v_top, omega), for a blade at `azimuth`: hub velocity along e_s and e_t, and the rotation
    rate that moves blade points along e_s in proportion to their radius (-omega . e_t)."""
    e_s, _, e_t = rotor_frame(tilt, azimuth)
    hub = _point_jacobian(apex)
    return np.vstack([e_s @ hub, e_t @ hub, np.concatenate([np.zeros(3), -e_t])])


def _rigid_top(turbine: Turbine, blade_modes, rigid: dict, apex, azimuth: float = 0.0):
    """6x6 mass matrix of the rigid top in (v_top, omega): yaw bearing, nacelle (point at its
    CM), hub (point at the apex) and the blades' rigid-body remainder summed over the rotor
    (blade inertia less what the blade modes carry). A rigid blade moves with
    v_apex + r (omega x e_r), whose rotation part off the shaft axis is -r (omega . e_t) e_s;
    the rotation about the shaft axis is the rotor's spin (the spin junction carries it), so
    T = m_b |v_apex|^2 / 2 + s_b v_apex . w + j_b |w|^2 / 2 with w = -(omega . e_t) e_s."""
    apex_jac = _point_jacobian(apex)
    total = np.zeros((6, 6))
    for mass, position in ((turbine.yaw_bearing_mass, np.zeros(3)),
                           (turbine.nacelle_mass, np.asarray(turbine.nacelle_cm, dtype=float)),
                           (turbine.hub_mass, apex)):
        jac = _point_jacobian(position)
        total += mass * jac.T @ jac
    for b in range(turbine.n_blades):
        psi = azimuth + 2 * math.pi * b / turbine.n_blades
        e_s, _, e_t = rotor_frame(turbine.shaft_tilt, psi)
        turn = np.hstack([np.zeros((3, 3)), -np.outer(e_s, e_t)])  # omega -> -(omega . e_t) e_s
        total += (rigid["m_b"] * apex_jac.T @ apex_jac + rigid["s_b"] * (apex_jac.T @ turn + turn.T @ apex_jac)
                  + rigid["j_b"] * turn.T @ turn)
        base = blade_base_rates(turbine.shaft_tilt, psi, apex)
        for mode in blade_modes.values():
            gamma = _mode_base_vector(mode) @ base
            total -= mode.mass * np.outer(gamma, gamma)
    return total


def _mode_base_vector(mode: BladeMode) -> np.ndarray:
    """Gamma of a blade mode at pitch 0 on the base rates (v_oop, v_ip, w_oop): the absolute
    modal velocity is q' + Gamma . base (flap: along e_s; edge: along e_t, its spin part on the
    rotor's spin)."""
    if mode.direction == "flap":
        return np.array([mode.first_moment, 0.0, mode.second_moment]) / mode.mass
    return np.array([0.0, mode.first_moment, 0.0]) / mode.mass


# ------------------------------------------------------------------------------------------
# tower

def _tower_modes(turbine: Turbine, names, from_deck: bool, top_matrix: np.ndarray, top_masses, gravity: float):
    tw = turbine.tower
    height = float(tw.height[-1])
    grid = _grid(height, tw.height)
    m = np.interp(grid, tw.height, tw.mass)
    integ = lambda f: np.trapezoid(f, grid)  # noqa: E731
    top_total = sum(mass for mass, _ in top_masses)
    n_axial = _cumulative(m[::-1], -grid[::-1])[::-1] + top_total
    ratio = lambda name: tw.mode_damping.get(name, tw.damping_ratio)  # noqa: E731
    modes, sections = {}, {}
    for direction, stiffness in (("fa", tw.fa_stiffness),
                                 ("ss", tw.ss_stiffness if tw.ss_stiffness is not None else tw.fa_stiffness)):
        chosen = [n for n in names if n.startswith(direction)]
        if not chosen:
            continue
        ei = np.interp(grid, tw.height, stiffness)
        if from_deck:
            basis = [polynomial_shape(tw.mode_shapes[n], grid, height) for n in chosen]
        else:
            basis = reference_shapes(tw.height, tw.mass, stiffness, grid, len(chosen), tip_mass=top_total)
        motion = [_top_motion(direction, b) for b in basis]  # 6-vectors (v_top, omega)
        own = np.array([[integ(m * a.value * b.value) for b in basis] for a in basis])
        elastic = np.array([[integ(ei * a.curvature * b.curvature) for b in basis] for a in basis])
        softening = np.array([[gravity * integ(n_axial * a.slope * b.slope) for b in basis] for a in basis])
        rotation = np.array([mv[3:] for mv in motion])
        pendulum = gravity * sum(mass * pos[2] for mass, pos in top_masses) * (rotation @ rotation.T)
        mass_m = own + np.array([[ma @ top_matrix @ mb for mb in motion] for ma in motion])
        stiff_m = elastic - softening - pendulum
        values, vectors = _ritz(basis, mass_m, stiff_m)
        damping_m = (_elastodyn_damping([ratio(n) for n in chosen], elastic, own) if from_deck else None)
        force = np.array([gravity * sum(mass * (mv[4] * pos[0] - mv[3] * pos[1]) for mass, pos in top_masses)
                          for mv in motion])
        sections[direction] = {
            "names": list(chosen),
            "mass": vectors.T @ own @ vectors,  # the tower's own mass in the Ritz coordinates
            "stiffness": vectors.T @ (elastic - softening) @ vectors,  # without the top's pendulum
            "damping": (vectors.T @ damping_m @ vectors) if from_deck else None,
            "first": np.array([integ(m * basis[0].combine(basis[1:], vectors[:, k]).value) for k in range(len(chosen))]),
            "zfirst": np.array([integ(m * grid * basis[0].combine(basis[1:], vectors[:, k]).value)
                                for k in range(len(chosen))]),
        }
        for k, name in enumerate(chosen):
            v = vectors[:, k]
            M, K = float(v @ mass_m @ v), float(v @ stiff_m @ v)
            B = float(v @ damping_m @ v) if from_deck else 2.0 * ratio(name) * math.sqrt(K * M)
            shape = basis[0].combine(basis[1:], v)
            rot = float(shape.slope[-1]) if direction == "fa" else -float(shape.slope[-1])
            modes[name] = TowerMode(name=name, direction=direction, mass=M, stiffness=K, damping=B,
                                    top_rotation=rot, gravity_force=float(v @ force),
                                    frequency_hz=math.sqrt(values[k]) / (2 * math.pi), shape=shape)
    return modes, grid, m, sections


def _top_motion(direction: str, shape: Shape) -> np.ndarray:
    """(v_top, omega) of the tower top per unit modal velocity: fore-aft moves along x and
    rotates about +y by the slope; side-to-side moves along y and rotates about x by -slope."""
    u, th = shape.value[-1], shape.slope[-1]
    if direction == "fa":
        return np.array([u, 0.0, 0.0, 0.0, th, 0.0])
    return np.array([0.0, u, 0.0, -th, 0.0, 0.0])


def tower_mode_motion(mode: TowerMode) -> np.ndarray:
    """(v_top, omega) of the tower top per unit velocity of a tower Ritz mode."""
    if mode.direction == "fa":
        return np.array([1.0, 0.0, 0.0, 0.0, mode.top_rotation, 0.0])
    return np.array([0.0, 1.0, 0.0, mode.top_rotation, 0.0, 0.0])


# ------------------------------------------------------------------------------------------

def _hub_inertia(turbine: Turbine, blade_second_moment: float) -> float:
    """The hub's inertia about the shaft: the file's hub inertia, or, when the file gives the
    whole rotor's inertia, what the blades' integral int m (R_h + r)^2 leaves of it."""
    given = turbine.drivetrain.rotor_inertia
    if given <= 0:
        return float(turbine.drivetrain.hub_inertia)
    hub = given - turbine.n_blades * blade_second_moment
    if hub < 0:
        raise InputError("drivetrain.rotor_inertia", given, f"at least the blades' own "
                         f"{turbine.n_blades * blade_second_moment:.6g} kg m^2 about the shaft")
    return float(hub)


def default_load_points(turbine: Turbine) -> np.ndarray:
    """The aerodynamic stations (AeroDyn blade nodes) as span from the blade root (m)."""
    length = turbine.tip_radius - turbine.hub_radius
    return np.clip(np.asarray(turbine.blade_aero.r, dtype=float) - turbine.hub_radius, 0.0, length)


SHAPE_SOURCES = ("auto", "elastodyn", "reference")


def modal_structure(turbine: Turbine, load_points=None, tower_modes=DEFAULT_TOWER_MODES,
                    gravity: float = GRAVITY, shapes: str = "auto") -> ModalStructure:
    """Assumed-modes reduction of `turbine` (see module docstring). shapes: "auto" (the
    deck's ElastoDyn polynomials when given, else the reference modes), "elastodyn" or
    "reference"."""
    if shapes not in SHAPE_SOURCES:
        raise InputError("shapes", shapes, f"one of {', '.join(SHAPE_SOURCES)}")
    if isinstance(turbine.n_blades, bool) or turbine.n_blades < 3:
        raise InputError("n_blades", turbine.n_blades, "3 or more blades (the rotor's rigid remainder is then "
                         "independent of azimuth)")
    bad = [n for n in tower_modes if n not in TOWER_MODES]
    if bad or "fa_1" not in tower_modes or "ss_1" not in tower_modes or len(set(tower_modes)) != len(tower_modes):
        raise InputError("tower_modes", list(tower_modes), f"distinct names of {list(TOWER_MODES)} with fa_1 and ss_1")
    length = turbine.tip_radius - turbine.hub_radius
    points = default_load_points(turbine) if load_points is None else np.asarray(load_points, dtype=float)
    if points.ndim != 1 or points.size == 0 or np.any(points < 0) or np.any(points > length * (1 + 1e-9)):
        raise InputError("load_points", points.tolist() if points.size < 8 else f"{points.size} values",
                         f"span positions from 0 to the blade length {length} m")
    deck_blade = all(n in turbine.blade_structure.mode_shapes for n in BLADE_MODES)
    deck_tower = all(n in turbine.tower.mode_shapes for n in tower_modes)
    from_deck = deck_blade and deck_tower and shapes != "reference"
    if shapes == "elastodyn" and not from_deck:
        raise InputError("shapes", shapes, "a turbine with ElastoDyn mode shapes for "
                         f"{', '.join(BLADE_MODES + tuple(tower_modes))}")
    blade_modes, rigid, blade_grid, blade_m, notes = _blade_modes(turbine, from_deck)

    apex_height = turbine.apex_height if turbine.apex_height > 0 else turbine.hub_height - float(turbine.tower.height[-1])
    apex = np.array([turbine.overhang * math.cos(turbine.shaft_tilt), 0.0, apex_height])
    top_matrix = _rigid_top(turbine, blade_modes, rigid, apex)
    shifted = _rigid_top(turbine, blade_modes, rigid, apex, azimuth=0.37)
    if np.max(np.abs(top_matrix - shifted)) > AZIMUTH_INVARIANCE_TOLERANCE * np.max(np.abs(top_matrix)):
        raise InputError("n_blades", turbine.n_blades, "equally spaced identical blades (azimuth-invariant rotor)")
    # weights on the top: the blades' centre of mass lies on the shaft, upwind of the apex by
    # the precone (s_b sin(precone) / m_b); their rigid inertia is in top_matrix
    e_s = rotor_frame(turbine.shaft_tilt, 0.0)[0]
    blades_total = turbine.n_blades * rigid["m_b"]
    rotor_cm = apex + rigid["s_b"] / rigid["m_b"] * math.sin(turbine.precone) * e_s
    top_masses = [(turbine.yaw_bearing_mass, np.zeros(3)),
                  (turbine.nacelle_mass, np.asarray(turbine.nacelle_cm, dtype=float)),
                  (turbine.hub_mass, apex), (blades_total, rotor_cm)]
    towers, tower_grid, tower_m, sections = _tower_modes(turbine, tower_modes, from_deck, top_matrix, top_masses,
                                                         gravity)

    hub_inertia = _hub_inertia(turbine, rigid["j_b"])
    edge_share = sum(m.second_moment**2 / m.mass for m in blade_modes.values() if m.direction == "edge")
    spin = hub_inertia + turbine.n_blades * (rigid["j_b"] - edge_share)
    drivetrain = {k: v for k, v in drivetrain_parameters(turbine).items() if k != "J_ls"}
    notes.append("shapes: " + ("ElastoDyn polynomials of the deck" if from_deck else
                               "windtwin reference cantilever modes") + "; damping: " +
                 ("ElastoDyn's rule (ratio of each basis shape without top mass and gravity)" if from_deck
                  else "ratio of each mode as it is"))
    structure = ModalStructure(
        turbine=turbine.name, shapes_from="elastodyn" if from_deck else "reference",
        damping_rule="elastodyn" if from_deck else "modal", n_blades=turbine.n_blades,
        blade_modes=blade_modes, tower_modes=towers, load_points=points,
        geometry={"x_apex": float(apex[0]), "z_apex": float(apex[2]), "tilt": float(turbine.shaft_tilt),
                  "cone": float(turbine.precone), "hub_radius": float(turbine.hub_radius),
                  "tower_height": float(turbine.tower.height[-1]),
                  "nacelle_x": float(turbine.nacelle_cm[0]), "nacelle_z": float(turbine.nacelle_cm[2])},
        blade=rigid,
        top={"yaw_bearing": float(turbine.yaw_bearing_mass), "nacelle": float(turbine.nacelle_mass),
             "hub": float(turbine.hub_mass), "hub_inertia": float(hub_inertia)},
        spin_inertia=float(spin), drivetrain=drivetrain, gravity=float(gravity), notes=notes)
    structure.tower_base = _tower_base_coefficients(structure, tower_grid, tower_m, top_matrix, top_masses)
    structure.tower_sections = sections
    weights = [(mass, pos) for mass, pos in top_masses]
    structure.gravity_moment = (float(gravity * sum(mass * pos[0] for mass, pos in weights)),
                                float(-gravity * sum(mass * pos[1] for mass, pos in weights)))
    return structure


def _tower_base_coefficients(structure: ModalStructure, grid, m, top_matrix, top_masses):
    """Per tower mode: angular momentum about the tower base per unit modal velocity (hy, hx:
    about y and x) and the gravity moment about the base per unit modal displacement (gy, gx),
    both from the tower's own mass and the rigid top (the blade modes add theirs in the graph).
    A rigid rotation w about the base axis a moves a point at p by w a x p."""
    g = structure.gravity
    height = structure.geometry["tower_height"]
    out = {}
    for name, mode in structure.tower_modes.items():
        motion = tower_mode_motion(mode)
        along = 0 if mode.direction == "fa" else 1
        coef = {}
        for axis, label in ((np.array([0.0, 1.0, 0.0]), "y"), (np.array([1.0, 0.0, 0.0]), "x")):
            # rigid rotation about the base: tower sections move by w a x (0, 0, z)
            section = np.cross(axis, np.array([0.0, 0.0, 1.0]))[along]
            own = np.trapezoid(m * mode.shape.value * grid * section, grid)
            rigid_top = np.concatenate([np.cross(axis, np.array([0.0, 0.0, height])), axis])
            coef[f"h{label}"] = float(own + motion @ top_matrix @ rigid_top)
            # gravity moment about the base axis of the displaced weights:
            # (p x (-m g z_hat)) . a = -m g (z_hat x a) . p ; tower sections and the top masses
            lever = -g * np.cross(np.array([0.0, 0.0, 1.0]), axis)
            sections = lever[along] * np.trapezoid(m * mode.shape.value, grid)
            tops = sum(mass * lever @ (motion[:3] + np.cross(motion[3:], pos)) for mass, pos in top_masses)
            coef[f"g{label}"] = float(sections + tops)
        out[name] = coef
    return out
