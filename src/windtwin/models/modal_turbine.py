"""The assembled assumed-modes turbine: modal blades on a rigid hub, modal tower, drivetrain.

ElastoDyn's degrees of freedom (Jonkman and Buhl 2005, FAST User's Guide, ch. 5) in one
bond graph built with the engine:

- tower: one 1-junction per Ritz mode j ("tower_<j>", flow q_j', the tower-top velocity in
  that mode) with I I_<j> (generalized mass carrying the rigid rotor-nacelle and the blades'
  rigid remainder), C K_<j> (with gravity softening), R B_<j> (ElastoDyn's damping) and the
  gravity force Qg_<j> of the overhanging top (windtwin.turbine.modes);
- rotor spin: a 1-junction "spin" (the hub's absolute spin rate Omega_abs about the shaft)
  with I J_rot, the rotor's rigid inertia less what the edge modes carry. A 0-junction adds
  the nacelle's roll about the shaft to the drivetrain's rotor speed (relative to the
  nacelle): Omega_abs = omega_r + sum_j (omega_j . e_s) q_j', so the shaft torque reacts on
  the tower (generator torque reaches the side-to-side mode);
- drivetrain "free": the paper's drivetrain (windtwin.models.drivetrain) on the relative
  rotor speed: B_r, the low-speed shaft K_ls, B_ls, J_G1, the gear n_g, J_G2 with R_g, the
  high-speed shaft K_hs, B_hs, the generator J_g, B_g and the electromagnetic torque T_em
  (inertias on nacelle-relative rates: the gearbox and generator's share of the roll, of order
  J_g n_g, is left out); "locked" (parked, generator held by the brake, as Jonkman et al. 2009
  Table 9-1's full-system frequencies): the rotor on K_ls, B_ls (and B_r) to the nacelle;
- blades (windtwin.models.modal_blade, component "blade<b>"): each root port is driven by the
  hub. v_root_oop, v_root_ip and w_root_oop are 0-junctions summing MTF contributions of the
  tower modes: with the tower-top motion (v_top, omega) of mode j (translation 1, rotation
  th_<j>) and the apex r_a = (x_apex, 0, z_apex) above the top, v_apex = v_top + omega x r_a and
      v_root_oop = e_s . v_apex,  v_root_ip = e_t(psi_b) . v_apex,  w_root_oop = -omega . e_t(psi_b),
  modulated by blade b's azimuth psi_b; w_root_ip is the spin junction itself.

Inputs: blade<b>.Foop<i>, blade<b>.Fip<i> (element forces, N, along e_s and e_t: downwind and
in the direction of rotation), T_em (free drivetrain). Signals (parameters if frozen): psi<b>
(blade b's azimuth, rad, 0 up; equally spaced), pitch<b> (rad), Omega (rotor speed for the
blade stiffening, rad/s).

Outputs (ElastoDyn's OutListParameters names, SI units): blade<b>.voop<i>, blade<b>.vip<i>;
OoPDefl<b>, IPDefl<b>; RootFxc<b>, RootFyc<b>, RootMyc<b>, RootMxc<b> (the blade's loads on the
hub, with the inertia of its rigid remainder moving with the hub); TTDspFA, TTDspSS (tower-top
displacement); TwrBsMyt, TwrBsMxt (tower-base moments about y and x: the moments of the
element forces and the displaced weights about the base less the rate of angular momentum);
omega_r (rotor speed relative to the nacelle, ElastoDyn's RotSpeed in rad/s); free: omega_g,
T_ls, T_hs.
"""

from __future__ import annotations

import sympy as sp

from windtwin.bondgraph import MTF, BondGraph, C, I, MSe, One, R, Se, Sf, TF, Zero
from windtwin.errors import InputError
from windtwin.models.drivetrain import gear_train
from windtwin.models.modal_blade import (BLADE_MODES, blade_gravity, check_points, mode_direction,
                                         modal_blade_graph, root_loads, tip_deflections)

TOWER_MODES = ("fa_1", "fa_2", "ss_1", "ss_2")
GENERATORS = ("free", "locked")


def rotor_vectors(psi, tilt):
    """Sympy twins of windtwin.turbine.modes.rotor_frame: e_s, e_r, e_t (fixed frame)."""
    e_s = sp.Matrix([sp.cos(tilt), 0, sp.sin(tilt)])
    up = sp.Matrix([-sp.sin(tilt), 0, sp.cos(tilt)])
    side = sp.Matrix([0, -1, 0])  # e_s x up
    return e_s, up * sp.cos(psi) + side * sp.sin(psi), side * sp.cos(psi) - up * sp.sin(psi)


