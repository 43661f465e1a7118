"""ElastoDyn-like blade of assumed modes as a bond graph: first and second flap, first edge.

Each mode k has a generalized coordinate q_k, the tip deflection of its tip-normalised shape
phi_k along its direction (flap: normal to the chord, edge: along it). Seen in the rotor's
frame (e_s along the shaft downwind, e_t in the rotor plane in the direction of rotation;
windtwin.turbine.modes.rotor_frame), the pitch angle theta turns the directions:
flap d = (cos theta, sin theta), edge d = (-sin theta, cos theta) in (e_s, e_t).

The blade's root moves with the hub: four base rates (the root ports) v_root_oop, v_root_ip
(hub velocity along e_s and e_t), w_root_oop (the rotation rate that moves blade points along
e_s in proportion to their radius r from the rotor axis) and w_root_ip (the hub's spin rate).
A blade point at radius r then moves with v_base(r) + sum_k phi_k(r) d_k q_k'.

Kinetic energy T = 1/2 int m |v|^2 dr holds the cross terms L_k = int m phi_k and
S_k = int m r phi_k between base and modes. Written with the absolute modal velocity
w_k = q_k' + Gamma_k . V (Gamma_k = d_k (L_k, S_k) / M_k on (v, w) in and out of plane),

    T = sum_k M_k w_k^2 / 2  +  (rigid remainder, a function of the base rates only),

so each mode is: a 1-junction "abs_k" (flow w_k) with I M_k; a 0-junction "mode_k" where
w_k = q_k' + Gamma_k . V (TFs Gamma_k to the root junctions, which receive the modal force
Gamma_k e_k); a 1-junction "def_k" (flow q_k') with the modal stiffness C K_k and damper R B_k.
The rigid remainder belongs to the hub's inertia (the assembled turbine gives it to the tower
and rotor; alone, the blade's root is a prescribed motion and the remainder's inertia force
is not part of the root outputs).

Modal stiffness (a modulated C, windtwin.bondgraph.elements.MC):
    K_k + Omega^2 (KO_k - d_ip^2 M_k) + g_r KG_k
with the centrifugal stiffening KO_k and the spin softening of the in-plane part (Southwell;
Hansen, Aerodynamics of Wind Turbines, 3rd ed., ch. 11), and the gravity along the blade
axis g_r = -g cos(tilt) cos(psi) (psi: this blade's azimuth, 0 up).

Loads: at each load point i (span r_i, the aerodynamic element positions) a 0-junction for
each direction joins the element force Se Foop{i} / Fip{i} (along e_s / e_t, N) to the modes
(TF phi_k(r_i) d_k) and to the root (directly, and through TF r_i for the rotation rates);
its flow is the point's absolute velocity (outputs voop{i}, vip{i}). Body loads as
modulated efforts on def_k: gravity L_k (d_oop g_oop + d_ip g_ip) with g_oop = -g sin(tilt),
g_ip = g cos(tilt) sin(psi); the centrifugal load of the precone -Omega^2 sin(cone) cos(cone)
S_k d_oop.

Outputs (OpenFAST names where they exist, ElastoDyn's OutListParameters):
    voop{i}, vip{i}   velocity of load point i along e_s, e_t (m/s)
    OoPDefl, IPDefl   tip deflection out of plane (along e_s) and in plane (along yc, i.e.
                      against the direction of rotation), from the mode shapes
    RootFxc, RootFyc  root shear force along xc (= e_s) and yc (= -e_t) (N)
    RootMyc, RootMxc  root bending moment out of plane (about yc) and in plane (about xc) (N m)
The root loads are the loads the blade puts on the hub: element forces, the blade's weight,
the precone's centrifugal load and the modal inertia forces, less the relief of the
centrifugal and axial gravity forces acting on the deflected blade.

With modulated=True psi, pitch and Omega are signals (inputs, named by the arguments);
with False they are parameters (a frozen azimuth, pitch and speed: a linear graph).
States: p_M_<mode>, q_K_<mode> per mode.
"""

from __future__ import annotations

import sympy as sp

from windtwin.bondgraph import MTF, BondGraph, I, MC, MSe, One, R, Se, Sf, Zero
from windtwin.errors import InputError

