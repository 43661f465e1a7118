"""The shape every wind input has, and the simplest inputs (steady, step, ramp).

The seed paper drives its model with one rotor-effective wind speed: the inflow is uniform
over the rotor disk and parallel to the shaft. A `WindInput` is a deterministic function of
time: `speed(t)` in m/s for one instant, `speeds(t)` for an array of instants (vectorized),
and `direction(t)` in rad (the wind direction relative to its initial direction; zero for
every input that does not turn). The wind component along a shaft that does not yaw is
`speed(t) * cos(direction(t))`; `shaft_speed(t)` and `shaft_speeds(t)` give it.

Two hooks let a uniform input become a field over the rotor (`windtwin.wind.field`):
`profile_speeds(t)` is the part of the speed that follows the vertical wind profile (the
whole speed unless the input adds a transient to a mean, as the IEC gusts and turbulence do),
and `shear_transient(t, y, z)` a transient that varies over the rotor (only the EWS has one).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from windtwin.errors import InputError


def require_finite(field: str, value: object, *, positive: bool = False,
                   nonnegative: bool = False) -> float:
    """Return `value` as a float, or raise InputError naming `field`."""
    if isinstance(value, bool):
        raise InputError(field, value, "a number")
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(field, value, "a number") from None
    if not np.isfinite(number):
        raise InputError(field, value, "a finite number")
    if positive and number <= 0.0:
        raise InputError(field, value, "a number > 0")
    if nonnegative and number < 0.0:
        raise InputError(field, value, "a number >= 0")
    return number


class WindInput(ABC):
    """A rotor-effective, uniform wind input: speed (m/s) and direction (rad) against time (s)."""

    @abstractmethod
    def speeds(self, t: np.ndarray) -> np.ndarray:
        """Wind speed (m/s) at each time of `t` (s), same shape."""

    def speed(self, t: float) -> float:
        """Wind speed (m/s) at time t (s)."""
        return float(self.speeds(np.asarray([float(t)]))[0])

    def directions(self, t: np.ndarray) -> np.ndarray:
        """Wind direction change (rad) at each time of `t`; zero unless the input turns."""
        return np.zeros_like(np.asarray(t, dtype=float))

    def direction(self, t: float) -> float:
        """Wind direction change (rad) at time t."""
        return float(self.directions(np.asarray([float(t)]))[0])

    def shaft_speeds(self, t: np.ndarray) -> np.ndarray:
        """Component along a non-yawing shaft, speed * cos(direction) (m/s)."""
        t = np.asarray(t, dtype=float)
        return self.speeds(t) * np.cos(self.directions(t))

    def shaft_speed(self, t: float) -> float:
        """Component along a non-yawing shaft at time t (m/s)."""
        return float(self.shaft_speeds(np.asarray([float(t)]))[0])

    def profile_speeds(self, t: np.ndarray) -> np.ndarray:
        """The part of `speeds(t)` that the vertical wind profile scales (m/s).

        IEC 61400-1 ed. 3 adds its gusts (eqs. (17), (22)) and turbulence to the profile
        V(z) of the hub-height mean, so those inputs return their mean; by default the
        whole speed follows the profile."""
        return self.speeds(t)

    def shear_transient(self, t: float, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Speed (m/s) added at lateral position y and height z (m, ground frame) by a
        transient that varies over the rotor; zero unless the input has one (EWS)."""
        return np.zeros(np.broadcast(y, z).shape)

    def describe(self) -> dict[str, object]:
        """The input's parameters, for reports and ROS parameters."""
        return {"type": type(self).__name__}


class Steady(WindInput):
    """Constant wind speed V (m/s)."""

    def __init__(self, speed: float):
        self.mean_speed = require_finite("speed", speed, nonnegative=True)

    def speeds(self, t: np.ndarray) -> np.ndarray:
        return np.full(np.shape(t), self.mean_speed, dtype=float)

    def describe(self) -> dict[str, object]:
        return {"type": "steady", "speed": self.mean_speed}


class Step(WindInput):
    """V = speed for t < t_start, final_speed for t >= t_start."""

    def __init__(self, speed: float, final_speed: float, t_start: float = 0.0):
        self.initial_speed = require_finite("speed", speed, nonnegative=True)
        self.final_speed = require_finite("final_speed", final_speed, nonnegative=True)
        self.t_start = require_finite("t_start", t_start)

    def speeds(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.where(t < self.t_start, self.initial_speed, self.final_speed).astype(float)

    def describe(self) -> dict[str, object]:
        return {"type": "step", "speed": self.initial_speed, "final_speed": self.final_speed,
                "t_start": self.t_start}


class Ramp(WindInput):
    """V rises (or falls) linearly from speed to final_speed over [t_start, t_start + duration]."""

    def __init__(self, speed: float, final_speed: float, t_start: float = 0.0,
                 duration: float = 10.0):
        self.initial_speed = require_finite("speed", speed, nonnegative=True)
        self.final_speed = require_finite("final_speed", final_speed, nonnegative=True)
        self.t_start = require_finite("t_start", t_start)
        self.duration = require_finite("duration", duration, positive=True)

    def speeds(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        fraction = np.clip((t - self.t_start) / self.duration, 0.0, 1.0)
        return self.initial_speed + fraction * (self.final_speed - self.initial_speed)

    def describe(self) -> dict[str, object]:
        return {"type": "ramp", "speed": self.initial_speed, "final_speed": self.final_speed,
                "t_start": self.t_start, "duration": self.duration}
