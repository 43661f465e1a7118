"""The wind at every blade station: per-blade azimuth, power-law shear, tower potential flow, full fields.

The seed paper drives the rotor with one rotor-effective wind speed; AeroDyn evaluates the
inflow at every blade node instead (OpenFAST AeroDyn documentation, "AeroDyn Theory",
InflowWind coupling). `StationInflow` gives the BEM kernel (`aero.kernel`, which takes the
wind along x per station and the azimuth of every blade) the wind speed each station sees.

Geometry (ground frame of `windtwin.wind.field`: x downwind, y left, z up, origin on the
ground on the tower axis; `aero.rotor` for the angles): nose-up shaft tilt tau, upwind cone
beta, hub centre at (overhang cos tau, 0, hub height) (ElastoDyn's Overhang, negative
upwind), the shaft's downwind unit vector e_s = (cos tau, 0, -sin tau), the rotor plane's up
vector e_up = (sin tau, 0, cos tau), lateral e_y = (0, 1, 0). Blade b is at azimuth
psi_b = rotor_angle + 2 pi b / B (0 = up, increasing in the direction of rotation, clockwise
seen from upwind, as OpenFAST's Azimuth), pointing along e_r = cos psi e_up - sin psi e_y, and
the station at distance r along the coned blade sits at

    p = hub + r (cos beta e_r - sin beta e_s).

The kernel resolves the wind U along x into the station's normal and tangential components
with tau, beta and psi (CCBlade's windComponents, `aero.kernel` step 2): that is the shaft
tilt and precone skew of the inflow, which rotate with the blades.

The wind speed U at a station (`wind(...)`):

- `rotor_effective` (the paper's model): the rotor-effective speed V of the wind node,
  uniform over the disc, with the blades held at their start azimuths (psi_b = 2 pi b / B;
  main's behaviour before issue 10).
- `per_blade`: V (z / z_hub)^alpha, the power law of `wind.shear_exponent` alpha with the
  hub height as reference (InflowWind's PLExp, RefHt; IEC 61400-1 ed. 3 eq. 10), V the wind
  node's hub-height speed; for an IEC gust or turbulence the whole speed follows the profile
  (the wind package's `UniformField` lets only the mean follow it: a difference of
  (V - V_mean) ((z / z_hub)^alpha - 1), zero without shear).
- `per_blade` with a TurbSim full field (`wind: {type: file, format: bts}`): the field's
  longitudinal velocity u at each station's position (`FullField.velocity`, InflowWind's
  interpolation), at the time the step starts; V (the wind node's rotor-effective average) is
  not used. The lateral and vertical components are not resolved (the kernel takes the wind
  along x).
- plus, with `tower_potential`, the tower's potential flow (AeroDyn TwrPotent = 1,
  `windtwin.wind.tower`): the along-x part of the disturbance at the station, with the
  undisturbed wind U at the station's height as the stream speed and the tower's diameter at
  that height (linear between the turbine's `tower.diameter` stations). The lateral part is
  not resolved; the tower is rigid here (its fore-aft motion does not move the stations).

Limits: the stations' positions are those of the undeflected blades; the hub does not move
with the tower top.
"""

from __future__ import annotations

import numpy as np

from windtwin.aero import compiled
from windtwin.aero.rotor import RotorStations
from windtwin.errors import InputError
from windtwin.wind.tower import tower_offsets, tower_potential_flow

INFLOW_MODELS = ("per_blade", "rotor_effective")


