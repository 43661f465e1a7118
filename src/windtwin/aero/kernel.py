"""The BEM station kernel: inflow, induction, residual and loads of every blade station at once.

All stations of all blades are evaluated together on flat, blade-major arrays (index
m = b * n_stations + s). The kernel has no solver in it: the cold and warm solvers
(`aero.cold`, `aero.warm`) find the root of its residual, and induction is an explicit stage,
so a caller can also give the inductions itself (a dynamic-inflow model filtering the
quasi-steady ones). The stages, in the order a solve uses them:

1. `operating_point(wind, omega, pitch, v_struct, rho, azimuth)`: the checked inputs.
2. `inflow(op)`: the velocity components of each station (azimuth psi of the blade, beta the
   upwind cone angle, tau the nose-up shaft tilt, U the wind, v the element's structural
   out-of-plane velocity seen at the station, positive downwind):
       Vx = U (cos tau cos beta + sin tau sin beta cos psi) - v,
       Vy = Omega r cos beta + U sin tau sin psi            (CCBlade's windComponents, yaw 0),
   theta = twist + pitch. U may differ per blade and station, psi per blade.
3. `residual(phi, args)`: with sigma' = B c / (2 pi r) and alpha = phi - theta,
       cn = cl cos phi + cd sin phi,  ct = cl sin phi - cd cos phi,
       F = Ftip Fhub,  Ftip = 2/pi acos(exp(-B/2 (Rtip - r) / (r |sin phi|))),
                       Fhub = 2/pi acos(exp(-B/2 (r - Rhub) / (Rhub |sin phi|)))
       (Ning 2014 eq. 9; Moriarty & Hansen 2005, AeroDyn theory manual, NREL/TP-500-36881,
       eqs. 4-5),
       k = sigma' cn / (4 F sin phi |sin phi|),  k' = sigma' ct / (4 F sin phi cos phi)
       (Ning 2014 eqs. 13, 15; k' changes sign with Vx, as in CCBlade.jl),
       a = k / (1 + k) for k <= 2/3 (momentum), else Buhl's high-induction relation
       (Buhl 2005, NREL/TP-500-36834: CT = 8/9 + (4F - 40/9) a + (50/9 - 4F) a^2, solved for
       a as in Ning 2014 eq. 20); a' = k' / (1 - k'),
       R(phi) = Vy sin phi / (1 - a) - Vx cos phi (1 - k')
   (Ning 2014 eq. 22 multiplied by Vy, so that it stays finite as Vy -> 0).
4. The flow at each station, either
   - `stations_at_phi`: at the solver's phi, the inductions of step 3 (the quasi-steady ones)
     and W = Vx (1 - a) / sin phi where |sin phi| >= |cos phi|, else Vy (1 + a') / cos phi; a
     station without a bracket gets the no-induction flow (phi = atan2(Vx, Vy)); or
   - `stations_at_induction`: at GIVEN inductions a, a', by the velocity triangle
       phi = atan2(Vx (1 - a), Vy (1 + a')),  W = |(Vx (1 - a), Vy (1 + a'))|.
   At a root of R the two agree (R = 0 is Vy (1 + a') sin phi = Vx (1 - a) cos phi; for the
   NREL 5-MW from a < 0 to a = 1, rotor turning backwards included, to 1e-9 rad). Where Vy ~ 0
   (parked rotor) or Vx ~ 0 (no wind) the factors are not fixed by the flow (a' or a grows
   without bound as its velocity vanishes), and the triangle gives the flow of the factors,
   not the solver's.
5. `rotor_result`: loads per unit length fn = 1/2 rho W^2 c cn (out of the coned rotor plane,
   positive downwind), ft = 1/2 rho W^2 c ct (in the direction of rotation), lumped onto the
   elements and integrated over the rotor by `aero.rotor`, as a `BEMResult`.

Ning 2014: "A simple solution method for the blade element momentum equations with guaranteed
convergence", Wind Energy 17:1327-1345.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from windtwin.aero import compiled
from windtwin.aero.rotor import RotorStations
from windtwin.errors import InputError

KINEMATIC_VISCOSITY_AIR = 1.464e-5  # m^2/s, AeroDyn 15 default KinVisc (NREL 5-MW deck)
ZERO_VELOCITY = 1e-9    # m/s, a velocity component below this counts as zero
PITCH_LIMIT = np.pi / 2
MOMENTUM_LIMIT = 2.0 / 3.0   # k above which Buhl's relation replaces momentum (a > 0.4)


@dataclass
class BEMResult:
    """BEM loads at one operating point. Spanwise arrays have shape (n_blades, n_stations);
    `r` (n_stations,) is along the blade from the rotor centre (m). Angles in rad, loads per
    unit length N/m. From a solver, `a`, `ap` are the quasi-steady inductions it converged
    to; from `loads_at_induction`, the inductions it was given."""

    element_force: np.ndarray   # (n_blades, n_elements) out-of-plane force per element, N, + downwind
    torque: float               # N m, aerodynamic torque on the low-speed shaft
    thrust: float               # N, along the shaft, + downwind
    power: float                # W, torque * omega
    cp: float
    ct: float
    cq: float
    tsr: float
    converged: bool             # solver: every station bracketed and closed to tol; given induction: True
    r: np.ndarray
    a: np.ndarray
    ap: np.ndarray
    alpha: np.ndarray
    phi: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    fn: np.ndarray              # N/m normal to the coned rotor plane, + downwind
    ft: np.ndarray              # N/m in the direction of rotation
    F: np.ndarray               # Prandtl loss factor
    W: np.ndarray               # m/s relative speed
    station_converged: np.ndarray
    element_inplane_force: np.ndarray = field(default=None)  # (n_blades, n_elements) int ft dr, N
    element_torque: np.ndarray = field(default=None)         # (n_blades, n_elements) int ft r cos(beta) dr, N m
    v_rel: np.ndarray = field(default=None)  # (n_blades, n_elements) out-of-plane relative wind at each element, m/s
    wind: float = 0.0           # m/s; with a wind per station, its disc mean (RotorStations.disc_mean)
    omega: float = 0.0
    pitch: float = 0.0
    rho: float = 0.0

    def summary(self) -> dict:
        """Rotor-level figures as plain floats (the CLI's --json)."""
        return {"cp": self.cp, "ct": self.ct, "cq": self.cq, "aero_power_w": self.power,
                "thrust_n": self.thrust, "aero_torque_nm": self.torque, "tsr": self.tsr,
                "converged": bool(self.converged), "wind_speed_m_s": self.wind,
                "rotor_speed_rad_s": self.omega, "rotor_speed_rpm": self.omega * 30.0 / np.pi,
                "pitch_deg": float(np.degrees(self.pitch)), "air_density_kg_m3": self.rho,
                "element_force_n": self.element_force.tolist()}


class OperatingPoint(NamedTuple):
    """Checked inputs of one evaluation (`StationKernel.operating_point`)."""

    wind: float | np.ndarray      # m/s: a float, or (n_blades, n_stations) one per station
    omega: float                  # rad/s
    pitch: float                  # rad
    v_struct: np.ndarray          # (n_blades, n_elements) m/s, + downwind
    rho: float                    # kg/m^3
    azimuth: float | np.ndarray   # rad: blade 1's (float) or every blade's (n_blades,)


class StationArgs(NamedTuple):
    """Per-station arguments of the residual (flat, blade-major), broadcastable with phi."""

    vx: np.ndarray
    vy: np.ndarray
    theta: np.ndarray
    sig4: np.ndarray        # sigma' / 4
    sig4x: np.ndarray       # +-sigma' / 4 for k' (sign of Vx), 0 without tangential induction
    offset: np.ndarray      # polar segment-table offset of the station
    ntip: np.ndarray        # -B/2 (R - r) / r
    nhub: np.ndarray        # -B/2 (r - Rhub) / Rhub

    def take(self, idx):
        """The stations idx (None: all) as columns, to broadcast with phi of shape (n, K)."""
        if idx is None:
            return StationArgs(*(a[:, None] for a in self))
        return StationArgs(*(a[idx][:, None] for a in self))

    def subset(self, idx):
        """The stations idx, flat."""
        return StationArgs(*(a[idx] for a in self))


class KernelTerms(NamedTuple):
    """Intermediate terms of the residual at one set of phi (same shape as phi)."""

    s: np.ndarray
    c: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cn: np.ndarray
    ct: np.ndarray
    F: np.ndarray
    k: np.ndarray
    kp: np.ndarray          # k' cos(phi)
    inv1ma: np.ndarray      # 1 / (1 - a)
    a_buhl: np.ndarray | None
    seg: np.ndarray         # polar segment index


class StationFlow(NamedTuple):
    """The flow at every station (flat, blade-major): what the loads are computed from."""

    phi: np.ndarray
    a: np.ndarray
    ap: np.ndarray
    W: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cn: np.ndarray
    ct: np.ndarray
    F: np.ndarray
    converged: np.ndarray


def finite_scalar(name: str, value, expected: str) -> float:
    """float(value), or InputError(name, value, expected) unless it is a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(name, value, expected) from None
    if not math.isfinite(x):
        raise InputError(name, value, expected)
    return x


def _as_array(name: str, value, expected: str) -> np.ndarray:
    try:
        return np.asarray(value, float)
    except (TypeError, ValueError):
        raise InputError(name, value, expected) from None


def prandtl_loss(abs_s, ntip, nhub, tip_loss: bool = True, hub_loss: bool = True):
    """F = Ftip Fhub, Ftip = 2/pi acos(exp(-B/2 (R - r)/(r |sin phi|))), Fhub alike
    (Ning 2014 eq. 9; AeroDyn theory manual eqs. 4-5); ntip, nhub are the exponents' factors
    -B/2 (R - r)/r, -B/2 (r - Rhub)/Rhub; F is kept >= 1e-300."""
    F = None
    n = 0
    for on, neg in ((tip_loss, ntip), (hub_loss, nhub)):
        if on:
            f = np.divide(neg, abs_s)
            np.exp(f, out=f)
            np.arccos(f, out=f)
            F = f if F is None else np.multiply(F, f, out=F)
            n += 1
    if F is None:
        return np.ones_like(abs_s)
    F *= (2.0 / np.pi) ** n
    np.maximum(F, 1e-300, out=F)
    return F


def buhl_induction(F, k):
    """Buhl's high-induction axial induction for k > 2/3 (Buhl 2005, NREL/TP-500-36834;
    Ning 2014 eq. 20): a = (g1 - sqrt(g2)) / g3, evaluated as (2Fk - 4/9) / (g1 + sqrt(g2))
    where that denominator is not small, g1 = 2Fk - (10/9 - F), g2 = 2Fk - F (4/3 - F),
    g3 = 2Fk - (25/9 - 2F)."""
    two_fk = F * k
    two_fk *= 2.0
    g1 = two_fk + F
    g1 -= 10.0 / 9.0
    g2 = (4.0 / 3.0) - F
    g2 *= F
    np.subtract(two_fk, g2, out=g2)
    np.maximum(g2, 0.0, out=g2)
    sq = np.sqrt(g2, out=g2)
    den_r = g1 + sq
    num = two_fk
    num -= 4.0 / 9.0
    a = np.divide(num, den_r, out=num)
    small = np.abs(den_r) <= 1e-9
    if small.any():
        g3 = 2 * F * k - (25.0 / 9.0 - 2 * F)
        a = np.where(small, (g1 - sq) / g3, a)
    return a


class StationKernel:
    """The station equations of one rotor (`RotorStations`), stage by stage (module docstring).

    The residual and `stations_at_phi` divide by zero at quadrant ends on purpose: a caller
    runs them under np.errstate(all="ignore"), as the solvers do.
    """

    def __init__(self, rotor: RotorStations, tip_loss: bool = True, hub_loss: bool = True,
                 tangential_induction: bool = True, kinematic_viscosity: float = KINEMATIC_VISCOSITY_AIR):
        self.rotor = rotor
        self.polars = rotor.polars
        self.tip_loss, self.hub_loss = bool(tip_loss), bool(hub_loss)
        self.tangential_induction = bool(tangential_induction)
        self.nu = float(kinematic_viscosity)
        B, S, r = rotor.n_blades, rotor.n_stations, rotor.r
        self.shape = (B, S)
        rt = np.tile(r, B)
        self.chord = np.tile(rotor.chord, B)
        self.twist = np.tile(rotor.twist, B)
        sigma = B * self.chord / (2 * np.pi * rt)
        self.sig4 = sigma / 4.0
        self.ntip = -(0.5 * B * (rotor.r_tip - rt) / rt)
        self.nhub = -(0.5 * B * (rt - rotor.r_hub) / rotor.r_hub)
        self.offset = self.polars.segment_offsets[np.tile(np.arange(S), B)]
        self._sig4x = self.sig4 if self.tangential_induction else np.zeros_like(self.sig4)
        self._vx_gain = np.cos(rotor.tilt) * np.cos(rotor.cone)
        self._vy_r = np.cos(rotor.cone) * rt
        self.implementation = compiled.kernel_choice()     # "numpy" or "numba" (WINDTWIN_KERNEL)
        self._compiled = self._compiled_residual() if self.implementation == "numba" else None

    def _compiled_residual(self):
        """The compiled residual bound to this rotor's polar tables (`aero.jitted`), or None
        when the polars stay on the numpy path (`compiled.polar_tables`)."""
        tables = compiled.polar_tables(self.polars)
        if tables is None:
            return None
        n_loss = int(self.tip_loss) + int(self.hub_loss)
        flags = (self.tip_loss, self.hub_loss, (2.0 / np.pi) ** n_loss, MOMENTUM_LIMIT)
        residual_2d = compiled.load().residual_2d
        no_segment = np.zeros((1, 1), dtype=np.intp)
        as_2d = compiled.as_2d

        def residual(phi, args: StationArgs, segment):
            """R and KernelTerms as the numpy path, or None where it must do them itself."""
            if type(phi) is not np.ndarray or phi.dtype != np.float64 or not 1 <= phi.ndim <= 2:
                return None
            use_segment = segment is not None
            seg2 = as_2d(segment) if use_segment else no_segment
            try:
                terms, seg, any_big = residual_2d(as_2d(phi), *map(as_2d, args), seg2, use_segment, *tables, *flags)
            except ValueError:          # arguments that do not broadcast to phi's shape
                return None
            if phi.ndim == 1:
                terms, seg = terms[:, 0], seg[0]
            R, s, c, cl, cd, cn, ct, F, k, kp, inv1ma, a_buhl = terms
            return R, KernelTerms(s, c, cl, cd, cn, ct, F, k, kp, inv1ma, a_buhl if any_big else None,
                                  segment if use_segment else seg)

        return residual

    # ------------------------------------------------------------------ 1. inputs
    def operating_point(self, wind, omega, pitch, v_struct=0.0, rho=None, azimuth=0.0) -> OperatingPoint:
        """The checked inputs: wind U (m/s, >= 0, along the horizontal, downwind; a number or an
        array broadcastable to (n_blades, n_stations)), rotor speed omega (rad/s), collective
        pitch (rad, within +-pi/2), element structural velocities v_struct (m/s, + downwind;
        scalar or (n_blades, n_elements)), air density rho (kg/m^3, None: the turbine's),
        azimuth (rad, 0 = up) of blade 1 (the others follow at 2 pi / B) or of each blade
        (n_blades,). Anything else: InputError naming the field."""
        U = self._wind(wind)
        om = finite_scalar("omega", omega, "a finite rotor speed (rad/s)")
        p = finite_scalar("pitch", pitch, "a finite blade pitch within +-pi/2 rad (+-90 deg)")
        if abs(p) > PITCH_LIMIT + 1e-12:
            raise InputError("pitch", pitch, "a blade pitch within +-pi/2 rad (+-90 deg)")
        rho_v = self.rotor.turbine.air_density if rho is None else rho
        rho_v = finite_scalar("rho", rho_v, "a finite air density > 0 kg/m^3")
        if rho_v <= 0:
            raise InputError("rho", rho_v, "a finite air density > 0 kg/m^3")
        psi = self._azimuth(azimuth)
        return OperatingPoint(U, om, p, self._element_velocities(v_struct), rho_v, psi)

    def _wind(self, wind):
        scalar = "a finite wind speed >= 0 m/s"
        if not isinstance(wind, float):
            arr = _as_array("wind", wind, scalar)
            if arr.ndim > 0:
                return self._wind_per_station(arr)
        U = finite_scalar("wind", wind, scalar)
        if U < 0:
            raise InputError("wind", wind, scalar)
        return U

    def _wind_per_station(self, wind: np.ndarray) -> np.ndarray:
        expected = f"a wind speed >= 0 m/s, or finite ones broadcastable to {self.shape} (n_blades, n_stations)"
        U = wind
        if wind.shape != self.shape:        # np.broadcast_to costs more than the checks: only when needed
            try:
                U = np.broadcast_to(wind, self.shape)
            except ValueError:
                raise InputError("wind", f"shape {wind.shape}", expected) from None
        # two reductions for both checks: a NaN makes the minimum NaN, an infinity the maximum
        if not (U.min() >= 0.0 and U.max() < math.inf):
            raise InputError("wind", "non-finite or negative entry", expected)
        return U

    def _azimuth(self, azimuth):
        scalar = "a finite azimuth (rad)"
        if not isinstance(azimuth, float):
            psi = _as_array("azimuth", azimuth, scalar)
            if psi.ndim > 0:
                return self._azimuth_per_blade(psi)
        return finite_scalar("azimuth", azimuth, scalar)

    def _azimuth_per_blade(self, psi: np.ndarray) -> np.ndarray:
        n_blades = self.rotor.n_blades
        expected = f"blade 1's azimuth, or one finite azimuth per blade, shape ({n_blades},) (rad)"
        if psi.shape != (n_blades,):
            raise InputError("azimuth", f"shape {psi.shape}", expected)
        if not np.all(np.isfinite(psi)):
            raise InputError("azimuth", "non-finite entry", expected)
        return psi

    def _element_velocities(self, v_struct) -> np.ndarray:
        try:
            v = np.asarray(v_struct, float)
        except (TypeError, ValueError):
            raise InputError("v_struct", v_struct, "a number or an array (n_blades, n_elements) in m/s") from None
        shape = (self.rotor.n_blades, self.rotor.n_elements)
        if v.ndim == 0:
            v = np.full(shape, float(v))
        elif v.shape != shape:
            raise InputError("v_struct", f"shape {v.shape}", f"a scalar or shape {shape} (n_blades, n_elements)")
        if not np.isfinite(v).all():
            raise InputError("v_struct", "non-finite entry", "finite velocities (m/s)")
        return v

    def blade_azimuths(self, azimuth) -> np.ndarray:
        """(n_blades,) azimuth of every blade: blade 1's plus 2 pi b / B, or as given."""
        if isinstance(azimuth, np.ndarray):
            return azimuth
        return azimuth + self.rotor.blade_azimuth_offsets

    # ------------------------------------------------------------------ 2. inflow
    def inflow(self, op: OperatingPoint) -> StationArgs:
        """Station inflow Vx, Vy, theta (module docstring, step 2) with the station constants
        of the residual; sets the polars' Reynolds-number tables (W0 c / nu, W0 = |(Vx, Vy)|,
        the mean over the blades per station) when an airfoil has several."""
        rotor = self.rotor
        U = op.wind
        v_station = rotor.station_velocity(op.v_struct)                          # (B, S)
        if rotor.tilt == 0.0:
            vx = (U * self._vx_gain - v_station).ravel()
            vy = op.omega * self._vy_r
        else:
            beta, tau = rotor.cone, rotor.tilt
            psi_b = self.blade_azimuths(op.azimuth)
            gain = np.cos(tau) * np.cos(beta) + np.sin(tau) * np.sin(beta) * np.cos(psi_b)
            vx = (U * gain[:, None] - v_station).ravel()
            if isinstance(U, np.ndarray):
                crossflow = ((U * np.sin(tau)) * np.sin(psi_b)[:, None]).ravel()
            else:
                crossflow = np.repeat(U * np.sin(tau) * np.sin(psi_b), self.shape[1])
            vy = op.omega * self._vy_r + crossflow
        theta = self.twist + op.pitch
        if self.polars.multi_re:
            re = np.hypot(vx, vy) * self.chord / self.nu
            self.polars.set_reynolds(re.reshape(self.shape).mean(axis=0))
        sig4x = np.where(vx < 0, -self._sig4x, self._sig4x)     # k' changes sign with Vx (CCBlade.jl)
        return StationArgs(vx, vy, theta, self.sig4, sig4x, self.offset, self.ntip, self.nhub)

    # ------------------------------------------------------------------ 3. residual
    def residual(self, phi, args: StationArgs, segment=None):
        """Residual R(phi) and the induction terms at inflow angles phi (module docstring,
        step 3; `args` broadcast with phi):
            k = sigma' cn / (4 F sin phi |sin phi|),   k' cos phi = +-sigma' ct / (4 F sin phi),
            1 / (1 - a) = 1 + k (k <= 2/3) or Buhl's relation,
            R = Vy sin phi / (1 - a) - Vx (cos phi - k' cos phi).
        `segment` pins each station's polar to one linear piece (StationPolars.segment_lookup).
        With the compiled kernel (`aero.compiled`) the same equations run in one loop."""
        if self._compiled is not None:
            out = self._compiled(phi, args, segment)
            if out is not None:
                return out
        s = np.sin(phi)
        c = np.cos(phi)
        cl, cd, seg = self.polars.segment_lookup(args.offset, phi - args.theta, segment)
        cn = cl * c
        cn += cd * s
        ct = cl * s
        ct -= cd * c
        abs_s = np.abs(s)
        F = prandtl_loss(abs_s, args.ntip, args.nhub, self.tip_loss, self.hub_loss)
        Fs = F * s
        k = Fs * abs_s
        np.divide(cn, k, out=k)
        k *= args.sig4
        kp = np.divide(ct, Fs)                      # k' cos(phi): finite at phi = +-pi/2
        kp *= args.sig4x
        big = k > MOMENTUM_LIMIT
        if big.any():
            a_buhl = buhl_induction(F, k)
            inv1ma = np.where(big, 1.0 / np.maximum(1.0 - a_buhl, 1e-300), 1.0 + k)
        else:
            a_buhl = None
            inv1ma = k + 1.0
        R = args.vy * s
        R *= inv1ma
        R -= args.vx * (c - kp)
        return R, KernelTerms(s, c, cl, cd, cn, ct, F, k, kp, inv1ma, a_buhl, seg)

    # ------------------------------------------------------------------ 4. flow at the stations
    def stations_at_phi(self, args: StationArgs, phi, t: KernelTerms, converged, bracketed) -> StationFlow:
        """The flow at the solver's phi (module docstring, step 4): the quasi-steady
        a = k / (1 + k) (or Buhl), a' = k' / (1 - k'), W = Vx (1 - a) / sin phi where
        |sin phi| >= |cos phi| else Vy (1 + a') / cos phi. Stations without a bracket, or with
        any non-finite remainder, get the no-induction flow and are marked not converged."""
        vx, vy, theta = args.vx, args.vy, args.theta
        sphi, cphi, k, kp_cos = t.s, t.c, t.k, t.kp
        cl, cd, cn, ct = t.cl, t.cd, t.cn, t.ct
        a = k / (1.0 + k) if t.a_buhl is None else np.where(k <= MOMENTUM_LIMIT, k / (1.0 + k), t.a_buhl)
        kp = kp_cos / cphi
        one_m_kp = 1.0 - kp
        ap = kp / one_m_kp
        w_ax = np.abs(vx / t.inv1ma / sphi)       # Vx (1 - a) / sin(phi)
        w_tg = np.abs(vy / one_m_kp / cphi)       # Vy (1 + a') / cos(phi)
        W = np.where(np.abs(sphi) >= np.abs(cphi), w_ax, w_tg)
        all_finite = bool(np.isfinite(W + a + ap).all()) and bool(bracketed.all())
        if all_finite:
            return StationFlow(phi, a, ap, W, cl, cd, cn, ct, t.F, converged)
        W = np.where(np.isfinite(W), W, np.where(np.isfinite(w_ax), w_ax, w_tg))
        bad = ~bracketed | ~np.isfinite(W) | ~np.isfinite(a) | ~np.isfinite(ap)
        if bad.any():
            bad &= np.hypot(vx, vy) >= ZERO_VELOCITY
        if bad.any():
            phi = np.where(bad, np.arctan2(vx, vy), phi)
            cl0, cd0, _ = self.polars.segment_lookup(args.offset, phi - theta)
            cl = np.where(bad, cl0, cl)
            cd = np.where(bad, cd0, cd)
            cn = np.where(bad, cl0 * np.cos(phi) + cd0 * np.sin(phi), cn)
            ct = np.where(bad, cl0 * np.sin(phi) - cd0 * np.cos(phi), ct)
            W = np.where(bad, np.hypot(vx, vy), W)
            a = np.where(bad, 0.0, a)
            ap = np.where(bad, 0.0, ap)
            converged = converged & ~bad
        still = ~(np.isfinite(a) & np.isfinite(ap))
        if still.any():
            a = np.where(still, 0.0, a)
            ap = np.where(still, 0.0, ap)
        return StationFlow(phi, a, ap, W, cl, cd, cn, ct, t.F, converged)

    def stations_at_induction(self, args: StationArgs, a, ap) -> StationFlow:
        """The flow at GIVEN axial and tangential inductions a, a' (numbers or arrays
        broadcastable to (n_blades, n_stations)) by the velocity triangle (module docstring,
        step 4): phi = atan2(Vx (1 - a), Vy (1 + a')), W = |(Vx (1 - a), Vy (1 + a'))|; F is
        the Prandtl factor at that phi (reported, not used)."""
        a = self._induction("a", a)
        ap = self._induction("ap", ap)
        ux = args.vx * (1.0 - a)
        uy = args.vy * (1.0 + ap)
        phi = np.arctan2(ux, uy)
        W = np.hypot(ux, uy)
        cl, cd, _ = self.polars.segment_lookup(args.offset, phi - args.theta)
        s, c = np.sin(phi), np.cos(phi)
        cn = cl * c + cd * s
        ct = cl * s - cd * c
        with np.errstate(divide="ignore"):    # sin phi = 0: exp(-inf) = 0, F = 1
            F = prandtl_loss(np.abs(s), args.ntip, args.nhub, self.tip_loss, self.hub_loss)
        return StationFlow(phi, a, ap, W, cl, cd, cn, ct, F, np.ones(len(phi), bool))

    def _induction(self, name: str, value) -> np.ndarray:
        expected = (f"finite induction factors, a number or an array broadcastable to {self.shape} "
                    "(n_blades, n_stations)")
        try:
            x = np.broadcast_to(np.asarray(value, float), self.shape)
        except (TypeError, ValueError):
            raise InputError(name, f"shape {np.shape(value)}", expected) from None
        if not np.all(np.isfinite(x)):
            raise InputError(name, "non-finite entry", expected)
        return x.ravel()

    # ------------------------------------------------------------------ 5. loads
    def rotor_result(self, op: OperatingPoint, args: StationArgs, flow: StationFlow) -> BEMResult:
        """Loads per unit length fn, ft = 1/2 rho W^2 c (cn, ct), their element and rotor
        integrals (`RotorStations.integrate`) and the rotor coefficients."""
        rotor = self.rotor
        shape = self.shape
        U, om, v, rho = op.wind, op.omega, op.v_struct, op.rho
        q = flow.W * flow.W
        q *= self.chord
        q *= 0.5 * rho
        fn = (q * flow.cn).reshape(shape)
        ft = (q * flow.ct).reshape(shape)
        loads = rotor.integrate(fn, ft)
        power = loads.torque * om
        if not isinstance(U, np.ndarray):
            v_rel = (U * self._vx_gain) - v
        else:
            v_rel = rotor.element_mean(U) * self._vx_gain - v
            U = rotor.disc_mean(U)
        qdisc = 0.5 * rho * U * U * rotor.area
        if U > 0:
            cp = power / (qdisc * U)
            ctr = loads.thrust / qdisc
            cq = loads.torque / (qdisc * rotor.r_disk)
            tsr = om * rotor.r_disk / U
        else:
            cp = ctr = cq = tsr = 0.0
        phi = flow.phi
        return BEMResult(
            element_force=loads.element_force, torque=loads.torque, thrust=loads.thrust, power=power,
            cp=float(cp), ct=float(ctr), cq=float(cq), tsr=float(tsr),
            converged=bool(flow.converged.all()), r=rotor.r.copy(), a=flow.a.reshape(shape),
            ap=flow.ap.reshape(shape),
            alpha=(np.mod(phi - args.theta + np.pi, 2 * np.pi) - np.pi).reshape(shape),
            phi=phi.reshape(shape), cl=flow.cl.reshape(shape), cd=flow.cd.reshape(shape), fn=fn, ft=ft,
            F=flow.F.reshape(shape), W=flow.W.reshape(shape),
            station_converged=flow.converged.reshape(shape),
            element_inplane_force=loads.element_inplane, element_torque=loads.element_torque,
            v_rel=v_rel, wind=U, omega=om, pitch=op.pitch, rho=rho)

    def loads_at_induction(self, op: OperatingPoint, a, ap) -> BEMResult:
        """Inflow, the flow at the given inductions and the loads, in one call."""
        args = self.inflow(op)
        return self.rotor_result(op, args, self.stations_at_induction(args, a, ap))