BLADE_MODES = ("flap_1", "flap_2", "edge_1")
ROOT_PORTS = ("v_root_oop", "v_root_ip", "w_root_oop", "w_root_ip")


def check_points(n_points) -> int:
    if isinstance(n_points, bool) or not isinstance(n_points, int) or n_points < 1:
        raise InputError("n_points", n_points, "an integer >= 1 (load points along the blade)")
    return n_points


def mode_direction(mode: str, pitch) -> tuple:
    """(out-of-plane, in-plane) components of a mode's direction at pitch angle `pitch`."""
    if mode.startswith("flap"):
        return sp.cos(pitch), sp.sin(pitch)
    if mode.startswith("edge"):
        return -sp.sin(pitch), sp.cos(pitch)
    raise InputError("mode", mode, f"one of {', '.join(BLADE_MODES)}")


def blade_gravity(psi, g, tilt) -> tuple:
    """Gravity per unit mass along e_s, e_t and the blade axis e_r at azimuth psi."""
    return -g * sp.sin(tilt), g * sp.cos(tilt) * sp.sin(psi), -g * sp.cos(tilt) * sp.cos(psi)


def modal_blade_graph(n_points: int = 3, modes=BLADE_MODES, modulated: bool = True, azimuth: str = "psi",
                      pitch: str = "pitch", rotor_speed: str = "Omega", own_outputs: bool = True) -> BondGraph:
    """Bond graph of one blade of assumed modes (see module docstring). own_outputs=False
    keeps only the point velocities: the assembly writes the tip and root outputs (the root
    loads with the rigid remainder's inertia)."""
    n = check_points(n_points)
    modes = tuple(modes)
    if not modes or len(set(modes)) != len(modes) or any(m not in BLADE_MODES for m in modes):
        raise InputError("modes", list(modes), f"distinct names of {list(BLADE_MODES)}")
    psi, theta, omega = sp.Symbol(azimuth), sp.Symbol(pitch), sp.Symbol(rotor_speed)
    signals = (azimuth, pitch, rotor_speed) if modulated else ()
    g, tilt, cone, r_hub = sp.symbols("g tilt cone r_hub")
    g_oop, g_ip, g_r = blade_gravity(psi, g, tilt)
    bg = BondGraph("modal_blade")

    root = {}
    for port in ROOT_PORTS:
        source = bg.add(Sf(port))
        junction = bg.add(One(f"root_{port}"))
        bg.connect(source, junction)
        bg.expose(source, port)
        root[port] = junction

    def feed(part_from, junction_to, modulus, name):
        """Flow modulus * (flow of junction_to) into part_from's sum; effort modulus * e back."""
        tf = bg.add(MTF(name, modulus, [s for s in signals if sp.Symbol(s) in sp.sympify(modulus).free_symbols]))
        bg.connect(part_from, tf.port(1))
        bg.connect(tf.port(0), junction_to)

    deform, modal_sum, direction = {}, {}, {}
    for k in modes:
        M, K, KO, KG, L, S = sp.symbols(f"M_{k} K_{k} KO_{k} KG_{k} L_{k} S_{k}")
        d_oop, d_ip = mode_direction(k, theta)
        direction[k] = (d_oop, d_ip)
        absolute = bg.add(One(f"abs_{k}"))
        bg.connect(absolute, bg.add(I(f"M_{k}")))
        total = bg.add(Zero(f"mode_{k}"))
        bg.connect(absolute, total)
        rel = bg.add(One(f"def_{k}"))
        bg.connect(total, rel)
        stiffness = K + omega**2 * (KO - d_ip**2 * M) + g_r * KG
        bg.connect(rel, bg.add(MC(f"K_{k}", stiffness, signals)))
        bg.connect(rel, bg.add(R(f"B_{k}")))
        body = L * (d_oop * g_oop + d_ip * g_ip) - omega**2 * sp.sin(cone) * sp.cos(cone) * S * d_oop
        bg.connect(bg.add(MSe(f"body_{k}", body, signals)), rel)
        for port, modulus in (("v_root_oop", L * d_oop / M), ("v_root_ip", L * d_ip / M),
                              ("w_root_oop", S * d_oop / M), ("w_root_ip", S * d_ip / M)):
            feed(total, root[port], modulus, f"G_{k}_{port}")
        deform[k], modal_sum[k] = rel, total

    for i in range(1, n + 1):
        r_i = sp.Symbol(f"r_{i}")
        for axis, v_port, w_port, d_index in (("oop", "v_root_oop", "w_root_oop", 0), ("ip", "v_root_ip", "w_root_ip", 1)):
            point = bg.add(Zero(f"pt_{axis}{i}"))
            force = bg.add(Se(f"F{axis}{i}"))
            bg.connect(force, point)
            bg.connect(point, root[v_port])
            feed(point, root[w_port], r_i, f"lever_{axis}{i}")
            for k in modes:
                feed(point, deform[k], sp.Symbol(f"phi_{k}_{i}") * direction[k][d_index], f"phi_{k}_{axis}{i}")
            bg.output(f"v{axis}{i}", bg.flow(force))

    if own_outputs:
        q = {k: bg.state(bg.elements[f"K_{k}"]) for k in modes}
        e = {k: bg.effort(modal_sum[k]) for k in modes}
        force = lambda axis, i: sp.Symbol(f"F{axis}{i}")  # noqa: E731
        outputs = tip_deflections(modes, direction, q)
        outputs.update(root_loads(n, modes, direction, q, e, force, omega, (g_oop, g_ip, g_r), cone, r_hub))
        for name, expr in outputs.items():
            bg.output(name, expr)
    return bg