class StationInflow:
    """The wind at every station of one rotor (module docstring)."""

    def __init__(self, rotor: RotorStations, model: str = "per_blade", shear_exponent: float = 0.0,
                 field=None, tower_potential: bool = False):
        if model not in INFLOW_MODELS:
            raise InputError("aero.inflow", model, f"one of {', '.join(INFLOW_MODELS)}")
        self.rotor = rotor
        self.model = model
        self.shear_exponent = float(shear_exponent)
        if not np.isfinite(self.shear_exponent):
            raise InputError("wind.shear_exponent", shear_exponent, "a finite power-law exponent")
        self.field = field
        turbine = rotor.turbine
        tau, beta = rotor.tilt, rotor.cone
        self.hub = np.array([float(turbine.overhang) * np.cos(tau), 0.0, float(turbine.hub_height)])
        self._e_s = np.array([np.cos(tau), 0.0, -np.sin(tau)])
        self._e_up = np.array([np.sin(tau), 0.0, np.cos(tau)])
        self._e_y = np.array([0.0, 1.0, 0.0])
        self._r_cos, self._r_sin = rotor.r * np.cos(beta), rotor.r * np.sin(beta)
        self.tower = _tower_geometry(turbine) if tower_potential else None
        self.uniform = model == "rotor_effective" or (
            field is None and self.shear_exponent == 0.0 and self.tower is None and tau == 0.0)
        self._compiled = self._compiled_wind() if not self.uniform and field is None else None

    def _compiled_wind(self):
        """`wind` as one compiled call (`aero.jitted.station_wind`) under WINDTWIN_KERNEL=numba,
        else None (also for a tower whose diameters the numpy path would refuse)."""
        if compiled.kernel_choice() != "numba":
            return None
        heights, diameters = self.tower if self.tower is not None else (np.zeros(1), np.ones(1))
        if not np.all(np.isfinite(diameters) & (diameters > 0.0)):
            return None
        frame = np.stack([self.hub, self._e_s, self._e_up, self._e_y])
        station_wind = compiled.load().station_wind
        geometry = (frame, self._r_cos, self._r_sin, self.rotor.blade_azimuth_offsets, self.tower is not None,
                    np.ascontiguousarray(heights, float), np.ascontiguousarray(diameters, float))
        exponent = self.shear_exponent

        def wind(rotor_angle: float, wind_speed: float) -> np.ndarray:
            return station_wind(rotor_angle, wind_speed, exponent, *geometry)

        return wind

    def positions(self, rotor_angle: float) -> np.ndarray:
        """(n_blades, n_stations, 3) positions of the stations (m, ground frame)."""
        psi = rotor_angle + self.rotor.blade_azimuth_offsets
        e_r = np.cos(psi)[:, None] * self._e_up - np.sin(psi)[:, None] * self._e_y        # (B, 3)
        return (self.hub + self._r_cos[None, :, None] * e_r[:, None, :]
                - self._r_sin[None, :, None] * self._e_s)

    def azimuth(self, rotor_angle: float) -> float:
        """Blade 1's azimuth as the kernel takes it: held at 0 for the rotor-effective model."""
        return 0.0 if self.model == "rotor_effective" else float(rotor_angle)

    def wind(self, t: float, wind_speed: float, rotor_angle: float):
        """The wind along x at every station (module docstring): the float wind_speed when the
        flow is uniform over the disc, else an array (n_blades, n_stations) (m/s)."""
        if self.uniform:
            return float(wind_speed)
        if self._compiled is not None:
            return self._compiled(float(rotor_angle), float(wind_speed))
        points = self.positions(rotor_angle)
        if self.field is not None:
            u = self.field.velocity(float(t), points)[..., 0]
        else:
            z = np.maximum(points[..., 2], 0.0)
            u = float(wind_speed) * (z / self.hub[2]) ** self.shear_exponent
        if self.tower is not None:
            u = u + self.tower_disturbance(points, u)
        return np.maximum(u, 0.0)

    def tower_disturbance(self, points: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The along-x tower potential-flow disturbance (m/s) at the points, stream speed u."""
        heights, diameters = self.tower
        offset = tower_offsets(points, (0.0, 0.0, 0.0), (0.0, 0.0, heights[-1]))
        axis_z = np.clip(points[..., 2], heights[0], heights[-1])
        diameter = np.interp(axis_z, heights, diameters)
        inflow = np.zeros(points.shape)
        inflow[..., 0] = u
        return tower_potential_flow(offset, diameter, inflow)[..., 0]

    def describe(self) -> dict:
        return {"inflow": self.model, "shear_exponent": self.shear_exponent,
                "full_field": self.field is not None, "tower_potential": self.tower is not None}


def _tower_geometry(turbine) -> tuple[np.ndarray, np.ndarray]:
    """(heights, diameters) of the tower from the ground (m), for the potential flow."""
    tower = turbine.tower
    diameter = getattr(tower, "diameter", None)
    if diameter is None:
        raise InputError("aero.tower_potential", True,
                         f"false: turbine {turbine.name!r} gives no tower.diameter")
    heights = np.asarray(tower.height, float)
    return heights, np.asarray(diameter, float)
