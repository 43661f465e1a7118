"""Unsteady airfoil aerodynamics: the Hansen-Gaunaa-Madsen 4-state dynamic stall model, per station.

A Beddoes-Leishman-type model in state-space form (Hansen, Gaunaa & Madsen 2004, "A
Beddoes-Leishman type dynamic stall model in state-space and indicial formulations",
Risø-R-1354(EN); as AeroDyn's UA_Mod 4, OpenFAST documentation "Unsteady Aerodynamics",
section "Beddoes-Leishman 4-states model", and Branlard et al. 2022, J. Phys. Conf. Ser. 2265
032044). Inputs per station: the angle of attack alpha and relative speed W of the flow the
loads are computed from; T_u = c / (2 W), within [0.001, 50] s (AeroDyn). States:

    dx1/dt = (b1 / T_u) (A1 alpha - x1),    dx2/dt = (b2 / T_u) (A2 alpha - x2)
        (the shed wake: alpha_E = alpha (1 - A1 - A2) + x1 + x2 is the effective angle),
    dx3/dt = (C_l^p - x3) / (T_p T_u),      C_l^p = C_l,alpha (alpha_E - alpha_0)
        (the lagged leading-edge pressure; alpha_F = x3 / C_l,alpha + alpha_0),
    dx4/dt = (f_st(alpha_F) - x4) / (T_f T_u)      (the lagged separation point, in [0, 1]).

Outputs: C_l = C_l,circ = x4 C_l,alpha (alpha_E - alpha_0) + (1 - x4) C_l,fs(alpha_E),
C_d = C_d(alpha_E) + (alpha - alpha_E) C_l,circ + (C_d(alpha_E) - C_d(alpha_0)) dC_d'',
dC_d'' = (sqrt(f_st(alpha_E)) - sqrt(x4)) / 2 - (f_st(alpha_E) - x4) / 4. The blade has no
torsion and the pitch rate is not an aero input, so the section's pitching rate is 0 here
(AeroDyn's pi T_u omega terms vanish) and alpha is the same at the aerodynamic centre and at
3/4 chord.

From the static polar, once per station (HGM 2004 section 2; AeroDyn's UA theory,
"Separation function"):
- alpha_0: the zero-lift angle (the upward zero crossing of C_l nearest 0 within +-20 deg);
- C_l,alpha: the largest secant slope C_l(alpha) / (alpha - alpha_0) for |alpha - alpha_0| <=
  20 deg, so the lift line C_l,alpha (alpha - alpha_0) bounds the polar there and the
  Kirchhoff ratio below never exceeds 1;
- f_st(alpha) = (2 sqrt(C_l(alpha) / (C_l,alpha (alpha - alpha_0))) - 1)^2, the separation
  point of a Kirchhoff flat plate, between the first angles on either side of alpha_0 where
  it reaches 0, and 0 beyond them (f_st(alpha_0) = 1); evaluated from the static C_l when
  needed, so it is exact for the piecewise-linear table;
- C_l,fs = (C_l - C_l,alpha (alpha - alpha_0) f_st) / (1 - f_st), C_l / 2 where f_st = 1:
  the fully separated lift, so that f_st C_l,alpha (alpha - alpha_0) + (1 - f_st) C_l,fs is
  the static C_l (the quasi-steady limit is the static polar).
A station with no lift slope (the NREL 5-MW's cylinders) keeps the static polar, as AeroDyn
turns UA off where C_l,alpha = 0 (UnsteadyAero.f90 UA_TurnOff_param); its states stay as they
started.

Constants: A1 = 0.165, A2 = 0.335, b1 = 0.0455, b2 = 0.3 (R. T. Jones' approximation of
Wagner's indicial function, phi(s) = 1 - A1 e^(-b1 s) - A2 e^(-b2 s), s = t / T_u, as HGM 2004
use for attached flow), T_p = 1.7, T_f = 3 (AeroDyn's defaults T_p and T_f0, the values in the
NREL 5-MW deck's airfoil files; AeroDyn reads A1..b2 from those files too, which hold the
compressible Beddoes-Leishman set 0.3, 0.7, 0.14, 0.53: the Jones set is kept here so that the
attached-flow response is Wagner's).

As AeroDyn (UnsteadyAero.f90 UA_BlendSteady, UA_BlendSteadyStates), the model is blended out
to the static polar, outputs and states alike, as |alpha| goes from 40 to 45 deg (UACutout 45
deg, 5 deg blend) and as W falls from 1 to 0.01 m/s, with the cosine blend
(1 - cos(pi x)) / 2; the states are blended in `step` only (AeroDyn too blends them after its
integration), so the continuous form is the plain ODE.

`step` advances the states over h with alpha and W held: x1, x2, x3 by the exact solution of
their linear cascade, x4 by the exponential integrator with f_st at the step's new alpha_F
(first order in h / (T_f T_u), and x4 stays in [0, 1]); `derivatives` is the continuous form.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from windtwin.aero.polar import StationPolars

UA_MODELS = ("hgm",)


class HGMConstants(NamedTuple):
    A1: float = 0.165
    A2: float = 0.335
    b1: float = 0.0455
    b2: float = 0.3
    T_p: float = 1.7
    T_f: float = 3.0


T_U_BOUNDS = (1e-3, 50.0)         # s, AeroDyn's plateau of T_u
ALPHA_RANGE = np.radians(20.0)    # alpha_0 and C_l,alpha are taken within +-20 deg
UA_CUTOUT = np.radians(45.0)      # AeroDyn UACutout default
UA_CUTOUT_BLEND = np.radians(40.0)
W_OFF, W_ON = 0.01, 1.0           # m/s, AeroDyn UA_u_min and the 1 m/s blend
F_ONE = 1e-6                      # 1 - f_st below this: C_l,fs = C_l / 2 (AeroDyn's f_st = 1 case)


def blend_cosine(x, x1: float, x2: float):
    """0 for x <= x1, 1 for x >= x2, (1 - cos(pi (x - x1) / (x2 - x1))) / 2 between (AeroDyn
    BlendCosine)."""
    t = np.clip((x - x1) / (x2 - x1), 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * t))


class SeparationTables(NamedTuple):
    """Per station (S,): whether UA applies, alpha_0, C_l,alpha, the f_st = 0 bounds, C_d(alpha_0)."""

    active: np.ndarray
    alpha0: np.ndarray
    cl_alpha: np.ndarray
    alpha_lo: np.ndarray
    alpha_hi: np.ndarray
    cd0: np.ndarray


def separation_tables(polars: StationPolars) -> SeparationTables:
    """alpha_0, C_l,alpha and the range of f_st of every station's static polar (module
    docstring), from the tables the polars hold now."""
    n = polars.n_stations
    grid = polars.grid
    cl, cd = polars.lookup(np.arange(n)[:, None], grid[None, :])
    out = [np.zeros(n, bool)] + [np.zeros(n) for _ in range(5)]
    for s in range(n):
        row = _station_constants(grid, cl[s], cd[s])
        if row is not None:
            out[0][s] = True
            for k, value in enumerate(row, 1):
                out[k][s] = value
    return SeparationTables(*out)


def _station_constants(grid, cl, cd):
    """(alpha_0, C_l,alpha, alpha_lo, alpha_hi, C_d(alpha_0)) of one piecewise-linear polar,
    or None when it has no upward zero crossing within +-20 deg or no positive lift slope."""
    near = (np.abs(grid[:-1]) <= ALPHA_RANGE) & (np.abs(grid[1:]) <= ALPHA_RANGE)
    up = np.nonzero(near & (cl[:-1] <= 0.0) & (cl[1:] > 0.0))[0]
    if len(up) == 0:
        return None
    zeros = grid[up] - cl[up] * (grid[up + 1] - grid[up]) / (cl[up + 1] - cl[up])
    j0 = int(np.argmin(np.abs(zeros)))
    alpha0, seg0 = float(zeros[j0]), int(up[j0])
    slope0 = (cl[seg0 + 1] - cl[seg0]) / (grid[seg0 + 1] - grid[seg0])   # the secant's limit at alpha_0
    ends = np.array([alpha0 - ALPHA_RANGE, alpha0 + ALPHA_RANGE])
    points = np.concatenate([grid[(np.abs(grid - alpha0) <= ALPHA_RANGE) & (np.abs(grid - alpha0) > 1e-9)], ends])
    secants = np.interp(points, grid, cl) / (points - alpha0)
    cl_alpha = float(max(secants.max(), slope0))
    if not cl_alpha > 0.0:
        return None
    alpha_hi = _first_quarter(grid, cl, alpha0, cl_alpha, +1)
    alpha_lo = _first_quarter(grid, cl, alpha0, cl_alpha, -1)
    return alpha0, cl_alpha, alpha_lo, alpha_hi, float(np.interp(alpha0, grid, cd))


def _first_quarter(grid, cl, alpha0, cl_alpha, side: int) -> float:
    """The first angle beyond alpha_0 on `side` where C_l = C_l,alpha (alpha - alpha_0) / 4
    (f_st = 0), exact on the linear piece it falls in; +-pi if there is none."""
    q = 0.25 * cl_alpha
    idx = np.nonzero(grid > alpha0)[0] if side > 0 else np.nonzero(grid < alpha0)[0][::-1]
    prev_a, prev_c = alpha0, 0.0
    for j in idx:
        a, c = grid[j], cl[j]
        if side * (c - q * (a - alpha0)) <= 0.0:
            m = (c - prev_c) / (a - prev_a)
            if m == q:
                return float(a)
            return float((prev_c - m * prev_a + q * alpha0) / (q - m))
        prev_a, prev_c = a, c
    return float(side * np.pi)


def wrap(alpha):
    """alpha in [-pi, pi)."""
    return np.mod(alpha + np.pi, 2 * np.pi) - np.pi


class HGMAirfoil:
    """The HGM 4-state model at M sections: `stations` (M,) says which station's polar each
    one has, `chord` (M,) its chord (m); the twin's are the kernel's flat, blade-major
    stations (m = b S + s). States (4, M): x1, x2 (rad), x3 (lift), x4 (separation point)."""

    def __init__(self, polars: StationPolars, stations, chord, constants: HGMConstants = HGMConstants()):
        self.polars = polars
        self.constants = c = constants
        taus = (1.0 / c.b1, 1.0 / c.b2, c.T_p)      # in units of T_u
        if len(set(taus)) != 3:
            raise ValueError("HGM constants: 1/b1, 1/b2 and T_p must differ (the exact step divides by their differences)")
        stations = np.asarray(stations, dtype=np.intp)
        self.tables = t = separation_tables(polars)
        self.active = t.active[stations]
        self.alpha0 = np.where(t.active, t.alpha0, 0.0)[stations]
        self.cl_alpha = np.where(t.active, t.cl_alpha, 1.0)[stations]
        self.alpha_lo = np.where(t.active, t.alpha_lo, 0.0)[stations]
        self.alpha_hi = np.where(t.active, t.alpha_hi, 0.0)[stations]
        self.cd0 = t.cd0[stations]
        self.half_chord = 0.5 * np.asarray(chord, float)
        self.offset = polars.segment_offsets[stations]
        self.n_states = 4 * len(stations)

    # -- the static polar's functions -------------------------------------------------------
    def static(self, alpha):
        """Static C_l, C_d at alpha (rad, any value)."""
        cl, cd, _ = self.polars.segment_lookup(self.offset, wrap(alpha))
        return cl, cd

    def separation(self, alpha, cl_static):
        """f_st(alpha) from the static C_l there (module docstring)."""
        alpha = wrap(alpha)
        d = alpha - self.alpha0
        line = self.cl_alpha * d
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.abs(d) > 1e-12, cl_static / line, 1.0)
        f = (2.0 * np.sqrt(np.maximum(ratio, 0.25)) - 1.0) ** 2
        inside = (alpha > self.alpha_lo) & (alpha < self.alpha_hi)
        return np.where(inside, np.minimum(f, 1.0), 0.0)

    def fully_separated(self, alpha, cl_static, f):
        """C_l,fs(alpha) (module docstring)."""
        line = self.cl_alpha * (wrap(alpha) - self.alpha0)
        one_m_f = 1.0 - f
        with np.errstate(divide="ignore", invalid="ignore"):
            cl_fs = (cl_static - line * f) / one_m_f
        return np.where(one_m_f > F_ONE, cl_fs, 0.5 * cl_static)

    # -- states -----------------------------------------------------------------------------
    def steady(self, alpha, cl_static) -> np.ndarray:
        """The states at rest at alpha: x1 = A1 alpha, x2 = A2 alpha, x3 = C_l,alpha (alpha -
        alpha_0), x4 = f_st(alpha)."""
        c = self.constants
        a = wrap(alpha)
        return np.stack([c.A1 * a, c.A2 * a, self.cl_alpha * (a - self.alpha0),
                         self.separation(a, cl_static)])

    def weight(self, alpha, W):
        """The share of the unsteady model (AeroDyn's UA cut-out blend, module docstring)."""
        w = 1.0 - blend_cosine(np.abs(wrap(alpha)), UA_CUTOUT_BLEND, UA_CUTOUT)
        w *= blend_cosine(np.abs(W), W_OFF, W_ON)
        return np.where(self.active, w, 0.0)

    def _time_unit(self, W):
        with np.errstate(divide="ignore"):
            return np.clip(self.half_chord / np.abs(W), *T_U_BOUNDS)

    def step(self, x: np.ndarray, alpha, W, cl_static, h: float) -> np.ndarray:
        """The states after h seconds with alpha, W held (module docstring); cl_static is the
        static C_l at alpha (for the blend towards the steady states)."""
        c = self.constants
        a = wrap(alpha)
        tu = self._time_unit(W)
        tau1, tau2, taup, tauf = tu / c.b1, tu / c.b2, c.T_p * tu, c.T_f * tu
        e1, e2, ep, ef = (np.exp(-h / tau) for tau in (tau1, tau2, taup, tauf))
        d1 = x[0] - c.A1 * a
        d2 = x[1] - c.A2 * a
        x1 = c.A1 * a + d1 * e1
        x2 = c.A2 * a + d2 * e2
        lift = self.cl_alpha * (a - self.alpha0)
        x3 = lift + (x[2] - lift) * ep + self.cl_alpha * (d1 * tau1 * (e1 - ep) / (tau1 - taup)
                                                           + d2 * tau2 * (e2 - ep) / (tau2 - taup))
        alpha_f = x3 / self.cl_alpha + self.alpha0
        f_target = self.separation(alpha_f, self.static(alpha_f)[0])
        x4 = f_target + (x[3] - f_target) * ef
        new = np.stack([x1, x2, x3, x4])
        w = self.weight(a, W)
        if np.all(w == 1.0):
            return new
        blended = w * new + (1.0 - w) * self.steady(a, cl_static)
        return np.where(self.active, blended, x)       # a station without UA keeps its states

    def derivatives(self, x: np.ndarray, alpha, W) -> np.ndarray:
        """dx/dt (module docstring)."""
        c = self.constants
        a = wrap(alpha)
        tu = self._time_unit(W)
        alpha_e = a * (1.0 - c.A1 - c.A2) + x[0] + x[1]
        alpha_f = x[2] / self.cl_alpha + self.alpha0
        f_target = self.separation(alpha_f, self.static(alpha_f)[0])
        rate = np.stack([c.b1 * (c.A1 * a - x[0]) / tu, c.b2 * (c.A2 * a - x[1]) / tu,
                         (self.cl_alpha * (alpha_e - self.alpha0) - x[2]) / (c.T_p * tu),
                         (f_target - x[3]) / (c.T_f * tu)])
        return np.where(self.active, rate, 0.0)

    # -- outputs ----------------------------------------------------------------------------
    def coefficients(self, x: np.ndarray, alpha, W, cl_static, cd_static):
        """(C_l, C_d) of the states at alpha, W, blended with the static ones there."""
        c = self.constants
        a = wrap(alpha)
        alpha_e = a * (1.0 - c.A1 - c.A2) + x[0] + x[1]
        cl_e, cd_e = self.static(alpha_e)
        f_e = self.separation(alpha_e, cl_e)
        x4 = np.clip(x[3], 0.0, 1.0)
        cl_circ = x4 * self.cl_alpha * (alpha_e - self.alpha0) + (1.0 - x4) * self.fully_separated(alpha_e, cl_e, f_e)
        d_cd = 0.5 * (np.sqrt(f_e) - np.sqrt(x4)) - 0.25 * (f_e - x4)
        cd = cd_e + (a - alpha_e) * cl_circ + (cd_e - self.cd0) * d_cd
        w = self.weight(a, W)
        return w * cl_circ + (1.0 - w) * cl_static, w * cd + (1.0 - w) * cd_static
