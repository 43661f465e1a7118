"""Reduction of a Turbine's distributed properties to the twin's lumped parameters.

`reduce(turbine, n_elements=3) -> Reduced` gives the parameter dicts of the bond-graph
sub-models, keyed as in docs/design.md (blade `I{i}`, `C{i}`, `R{i}`; drivetrain `J_ls` ...
`B_g`; tower `I_t`, `C_t`, `R_t`, `m_1`, `m_2`), with SI float values, and the reduced and
reference natural frequencies.

Reference model (`cantilever_modes`): the continuous cantilever (Euler-Bernoulli, properties
linear between stations, as ElastoDyn interpolates them) discretised into many lumped masses
whose flexibility matrix is integrated exactly from 1/EI by the unit-load (Maxwell-Mohr)
formula d_ij = int_0^min(xi,xj) (xi - s)(xj - s) / EI(s) ds (e.g. Clough and Penzien,
Dynamics of Structures, 2nd ed., ch. 11, flexibility formulation). Eigenvalues of M^1/2 D M^1/2
give 1/omega^2. With 240 masses the first frequency converges to better than 0.1 %.

Blade (flapwise, root clamped to the hub): the blade is cut into `n_elements` segments of
equal length; element i carries the segment's mass at the segment's centre of mass, so the
total blade mass is kept. The chain springs are chosen so that the reference first flap mode
phi is an exact mode of the chain (Stodola's inertia-load idea: the spring k between
elements k-1 and k carries the inertia load S_k = omega_1^2 sum_{j>=k} m_j phi_j of the outer
elements and stretches by phi_k - phi_{k-1}), hence
    C_k = (phi_k - phi_{k-1}) / (omega_1^2 sum_{j>=k} m_j phi_j),  phi_0 = 0 (root).
The chain's first frequency then equals the reference first flap frequency and its mode shape
equals the reference shape at the element positions; phi has no sign change, so by the
oscillation theorem for a spring-mass chain it is the chain's lowest mode. Dampers are
stiffness-proportional (Rayleigh, Chopra, Dynamics of Structures, 4th ed., sec. 11.4):
R_k = beta / C_k with beta = 2 zeta_1 / omega_1, which gives the first mode damping ratio
zeta_1 of the turbine file exactly.

Tower (first fore-aft mode, base clamped): the reference model with the tower-top mass of
nacelle, hub and yaw bearing (not the blades: they are the blade model's masses and act on the
tower through the root force) gives omega_t and the mode shape phi normalised to 1 at the top.
Rayleigh-Ritz with that shape: I_t = int m phi^2 dh + M_top (modal mass), K_t = omega_t^2 I_t,
C_t = 1 / K_t, R_t = 2 zeta_t sqrt(K_t I_t). With phi(top) = 1 the modal coordinate is the
tower-top deflection, so the transformer moduli are m_1 = m_2 = 1 (top force -> modal force,
modal velocity -> top velocity). Gravity softening of the tower by its own weight and the
whole rotor-nacelle weight is included (lumped geometric stiffness, see cantilever_modes). The
frequency with the full rotor mass added at the top is reported for comparison with the
published 0.324 Hz of the NREL 5-MW (Jonkman et al. 2009, NREL/TP-500-38060, Table 9-1);
the rotary inertia of rotor and nacelle about the tower top is not modelled.

Drivetrain: J_ls is the rotor inertia about the shaft (hub + blades, sum of m (r cos
precone)^2 dr, as ElastoDyn computes it); K_ls, B_ls are the deck's DTTorSpr, DTTorDmp
(LSS-equivalent); n_g the gearbox ratio; J_g the generator inertia on the HSS. The paper's
gear-wheel inertias J_G1 (LSS) and J_G2 (HSS) and the HSS shaft spring K_hs are taken from the
file when given; otherwise 1 % of the generator inertia is moved into each wheel (J_G1 = 0.01
n_g^2 J_g on the LSS, J_G2 = 0.01 J_g on the HSS, J_g reduced by 2 % so the total inertia is
unchanged) and K_hs = 100 K_ls / n_g^2 (1 % of the LSS compliance), B_hs = K_hs B_ls / K_ls.
B_r, R_g, B_g come from the file (0 by default: the deck gives none).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from windtwin.errors import InputError
from windtwin.turbine.model import Turbine

REFERENCE_MASSES = 240
GRAVITY = 9.80665  # m/s^2, standard gravity (the NREL 5-MW deck's Gravity)
_QUADRATURE_POINTS = 4000
SMALL_GEAR_FRACTION = 0.01
HSS_STIFFNESS_FACTOR = 100.0


@dataclass
class Reduced:
    """Lumped parameters of one turbine (SI floats) and the frequencies behind them.

    blade_nodes: span (m from the blade root) of each lumped blade element's mass;
    blade_edges: the n_elements + 1 segment boundaries (m from the root) whose distributed
    loads belong to each element. frequencies: {name: {"reduced_hz", "reference_hz"
    [, "published_hz"]}}.
    """

    turbine: str
    n_elements: int
    blade: dict[str, float]
    drivetrain: dict[str, float]
    tower: dict[str, float]
    frequencies: dict[str, dict[str, float]]
    blade_nodes: list[float] = field(default_factory=list)
    blade_edges: list[float] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {
            "turbine": self.turbine,
            "n_elements": self.n_elements,
            "blade": self.blade,
            "drivetrain": self.drivetrain,
            "tower": self.tower,
            "frequencies": self.frequencies,
            "blade_nodes": self.blade_nodes,
            "blade_edges": self.blade_edges,
            "notes": self.notes,
        }


@dataclass
class CantileverModes:
    """Reference modes of a clamped-free beam: node positions x (m), lumped masses (kg),
    omega (rad/s, ascending) and mode shapes (columns, normalised to 1 at the free end
    position of the largest x), plus the flexibility evaluator for shapes between nodes."""

    x: np.ndarray
    masses: np.ndarray
    omega: np.ndarray
    shapes: np.ndarray
    _s: np.ndarray
    _w_over_ei: np.ndarray

    def flexibility(self, xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
        """Deflection at xa due to unit loads at xb (m/N): unit-load integral over 1/EI."""
        la = np.clip(xa[:, None] - self._s[None, :], 0.0, None)
        lb = np.clip(xb[:, None] - self._s[None, :], 0.0, None)
        return (la * self._w_over_ei) @ lb.T

    def shape_at(self, points: np.ndarray, mode: int = 0) -> np.ndarray:
        """Mode shape at arbitrary positions: static deflection under the mode's inertia
        loads omega^2 m_j phi_j (exact for this lumped model)."""
        load = self.omega[mode] ** 2 * self.masses * self.shapes[:, mode]
        return self.flexibility(np.asarray(points, dtype=float), self.x) @ load


def cantilever_modes(station: np.ndarray, mass: np.ndarray, stiffness: np.ndarray,
                     tip_mass: float = 0.0, n_masses: int = REFERENCE_MASSES,
                     n_modes: int = 3, gravity: float = 0.0, top_weight: float = 0.0
                     ) -> CantileverModes:
    """Fine lumped-mass flexibility model of a cantilever (clamped at station[0] = 0).

    With `gravity` > 0 the beam stands upright and carries `top_weight` (N) at its free end
    plus its own weight: the axial compression N(h) softens it through the lumped geometric
    (P-delta) stiffness of each segment between nodes, N/l [[1, -1], [-1, 1]] (Clough and
    Penzien, ch. 10, linearized geometric stiffness), subtracted from the inverse of the
    flexibility matrix. ElastoDyn includes the same gravity softening in its tower modes
    (Jonkman and Buhl 2005, FAST User's Guide).
    """
    station = np.asarray(station, dtype=float)
    length = station[-1]
    edges = np.linspace(0.0, length, n_masses + 1)
    # segment masses by fine trapezoid integration of the piecewise-linear density
    fine = np.union1d(np.linspace(0.0, length, 20 * n_masses + 1), station)  # exact for linear
    density = np.interp(fine, station, mass)
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(fine))])
    segment_mass = np.diff(np.interp(edges, fine, cumulative))
    x = 0.5 * (edges[1:] + edges[:-1])
    masses = segment_mass.copy()
    with_tip = tip_mass > 0 or gravity > 0
    if with_tip:
        x = np.append(x, length)
        masses = np.append(masses, max(tip_mass, 1e-9 * cumulative[-1]))
    s = np.linspace(0.0, length, _QUADRATURE_POINTS + 1)
    weights = np.full_like(s, length / _QUADRATURE_POINTS)
    weights[[0, -1]] *= 0.5
    w_over_ei = weights / np.interp(s, station, stiffness)
    modes = CantileverModes(x, masses, np.empty(0), np.empty((0, 0)), s, w_over_ei)
    flex = modes.flexibility(x, x)
    if gravity > 0:
        k_matrix = linalg.inv(flex)
        k_matrix = 0.5 * (k_matrix + k_matrix.T)
        lower = np.concatenate([[0.0], x[:-1]])
        middle = 0.5 * (lower + x)
        mass_above = cumulative[-1] - np.interp(middle, fine, cumulative)
        axial = top_weight + gravity * mass_above
        k_seg = axial / (x - lower)
        for i, k in enumerate(k_seg):
            k_matrix[i, i] -= k
            if i > 0:
                k_matrix[i - 1, i - 1] -= k
                k_matrix[i, i - 1] += k
                k_matrix[i - 1, i] += k
        values, vectors = linalg.eigh(k_matrix, np.diag(masses))
        order = np.argsort(values)[:n_modes]
        if values[order[0]] <= 0:
            raise InputError("tower", "weight", "a tower that stands under its own and the top weight (buckles)")
        omega = np.sqrt(values[order])
        shapes = vectors[:, order]
    else:
        root_m = np.sqrt(masses)
        sym = root_m[:, None] * flex * root_m[None, :]
        values, vectors = linalg.eigh(sym)
        order = np.argsort(values)[::-1][:n_modes]
        omega = 1.0 / np.sqrt(values[order])
        shapes = vectors[:, order] / root_m[:, None]
    modes.omega, modes.shapes = omega, shapes / shapes[-1, :]
    if not with_tip:
        # normalise each shape to 1 at the free end (the tip), evaluated exactly
        tip = np.array([modes.shape_at(np.array([length]), k)[0] for k in range(len(omega))])
        modes.shapes = modes.shapes / tip
    return modes


def chain_frequencies(masses: np.ndarray, compliances: np.ndarray, ground_mass: float | None = None
                      ) -> np.ndarray:
    """Natural frequencies (Hz) of a spring-mass chain clamped at element 0 (spring i joins
    mass i to mass i-1)."""
    n = len(masses)
    k = 1.0 / np.asarray(compliances, dtype=float)
    stiffness = np.zeros((n, n))
    for i in range(n):
        stiffness[i, i] += k[i]
        if i > 0:
            stiffness[i - 1, i - 1] += k[i]
            stiffness[i, i - 1] -= k[i]
            stiffness[i - 1, i] -= k[i]
    values = linalg.eigh(stiffness, np.diag(masses), eigvals_only=True)
    return np.sqrt(np.clip(values, 0.0, None)) / (2 * math.pi)


def blade_mass(turbine: Turbine) -> float:
    bs = turbine.blade_structure
    return float(np.trapezoid(bs.mass, bs.span))


def rotor_inertia(turbine: Turbine) -> float:
    """Hub + blades about the shaft: J_hub + N int m (r cos precone)^2 dr (ElastoDyn)."""
    if turbine.drivetrain.rotor_inertia > 0:
        return float(turbine.drivetrain.rotor_inertia)
    bs = turbine.blade_structure
    r = (turbine.hub_radius + bs.span) * math.cos(turbine.precone)
    return float(turbine.drivetrain.hub_inertia + turbine.n_blades * np.trapezoid(bs.mass * r**2, bs.span))


def tower_top_mass(turbine: Turbine) -> float:
    """Mass carried by the tower model's top: nacelle + hub + yaw bearing (no blades)."""
    return float(turbine.nacelle_mass + turbine.hub_mass + turbine.yaw_bearing_mass)


def blade_elements(turbine: Turbine, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(masses kg, nodes, edges) of the n lumped blade elements: equal-length segments of the
    blade (edges, m from the root), each segment's mass (the mass per length integrated) at the
    segment's centre of mass (nodes, m from the root). Cheap: no eigenvalue problem."""
    bs = turbine.blade_structure
    length = float(bs.span[-1])
    edges = np.linspace(0.0, length, n + 1)
    fine = np.union1d(np.linspace(0.0, length, 200 * n + 1), bs.span)  # exact for linear
    density = np.interp(fine, bs.span, bs.mass)
    masses = np.empty(n)
    nodes = np.empty(n)
    for i in range(n):
        inside = (fine >= edges[i] - 1e-12) & (fine <= edges[i + 1] + 1e-12)
        masses[i] = np.trapezoid(density[inside], fine[inside])
        nodes[i] = np.trapezoid(density[inside] * fine[inside], fine[inside]) / masses[i]
    return masses, nodes, edges


def _reduce_blade(turbine: Turbine, n: int):
    bs = turbine.blade_structure
    ref = cantilever_modes(bs.span, bs.mass, bs.flap_stiffness)
    omega1 = ref.omega[0]
    masses, nodes, edges = blade_elements(turbine, n)
    phi = ref.shape_at(nodes, 0)
    phi_prev = np.concatenate([[0.0], phi[:-1]])
    outer_load = omega1**2 * np.cumsum((masses * phi)[::-1])[::-1]
    compliances = (phi - phi_prev) / outer_load
    if np.any(compliances <= 0):
        raise InputError("blade_structure", "first flap mode", "a mode shape increasing from root to tip")
    beta = 2.0 * bs.damping_ratio / omega1
    params: dict[str, float] = {}
    for i in range(n):
        params[f"I{i + 1}"] = float(masses[i])
        params[f"C{i + 1}"] = float(compliances[i])
        params[f"R{i + 1}"] = float(beta / compliances[i])
    reduced_hz = chain_frequencies(masses, compliances)
    frequencies = {"blade_flap_1": {"reduced_hz": float(reduced_hz[0]),
                                    "reference_hz": float(omega1 / (2 * math.pi))}}
    if n >= 2:
        frequencies["blade_flap_2"] = {"reduced_hz": float(reduced_hz[1]),
                                       "reference_hz": float(ref.omega[1] / (2 * math.pi))}
    return params, frequencies, nodes, edges


def _reduce_tower(turbine: Turbine, gravity: float):
    tw = turbine.tower
    top = tower_top_mass(turbine)
    blades = turbine.n_blades * blade_mass(turbine)
    weight = gravity * (top + blades)  # the tower carries the whole rotor's weight
    ref = cantilever_modes(tw.height, tw.mass, tw.fa_stiffness, tip_mass=top, gravity=gravity,
                           top_weight=weight)
    omega = ref.omega[0]
    phi = ref.shapes[:, 0]
    modal_mass = float(np.sum(ref.masses * phi**2))  # includes the top mass (phi = 1 there)
    stiffness = omega**2 * modal_mass
    params = {
        "I_t": modal_mass,
        "C_t": float(1.0 / stiffness),
        "R_t": float(2.0 * tw.damping_ratio * math.sqrt(stiffness * modal_mass)),
        "m_1": 1.0,
        "m_2": 1.0,
    }
    full = cantilever_modes(tw.height, tw.mass, tw.fa_stiffness, tip_mass=top + blades, n_modes=1,
                            gravity=gravity, top_weight=weight)
    frequencies = {
        "tower_fa_1": {"reduced_hz": float(math.sqrt(stiffness / modal_mass) / (2 * math.pi)),
                       "reference_hz": float(omega / (2 * math.pi))},
        "tower_fa_1_full_rotor": {
            "reduced_hz": float(math.sqrt(stiffness / (modal_mass + blades)) / (2 * math.pi)),
            "reference_hz": float(full.omega[0] / (2 * math.pi))},
    }
    return params, frequencies


def _reduce_drivetrain(turbine: Turbine):
    dt = turbine.drivetrain
    n_g = dt.gearbox_ratio
    j_rotor = rotor_inertia(turbine)
    j_gen = dt.generator_inertia
    notes = []
    j_g1, j_g2 = dt.gearbox_inertia_lss, dt.gearbox_inertia_hss
    if j_g1 <= 0 or j_g2 <= 0:
        j_g1 = SMALL_GEAR_FRACTION * n_g**2 * j_gen if j_g1 <= 0 else j_g1
        j_g2 = SMALL_GEAR_FRACTION * j_gen if j_g2 <= 0 else j_g2
        j_gen = j_gen - j_g2 - j_g1 / n_g**2
        notes.append("J_G1, J_G2 not given: 1 % of the generator inertia moved into each gear wheel")
    k_hs, b_hs = dt.hss_stiffness, dt.hss_damping
    if k_hs <= 0:
        k_hs = HSS_STIFFNESS_FACTOR * dt.shaft_stiffness / n_g**2
        b_hs = k_hs * dt.shaft_damping / dt.shaft_stiffness
        notes.append("K_hs not given: 100 K_ls / n_g^2 (1 % of the shaft compliance), B_hs stiffness-proportional")
    params = {
        "J_ls": j_rotor, "B_r": float(dt.rotor_damping), "K_ls": float(dt.shaft_stiffness),
        "B_ls": float(dt.shaft_damping), "J_G1": float(j_g1), "n_g": float(n_g), "J_G2": float(j_g2),
        "R_g": float(dt.gearbox_damping), "K_hs": float(k_hs), "B_hs": float(b_hs),
        "J_g": float(j_gen), "B_g": float(dt.generator_damping),
    }
    # free-free torsion, everything referred to the LSS: J_ls -K_ls- (J_G1 + n^2 J_G2) -n^2 K_hs- n^2 J_g
    inertia = np.diag([j_rotor, j_g1 + n_g**2 * j_g2, n_g**2 * j_gen])
    k1, k2 = dt.shaft_stiffness, n_g**2 * k_hs
    stiffness = np.array([[k1, -k1, 0.0], [-k1, k1 + k2, -k2], [0.0, -k2, k2]])
    values = np.sort(linalg.eigh(stiffness, inertia, eigvals_only=True))
    reduced = math.sqrt(values[1]) / (2 * math.pi)
    reference = math.sqrt(dt.shaft_stiffness * (1 / j_rotor + 1 / (n_g**2 * dt.generator_inertia))) / (2 * math.pi)
    return params, {"drivetrain_torsion_1": {"reduced_hz": reduced, "reference_hz": reference}}, notes


def drivetrain_parameters(turbine: Turbine) -> dict[str, float]:
    """The drivetrain's lumped parameters (J_ls ... B_g), as `reduce` gives them."""
    return _reduce_drivetrain(turbine)[0]


def reduce(turbine: Turbine, n_elements: int = 3, gravity: float = GRAVITY) -> Reduced:
    """Lumped parameters of `turbine` with `n_elements` flapwise elements per blade.

    `gravity` (m/s^2) softens the tower (its weight and the rotor-nacelle weight); 0 turns
    that off."""
    if isinstance(n_elements, bool) or not isinstance(n_elements, int) or not 1 <= n_elements <= 50:
        raise InputError("n_elements", n_elements, "an integer from 1 to 50")
    blade, frequencies, nodes, edges = _reduce_blade(turbine, n_elements)
    if not isinstance(gravity, (int, float)) or not 0 <= gravity < 100:
        raise InputError("gravity", gravity, "an acceleration from 0 to 100 m/s^2")
    tower, tower_freq = _reduce_tower(turbine, float(gravity))
    drivetrain, dt_freq, notes = _reduce_drivetrain(turbine)
    frequencies.update(tower_freq)
    frequencies.update(dt_freq)
    for name, value in turbine.published_frequencies.items():
        if name in frequencies:
            frequencies[name]["published_hz"] = float(value)
    return Reduced(turbine=turbine.name, n_elements=n_elements, blade=blade, drivetrain=drivetrain,
                   tower=tower, frequencies=frequencies, blade_nodes=[float(v) for v in nodes],
                   blade_edges=[float(v) for v in edges], notes=notes)
