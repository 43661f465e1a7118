"""Independent finite-element models for the structure tests (test helper, not windtwin code).

Euler-Bernoulli beams of Hermite cubic elements (Przemieniecki, Theory of Matrix Structural
Analysis, ch. 11: consistent mass, stiffness; consistent geometric stiffness N/(30 l) [...]
for an axial tension N), properties at element midpoints. Written from the beam equations
only; nothing here uses windtwin's mode shapes, Ritz reduction or bond graphs.

- `clamped_beam(...)`: a cantilever in one plane, optionally rotating (centrifugal tension
  Omega^2 int_r^L m (R_h + s) ds, and for an in-plane beam the spin softening -Omega^2 M),
  with gravity along its axis.
- `parked_turbine(turbine, ...)`: tower (fore-aft and side-to-side planes), a rigid top
  (yaw bearing, nacelle point mass at its CM, hub point mass at the apex with its spin
  inertia), three blades as beams bending out of and in the rotor plane, clamped to the hub,
  the rotor on a torsional spring K_ls to the nacelle (generator locked), gravity (tower and
  blade axial loads, the top bodies' pendulum). Root constraints by a transformation matrix.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg


def element(l, ei, mu, axial=0.0):
    k = ei / l**3 * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                               [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])
    m = mu * l / 420 * np.array([[156, 22 * l, 54, -13 * l], [22 * l, 4 * l * l, 13 * l, -3 * l * l],
                                  [54, 13 * l, 156, -22 * l], [-13 * l, -3 * l * l, -22 * l, 4 * l * l]])
    kg = axial / (30 * l) * np.array([[36, 3 * l, -36, 3 * l], [3 * l, 4 * l * l, -3 * l, -l * l],
                                       [-36, -3 * l, 36, -3 * l], [3 * l, -l * l, -3 * l, 4 * l * l]])
    return k + kg, m


def beam(station, mass, ei, n_el, axial=None):
    """Free-free stiffness and mass of a beam (dofs w_0, w'_0, w_1, ...); axial(x): tension."""
    length = station[-1]
    nodes = np.linspace(0.0, length, n_el + 1)
    ndof = 2 * (n_el + 1)
    K, M = np.zeros((ndof, ndof)), np.zeros((ndof, ndof))
    for e in range(n_el):
        l = nodes[e + 1] - nodes[e]
        mid = 0.5 * (nodes[e] + nodes[e + 1])
        n = axial(mid) if axial is not None else 0.0
        k, m = element(l, np.interp(mid, station, ei), np.interp(mid, station, mass), n)
        idx = slice(2 * e, 2 * e + 4)
        K[idx, idx] += k
        M[idx, idx] += m
    return K, M, nodes


def outboard(station, mass, weight=lambda s: 1.0):
    """x -> int_x^L mass(s) weight(s) ds (fine trapezoid)."""
    fine = np.linspace(0.0, station[-1], 4001)
    density = np.interp(fine, station, mass) * np.array([weight(s) for s in fine])
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(fine))])
    total = cumulative[-1]
    return lambda x: total - np.interp(x, fine, cumulative)


def blade_axial(turbine, omega=0.0, gravity_along=0.0):
    """Tension N(r) of a blade: centrifugal Omega^2 int m (R_h + s) + g_r int m."""
    bs = turbine.blade_structure
    cf = outboard(bs.span, bs.mass, lambda s: turbine.hub_radius + s)
    gr = outboard(bs.span, bs.mass)
    return lambda x: omega**2 * cf(x) + gravity_along * gr(x)


def clamped_beam(turbine, stiffness, n_el=60, omega=0.0, in_plane=False, gravity_along=0.0):
    """Frequencies (Hz) of a clamped blade bending in one plane (see module docstring)."""
    bs = turbine.blade_structure
    K, M, _ = beam(bs.span, bs.mass, stiffness, n_el, blade_axial(turbine, omega, gravity_along))
    if in_plane:
        K = K - omega**2 * _translation_mass(M)
    free = slice(2, None)
    values = linalg.eigh(K[free, free], M[free, free], eigvals_only=True)
    return np.sqrt(values) / (2 * math.pi)


def clamped_static(turbine, stiffness, loads, n_el=120, omega=0.0):
    """Static deflection (tip) and root bending moment of a clamped blade under point loads
    [(span, force)], and the root moment from the element's elastic end forces."""
    bs = turbine.blade_structure
    K, M, nodes = beam(bs.span, bs.mass, stiffness, n_el, blade_axial(turbine, omega))
    f = np.zeros(K.shape[0])
    for s, force in loads:
        e = min(int(s / nodes[-1] * n_el), n_el - 1)
        xi = (s - nodes[e]) / (nodes[e + 1] - nodes[e])
        l = nodes[e + 1] - nodes[e]
        shape = np.array([1 - 3 * xi**2 + 2 * xi**3, l * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3,
                          l * (-xi**2 + xi**3)])
        f[2 * e:2 * e + 4] += force * shape
    free = slice(2, None)
    u = np.zeros(K.shape[0])
    u[free] = np.linalg.solve(K[free, free], f[free])
    l0 = nodes[1] - nodes[0]
    k0, _ = element(l0, np.interp(0.5 * l0, bs.span, stiffness), 0.0)
    root_moment = -(k0 @ u[:4])[1]  # elastic end moment of the first element at the root
    return u[-2], root_moment


def _translation_mass(M):
    """The consistent mass for the spin softening (all dofs: displacements and slopes)."""
    return M


def _point_jacobian(p):
    """Velocity of a point fixed to the nacelle at p: v_top + theta x p, dofs (u(3), theta(3))."""
    skew = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    return np.hstack([np.eye(3), -skew])


