"""Wind as a field: the velocity vector at any points and time, and its rotor-disc average.

The seed paper's wind is one rotor-effective speed. A blade-element model that places each
blade at its own azimuth needs the wind at every element instead: `WindField.velocity(t,
points)` gives it, vectorized over points of any shape (..., 3), for example all elements of
all blades at once (3, 17, 3) -> (3, 17, 3).

Ground frame (REP 103: right-handed, x forward, y left, z up; the axes of OpenFAST's inertial
frame and of InflowWind): origin on the ground (z = 0) on the tower axis, x downwind along the
nominal inflow (the wind blows towards +x when its direction change is zero), y to the left
looking downwind, z up. The velocity components (u, v, w) are along (x, y, z), in m/s. Points
at or below the ground (z <= 0) get zero velocity, as InflowWind does.

Fields here:

- `UniformField`: a rotor-effective `WindInput` spread over the rotor with a power-law
  profile (InflowWind's steady and uniform wind, PLExp with RefHt; IEC 61400-1 ed. 3 eq. (10)):
  u_h(y, z, t) = V(t) + P(t) ((z / z_ref)^alpha - 1) + E(t, y, z), where V is the input's
  speed, P the part of it that follows the profile (`profile_speeds`: the IEC gusts and the
  turbulence are added to the profile of the mean, IEC eqs. (17), (22), (26)), E the EWS
  transient, alpha the exponent (`wind.shear_exponent`) and z_ref the hub height. The
  direction change delta turns the flow as InflowWind's does (a positive angle turns the
  propagation from +x towards -y): velocity = (u_h cos delta, -u_h sin delta, 0).
- `UniformWindFileField`: an InflowWind uniform wind file (.hh) with all its columns
  (InflowWind User's Guide, Platt, Jonkman and Jonkman 2016, uniform wind files):
  V1 = V_h ((z/z_ref)^alpha_v + (s_h (y cos delta + x sin delta) + s_v (z - z_ref)) / L_ref)
  + V_gust, tilted by the upflow angle phi with the vertical speed w0 (u' = V1 cos phi - w0
  sin phi, w = V1 sin phi + w0 cos phi), turned by delta: (u' cos delta, -u' sin delta, w).
  L_ref (InflowWind's RefLength) is the rotor diameter; `wind.shear_exponent` may stand in
  for a vertical shear column of zeros.
- `windtwin.wind.full_field.FullField`: a TurbSim full field (.bts).

The rotor disc average (`disc_average`, `RotorAverage`) weights the velocity by area over the
disc x = x_hub, (y - y_hub)^2 + (z - z_hub)^2 <= R^2 (see `disc_quadrature`). It lets a full
field drive the rotor-effective twin; see docs/wind.md.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from windtwin.errors import InputError
from windtwin.wind.base import WindInput, require_finite
from windtwin.wind.files import FileWind

DISC_RINGS = 20      # radial midpoints of the disc quadrature
DISC_AZIMUTHS = 36   # azimuths of the disc quadrature (every 10 deg)


def as_points(points: object) -> np.ndarray:
    """Points as a float array of shape (..., 3); InputError if the last axis is not 3."""
    array = np.asarray(points, dtype=float)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise InputError("points", np.shape(points), "an array of shape (..., 3) (x, y, z in m)")
    return array


def disc_quadrature(centre: object, radius: float, rings: int = DISC_RINGS,
                    azimuths: int = DISC_AZIMUTHS) -> tuple[np.ndarray, np.ndarray]:
    """Points (n, 3) and area weights (n,) that average over a disc normal to x.

    Midpoint rule in the radius and in the azimuth: rings at r_i = (i + 1/2) R / rings, each
    with `azimuths` points at psi_j = 2 pi j / azimuths; the weight of a point is its share
    r_i dr dpsi / (pi R^2) of the disc's area, so the weights add up to 1 and the average of
    a function linear in y and z is exact."""
    centre = np.asarray(centre, dtype=float).reshape(3)
    radius = require_finite("radius", radius, positive=True)
    dr = radius / rings
    r = (np.arange(rings) + 0.5) * dr
    psi = 2.0 * np.pi * np.arange(azimuths) / azimuths
    rr, pp = np.meshgrid(r, psi, indexing="ij")
    points = np.empty(rr.shape + (3,))
    points[..., 0] = centre[0]
    points[..., 1] = centre[1] + rr * np.sin(pp)
    points[..., 2] = centre[2] + rr * np.cos(pp)
    weights = rr * dr * (2.0 * np.pi / azimuths) / (np.pi * radius**2)
    return points.reshape(-1, 3), weights.ravel()


class WindField(ABC):
    """Wind velocity (m/s) at points (m, ground frame) and time (s); see the module docstring."""

    @abstractmethod
    def velocity(self, t: float, points: np.ndarray) -> np.ndarray:
        """Velocity (u, v, w) at each point of `points` (..., 3) at time t: shape (..., 3)."""

    def disc_averages(self, t: np.ndarray, centre: object, radius: float) -> np.ndarray:
        """Area-weighted mean velocity over the disc (`disc_quadrature`) at each time of t:
        shape t.shape + (3,)."""
        points, weights = disc_quadrature(centre, radius)
        times = np.asarray(t, dtype=float)
        means = [weights @ self.velocity(float(ti), points) for ti in times.ravel()]
        return np.asarray(means, dtype=float).reshape(times.shape + (3,))

    def disc_average(self, t: float, centre: object, radius: float) -> np.ndarray:
        """Area-weighted mean velocity (3,) over the disc at time t."""
        return self.disc_averages(np.asarray([float(t)]), centre, radius)[0]

    def describe(self) -> dict[str, object]:
        """The field's parameters, for reports and ROS parameters."""
        return {"type": type(self).__name__}


