"""IEC 61400-1 wind conditions reduced to one rotor-effective, uniform wind speed.

Sources: IEC 61400-1 ed. 3 (2005), clause 6.3 "Wind conditions" (the clause and equation
numbers below are those of ed. 3); ed. 4 (2019) keeps these deterministic models and adds
the turbulence category A+ (I_ref = 0.18). The formulas were checked against the ed. 3
text as reproduced by NREL's IECWind input description and ROSCO's pyIECWind.py,
and against the summaries of IEC 61400-1 (2019) in the Ashes (simis.io) "IEC extreme
events" page and the pyIECWind theory page (see docs/wind.md).

The seed paper's model sees one uniform wind speed over the rotor. Each condition therefore
keeps its hub-height time history; the normal wind profile (power law) is not applied, so
every condition is referred to the hub-height speed V_hub. The extreme wind shear (EWS),
whose transient is linear in height (or lateral position), has a rotor-averaged speed change
of exactly zero; `ExtremeWindShear.speed` is V_hub and the shear itself is available from
`shear_difference(t)` for users who need it (see that class).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from windtwin.errors import InputError
from windtwin.wind.base import WindInput, require_finite

#: Reference wind speed V_ref (m/s) per turbine class, IEC 61400-1 ed. 3 Table 1.
V_REF = {"I": 50.0, "II": 42.5, "III": 37.5}
#: Reference turbulence intensity I_ref per category, ed. 3 Table 1 (A, B, C); A+ from ed. 4.
I_REF = {"A+": 0.18, "A": 0.16, "B": 0.14, "C": 0.12}


@dataclass(frozen=True)
class IECSite:
    """The class parameters of IEC 61400-1 (ed. 3 clause 6.2, Table 1) and the turbine size.

    v_ref: reference wind speed (m/s); i_ref: reference turbulence intensity at 15 m/s;
    hub_height (m); rotor_diameter (m).
    """

    v_ref: float
    i_ref: float
    hub_height: float
    rotor_diameter: float

    @classmethod
    def from_class(cls, iec_class: str = "I", category: str = "B", *, hub_height: float,
                   rotor_diameter: float, v_ref: float | None = None,
                   i_ref: float | None = None) -> IECSite:
        """Look up V_ref and I_ref; explicit v_ref / i_ref (class S) override the tables."""
        if v_ref is None:
            key = str(iec_class).strip().upper()
            if key not in V_REF:
                raise InputError("iec_class", iec_class, "one of 'I', 'II', 'III' (or give v_ref)")
            v_ref = V_REF[key]
        if i_ref is None:
            key = str(category).strip().upper()
            if key not in I_REF:
                raise InputError("turbulence_category", category,
                                 "one of 'A+', 'A', 'B', 'C' (or give i_ref)")
            i_ref = I_REF[key]
        return cls(
            v_ref=require_finite("v_ref", v_ref, positive=True),
            i_ref=require_finite("i_ref", i_ref, positive=True),
            hub_height=require_finite("hub_height", hub_height, positive=True),
            rotor_diameter=require_finite("rotor_diameter", rotor_diameter, positive=True),
        )

    @property
    def turbulence_scale(self) -> float:
        """Lambda_1 (m): 0.7 z_hub for z_hub <= 60 m, else 42 m (ed. 3 clause 6.3, eq. (5))."""
        return 0.7 * self.hub_height if self.hub_height <= 60.0 else 42.0

    def sigma_ntm(self, v_hub: float) -> float:
        """NTM: sigma_1 = I_ref (0.75 V_hub + b), b = 5.6 m/s (ed. 3 6.3.1.3, eq. (11))."""
        return self.i_ref * (0.75 * v_hub + 5.6)

    def sigma_etm(self, v_hub: float) -> float:
        """ETM: sigma_1 = c I_ref (0.072 (V_ave/c + 3)(V_hub/c - 4) + 10), c = 2 m/s,
        V_ave = 0.2 V_ref (ed. 3 6.3.2.3, eq. (19); V_ave eq. (9))."""
        c = 2.0
        v_ave = 0.2 * self.v_ref
        return c * self.i_ref * (0.072 * (v_ave / c + 3.0) * (v_hub / c - 4.0) + 10.0)

    @property
    def v_e50(self) -> float:
        """50-year extreme wind speed at hub height, 1.4 V_ref (ed. 3 6.3.2.1)."""
        return 1.4 * self.v_ref

    @property
    def v_e1(self) -> float:
        """1-year extreme wind speed at hub height, 0.8 V_e50 (ed. 3 6.3.2.1)."""
        return 0.8 * self.v_e50

    def size_factor(self) -> float:
        """1 + 0.1 D / Lambda_1, the rotor-size reduction shared by EOG and EDC."""
        return 1.0 + 0.1 * self.rotor_diameter / self.turbulence_scale


def _window(t: np.ndarray, t_start: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Local time tau = t - t_start and the mask 0 <= tau <= T of a transient."""
    tau = np.asarray(t, dtype=float) - t_start
    return tau, (tau >= 0.0) & (tau <= period)


