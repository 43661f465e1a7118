"""Tune the baseline controller for another turbine with the rules the NREL 5-MW one used.

Source: Jonkman et al. 2009, NREL/TP-500-38060, chapter 7.

- Region-2 gain (sec. 7.2): the torque that holds the peak power coefficient,
  K = pi rho R^5 Cp_max / (2 lambda*^3 n_g^3) on the generator (HSS) speed.
  (5-MW: Cp_max = 0.482 at lambda* = 7.55 gives K = 0.0255764 N m/rpm^2 = 2.332287 N m s^2/rad^2.)
  DISCON's torque law needs K w^2 to meet the region-2.5 line no later than VS_RtGnSp, i.e.
  the optimal-TSR curve must not reach rated torque before rated speed:
  K <= VS_RtPwr / VS_RtGnSp^3. The 5-MW is well inside (K VS_RtGnSp^3 = 4.20 MW against
  5.30 MW). A turbine that reaches rated power and rated speed together (the IEA-15, see the
  pitch schedule below; K VS_RtGnSp^3 = 15.9 MW from the BEM's Cp_max against 15 MW) gets
  K = VS_RtPwr / VS_RtGnSp^3 (one part per million below, so that rounding keeps the meeting
  point at or below VS_RtGnSp): region 2.5 shrinks to the corner, and below rated the rotor runs
  at (K_opt / K)^(1/3) = 1.9 % above its optimal tip-speed ratio, where Cp is flat.
- Speeds (sec. 7.2): the pitch reference is the rated generator speed; region 3 starts at
  99 % of it (VS_RtGnSp); region 2.5 is an induction-generator line with 10 % slip; the
  generator cut-in is the minimum rotor speed times n_g (5-MW: 670 rpm) and region 2 starts
  30 % above it (871 rpm).
- Torque limits: rated mechanical power P_e / eta; maximum torque 10 % above the rated
  torque; torque rate limit 15000 N m/s for the 5-MW, scaled here with the rated torque
  (so the time to apply rated torque stays 2.9 s).
- Pitch PI (sec. 7.3): with the rotor treated as one rigid body of drivetrain inertia
  I = I_rotor + n_g^2 I_gen and the power sensitivity dP/dtheta at rated rotor speed
  Omega_0, the speed-error equation is
      I phi'' + (1/Omega_0)(-dP/dtheta) n_g K_P phi' + (1/Omega_0)(-dP/dtheta) n_g K_I phi = 0,
  so a natural frequency omega_n (0.6 rad/s) and damping ratio zeta (0.7) give
      K_P = 2 I Omega_0 zeta omega_n / (n_g (-dP/dtheta)),
      K_I = I Omega_0 omega_n^2 / (n_g (-dP/dtheta)).
  dP/dtheta is fitted by a straight line over region 3, dP/dtheta(theta) =
  dP/dtheta(theta_s) (1 + (theta - theta_s) / theta_K); theta_K is the gain-schedule constant
  PC_KK and the gains are computed at theta_s, the first pitch of the fit (5-MW, fitted from
  theta_s = 0: dP/dtheta(0) = -25.52e6 W/rad, theta_K = 6.302336 deg). Below theta_s the
  controller holds the gains of theta_s (`BaselineParams.pitch_schedule_start`).

  Why the schedule starts inside region 3 and not at 0 deg: at rated wind and minimum pitch a
  variable-speed rotor runs near the top of Cp(theta), where dCp/dtheta = 0, and dP/dtheta
  grows about linearly with pitch from there, so the straight line through region 3 passes
  close to the origin. Its value at 0 deg is a small difference of large numbers whose sign
  depends on the rotor model: fitted over 4..20 deg, ROSCO's CCBlade tables give -1.1 MW/rad
  (5-MW, theta_K = 0.25 deg) and -4.6 MW/rad (IEA-15, 0.35 deg), windtwin's BEM +4.75 MW/rad
  for the IEA-15, which has no valid schedule about 0 deg at all (the 5-MW's published
  -25.5 MW/rad, theta_K = 6.3 deg, came from FAST linearizations). The IEA-15 sits on the
  peak itself: it reaches rated speed and rated power together, at lambda = 0.79168 * 120 /
  10.59 = 8.97 against its optimum 9.0 (Gaertner et al. 2020, NREL/TP-5000-75698, Table 1),
  and its dP/dtheta at 0 deg is positive (+1.1 MW/rad on ROSCO's Cp_Ct_Cq.IEA15MW.txt, +3.5
  by the BEM). The gains K ~ 1/(-dP/dtheta) of a fixed closed-loop design written about 0 deg
  are then more than ten times those at 4 deg, or negative. Written about the first fitted
  pitch the schedule is what the region-3 data say, and holding the gains below it is what
  ROSCO does too (its gain table is computed at region-3 operating points only and holds its
  end values; Abbas et al. 2022, "A reference open-source controller for fixed and floating
  offshore wind turbines", Wind Energ. Sci. 7, 53-73): the pitch loop is weak just above
  rated, where the rotor itself sheds little power per degree, instead of unbounded.

The rotor model is duck-typed so this module does not depend on windtwin.aero:
`cp_max`, `tsr_opt` (lambda*), `power_sensitivity(pitch) -> dP/dtheta` (W/rad, at rated rotor
speed and the trimmed region-3 operating point for that pitch), and optionally
`region3_pitch` (the pitch angles, rad, to fit over; default 0..0.4 rad, about the 5-MW's
region 3 from 11.4 to 25 m/s).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from windtwin.control.baseline import BaselineParams
from windtwin.errors import InputError

#: Design of the rotor-speed error response (Jonkman et al. 2009 sec. 7.3).
NATURAL_FREQUENCY = 0.6      # rad/s
DAMPING_RATIO = 0.7

#: The 5-MW's proportions, carried to other turbines (sec. 7.2).
RATED_SPEED_FRACTION = 0.99          # VS_RtGnSp / PC_RefSpd
REGION2_START_FACTOR = 871.0 / 670.0  # VS_Rgn2Sp / VS_CtInSp = 1.3
CUT_IN_FRACTION = 670.0 / 1173.7      # cut-in / rated generator speed when no minimum is given
MAX_TORQUE_FACTOR = 1.1
TORQUE_RATE_PER_RATED_TORQUE = 15000.0 / (5296610.0 / 122.9096)   # 1/s


def region2_gain(rho: float, radius: float, cp_max: float, tsr_opt: float,
                 gearbox_ratio: float) -> float:
    """K = pi rho R^5 Cp_max / (2 lambda*^3 n_g^3) (N m per (rad/s)^2 of generator speed)."""
    return math.pi * rho * radius**5 * cp_max / (2.0 * tsr_opt**3 * gearbox_ratio**3)


def capped_region2_gain(optimal_gain: float, rated_power: float, rated_generator_speed: float) -> float:
    """K = min(K_opt, VS_RtPwr / VS_RtGnSp^3 (1 - 1e-6)): the optimal-TSR torque curve meets
    rated torque no earlier than rated speed (module docstring)."""
    return min(optimal_gain, (1.0 - 1e-6) * rated_power / rated_generator_speed**3)


def pitch_gains(inertia: float, rotor_speed: float, gearbox_ratio: float, sensitivity: float,
                natural_frequency: float = NATURAL_FREQUENCY,
                damping_ratio: float = DAMPING_RATIO) -> tuple[float, float]:
    """(K_P s, K_I) at the pitch where dP/dtheta = sensitivity (W/rad, negative)."""
    if not sensitivity < 0.0:
        raise InputError("power_sensitivity", sensitivity, "dP/dtheta < 0 W/rad in region 3")
    stiffness = gearbox_ratio * (-sensitivity)
    kp = 2.0 * inertia * rotor_speed * damping_ratio * natural_frequency / stiffness
    ki = inertia * rotor_speed * natural_frequency**2 / stiffness
    return kp, ki


def fit_sensitivity(power_sensitivity: Callable[[float], float], pitches: np.ndarray,
                    start: float = 0.0) -> tuple[float, float]:
    """Least-squares line dP/dtheta = a + b theta over `pitches`, written about `start`
    (theta_s): returns (s = a + b theta_s, dP/dtheta there; theta_K = s / b), so that
    dP/dtheta = s (1 + (theta - theta_s) / theta_K)."""
    pitches = np.asarray(pitches, dtype=float)
    if pitches.size < 2 or not np.all(np.isfinite(pitches)):
        raise InputError("region3_pitch", pitches.tolist(), "two or more finite angles (rad)")
    values = np.array([float(power_sensitivity(float(p))) for p in pitches])
    if not np.all(np.isfinite(values)):
        raise InputError("power_sensitivity", values.tolist(), "finite dP/dtheta values")
    slope, intercept = np.polyfit(pitches, values, 1)
    at_start = intercept + slope * start
    if not (at_start < 0.0 and slope < 0.0):
        raise InputError("power_sensitivity",
                         f"{at_start:g} W/rad at {math.degrees(start):.3g} deg, slope {slope:g} W/rad^2",
                         "a sensitivity that is negative over region 3 and grows in magnitude with pitch")
    return float(at_start), float(at_start / slope)


def _attribute(obj, name: str):
    if not hasattr(obj, name):
        raise InputError(f"rotor_model.{name}", None, "an attribute of the rotor model")
    return getattr(obj, name)


def tune(turbine, rotor_model, *, natural_frequency: float = NATURAL_FREQUENCY,
         damping_ratio: float = DAMPING_RATIO, rotor_inertia: float | None = None,
         **overrides) -> BaselineParams:
    """BaselineParams for `turbine` (windtwin.turbine.model.Turbine) and `rotor_model`.

    overrides: any BaselineParams field to set explicitly (e.g. corner_frequency).
    rotor_inertia: LSS inertia of hub and blades (kg m^2) when the turbine has none.
    """
    dt, op = turbine.drivetrain, turbine.operation
    n_g = float(dt.gearbox_ratio)
    eta = float(dt.generator_efficiency)
    for name, value in (("drivetrain.gearbox_ratio", n_g), ("drivetrain.generator_efficiency", eta),
                        ("operation.rated_power", op.rated_power),
                        ("operation.rated_rotor_speed", op.rated_rotor_speed),
                        ("tip_radius", turbine.tip_radius), ("air_density", turbine.air_density)):
        if not (math.isfinite(float(value)) and float(value) > 0.0):
            raise InputError(name, value, "a number > 0")
    inertia_rotor = float(rotor_inertia if rotor_inertia is not None else dt.rotor_inertia)
    if not inertia_rotor > 0.0:
        raise InputError("drivetrain.rotor_inertia", inertia_rotor,
                         "> 0 kg m^2 (or pass rotor_inertia)")
    cp_max = float(_attribute(rotor_model, "cp_max"))
    tsr_opt = float(_attribute(rotor_model, "tsr_opt"))
    sensitivity = _attribute(rotor_model, "power_sensitivity")
    if not 0.0 < cp_max < 16.0 / 27.0:
        raise InputError("rotor_model.cp_max", cp_max, "0 < Cp_max < 16/27 (Betz)")
    if not tsr_opt > 0.0:
        raise InputError("rotor_model.tsr_opt", tsr_opt, "> 0")
    pitches = getattr(rotor_model, "region3_pitch", None)
    if pitches is None:
        pitches = np.linspace(0.0, 0.4, 17)

    rotor_speed = float(op.rated_rotor_speed)
    reference = rotor_speed * n_g
    rated_power = float(op.rated_power) / eta
    rated_torque = rated_power / reference
    cut_in = (float(op.min_rotor_speed) * n_g if op.min_rotor_speed > 0.0
              else CUT_IN_FRACTION * reference)
    drivetrain_inertia = inertia_rotor + n_g**2 * float(dt.generator_inertia)
    schedule_start = max(0.0, float(np.min(pitches)))
    dpdtheta_start, theta_k = fit_sensitivity(sensitivity, pitches, schedule_start)
    kp, ki = pitch_gains(drivetrain_inertia, rotor_speed, n_g, dpdtheta_start,
                         natural_frequency, damping_ratio)
    values = dict(
        cut_in_speed=cut_in,
        region2_start_speed=REGION2_START_FACTOR * cut_in,
        rated_generator_speed=RATED_SPEED_FRACTION * reference,
        region2_gain=capped_region2_gain(
            region2_gain(float(turbine.air_density), float(turbine.tip_radius), cp_max, tsr_opt, n_g),
            rated_power, RATED_SPEED_FRACTION * reference),
        rated_power=rated_power,
        max_torque=MAX_TORQUE_FACTOR * rated_torque,
        max_torque_rate=TORQUE_RATE_PER_RATED_TORQUE * rated_torque,
        pitch_kp=kp,
        pitch_ki=ki,
        pitch_kk=theta_k,
        pitch_schedule_start=schedule_start,
        reference_speed=reference,
        generator_efficiency=eta,
    )
    for key, value in overrides.items():
        if key not in BaselineParams.__dataclass_fields__:
            raise InputError(key, value, "a BaselineParams field")
        values[key] = value
    return BaselineParams(**values)
