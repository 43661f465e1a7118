"""The steady operating point of the closed loop at a mean wind speed (trim).

At equilibrium the rotor speed is constant, so the aerodynamic torque balances what the
drivetrain needs at that speed: the generator torque the controller's torque law gives,
referred through the gearbox, plus the drivetrain's viscous losses. The drivetrain's needs
come from its own state equations (A x + B u = 0 with the rotor speed fixed), so the losses of
any parameter set are counted without a second formula.

Below rated the pitch sits at its minimum and the speed is the root of the torque balance
(bracketed, Brent). Above rated the baseline controller holds the generator speed at its
pitch-control reference with constant power, and the pitch is the root of the same balance.
This is the trim the twin starts from, and the `windtwin steady` command.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from windtwin.errors import InputError


@dataclass
class OperatingPoint:
    wind_speed: float  # m/s
    rotor_speed: float  # rad/s
    generator_speed: float  # rad/s
    pitch: float  # rad
    generator_torque: float  # N m (HSS)
    aero_torque: float  # N m (LSS)
    thrust: float  # N
    aero_power: float  # W
    electrical_power: float  # W
    region: str
    bem: object = None  # BEMResult at the point

    def as_dict(self) -> dict:
        return {
            "wind_speed_m_s": self.wind_speed,
            "rotor_speed_rpm": self.rotor_speed * 30.0 / np.pi,
            "generator_speed_rpm": self.generator_speed * 30.0 / np.pi,
            "pitch_deg": float(np.degrees(self.pitch)),
            "generator_torque_knm": self.generator_torque / 1e3,
            "aero_torque_knm": self.aero_torque / 1e3,
            "thrust_kn": self.thrust / 1e3,
            "aero_power_kw": self.aero_power / 1e3,
            "electrical_power_kw": self.electrical_power / 1e3,
            "tsr": float(getattr(self.bem, "tsr", float("nan"))) if self.bem is not None else float("nan"),
            "cp": float(getattr(self.bem, "cp", float("nan"))) if self.bem is not None else float("nan"),
            "region": self.region,
        }


def required_aero_torque_coefficients(drivetrain_ss) -> tuple[float, float]:
    """(c_omega, c_em): the steady T_a the drivetrain needs is c_omega * omega_r + c_em * T_em.

    Solved from the drivetrain's own equations: unknowns are the states and T_a, equations
    A x + B [T_a, T_em] = 0 and omega_r(x) = omega.
    """
    A, B, C = (np.asarray(m, dtype=float) for m in (drivetrain_ss.A, drivetrain_ss.B, drivetrain_ss.C))
    ia, ie = drivetrain_ss.inputs.index("T_a"), drivetrain_ss.inputs.index("T_em")
    iw = drivetrain_ss.outputs.index("omega_r")
    n = A.shape[0]
    lhs = np.zeros((n + 1, n + 1))
    lhs[:n, :n] = A
    lhs[:n, n] = B[:, ia]
    lhs[n, :n] = C[iw]
    # equilibrate rows and columns: momenta (~1e7) and compliances (~1e-9) differ by decades
    row = 1.0 / np.maximum(np.abs(lhs).max(axis=1), 1e-300)
    scaled = lhs * row[:, None]
    col = 1.0 / np.maximum(np.abs(scaled).max(axis=0), 1e-300)
    scaled = scaled * col[None, :]

    def solve(omega, t_em):
        rhs = np.concatenate([-B[:, ie] * t_em, [omega]]) * row
        return np.linalg.solve(scaled, rhs)[n] * col[n]

    return float(solve(1.0, 0.0)), float(solve(0.0, 1.0))


def operating_point(
    bem,
    drivetrain_ss,
    gearbox_ratio: float,
    torque_law,
    wind_speed: float,
    speed_reference: float,
    rated_torque: float,
    efficiency,
    pitch_min: float = 0.0,
    pitch_max: float = np.pi / 2,
    omega_min: float = 1e-3,
) -> OperatingPoint:
    """Trim the closed loop at `wind_speed` (m/s).

    torque_law(generator_speed) -> steady generator torque below rated (N m);
    speed_reference: generator-speed reference of the pitch loop (rad/s); rated_torque:
    generator torque in region 3 at that speed (N m); efficiency(torque, speed) -> eta.
    """
    if not np.isfinite(wind_speed) or wind_speed <= 0:
        raise InputError("wind", wind_speed, "a positive, finite wind speed in m/s")
    c_w, c_em = required_aero_torque_coefficients(drivetrain_ss)
    ng = gearbox_ratio

    def imbalance(omega, pitch, t_gen):
        res = bem.solve(wind_speed, omega, pitch)
        return res.torque - (c_w * omega + c_em * t_gen), res

    def below_rated(omega):
        return imbalance(omega, pitch_min, torque_law(ng * omega))[0]

    omega_ref = speed_reference / ng
    f_ref = below_rated(omega_ref)
    if f_ref <= 0.0:
        lo = omega_min
        if below_rated(lo) <= 0.0:
            omega, region = lo, "parked"
        else:
            omega = brentq(below_rated, lo, omega_ref, xtol=1e-12, rtol=1e-12)
            region = "below rated"
        pitch, t_gen = pitch_min, torque_law(ng * omega)
    else:
        omega, t_gen = omega_ref, rated_torque

        def above(pitch):
            return imbalance(omega, pitch, t_gen)[0]

        if above(pitch_max) > 0.0:
            raise InputError("wind", wind_speed, "a wind speed the rotor can be pitched to hold rated speed at")
        pitch = brentq(above, pitch_min, pitch_max, xtol=1e-12, rtol=1e-12)
        region = "above rated"
    _, res = imbalance(omega, pitch, t_gen)
    omega_g = ng * omega
    return OperatingPoint(
        wind_speed=wind_speed,
        rotor_speed=omega,
        generator_speed=omega_g,
        pitch=pitch,
        generator_torque=t_gen,
        aero_torque=float(res.torque),
        thrust=float(res.thrust),
        aero_power=float(res.torque * omega),
        electrical_power=float(efficiency(t_gen, omega_g) * t_gen * omega_g),
        region=region,
        bem=res,
    )