def _sign(field: str, sign: object) -> float:
    value = require_finite(field, sign)
    if value not in (1.0, -1.0):
        raise InputError(field, sign, "+1 or -1")
    return value


class ExtremeOperatingGust(WindInput):
    """EOG, IEC 61400-1 ed. 3 clause 6.3.2.2, eqs. (16)-(17), T = 10.5 s.

    V_gust = min(1.35 (V_e1 - V_hub), 3.3 sigma_1 / (1 + 0.1 D / Lambda_1)), sigma_1 of the
    NTM; V(t) = V_hub - 0.37 V_gust sin(3 pi tau / T)(1 - cos(2 pi tau / T)) for
    0 <= tau = t - t_start <= T, V_hub otherwise. The peak, at tau = T/2, is V_hub + 0.74 V_gust.
    """

    def __init__(self, site: IECSite, v_hub: float, t_start: float = 0.0, period: float = 10.5):
        self.site = site
        self.v_hub = require_finite("speed", v_hub, positive=True)
        self.t_start = require_finite("t_start", t_start)
        self.period = require_finite("period", period, positive=True)
        self.sigma_1 = site.sigma_ntm(self.v_hub)
        self.v_gust = min(1.35 * (site.v_e1 - self.v_hub),
                          3.3 * self.sigma_1 / site.size_factor())
        if self.v_gust < 0.0:
            raise InputError("speed", v_hub, f"below V_e1 = {site.v_e1:g} m/s for an EOG")

    def speeds(self, t: np.ndarray) -> np.ndarray:
        tau, inside = _window(t, self.t_start, self.period)
        shape = np.sin(3.0 * np.pi * tau / self.period) * (1.0 - np.cos(2.0 * np.pi * tau / self.period))
        return np.where(inside, self.v_hub - 0.37 * self.v_gust * shape, self.v_hub)

    def profile_speeds(self, t: np.ndarray) -> np.ndarray:
        """V_hub: eq. (17) adds the gust to the profile V(z)."""
        return np.full(np.shape(t), self.v_hub, dtype=float)

    def describe(self) -> dict[str, object]:
        return {"type": "eog", "speed": self.v_hub, "t_start": self.t_start,
                "period": self.period, "v_gust": self.v_gust, "sigma_1": self.sigma_1}


class ExtremeCoherentGustDirectionChange(WindInput):
    """ECD, IEC 61400-1 ed. 3 clause 6.3.2.5, eqs. (22)-(25), T = 10 s.

    Speed: V(t) = V_hub + 0.5 V_cg (1 - cos(pi tau / T)) for 0 <= tau <= T, V_hub + V_cg after,
    V_cg = 15 m/s (eq. (22)). Direction: theta(t) = +-0.5 theta_cg (1 - cos(pi tau / T)),
    theta_cg = 180 deg for V_hub < 4 m/s, else 720 deg / V_hub (V_hub in m/s) (eq. (24)),
    and +-theta_cg after the rise. `direction(t)` returns theta in rad (sign from `sign`).
    """

    def __init__(self, v_hub: float, t_start: float = 0.0, period: float = 10.0,
                 sign: float = 1.0, gust: float = 15.0):
        self.v_hub = require_finite("speed", v_hub, positive=True)
        self.t_start = require_finite("t_start", t_start)
        self.period = require_finite("period", period, positive=True)
        self.sign = _sign("sign", sign)
        self.v_cg = require_finite("gust", gust, nonnegative=True)
        theta_deg = 180.0 if self.v_hub < 4.0 else 720.0 / self.v_hub
        self.theta_cg = np.radians(theta_deg)

    def _rise(self, t: np.ndarray) -> np.ndarray:
        tau = np.asarray(t, dtype=float) - self.t_start
        fraction = 0.5 * (1.0 - np.cos(np.pi * np.clip(tau, 0.0, self.period) / self.period))
        return fraction

    def speeds(self, t: np.ndarray) -> np.ndarray:
        return self.v_hub + self.v_cg * self._rise(t)

    def profile_speeds(self, t: np.ndarray) -> np.ndarray:
        """V_hub: eq. (22) adds the gust to the profile V(z)."""
        return np.full(np.shape(t), self.v_hub, dtype=float)

    def directions(self, t: np.ndarray) -> np.ndarray:
        return self.sign * self.theta_cg * self._rise(t)

    def describe(self) -> dict[str, object]:
        return {"type": "ecd", "speed": self.v_hub, "t_start": self.t_start,
                "period": self.period, "sign": self.sign, "gust": self.v_cg,
                "theta_cg": float(self.theta_cg)}


