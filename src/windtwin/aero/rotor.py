"""The blade stations of a BEM rotor and the quadrature that lumps their loads onto the elements.

This module says where the aerodynamic loads are computed and how they are summed; the station
equations are in `aero.kernel`.

- Stations (r along the coned blade from the rotor centre): by default the turbine's
  aerodynamic nodes strictly between hub and tip (those within 1e-4 R of either end are
  dropped: the Prandtl factor vanishes there and the loads are zero), as CCBlade's 17 NREL 5-MW
  stations. With `n_stations = K`: K stations at the midpoints of equal span intervals, chord
  and twist interpolated linearly, the polars blended linearly in span between the
  neighbouring defined stations (as linear interpolation between AeroDyn nodes).
- Loads per unit length are linear between (hub, stations..., tip) and zero at hub and tip
  (CCBlade's thrusttorque). Element i covers edges[i-1]..edges[i] of `element_edges` (N
  equal-length segments from root to tip, as `turbine.reduction`), and its force is the exact
  integral of that piecewise-linear fn over the segment, W[i] @ fn (`segment_weights`).
  Rotor: thrust = sum over blades of int fn cos(beta) dr, torque = sum int ft r cos(beta) dr.
- Element velocities reach the stations through the transpose of the same weights, each
  station column normalised to 1 (the station sees the weighted mean of the elements its load
  goes to), which keeps force and velocity power-conjugate; a station outside every element
  (none with equal segments from hub to tip) takes the velocity of the element it lies in.
- Angles (`cone_and_tilt`): Turbine.precone follows ElastoDyn's PreCone (negative cones an
  upwind rotor's blades upwind, NREL 5-MW -2.5 deg), so the upwind cone is beta = -precone;
  the shaft tilt tau is taken nose-up positive in magnitude (NREL 5-MW 5 deg; ElastoDyn's
  ShftTilt -5 deg means the same): only cos(tau) enters the azimuth-averaged loads, the sign
  only sets the phase of the once-per-revolution variation. Coefficients use the disc radius
  R cos(beta) (CCBlade's nondim).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from windtwin.aero.polar import StationPolars
from windtwin.errors import InputError
from windtwin.turbine.model import Turbine

STATION_MARGIN = 1e-4   # of the tip radius: default stations this close to hub or tip are dropped


def element_edges(turbine: Turbine, n_elements: int) -> np.ndarray:
    """Edges (n_elements + 1,) of the N lumped blade elements, as distances r along the blade
    from the rotor centre (m): N equal-length segments from the root (hub radius) to the tip.
    Element i (1-based, as the blade model's I{i}, F{i}) covers edges[i-1]..edges[i]."""
    if isinstance(n_elements, bool) or not isinstance(n_elements, (int, np.integer)) or n_elements < 1:
        raise InputError("n_elements", n_elements, "an integer >= 1")
    return np.linspace(float(turbine.hub_radius), float(turbine.tip_radius), int(n_elements) + 1)


def segment_weights(points: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Matrix W (len(edges)-1, len(points)) with int_{edges[i]}^{edges[i+1]} q(r) dr =
    W[i] @ q(points) exactly for q piecewise linear between `points` (zero outside them)."""
    lo, hi = points[0], points[-1]
    fine = np.unique(np.concatenate([points, np.clip(edges, lo, hi)]))
    eye = np.eye(len(points))
    hats = np.array([np.interp(fine, points, eye[k]) for k in range(len(points))])  # (P, F)
    weights = np.zeros((len(edges) - 1, len(points)))
    for i in range(len(edges) - 1):
        inside = (fine >= edges[i]) & (fine <= edges[i + 1])
        x = fine[inside]
        if len(x) > 1:
            weights[i] = np.sum(0.5 * (hats[:, inside][:, 1:] + hats[:, inside][:, :-1]) * np.diff(x), axis=1)
    return weights


def cone_and_tilt(turbine: Turbine) -> tuple[float, float]:
    """(upwind cone angle beta, nose-up shaft tilt tau) in rad from the turbine's fields (the
    module docstring gives the sign conventions)."""
    return -float(turbine.precone), abs(float(turbine.shaft_tilt))


class RotorLoads(NamedTuple):
    """Loads per unit length integrated over the elements and the rotor."""

    element_force: np.ndarray     # (n_blades, n_elements) int fn dr, N, + downwind
    element_inplane: np.ndarray   # (n_blades, n_elements) int ft dr, N
    element_torque: np.ndarray    # (n_blades, n_elements) int ft r cos(beta) dr, N m
    thrust: float                 # N, along the shaft
    torque: float                 # N m, on the low-speed shaft


def _blade_tables(turbine: Turbine):
    """The turbine's aerodynamic blade table (r, chord, twist, airfoil names), checked."""
    blade = turbine.blade_aero
    r_def = np.asarray(blade.r, float)
    chord_def = np.asarray(blade.chord, float)
    twist_def = np.asarray(blade.twist, float)
    names = list(blade.airfoil)
    n_def = len(r_def)
    for label, arr in (("blade_aero.chord", chord_def), ("blade_aero.twist", twist_def)):
        if arr.shape != r_def.shape:
            raise InputError(label, f"{arr.size} values", f"{n_def} values, one per station")
        if not np.all(np.isfinite(arr)):
            raise InputError(label, "non-finite value", "finite numbers")
    if len(names) != n_def:
        raise InputError("blade_aero.airfoil", f"{len(names)} names", f"{n_def}, one per station")
    if n_def < 2 or not np.all(np.isfinite(r_def)) or np.any(np.diff(r_def) <= 0):
        raise InputError("blade_aero.r", r_def.tolist() if n_def < 30 else "array",
                         ">= 2 finite, strictly increasing radii (m)")
    for i, name in enumerate(names):
        if name not in turbine.airfoils:
            raise InputError(f"blade_aero.airfoil[{i}]", name,
                             f"an airfoil id defined in the turbine ({sorted(turbine.airfoils)})")
    if np.any(np.abs(twist_def) > np.pi):
        raise InputError("blade_aero.twist", float(twist_def[np.argmax(np.abs(twist_def))]),
                         "twist angles in radians within +-pi")
    if np.any(chord_def < 0):
        raise InputError("blade_aero.chord", float(chord_def.min()), "chords >= 0 m")
    return r_def, chord_def, twist_def, names


def _stations(turbine: Turbine, r_hub: float, r_tip: float, n_stations: int | None):
    """(r, chord, twist, polar blends) of the BEM stations (module docstring)."""
    r_def, chord_def, twist_def, names = _blade_tables(turbine)
    n_def = len(r_def)
    margin = STATION_MARGIN * r_tip
    if n_stations is None:
        keep = (r_def > r_hub + margin) & (r_def < r_tip - margin)
        r = r_def[keep]
        chord, twist = chord_def[keep], twist_def[keep]
        blends = [[(1.0, turbine.airfoils[names[i]])] for i in np.nonzero(keep)[0]]
    else:
        if isinstance(n_stations, bool) or not isinstance(n_stations, (int, np.integer)) or n_stations < 2:
            raise InputError("n_stations", n_stations, "None or an integer >= 2")
        bounds = np.linspace(r_hub, r_tip, int(n_stations) + 1)
        r = 0.5 * (bounds[1:] + bounds[:-1])
        chord = np.interp(r, r_def, chord_def)
        twist = np.interp(r, r_def, twist_def)
        blends = []
        for x in r:
            j = int(np.clip(np.searchsorted(r_def, x, side="right") - 1, 0, n_def - 2))
            w = float(np.clip((x - r_def[j]) / (r_def[j + 1] - r_def[j]), 0.0, 1.0))
            a0, a1 = turbine.airfoils[names[j]], turbine.airfoils[names[j + 1]]
            blends.append([(1.0, a0)] if a0 is a1 or w == 0.0 else
                          [(1.0, a1)] if w == 1.0 else [(1.0 - w, a0), (w, a1)])
    if len(r) < 1:
        raise InputError("blade_aero.r", r_def.tolist(), "at least one station strictly between hub and tip")
    return r, chord, twist, blends


class RotorStations:
    """Stations, polars, lumped elements and quadrature weights of one rotor (module docstring).

    Attributes: turbine, edges (n_elements + 1,), n_elements, n_blades, r_hub, r_tip, cone,
    tilt (rad), r, chord, twist (n_stations,), n_stations, blends (per station the airfoils and
    their weights), polars (`StationPolars`), r_disk
    (R cos(cone)), area (pi r_disk^2), blade_azimuth_offsets (2 pi b / B).
    """

    def __init__(self, turbine: Turbine, n_elements: int = 3, n_stations: int | None = None,
                 cd_max: float = 1.3):
        self.turbine = turbine
        self.edges = element_edges(turbine, n_elements)
        self.n_elements = int(n_elements)
        self.n_blades = int(turbine.n_blades)
        if self.n_blades < 1:
            raise InputError("n_blades", turbine.n_blades, "an integer >= 1")
        self.r_hub = float(turbine.hub_radius)
        self.r_tip = float(turbine.tip_radius)
        if not (np.isfinite(self.r_hub) and np.isfinite(self.r_tip) and 0 < self.r_hub < self.r_tip):
            raise InputError("hub_radius/tip_radius", (turbine.hub_radius, turbine.tip_radius),
                             "0 < hub_radius < tip_radius (m)")
        self.cone, self.tilt = cone_and_tilt(turbine)
        self.r, self.chord, self.twist, blends = _stations(turbine, self.r_hub, self.r_tip, n_stations)
        self.n_stations = len(self.r)
        self.blends = blends          # per station: [(weight, Airfoil)]
        self.polars = StationPolars(blends, cd_max=cd_max)
        self.r_disk = self.r_tip * np.cos(self.cone)
        self.area = np.pi * self.r_disk ** 2
        self.blade_azimuth_offsets = 2 * np.pi * np.arange(self.n_blades) / self.n_blades
        self._build_quadrature()

    def _build_quadrature(self) -> None:
        r = self.r
        points = np.concatenate([[self.r_hub], r, [self.r_tip]])
        self._w_elem = segment_weights(points, self.edges)[:, 1:-1]           # (E, S)
        self._w_elem_t = self._w_elem.T
        self._w_torque = (self._w_elem * (r * np.cos(self.cone))[None, :]).T   # int ft r cos(beta) dr
        col = self._w_elem.sum(axis=0)
        self._elem_to_station = (self._w_elem / np.where(col > 0, col, 1.0)).T  # (S, E)
        orphan = col <= 0
        if np.any(orphan):
            idx = np.clip(np.searchsorted(self.edges, r[orphan]) - 1, 0, self.n_elements - 1)
            self._elem_to_station[np.nonzero(orphan)[0], :] = 0.0
            self._elem_to_station[np.nonzero(orphan)[0], idx] = 1.0
        row = self._w_elem.sum(axis=1)
        self._station_to_elem = self._w_elem / np.where(row > 0, row, 1.0)[:, None]   # (E, S)
        annulus = col * r                                                       # int r hat_s dr
        self._disc_weights = annulus / (self.n_blades * annulus.sum())

    def station_velocity(self, v_elements: np.ndarray) -> np.ndarray:
        """(n_blades, n_stations) velocities seen at the stations of element velocities
        (n_blades, n_elements): the normalised transpose of the lumping."""
        return v_elements @ self._elem_to_station.T

    def element_mean(self, station_values: np.ndarray) -> np.ndarray:
        """(n_blades, n_elements) load-weighted mean over each element of station values
        (n_blades, n_stations): sum_s W[i, s] q_s / sum_s W[i, s]."""
        return station_values @ self._station_to_elem.T

    def disc_mean(self, station_values: np.ndarray) -> float:
        """Annulus-area-weighted mean over the disc of station values (n_blades, n_stations):
        sum_b sum_s q_bs r_s w_s / (B sum_s r_s w_s), w_s = int hat_s dr."""
        return float(np.sum(station_values * self._disc_weights))

    def integrate(self, fn: np.ndarray, ft: np.ndarray) -> RotorLoads:
        """Element and rotor loads of fn, ft (n_blades, n_stations) N/m (module docstring)."""
        element_force = fn @ self._w_elem_t
        element_inplane = ft @ self._w_elem_t
        element_torque = ft @ self._w_torque
        thrust = float(element_force.sum() * np.cos(self.cone))
        torque = float(element_torque.sum())
        return RotorLoads(element_force, element_inplane, element_torque, thrust, torque)