def tower_motion(mode: str):
    """(v_top, omega) of the tower top per unit velocity of tower mode `mode`."""
    th = sp.Symbol(f"th_{mode}")
    if mode.startswith("fa"):
        return sp.Matrix([1, 0, 0]), sp.Matrix([0, th, 0])
    return sp.Matrix([0, 1, 0]), sp.Matrix([th, 0, 0])


def base_couplings(mode: str, psi, tilt) -> dict:
    """Blade base rates per unit velocity of tower mode `mode` for a blade at azimuth psi,
    and the nacelle's roll about the shaft (key 'spin')."""
    e_s, _, e_t = rotor_vectors(psi, tilt)
    v_top, omega = tower_motion(mode)
    apex = sp.Matrix([sp.Symbol("x_apex"), 0, sp.Symbol("z_apex")])
    v_apex = v_top + omega.cross(apex)
    return {"v_root_oop": e_s.dot(v_apex), "v_root_ip": e_t.dot(v_apex), "w_root_oop": -omega.dot(e_t),
            "spin": omega.dot(e_s)}


def check_modal_turbine(n_blades, n_points, tower_modes, generator) -> tuple:
    if isinstance(n_blades, bool) or not isinstance(n_blades, int) or n_blades < 3:
        raise InputError("n_blades", n_blades, "an integer >= 3 (equally spaced blades)")
    check_points(n_points)
    tower_modes = tuple(tower_modes)
    if (len(set(tower_modes)) != len(tower_modes) or any(m not in TOWER_MODES for m in tower_modes)
            or "fa_1" not in tower_modes or "ss_1" not in tower_modes):
        raise InputError("tower_modes", list(tower_modes), f"distinct names of {list(TOWER_MODES)} with fa_1, ss_1")
    if generator not in GENERATORS:
        raise InputError("generator", generator, f"one of {', '.join(GENERATORS)}")
    return tower_modes


def modal_turbine_graph(n_blades: int = 3, n_points: int = 3, tower_modes=("fa_1", "fa_2", "ss_1"),
                        generator: str = "free", modulated: bool = True) -> BondGraph:
    """Global bond graph of the assumed-modes turbine (see module docstring)."""
    tower_modes = check_modal_turbine(n_blades, n_points, tower_modes, generator)
    tilt = sp.Symbol("tilt")
    bg = BondGraph("modal_turbine")

    def feed(part_from, junction_to, modulus, name, signals):
        """A 0-junction's outgoing part: flow = modulus * flow(junction_to), which receives
        modulus times the 0-junction's effort."""
        tf = _transformer(bg, name, modulus, signals)
        bg.connect(part_from, tf.port(1))
        bg.connect(tf.port(0), junction_to)

    tower = tower_junctions(bg, tower_modes)

    spin = bg.add(One("spin"))
    bg.connect(spin, bg.add(I("J_rot")))
    spin_sum = bg.add(Zero("spin_sum"))
    bg.connect(spin, spin_sum)
    rotor = bg.add(One("rotor"))
    bg.connect(spin_sum, rotor)
    bg.connect(rotor, bg.add(R("B_r")))
    for j in tower_modes:
        roll = base_couplings(j, 0, tilt)["spin"]
        if roll != 0:
            feed(spin_sum, tower[j], roll, f"roll_{j}", ())
    _drivetrain(bg, rotor, generator)

    blades_on_hub(bg, n_blades, n_points, tower, spin, modulated)
    _outputs(bg, n_blades, n_points, tower_modes, generator)
    return bg


def _transformer(bg: BondGraph, name: str, modulus, signals):
    """A TF, or an MTF when the modulus holds one of the signals."""
    used = [s for s in signals if sp.Symbol(s) in sp.sympify(modulus).free_symbols]
    return bg.add(MTF(name, modulus, used) if used else TF(name, modulus))