def tip_deflections(modes, direction, q) -> dict:
    """OoPDefl (along e_s) and IPDefl (along yc = -e_t) from the tip-normalised modes."""
    return {"OoPDefl": sum(q[k] * direction[k][0] for k in modes),
            "IPDefl": -sum(q[k] * direction[k][1] for k in modes)}


def root_loads(n, modes, direction, q, e, force, omega, gravity, cone, r_hub) -> dict:
    """RootFxc, RootFyc, RootMyc, RootMxc as expressions (see module docstring).

    Shear and moment about the rotor axis from the root junctions (element forces, r_i times
    them, Gamma_k e_k of each mode), plus the direct body loads (the weight m_b g with its
    moment s_b g; the precone's centrifugal load -Omega^2 sin cos (s_b, j_b)); moments taken
    about the root (minus R_h times the shear); then the relief of the radial forces on the
    deflected blade, -sum_k q_k d_oop (Omega^2 S_k + g_r L_k), and in plane the tangential
    centrifugal force Omega^2 sum_k L_k d_ip q_k (moment -R_h times it)."""
    g_oop, g_ip, g_r = gravity
    m_b, s_b, j_b = sp.symbols("m_b s_b j_b")
    sym = lambda name, k: sp.Symbol(f"{name}_{k}")  # noqa: E731
    loads = {axis: [sum(force(axis, i) for i in range(1, n + 1)),
                    sum(sp.Symbol(f"r_{i}") * force(axis, i) for i in range(1, n + 1))]
             for axis in ("oop", "ip")}
    for k in modes:
        for axis, d in zip(("oop", "ip"), direction[k]):
            loads[axis][0] += sym("L", k) * d * e[k] / sym("M", k)
            loads[axis][1] += sym("S", k) * d * e[k] / sym("M", k)
    cone_load = -omega**2 * sp.sin(cone) * sp.cos(cone)
    for axis, g_axis, extra in (("oop", g_oop, cone_load), ("ip", g_ip, 0)):
        loads[axis][0] += m_b * (g_axis) + s_b * extra
        loads[axis][1] += s_b * g_axis + j_b * extra
    tangential = omega**2 * sum(sym("L", k) * direction[k][1] * q[k] for k in modes)
    relief = -sum(q[k] * direction[k][0] * (omega**2 * sym("S", k) + g_r * sym("L", k)) for k in modes)
    f_oop, m_oop = loads["oop"]
    f_ip, m_ip = loads["ip"][0] + tangential, loads["ip"][1]
    return {"RootFxc": f_oop, "RootFyc": -f_ip, "RootMyc": m_oop - r_hub * f_oop + relief,
            "RootMxc": m_ip - r_hub * f_ip}
