"""Drivetrain of the seed paper, Figs. 11-12 (sec. 5): rotor, two flexible shafts, gearbox.

1-junction "rotor" (omega_r): aerodynamic torque Se T_a, rotor + low-speed-shaft inertia
I J_ls, rotor friction R B_r. Low-speed shaft: 0-junction "ls" (torque T_ls) with the
relative-rate 1-junction holding C K_ls (given as a stiffness, N m/rad) and R B_ls.
1-junction "G1" (gearbox input) with I J_G1; TF n_g (omega_G2 = n_g omega_G1, torque divided
by n_g); 1-junction "G2" with I J_G2 and gearbox friction R R_g. High-speed shaft: 0-junction
"hs" (T_hs) with C K_hs, R B_hs. 1-junction "gen" (omega_g) with I J_g, R B_g and the
electromagnetic torque Se T_em, whose half-arrow points into the source: T_em > 0 brakes the
generator (power leaves to the grid).

J_G1 and J_G2 are joined rigidly by the gear, so the SCAP puts J_G2 in derivative causality:
the engine folds it into J_G1 (effective inertia J_G1 + n_g^2 J_G2 on the gearbox input).
States (in order): p_J_ls, q_K_ls, p_J_G1, q_K_hs, p_J_g. Inputs: T_a, T_em.
Outputs: omega_r, omega_g, T_ls, T_hs.
"""

from __future__ import annotations

from windtwin.bondgraph import TF, BondGraph, C, I, One, R, Se, Zero


def _shaft(bg: BondGraph, name: str, stiffness: str, damping: str, left, right):
    torque = bg.add(Zero(name))
    twist = bg.add(One(f"{name}_twist"))
    bg.connect(left, torque)
    bg.connect(torque, right)
    bg.connect(torque, twist)
    bg.connect(twist, bg.add(C(stiffness, stiffness=True)))
    bg.connect(twist, bg.add(R(damping)))
    return torque


def gear_train(bg: BondGraph, rotor):
    """From the rotor's 1-junction on: the low-speed shaft, J_G1, the gear n_g, J_G2 with R_g,
    the high-speed shaft and the generator's 1-junction with J_g and B_g. Returns the two
    shafts' torque junctions and the generator junction (the paper's and the modal turbine's
    drivetrain share it)."""
    g1 = bg.add(One("G1"))
    ls = _shaft(bg, "ls", "K_ls", "B_ls", rotor, g1)
    bg.connect(g1, bg.add(I("J_G1")))
    gear = bg.add(TF("n_g"))
    g2 = bg.add(One("G2"))
    bg.connect(g1, gear.port(0))
    bg.connect(gear.port(1), g2)
    bg.connect(g2, bg.add(I("J_G2")))
    bg.connect(g2, bg.add(R("R_g")))
    gen = bg.add(One("gen"))
    hs = _shaft(bg, "hs", "K_hs", "B_hs", g2, gen)
    bg.connect(gen, bg.add(I("J_g")))
    bg.connect(gen, bg.add(R("B_g")))
    return ls, hs, gen


def drivetrain_graph() -> BondGraph:
    """Bond graph of the paper's drivetrain (see module docstring)."""
    bg = BondGraph("drivetrain")
    rotor = bg.add(One("rotor"))
    t_a = bg.add(Se("T_a"))
    bg.connect(t_a, rotor)
    bg.expose(t_a, "T_a")
    bg.connect(rotor, bg.add(I("J_ls")))
    bg.connect(rotor, bg.add(R("B_r")))
    ls, hs, gen = gear_train(bg, rotor)
    t_em = bg.add(Se("T_em"))
    bg.connect(gen, t_em)
    bg.expose(t_em, "T_em")
    bg.output("omega_r", bg.flow(rotor))
    bg.output("omega_g", bg.flow(gen))
    bg.output("T_ls", bg.effort(ls))
    bg.output("T_hs", bg.effort(hs))
    return bg