def tower_junctions(bg: BondGraph, tower_modes) -> dict:
    """One 1-junction per tower mode with its I, C, R and the top's gravity force Qg."""
    tower = {}
    for j in tower_modes:
        junction = bg.add(One(f"tower_{j}"))
        bg.connect(junction, bg.add(I(f"I_{j}")))
        bg.connect(junction, bg.add(C(f"K_{j}", stiffness=True)))
        bg.connect(junction, bg.add(R(f"B_{j}")))
        bg.connect(bg.add(MSe(f"Qg_{j}", sp.Symbol(f"Qg_{j}"), signals=())), junction)
        tower[j] = junction
    return tower


def blades_on_hub(bg: BondGraph, n_blades: int, n_points: int, tower: dict, spin, modulated: bool) -> None:
    """The blades (components blade<b>) with their roots driven by the tower junctions (one
    per tower mode, through the azimuth-modulated base couplings) and the spin junction."""
    tilt = sp.Symbol("tilt")
    for b in range(1, n_blades + 1):
        names = (f"psi{b}", f"pitch{b}", "Omega")
        blade = bg.add(modal_blade_graph(n_points, modulated=modulated, azimuth=names[0], pitch=names[1],
                                         rotor_speed=names[2], own_outputs=False),
                       f"blade{b}", shared=names if modulated else ())
        signals = names if modulated else ()
        psi = sp.Symbol(names[0])
        bg.connect(spin, blade.port("w_root_ip"))
        for port in ("v_root_oop", "v_root_ip", "w_root_oop"):
            hub = bg.add(Zero(f"hub{b}_{port}"))
            bg.connect(hub, blade.port(port))
            for j, junction in tower.items():
                modulus = base_couplings(j, psi, tilt)[port]
                if sp.simplify(modulus) != 0:
                    tf = _transformer(bg, f"c{b}_{port}_{j}", modulus, signals)
                    bg.connect(junction, tf.port(0))
                    bg.connect(tf.port(1), hub)


def _drivetrain(bg: BondGraph, rotor, generator: str) -> None:
    """The drivetrain on the rotor's nacelle-relative speed (see module docstring)."""
    if generator == "locked":
        bg.connect(rotor, bg.add(C("K_ls", stiffness=True)))
        bg.connect(rotor, bg.add(R("B_ls")))
        bg.output("omega_r", bg.flow(rotor))
        return
    ls, hs, gen = gear_train(bg, rotor)
    bg.connect(gen, bg.add(Se("T_em")))
    bg.output("omega_r", bg.flow(rotor))
    bg.output("omega_g", bg.flow(gen))
    bg.output("T_ls", bg.effort(ls))
    bg.output("T_hs", bg.effort(hs))


def residual_matrix():
    """The blade's rigid remainder on its base rates (v_oop, v_ip, w_oop, w_ip) at pitch 0:
    rigid-blade inertia less sum_k M_k Gamma_k Gamma_k^T (sympy, blade-integral symbols)."""
    m_b, s_b, j_b = sp.symbols("m_b s_b j_b")
    rigid = sp.Matrix([[m_b, 0, s_b, 0], [0, m_b, 0, s_b], [s_b, 0, j_b, 0], [0, s_b, 0, j_b]])
    for k in BLADE_MODES:
        M, L, S = sp.symbols(f"M_{k} L_{k} S_{k}")
        d_oop, d_ip = mode_direction(k, 0)
        gamma = sp.Matrix([L * d_oop, L * d_ip, S * d_oop, S * d_ip]) / M
        rigid -= M * gamma * gamma.T
    return rigid


def _outputs(bg: BondGraph, n_blades: int, n_points: int, tower_modes, generator) -> None:
    tower_rate = {j: bg.effort(f"I_{j}") / sp.Symbol(f"I_{j}") for j in tower_modes}  # q_j''
    spin_rate = bg.effort("J_rot") / sp.Symbol("J_rot")
    rotor_part = blade_outputs(bg, n_blades, n_points, tower_modes, tower_rate, spin_rate)
    rotor_part["x"] -= sp.cos(sp.Symbol("tilt")) * bg.effort("J_rot")  # the spinning rotor's momentum
    tower_outputs(bg, tower_modes, rotor_part, tower_rate)


