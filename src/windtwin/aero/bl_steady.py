"""The steady state of AeroDyn's Beddoes-Leishman models (UA_Mod 2, 3), with the airfoil files' constants.

AeroDyn's B-L models (OpenFAST v5.0.0 UnsteadyAero.f90, UA_CalcOutput; Damiani & Hayman 2019,
"The Unsteady Aerodynamics Module for FAST 8", NREL/TP-5000-66347, eqs. 1.2a-b, 1.40, 1.53)
build the normal and chordwise force coefficients on the attached-flow line that the file's
constants draw, Cn_lin = C_nalpha (alpha - alpha0), with Kirchhoff's separation points f and
f_c looked up from the static table (FLookup True; eta_e = 1):

    Cn = Cn_lin ((1 + sqrt f) / 2)^2,     Cc = Cn_lin tan(alpha) sqrt(f_c),
    Cl = Cn cos(alpha) + Cc sin(alpha),   Cd = Cn sin(alpha) - Cc cos(alpha) + Cd0.

In steady flow the lagged states equal their static values, and f, f_c are those that give
the table's Cn_st = Cl cos + (Cd - Cd0) sin and Cc_st = Cl sin - (Cd - Cd0) cos, except that
a separation point is at most 1 (fully attached). So where the table lies within the line
(|Cn_st| <= |Cn_lin|, |Cc_st| <= |Cn_lin tan(alpha)|) the model gives the table back; where the
table's force rises above the line, as it does on the NREL 5-MW's DU airfoils whose files give
a C_nalpha below the tables' own slope, it gives the line: lift below the table, drag Cd0.
The inconsistency is known (OpenFAST r-test issue #20, J. Jonkman 2020: the UA constants of
the NREL 5-MW's AeroDyn files move the mean lift of the DU25). Measured on the deck with
OpenFAST v5.0.0 (docs/aero.md): at 8 m/s and 8.955 rpm AeroDyn's nodal lift is 5-14 % below the
table on the DU35-DU21 nodes and this model's within 0.7 % of AeroDyn's there; the rotor
torque 1872 kN m against OpenFAST's 1872.

`BLSteady` applies it to the flow of every station, above the BEM's induction solve: AeroDyn's
BEMT solves its inductions with the static table and UA changes only the loads. It has no
states and no dynamics (for dynamic stall the twin has `hgm`); above AeroDyn's default UA
cut-out, |alpha| >= 45 deg, and at stations without the constants (a cylinder; a polar whose
file gives "Default") the table stands. A blended station takes its airfoils' constants with
the blend's weights; of several Reynolds-number tables the first with constants.
"""

from __future__ import annotations

import numpy as np

from windtwin.errors import InputError

UA_CUTOUT = np.radians(45.0)        # AeroDyn's default UACutout


class BLSteady:
    """AeroDyn B-L's steady coefficients at the flat, blade-major stations of `rotor`."""

    def __init__(self, rotor):
        constants = np.zeros((rotor.n_stations, 3))
        known = np.zeros(rotor.n_stations, bool)
        for s, blend in enumerate(rotor.blends):
            with_ua = [(w, next((p for p in airfoil.polars if p.has_ua), None)) for w, airfoil in blend]
            if all(p is not None for _, p in with_ua):
                known[s] = True
                constants[s] = sum(w * np.array([p.ua_alpha0, p.ua_cn_alpha, p.ua_cd0]) for w, p in with_ua)
        if not known.any():
            raise InputError("aero.unsteady_airfoil", "bl_steady",
                             "a turbine whose airfoil polars give AeroDyn's UA constants (ua_alpha0, "
                             "ua_cn_alpha, ua_cd0: an OpenFAST deck's AirfoilInfo files with InclUAdata)")
        tile = lambda x: np.tile(x, rotor.n_blades)                                     # noqa: E731
        self.known = tile(known)
        self.alpha0, self.cn_alpha, self.cd0 = (tile(constants[:, k]) for k in range(3))

    def coefficients(self, alpha: np.ndarray, cl: np.ndarray, cd: np.ndarray):
        """(Cl, Cd) at the stations' angles of attack alpha (rad) from the table's cl, cd there
        (module docstring)."""
        s, c = np.sin(alpha), np.cos(alpha)
        cn_st = cl * c + (cd - self.cd0) * s
        cc_st = cl * s - (cd - self.cd0) * c
        cn_lin = self.cn_alpha * (alpha - self.alpha0)
        cc_lin = cn_lin * np.tan(alpha)
        on = self.known & (np.abs(alpha) < UA_CUTOUT)
        cn = np.where(on & (cn_st * cn_lin > 0) & (np.abs(cn_st) > np.abs(cn_lin)), cn_lin, cn_st)
        cc = np.where(on & (cc_st * cc_lin > 0) & (np.abs(cc_st) > np.abs(cc_lin)), cc_lin, cc_st)
        changed = (cn != cn_st) | (cc != cc_st)
        return (np.where(changed, cn * c + cc * s, cl),
                np.where(changed, cn * s - cc * c + self.cd0, cd))