class ExtremeDirectionChange(WindInput):
    """EDC, IEC 61400-1 ed. 3 clause 6.3.2.4, eqs. (20)-(21), T = 6 s.

    theta_e = +-4 arctan(sigma_1 / (V_hub (1 + 0.1 D / Lambda_1))), limited to +-180 deg,
    sigma_1 of the NTM; theta(t) = 0.5 theta_e (1 - cos(pi tau / T)) for 0 <= tau <= T and
    theta_e after. The speed stays V_hub.
    """

    def __init__(self, site: IECSite, v_hub: float, t_start: float = 0.0, period: float = 6.0,
                 sign: float = 1.0):
        self.site = site
        self.v_hub = require_finite("speed", v_hub, positive=True)
        self.t_start = require_finite("t_start", t_start)
        self.period = require_finite("period", period, positive=True)
        self.sign = _sign("sign", sign)
        self.sigma_1 = site.sigma_ntm(self.v_hub)
        theta = 4.0 * np.arctan(self.sigma_1 / (self.v_hub * site.size_factor()))
        self.theta_e = float(min(theta, np.pi))

    def speeds(self, t: np.ndarray) -> np.ndarray:
        return np.full(np.shape(t), self.v_hub, dtype=float)

    def directions(self, t: np.ndarray) -> np.ndarray:
        tau = np.asarray(t, dtype=float) - self.t_start
        fraction = 0.5 * (1.0 - np.cos(np.pi * np.clip(tau, 0.0, self.period) / self.period))
        return self.sign * self.theta_e * fraction

    def describe(self) -> dict[str, object]:
        return {"type": "edc", "speed": self.v_hub, "t_start": self.t_start,
                "period": self.period, "sign": self.sign, "theta_e": self.theta_e}


class ExtremeWindShear(WindInput):
    """EWS, IEC 61400-1 ed. 3 clause 6.3.2.6, eqs. (26)-(27), T = 12 s, beta = 6.4.

    Vertical: V(z, t) = V_hub (z/z_hub)^alpha +- ((z - z_hub)/D) A (1 - cos(2 pi tau / T));
    horizontal: the same with the lateral position y in place of z - z_hub;
    A = 2.5 m/s + 0.2 beta sigma_1 (D / Lambda_1)^(1/4), for 0 <= tau <= T.

    Reduction to a uniform inflow: the transient is linear in (z - z_hub) (or y), an odd
    function about the hub, so its average over the rotor disk (or over any weighting that
    is symmetric about the hub) is exactly zero. The rotor-effective speed is therefore
    V_hub for the whole event: `speed(t)` = V_hub. The shear the uniform model cannot carry
    (it loads the blades unevenly, 1P) is reported by `shear_difference(t)` (tip-to-tip
    speed difference across the diameter, m/s) and `speed_at(t, offset)`.
    """

    beta = 6.4

    def __init__(self, site: IECSite, v_hub: float, t_start: float = 0.0, period: float = 12.0,
                 sign: float = 1.0, orientation: str = "vertical"):
        self.site = site
        self.v_hub = require_finite("speed", v_hub, positive=True)
        self.t_start = require_finite("t_start", t_start)
        self.period = require_finite("period", period, positive=True)
        self.sign = _sign("sign", sign)
        if orientation not in ("vertical", "horizontal"):
            raise InputError("orientation", orientation, "'vertical' or 'horizontal'")
        self.orientation = orientation
        self.sigma_1 = site.sigma_ntm(self.v_hub)
        d = site.rotor_diameter
        self.amplitude = 2.5 + 0.2 * self.beta * self.sigma_1 * (d / site.turbulence_scale) ** 0.25

    def _shape(self, t: np.ndarray) -> np.ndarray:
        tau, inside = _window(t, self.t_start, self.period)
        return np.where(inside, 1.0 - np.cos(2.0 * np.pi * tau / self.period), 0.0)

    def speeds(self, t: np.ndarray) -> np.ndarray:
        return np.full(np.shape(t), self.v_hub, dtype=float)

    def shear_difference(self, t: np.ndarray) -> np.ndarray:
        """Speed difference between the two ends of a vertical (or horizontal) diameter (m/s)."""
        return self.sign * self.amplitude * self._shape(t)

    def profile_speeds(self, t: np.ndarray) -> np.ndarray:
        """V_hub: eqs. (26)-(27) add the transient to the profile V(z)."""
        return np.full(np.shape(t), self.v_hub, dtype=float)

    def shear_transient(self, t: float, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """+-(offset / D) A (1 - cos(2 pi tau / T)), offset = z - z_hub (vertical) or the
        lateral position y (horizontal, positive to the left looking downwind)."""
        offset = (np.asarray(z, dtype=float) - self.site.hub_height
                  if self.orientation == "vertical" else np.asarray(y, dtype=float))
        offset = np.broadcast_to(offset, np.broadcast(y, z).shape)
        return (offset / self.site.rotor_diameter) * float(self.shear_difference(np.asarray(t)))

    def speed_at(self, t: np.ndarray, offset: float) -> np.ndarray:
        """Transient speed at `offset` (m) from the hub along the shear direction, without the
        power-law profile: V_hub +- (offset/D) A (1 - cos(2 pi tau / T))."""
        return self.v_hub + (offset / self.site.rotor_diameter) * self.shear_difference(t)

    def describe(self) -> dict[str, object]:
        return {"type": "ews", "speed": self.v_hub, "t_start": self.t_start,
                "period": self.period, "sign": self.sign, "orientation": self.orientation,
                "amplitude": self.amplitude, "rotor_average_change": 0.0}