def _heading(speed: np.ndarray, direction: float) -> np.ndarray:
    """Horizontal speed turned by the direction change (InflowWind's sign): (..., 3)."""
    out = np.zeros(np.shape(speed) + (3,))
    out[..., 0] = speed * np.cos(direction)
    out[..., 1] = -speed * np.sin(direction)
    return out


def _profile(z: np.ndarray, reference_height: float, exponent: float) -> np.ndarray:
    """(z / z_ref)^alpha above the ground, 0 at and below it."""
    above = z > 0.0
    ratio = np.where(above, z, reference_height) / reference_height
    return np.where(above, ratio**exponent, 0.0)


class UniformField(WindField):
    """A rotor-effective input spread over the rotor with a power-law profile (module docstring)."""

    def __init__(self, wind: WindInput, reference_height: float, shear_exponent: float = 0.0):
        self.wind = wind
        self.reference_height = require_finite("reference_height", reference_height,
                                               positive=True)
        self.shear_exponent = require_finite("shear_exponent", shear_exponent)

    def velocity(self, t: float, points: np.ndarray) -> np.ndarray:
        p = as_points(points)
        y, z = p[..., 1], p[..., 2]
        at_t = np.asarray([float(t)])
        speed = float(self.wind.speeds(at_t)[0])
        profile_part = float(self.wind.profile_speeds(at_t)[0])
        shape = _profile(z, self.reference_height, self.shear_exponent)
        u_h = speed + profile_part * (shape - 1.0) + self.wind.shear_transient(t, y, z)
        out = _heading(u_h, float(self.wind.directions(at_t)[0]))
        out[z <= 0.0] = 0.0
        return out

    def describe(self) -> dict[str, object]:
        return {"type": "uniform", "wind": self.wind.describe(),
                "reference_height": self.reference_height,
                "shear_exponent": self.shear_exponent}


class UniformWindFileField(WindField):
    """An InflowWind uniform wind file (.hh) with every column applied (module docstring).

    The columns are interpolated linearly in time and held beyond the ends, as InflowWind does.
    """

    def __init__(self, wind: FileWind, reference_height: float, reference_length: float,
                 shear_exponent: float = 0.0):
        if wind.hh_columns is None:
            raise InputError("wind.format", "csv", "a .hh file for the uniform wind file field")
        self.wind = wind
        self.columns = wind.hh_columns
        self.reference_height = require_finite("reference_height", reference_height,
                                               positive=True)
        self.reference_length = require_finite("reference_length", reference_length,
                                               positive=True)
        self.shear_exponent = require_finite("shear_exponent", shear_exponent)

    def _at(self, name: str, t: float) -> float:
        return float(np.interp(t, self.columns["time"], self.columns[name]))

    def velocity(self, t: float, points: np.ndarray) -> np.ndarray:
        p = as_points(points)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        t = float(t)
        direction, upflow = self._at("wind_dir", t), self._at("upflow", t)
        lateral = y * np.cos(direction) + x * np.sin(direction)
        linear = (self._at("horiz_shear", t) * lateral
                  + self._at("linv_shear", t) * (z - self.reference_height))
        v1 = (self._at("wind_speed", t)
              * (_profile(z, self.reference_height,
                          self._at("vert_shear", t) + self.shear_exponent)
                 + linear / self.reference_length)
              + self._at("gust_speed", t))
        w0 = self._at("vert_speed", t)
        along = v1 * np.cos(upflow) - w0 * np.sin(upflow)
        out = _heading(along, direction)
        out[..., 2] = v1 * np.sin(upflow) + w0 * np.cos(upflow)
        out[z <= 0.0] = 0.0
        return out

    def describe(self) -> dict[str, object]:
        return {"type": "uniform_file", "wind": self.wind.describe(),
                "reference_height": self.reference_height,
                "reference_length": self.reference_length}


class RotorAverage(WindInput):
    """The rotor-effective input of a field: its velocity averaged over the rotor disc.

    The disc is centred on the hub (hub_x, hub_y, hub_height), normal to x, of the rotor's
    radius; the mean velocity (u, v, w) is weighted by area (`disc_quadrature`). The speed is
    the horizontal magnitude sqrt(u^2 + v^2) of the mean and the direction change
    atan2(-v, u) (InflowWind's sign), so `shaft_speed` is the mean downwind component u.
    """

    def __init__(self, field: WindField, hub_height: float, radius: float,
                 hub_x: float = 0.0, hub_y: float = 0.0):
        self.field = field
        self.centre = np.array([require_finite("hub_x", hub_x), require_finite("hub_y", hub_y),
                                require_finite("hub_height", hub_height, positive=True)])
        self.radius = require_finite("radius", radius, positive=True)

    def mean_velocities(self, t: np.ndarray) -> np.ndarray:
        """Disc-averaged velocity at each time of t: shape t.shape + (3,)."""
        return self.field.disc_averages(np.asarray(t, dtype=float), self.centre, self.radius)

    def speeds(self, t: np.ndarray) -> np.ndarray:
        mean = self.mean_velocities(t)
        return np.hypot(mean[..., 0], mean[..., 1])

    def directions(self, t: np.ndarray) -> np.ndarray:
        mean = self.mean_velocities(t)
        return np.arctan2(-mean[..., 1], mean[..., 0])

    def describe(self) -> dict[str, object]:
        return {"type": "rotor_average", "field": self.field.describe(),
                "hub": self.centre.tolist(), "radius": self.radius,
                "quadrature": f"{DISC_RINGS} rings x {DISC_AZIMUTHS} azimuths, area-weighted"}