def blade_outputs(bg: BondGraph, n_blades: int, n_points: int, tower_modes, tower_rate: dict, spin_rate) -> dict:
    """OoPDefl<b>, IPDefl<b>, RootFxc<b>, RootFyc<b>, RootMyc<b>, RootMxc<b>; returns the
    rotor's part of the tower-base moments (label y/x -> expression): the moments of the
    element forces, the weights shifted by the blade modes, less the blade modes' momentum
    rates. tower_rate (mode -> q_j'') and spin_rate accelerate the blades' rigid remainder."""
    g, tilt, cone, r_hub, height = sp.symbols("g tilt cone r_hub H_tower")
    omega = sp.Symbol("Omega")
    ports = ("v_root_oop", "v_root_ip", "w_root_oop", "w_root_ip")
    residual = residual_matrix()
    apex = sp.Matrix([sp.Symbol("x_apex"), 0, height + sp.Symbol("z_apex")])  # from the tower base
    moment = {"y": sp.Integer(0), "x": sp.Integer(0)}
    axes = {"y": sp.Matrix([0, 1, 0]), "x": sp.Matrix([1, 0, 0])}
    for b in range(1, n_blades + 1):
        psi, theta = sp.Symbol(f"psi{b}"), sp.Symbol(f"pitch{b}")
        e_s, e_r, e_t = rotor_vectors(psi, tilt)
        direction = {k: mode_direction(k, theta) for k in BLADE_MODES}
        q = {k: bg.state(f"blade{b}.K_{k}") for k in BLADE_MODES}
        e = {k: bg.effort(f"blade{b}.mode_{k}") for k in BLADE_MODES}
        force = lambda axis, i, b=b: sp.Symbol(f"blade{b}.F{axis}{i}")  # noqa: E731
        loads = root_loads(n_points, BLADE_MODES, direction, q, e, force, omega, blade_gravity(psi, g, tilt),
                           cone, r_hub)
        # the rigid remainder's inertia: its base rates accelerate with the tower and the spin
        rates = []
        for port in ports:
            if port == "w_root_ip":
                rates.append(spin_rate)
            else:
                rates.append(sum(base_couplings(j, psi, tilt)[port] * tower_rate[j] for j in tower_modes))
        inertia = residual * sp.Matrix(rates)
        f_oop, f_ip, m_oop, m_ip = (inertia[i] for i in range(4))
        loads["RootFxc"] -= f_oop
        loads["RootFyc"] += f_ip
        loads["RootMyc"] -= m_oop - r_hub * f_oop
        loads["RootMxc"] -= m_ip - r_hub * f_ip
        for name, expr in tip_deflections(BLADE_MODES, direction, q).items():
            bg.output(f"{name}{b}", expr)
        for name, expr in loads.items():
            bg.output(f"{name}{b}", expr)
        # tower base: moments of the element forces, displaced blade weights, blade momenta
        for label, axis in axes.items():
            for i in range(1, n_points + 1):
                point = apex + sp.Symbol(f"r_{i}") * e_r
                f_vec = force("oop", i) * e_s + force("ip", i) * e_t
                moment[label] += point.cross(f_vec).dot(axis)
            lever = -g * sp.Matrix([0, 0, 1]).cross(axis)
            for k in BLADE_MODES:
                M, L, S = sp.symbols(f"M_{k} L_{k} S_{k}")
                shift = q[k] * L * (direction[k][0] * e_s + direction[k][1] * e_t)
                moment[label] += lever.dot(shift)
                v_virtual = axis.cross(apex)
                base = sp.Matrix([e_s.dot(v_virtual), e_t.dot(v_virtual), -axis.dot(e_t), axis.dot(e_s)])
                gamma = sp.Matrix([L * direction[k][0], L * direction[k][1], S * direction[k][0],
                                   S * direction[k][1]]) / M
                moment[label] -= bg.effort(f"blade{b}.M_{k}") * gamma.dot(base)
    return moment


def tower_outputs(bg: BondGraph, tower_modes, rotor_part: dict, tower_rate: dict) -> None:
    """TTDspFA, TTDspSS and TwrBsMyt, TwrBsMxt: the rotor's part (rotor_part) plus the
    weights of the undeflected top (Mg0), the tower modes' gravity moments (g<axis>_<j> q_j)
    less their angular momentum rates (h<axis>_<j> q_j'')."""
    total = {}
    for label in ("y", "x"):
        total[label] = rotor_part[label] + sp.Symbol(f"Mg0_{label}")
        for j in tower_modes:
            total[label] += sp.Symbol(f"g{label}_{j}") * bg.state(f"K_{j}")
            total[label] -= sp.Symbol(f"h{label}_{j}") * tower_rate[j]
    bg.output("TTDspFA", sum(bg.state(f"K_{j}") for j in tower_modes if j.startswith("fa")))
    bg.output("TTDspSS", sum(bg.state(f"K_{j}") for j in tower_modes if j.startswith("ss")))
    bg.output("TwrBsMyt", total["y"])
    bg.output("TwrBsMxt", total["x"])