def parked_turbine(turbine, azimuth=0.0, n_tower=40, n_blade=40, gravity=9.80665):
    """Natural frequencies (Hz) of the parked turbine (see module docstring)."""
    tw, bs = turbine.tower, turbine.blade_structure
    height = tw.height[-1]
    tilt = turbine.shaft_tilt
    apex_z = turbine.apex_height if turbine.apex_height > 0 else turbine.hub_height - height
    apex = np.array([turbine.overhang * math.cos(tilt), 0.0, apex_z])
    blade_mass = np.trapezoid(bs.mass, bs.span)
    top_weight = gravity * (turbine.yaw_bearing_mass + turbine.nacelle_mass + turbine.hub_mass
                            + turbine.n_blades * blade_mass)
    tower_axial_weight = outboard(tw.height, tw.mass)
    tension = lambda z: -(top_weight + gravity * tower_axial_weight(z))  # noqa: E731
    ss = tw.ss_stiffness if tw.ss_stiffness is not None else tw.fa_stiffness
    K_fa, M_fa, _ = beam(tw.height, tw.mass, tw.fa_stiffness, n_tower, tension)
    K_ss, M_ss, _ = beam(tw.height, tw.mass, ss, n_tower, tension)
    nt = K_fa.shape[0]
    # independent dofs: tower FA (w, w') without the base, tower SS, rotor spin, blade interiors
    blocks = {"fa": (0, nt - 2), "ss": (nt - 2, 2 * (nt - 2))}
    n_ind = 2 * (nt - 2) + 1
    spin = n_ind - 1
    blade_blocks = []
    nb = 2 * n_blade  # per plane: dofs without the root node
    for b in range(turbine.n_blades):
        blade_blocks.append((n_ind, n_ind + nb, n_ind + 2 * nb))
        n_ind += 2 * nb
    K = np.zeros((n_ind, n_ind))
    M = np.zeros((n_ind, n_ind))

    def put(Kb, Mb, T):
        nonlocal K, M
        K += T.T @ Kb @ T
        M += T.T @ Mb @ T

    # tower: its dof map (clamped base) into the independent dofs
    for name, Kt, Mt in (("fa", K_fa, M_fa), ("ss", K_ss, M_ss)):
        T = np.zeros((nt, n_ind))
        a, _ = blocks[name]
        T[2:, a:a + nt - 2] = np.eye(nt - 2)
        put(Kt, Mt, T)
    # tower top (u(3), theta(3)) from the top node dofs: FA w -> x, w' -> theta_y; SS w -> y, w' -> -theta_x
    top = np.zeros((6, n_ind))
    top[0, blocks["fa"][1] - 2] = 1.0
    top[4, blocks["fa"][1] - 1] = 1.0
    top[1, blocks["ss"][1] - 2] = 1.0
    top[3, blocks["ss"][1] - 1] = -1.0
    e_s = np.array([math.cos(tilt), 0.0, math.sin(tilt)])
    up = np.array([-math.sin(tilt), 0.0, math.cos(tilt)])
    side = np.cross(e_s, up)
    # point masses on the top and their gravity pendulum (-g m z |theta|^2 / 2)
    rotation = top[3:5, :]
    for mass, p in ((turbine.yaw_bearing_mass, np.zeros(3)), (turbine.nacelle_mass, np.array(turbine.nacelle_cm)),
                    (turbine.hub_mass, apex)):
        J = _point_jacobian(p) @ top
        M += mass * J.T @ J
        K -= gravity * mass * p[2] * rotation.T @ rotation
    # hub spin inertia on the absolute spin (rotor dof + nacelle rotation about e_s)
    spin_abs = e_s @ top[3:, :]
    spin_abs[spin] += 1.0
    M += turbine.drivetrain.hub_inertia * np.outer(spin_abs, spin_abs)
    K[spin, spin] += turbine.drivetrain.shaft_stiffness
    # blades
    for b, (a0, a1, a2) in enumerate(blade_blocks):
        psi = azimuth + 2 * math.pi * b / turbine.n_blades
        e_r = up * math.cos(psi) + side * math.sin(psi)
        e_t = np.cross(e_s, e_r)
        g_r = -gravity * e_r[2]
        axial = blade_axial(turbine, 0.0, g_r)
        root = turbine.hub_radius
        # root of the beam at the root point apex + R_h e_r; the beam coordinate r runs from it
        p_root = apex + root * e_r
        J_root = _point_jacobian(p_root) @ top
        theta = top[3:, :]
        for plane, stiffness, unit, lo, slope_of in (
                ("oop", bs.flap_stiffness, e_s, a0, -(e_t @ theta)),
                ("ip", bs.edge_stiffness, e_t, a1, e_s @ theta)):
            Kb, Mb, _ = beam(bs.span, bs.mass, stiffness, n_blade, axial)
            T = np.zeros((Kb.shape[0], n_ind))
            T[0] = unit @ J_root
            T[1] = slope_of
            if plane == "ip":
                T[0, spin] += root
                T[1, spin] += 1.0
            T[2:, lo:lo + nb] = np.eye(nb)
            put(Kb, Mb, T)
        # the blade's radial (axial) rigid motion with the hub, and its pendulum
        radial = e_r @ _point_jacobian(apex) @ top
        M += blade_mass * np.outer(radial, radial)
        first_root = np.trapezoid(bs.mass * (root + bs.span), bs.span)
        K -= gravity * (blade_mass * apex[2] + first_root * e_r[2]) * rotation.T @ rotation
    values = linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(values, 0.0, None)) / (2 * math.pi)
