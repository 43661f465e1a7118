"""The NREL 5-MW baseline controller: variable-speed torque law and gain-scheduled pitch PI.

Source: J. Jonkman, S. Butterfield, W. Musial, G. Scott, "Definition of a 5-MW Reference Wind
Turbine for Offshore System Development", NREL/TP-500-38060 (2009), chapter 7, and its
Bladed-style DISCON.F90 (OpenFAST reg_tests/5MW_Baseline/ServoData/Source/DISCON.f90), whose
logic this class follows call for call:

1. Generator-speed measurement filter (sec. 7.1): first-order low pass, corner
   omega_c = 1.570796 rad/s (0.25 Hz). With the measured speed held over the sample interval h
   the exact discrete update is y <- a y + (1 - a) u, a = exp(-omega_c h).
2. Torque law on the filtered speed w (sec. 7.2, DISCON "VS_" constants):
   region 3 (w >= VS_RtGnSp or the previous pitch command >= VS_Rgn3MP): T = P_rated / w;
   region 1 (w <= VS_CtInSp): T = 0;
   region 1.5 (w < VS_Rgn2Sp): T = VS_Slope15 (w - VS_CtInSp),
       VS_Slope15 = K VS_Rgn2Sp^2 / (VS_Rgn2Sp - VS_CtInSp);
   region 2 (w < VS_TrGnSp): T = K w^2;
   region 2.5: T = VS_Slope25 (w - VS_SySp), the line of an induction generator with
       VS_SlPc % slip, VS_SySp = VS_RtGnSp / (1 + VS_SlPc/100),
       VS_Slope25 = (P_rated / VS_RtGnSp) / (VS_RtGnSp - VS_SySp),
       VS_TrGnSp = (VS_Slope25 - sqrt(VS_Slope25 (VS_Slope25 - 4 K VS_SySp))) / (2 K),
       where the line meets K w^2.
   Then T <= VS_MaxTq and |dT/dt| <= VS_MaxRat.
3. Collective pitch PI on the speed error e = w - PC_RefSpd (sec. 7.3), gain-scheduled with
   GK = 1 / (1 + theta / PC_KK) evaluated at the previous pitch command:
   theta = GK (KP e + KI int e dt), the integral clipped so that GK KI int e stays within the
   pitch limits (anti-windup), the command clipped to [PC_MinPit, PC_MaxPit] and its rate to
   +-PC_MaxRat relative to the measured blade pitch (here: the previous command, an ideal
   actuator, unless the caller passes the measured pitch).
   A tuned turbine may write the schedule about a pitch theta_s > 0 inside region 3
   (`pitch_schedule_start`; windtwin.control.tuning says why): the same law in the pitch
   measured from theta_s, x = theta - theta_s, i.e. theta = theta_s + GK (KP e + KI int e dt)
   with GK = 1 / (1 + x / PC_KK), held at 1 below theta_s (the gains of theta_s hold there, as
   ROSCO's gain table holds its first entry). theta_s = 0 is DISCON's law unchanged.
4. Electrical power P_e = eta T omega_g, eta = 94.4 % (sec. 7.1 and ServoDyn GenEff).

Timing (co-simulation): `step(t, h, omega_g)` is one controller call at time t; h is the time
since the previous call (the sample interval) and omega_g the generator speed measured for
this call. The filter, integrator and rate limits advance by h. The torque is computed
before the pitch, with the previous pitch command, as DISCON does.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from windtwin.errors import InputError

RPM = math.pi / 30.0


@dataclass(frozen=True)
class BaselineParams:
    """Constants of the baseline controller, SI (rad, rad/s, N m, W). Names follow DISCON.

    Defaults are the NREL 5-MW values of DISCON.F90 / Jonkman et al. 2009 ch. 7.
    """

    corner_frequency: float = 1.570796        # CornerFreq, rad/s (0.25 Hz)
    cut_in_speed: float = 70.16224            # VS_CtInSp, rad/s (670 rpm)
    region2_start_speed: float = 91.21091     # VS_Rgn2Sp, rad/s (871 rpm)
    rated_generator_speed: float = 121.6805   # VS_RtGnSp, rad/s (99 % of 1173.7 rpm)
    slip_percent: float = 10.0                # VS_SlPc, %
    region2_gain: float = 2.332287            # VS_Rgn2K, N m/(rad/s)^2
    rated_power: float = 5296610.0            # VS_RtPwr, W (mechanical = 5 MW / 0.944)
    max_torque: float = 47402.91              # VS_MaxTq, N m (10 % above rated torque)
    max_torque_rate: float = 15000.0          # VS_MaxRat, N m/s
    region3_min_pitch: float = 0.01745329     # VS_Rgn3MP, rad (1 deg)
    pitch_kp: float = 0.01882681              # PC_KP, s
    pitch_ki: float = 0.008068634             # PC_KI, -
    pitch_kk: float = 0.1099965               # PC_KK, rad (6.302336 deg)
    reference_speed: float = 122.9096         # PC_RefSpd, rad/s (1173.7 rpm)
    min_pitch: float = 0.0                    # PC_MinPit, rad
    max_pitch: float = 1.570796               # PC_MaxPit, rad (90 deg)
    max_pitch_rate: float = 0.1396263         # PC_MaxRat, rad/s (8 deg/s)
    generator_efficiency: float = 0.944       # ServoDyn GenEff
    pitch_schedule_start: float = 0.0         # theta_s, rad: pitch_kp, pitch_ki hold at and below it

    @classmethod
    def nrel5mw(cls) -> BaselineParams:
        """The published NREL 5-MW baseline constants."""
        return cls()

    @classmethod
    def from_turbine(cls, turbine, rotor_model, **overrides) -> BaselineParams:
        """Tune for another turbine with the rules of Jonkman et al. 2009 ch. 7
        (see `windtwin.control.tuning.tune`)."""
        from windtwin.control.tuning import tune

        return tune(turbine, rotor_model, **overrides)

    @classmethod
    def from_dict(cls, values: dict) -> BaselineParams:
        """From a mapping of field names (unknown names are an error)."""
        names = {f.name for f in fields(cls)}
        for key in values:
            if key not in names:
                raise InputError(f"controller.{key}", values[key],
                                 "one of " + ", ".join(sorted(names)))
        return cls(**values)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f.name, value, "a finite number")
        positive = ("corner_frequency", "cut_in_speed", "region2_start_speed",
                    "rated_generator_speed", "region2_gain", "rated_power", "max_torque",
                    "max_torque_rate", "pitch_kk", "reference_speed", "max_pitch_rate",
                    "slip_percent")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise InputError(name, getattr(self, name), "a number > 0")
        if self.pitch_kp < 0.0 or self.pitch_ki <= 0.0:
            name = "pitch_kp" if self.pitch_kp < 0.0 else "pitch_ki"
            raise InputError(name, getattr(self, name), "a gain >= 0 (KI > 0)")
        if not 0.0 < self.generator_efficiency <= 1.0:
            raise InputError("generator_efficiency", self.generator_efficiency, "in (0, 1]")
        if not self.cut_in_speed < self.region2_start_speed < self.rated_generator_speed:
            raise InputError("region2_start_speed", self.region2_start_speed,
                             f"between cut_in_speed {self.cut_in_speed:g} and "
                             f"rated_generator_speed {self.rated_generator_speed:g} rad/s")
        if self.max_pitch <= self.min_pitch:
            raise InputError("max_pitch", self.max_pitch, f"> min_pitch {self.min_pitch:g} rad")
        if not 0.0 <= self.pitch_schedule_start < self.max_pitch:
            raise InputError("pitch_schedule_start", self.pitch_schedule_start,
                             f"within [0, max_pitch {self.max_pitch:g}) rad")
        disc = self.slope25 * (self.slope25 - 4.0 * self.region2_gain * self.synchronous_speed)
        if disc < 0.0:
            raise InputError("region2_gain", self.region2_gain,
                             "small enough that K w^2 meets the region-2.5 line "
                             "(K <= VS_Slope25 / (4 VS_SySp))")
        if not self.region2_start_speed <= self.transition_speed <= self.rated_generator_speed:
            raise InputError("region2_gain", self.region2_gain,
                             "a region-2 curve that meets the region-2.5 line between "
                             "region2_start_speed and rated_generator_speed "
                             f"(it meets it at {self.transition_speed:g} rad/s)")

    @property
    def synchronous_speed(self) -> float:
        """VS_SySp = VS_RtGnSp / (1 + 0.01 VS_SlPc) (rad/s)."""
        return self.rated_generator_speed / (1.0 + 0.01 * self.slip_percent)

    @property
    def slope15(self) -> float:
        """VS_Slope15 = K VS_Rgn2Sp^2 / (VS_Rgn2Sp - VS_CtInSp) (N m s/rad)."""
        return (self.region2_gain * self.region2_start_speed**2
                / (self.region2_start_speed - self.cut_in_speed))

    @property
    def slope25(self) -> float:
        """VS_Slope25 = (VS_RtPwr / VS_RtGnSp) / (VS_RtGnSp - VS_SySp) (N m s/rad)."""
        return ((self.rated_power / self.rated_generator_speed)
                / (self.rated_generator_speed - self.synchronous_speed))

    @property
    def transition_speed(self) -> float:
        """VS_TrGnSp, where K w^2 meets the region-2.5 line (rad/s)."""
        k, s25, sy = self.region2_gain, self.slope25, self.synchronous_speed
        return (s25 - math.sqrt(s25 * (s25 - 4.0 * k * sy))) / (2.0 * k)

    @property
    def rated_torque(self) -> float:
        """Torque at the pitch reference speed in region 3, P_rated / PC_RefSpd (N m)."""
        return self.rated_power / self.reference_speed


class BaselineController:
    """Discrete NREL 5-MW baseline controller (see the module docstring for the equations)."""

    is_static = False

    def __init__(self, params: BaselineParams | None = None):
        if params is None:
            params = BaselineParams.nrel5mw()
        if not isinstance(params, BaselineParams):
            raise InputError("params", type(params).__name__, "a BaselineParams")
        self.params = params
        self.initialized = False
        self.filtered_speed = 0.0
        self.pitch = 0.0
        self.torque = 0.0
        self.pitch_rate = 0.0
        self.speed_error_integral = 0.0
        self.time = 0.0

    # -- laws -------------------------------------------------------------------------------

    def torque_law(self, generator_speed: float, pitch: float = 0.0) -> float:
        """Steady torque (N m) at filtered speed w and pitch, before the rate limit."""
        p = self.params
        w = float(generator_speed)
        if w >= p.rated_generator_speed or pitch >= p.region3_min_pitch:
            # DISCON: VS_RtPwr / 0 is +Inf, which MIN(., VS_MaxTq) turns into VS_MaxTq
            torque = p.rated_power / w if w != 0.0 else math.inf
        elif w <= p.cut_in_speed:
            torque = 0.0
        elif w < p.region2_start_speed:
            torque = p.slope15 * (w - p.cut_in_speed)
        elif w < p.transition_speed:
            torque = p.region2_gain * w * w
        else:
            torque = p.slope25 * (w - p.synchronous_speed)
        return min(torque, p.max_torque)

    def gain_schedule(self, pitch: float) -> float:
        """GK = 1 / (1 + (theta - theta_s) / PC_KK), held at 1 below theta_s > 0; theta_s = 0 is
        DISCON's schedule, which goes on below 0 as DISCON's does."""
        start = self.params.pitch_schedule_start
        theta = max(pitch, start) if start > 0.0 else pitch
        return 1.0 / (1.0 + (theta - start) / self.params.pitch_kk)

    def _pitch_above_start(self, pitch: float) -> float:
        """x = theta - theta_s, the pitch the PI output and its integral carry."""
        return pitch - self.params.pitch_schedule_start

    def electrical_power(self, generator_torque: float, generator_speed: float) -> float:
        """P_e = eta T_g omega_g (W)."""
        return self.params.generator_efficiency * float(generator_torque) * float(generator_speed)

    # -- states -----------------------------------------------------------------------------

    def initialize(self, generator_speed: float, pitch: float, torque: float,
                   t: float = 0.0) -> None:
        """Trimmed start: filter at generator_speed, pitch and torque commands as given, and
        the integrator set so that the pitch is unchanged for a zero speed error (DISCON)."""
        p = self.params
        for name, value in (("generator_speed", generator_speed), ("pitch", pitch),
                            ("torque", torque), ("t", t)):
            if not math.isfinite(float(value)):
                raise InputError(name, value, "a finite number")
        if not p.min_pitch <= pitch <= p.max_pitch:
            raise InputError("pitch", pitch, f"within [{p.min_pitch:g}, {p.max_pitch:g}] rad")
        self.filtered_speed = float(generator_speed)
        self.pitch = float(pitch)
        self.torque = float(torque)
        self.pitch_rate = 0.0
        self.speed_error_integral = (self._pitch_above_start(self.pitch)
                                     / (self.gain_schedule(self.pitch) * p.pitch_ki))
        self.time = float(t)
        self.initialized = True

    def step(self, t: float, h: float, generator_speed: float,
             measured_pitch: float | None = None) -> tuple[float, float]:
        """One controller call at time t, sample interval h (s), measured generator speed
        (rad/s). Returns (pitch command rad, generator torque command N m)."""
        p = self.params
        h = float(h)
        omega = float(generator_speed)
        if not (math.isfinite(h) and h > 0.0):
            raise InputError("h", h, "a sample interval > 0 s")
        if not math.isfinite(omega):
            raise InputError("generator_speed", omega, "a finite number")
        first = not self.initialized
        if first:
            start_pitch = p.min_pitch if measured_pitch is None else float(measured_pitch)
            self.initialize(omega, start_pitch, 0.0, t)
        blade_pitch = self.pitch if measured_pitch is None else float(measured_pitch)

        alpha = math.exp(-p.corner_frequency * h)
        self.filtered_speed = alpha * self.filtered_speed + (1.0 - alpha) * omega
        w = self.filtered_speed

        torque = self.torque_law(w, self.pitch)
        if first:
            self.torque = torque                    # DISCON: LastGenTrq = GenTrq on first pass
        rate = max(-p.max_torque_rate, min(p.max_torque_rate, (torque - self.torque) / h))
        self.torque = self.torque + rate * h

        gk = self.gain_schedule(self.pitch)
        error = w - p.reference_speed
        integral = self.speed_error_integral + error * h
        lower = self._pitch_above_start(p.min_pitch) / (gk * p.pitch_ki)
        upper = self._pitch_above_start(p.max_pitch) / (gk * p.pitch_ki)
        self.speed_error_integral = min(max(integral, lower), upper)
        command = (p.pitch_schedule_start
                   + gk * p.pitch_kp * error + gk * p.pitch_ki * self.speed_error_integral)
        command = min(max(command, p.min_pitch), p.max_pitch)
        pitch_rate = max(-p.max_pitch_rate, min(p.max_pitch_rate, (command - blade_pitch) / h))
        new_pitch = min(max(blade_pitch + pitch_rate * h, p.min_pitch), p.max_pitch)
        self.pitch_rate = (new_pitch - self.pitch) / h
        self.pitch = new_pitch
        self.time = float(t)
        return self.pitch, self.torque

    def state(self) -> dict[str, float]:
        """The discrete states: filtered speed, speed-error integral, last commands."""
        return {"filtered_speed": self.filtered_speed,
                "speed_error_integral": self.speed_error_integral,
                "pitch": self.pitch, "torque": self.torque, "time": self.time}