# -- the co-simulation split ------------------------------------------------------------------
# The same graph cut at the bonds between the tower junctions and the hub couplings and at the
# spin junction: each tower junction's I fixes its flow (integral causality), so the rotor side
# sees it as a flow source and answers with an effort; the spin's inertia J_rot moves to the
# drivetrain (its first inertia), which gives the rotor its speed the same way.

def modal_rotor_graph(n_blades: int = 3, n_points: int = 3, tower_modes=("fa_1", "fa_2", "ss_1"),
                      modulated: bool = True) -> BondGraph:
    """The rotor unit: the modal blades on a hub moved by flow sources, one per tower mode
    (Sf v_<j>: the tower's modal velocity q_j') and one for the spin (Sf w_spin: the rotor
    speed). Their efforts, with the sign of the load the rotor puts on the tower and shaft,
    are the outputs Q_<j> (generalized force on tower mode j, N) and T_hub (torque on the
    shaft, N m). Besides the blades' outputs: Mrot_y, Mrot_x, the rotor's part of the tower-base
    moments (windtwin.models.modal_turbine.blade_outputs), and RotThrust, the force along the
    shaft on the hub (ElastoDyn's LSShftFxa: the roots' shear along the shaft and the hub's
    weight). The rigid remainder's inertia is the tower's and the drivetrain's: the root loads
    leave out its share of the hub's acceleration (the tower top's and the spin's rates)."""
    tower_modes = check_modal_turbine(n_blades, n_points, tower_modes, "free")
    bg = BondGraph("modal_rotor")
    hub = {}
    for j in tower_modes:
        junction = bg.add(One(f"hub_{j}"))
        bg.connect(bg.add(Sf(f"v_{j}")), junction)
        hub[j] = junction
    spin = bg.add(One("spin"))
    bg.connect(bg.add(Sf("w_spin")), spin)
    blades_on_hub(bg, n_blades, n_points, hub, spin, modulated)
    zero = {j: sp.Integer(0) for j in tower_modes}
    rotor_part = blade_outputs(bg, n_blades, n_points, tower_modes, zero, sp.Integer(0))
    for j in tower_modes:
        bg.output(f"Q_{j}", -bg.effort(f"v_{j}"))
    bg.output("T_hub", -bg.effort("w_spin"))
    bg.output("Mrot_y", rotor_part["y"])
    bg.output("Mrot_x", rotor_part["x"])
    # along the shaft: the roots' shear without the precone's centrifugal load (the centrifugal
    # force is normal to the shaft: the blade's axial tension balances that part), and the hub's weight
    g, tilt, cone, omega = sp.symbols("g tilt cone Omega")
    shear = sum(bg.outputs[f"RootFxc{b}"] for b in range(1, n_blades + 1))
    shear += n_blades * omega**2 * sp.sin(cone) * sp.cos(cone) * sp.Symbol("s_b")
    bg.output("RotThrust", sp.cos(cone) * shear + sp.Symbol("m_hub") * blade_gravity(0, g, tilt)[0])
    return bg


def modal_tower_graph(tower_modes=("fa_1", "fa_2", "ss_1")) -> BondGraph:
    """The tower unit: one junction per tower mode (tower_junctions) driven by the rotor's
    generalized forces (Se Q_<j>, inputs). Outputs v_<j> (modal velocities, the flows the
    rotor receives), TTDspFA, TTDspSS, and TwrBsMyt, TwrBsMxt without the rotor's part
    (modal_rotor_graph's Mrot_y, Mrot_x, which the tower unit adds)."""
    bg = BondGraph("modal_tower")
    tower = tower_junctions(bg, tower_modes)
    for j, junction in tower.items():
        bg.connect(bg.add(Se(f"Q_{j}")), junction)
        bg.output(f"v_{j}", bg.flow(junction))
    rate = {j: bg.effort(f"I_{j}") / sp.Symbol(f"I_{j}") for j in tower_modes}
    tower_outputs(bg, tower_modes, {"y": sp.Integer(0), "x": sp.Integer(0)}, rate)
    return bg
