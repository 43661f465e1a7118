"""The 3-D view of a twin: tower, nacelle, hub and blades as visualization_msgs markers.

`TurbineGeometry.from_turbine(turbine, n_elements)` takes what the drawing needs from the
turbine's data; `scene(geometry, values, rotor_state, frame_id, stamp_ns)` gives the
visualization_msgs/msg/MarkerArray (a dict for `windtwin.bag.cdr.encode`) of one step, moved
by what the twin computed: the tower-top fore-aft displacement (channel TTDspFA), the rotor
azimuth (channel Azimuth, from drivetrain/state `rotor` position) and the flap deflection of
every blade element (rotor/state `blade{b}_elem{i}` position) or, with the modal structure, of
every tip (`blade{b}_tip`, drawn along a tip-loaded cantilever's shape). `values` are the step's
channels (`windtwin.outputs.channels.step_values`), so the view reads the twin's topics
through the same table as `windtwin export`.

Frame (one fixed frame, `{ns}/ground`; no TF is needed): x downwind, y to the left looking
downwind, z up, origin on the ground below the yaw axis (OpenFAST's inertial frame). All
markers are drawn in it with poses computed here.

Geometry (turbine fields; lengths in m, angles in rad):
- rotor apex at z = hub_height, on the shaft; the shaft points downwind along
  s = (cos tau, 0, -sin tau) with the nose-up tilt tau, and the apex lies `overhang` along s
  from the yaw axis (negative: upwind), as ElastoDyn's OverHang and ShftTilt
  (`windtwin.aero.rotor.cone_and_tilt` gives tau and the upwind cone beta);
- blade b at azimuth psi_b = psi + 2 pi (b - 1) / B, psi about +s (0: blade 1 up); blade axis
  d_b = cos(beta) e_r(psi_b) - sin(beta) s with e_r(psi) = cos(psi) e_up - sin(psi) y,
  e_up = (sin tau, 0, cos tau); a point r from the rotor centre with flap deflection q is at
  apex + r d_b + q s. The polyline runs through the root (r = hub radius, q = 0) and the
  element mass centres (`windtwin.turbine.reduction.blade_elements`, where rotor/state gives
  the deflection) and goes on straight to the tip (r = tip radius) with the slope of its last
  segment: the twin has no tip coordinate;
- tower: base to top, length = the tower's height, its top `hub_radius` below the shaft (the
  shaft-to-tower-top distance Twr2Shft is not in the turbine data: 1.5 m drawn for the NREL
  5-MW's 1.96 m; the IEA-15's base comes out at 15.4 m, its transition piece is at 15 m).
  The fore-aft line follows the static shape of a cantilever under a tip load,
  x(z) = x_top xi^2 (3 - xi) / 2, xi = z / H (e.g. Gere and Goodno, Mechanics of Materials,
  table of beam deflections: cantilever with a load at the free end); rotor and nacelle move
  with x_top (translation only);
- nacelle: a box on the shaft centred at the yaw axis, 2 |overhang| long, 2 hub radii wide
  and high; hub: a sphere of the hub radius. These sizes are schematic (the turbine file
  has no nacelle dimensions).

`deflection_scale` multiplies every displacement (1: true scale, the default).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache
from typing import Mapping

import numpy as np

from windtwin.bag.cdr import stamp as ros_stamp
from windtwin.bag.msgdefs import get_msgdef
from windtwin.cosim.wiring import tip_entries
from windtwin.errors import InputError

MARKER = "visualization_msgs/msg/Marker"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
MARKER_NS = "windtwin"
TOWER_POINTS = 12
_ELEMENT = re.compile(r"^blade(\d+)_elem(\d+)$")

# marker ids: tower, nacelle, hub, the readout text, then one per blade
TOWER_ID, NACELLE_ID, HUB_ID, TEXT_ID, FIRST_BLADE_ID = 0, 1, 2, 3, 10
COLORS = {"tower": (0.62, 0.64, 0.68, 1.0), "nacelle": (0.92, 0.92, 0.94, 1.0),
          "hub": (0.80, 0.80, 0.84, 1.0), "text": (1.0, 1.0, 1.0, 1.0),
          "blade1": (0.90, 0.25, 0.20, 1.0), "blade": (0.95, 0.95, 0.97, 1.0)}
# the readout above the rotor: (channel, format)
READOUT = (("RotSpeed", "{:.2f} rpm"), ("GenPwr", "{:.0f} kW"), ("BldPitch1", "{:.2f} deg"),
           ("Wind1VelX", "{:.2f} m/s"))


@dataclass(frozen=True)
class TurbineGeometry:
    """What the drawing takes from a turbine (SI, rad); `element_radius` (n_elements,) is the
    distance of each blade element's mass centre from the rotor centre."""

    name: str
    n_blades: int
    hub_radius: float
    tip_radius: float
    hub_height: float
    tower_height: float
    overhang: float
    tilt: float
    cone: float
    element_radius: tuple[float, ...]

    @classmethod
    def from_turbine(cls, turbine, n_elements: int) -> "TurbineGeometry":
        from windtwin.aero.rotor import cone_and_tilt
        from windtwin.turbine.reduction import blade_elements

        if isinstance(n_elements, bool) or not isinstance(n_elements, int) or n_elements < 1:
            raise InputError("n_elements", n_elements, "an integer >= 1")
        cone, tilt = cone_and_tilt(turbine)
        _, nodes, _ = blade_elements(turbine, n_elements)
        return cls(str(turbine.name), int(turbine.n_blades), float(turbine.hub_radius),
                   float(turbine.tip_radius), float(turbine.hub_height), float(turbine.tower.height[-1]),
                   float(turbine.overhang), float(tilt), float(cone),
                   tuple(float(turbine.hub_radius + n) for n in nodes))

    @property
    def shaft(self) -> np.ndarray:
        """Unit vector along the shaft, downwind."""
        return np.array([math.cos(self.tilt), 0.0, -math.sin(self.tilt)])

    @property
    def apex(self) -> np.ndarray:
        """Rotor centre, undeflected: `overhang` along the shaft from the yaw axis (x = 0)."""
        return np.array([self.overhang * math.cos(self.tilt), 0.0, self.hub_height])

    @property
    def yaw_point(self) -> np.ndarray:
        """Where the yaw axis meets the shaft."""
        return self.apex - self.overhang * self.shaft

    @property
    def tower_top(self) -> float:
        return float(self.yaw_point[2] - self.hub_radius)

    def blade_axis(self, azimuth: float) -> np.ndarray:
        """Unit vector from the rotor centre along a blade at `azimuth` (rad, 0 up)."""
        e_up = np.array([math.sin(self.tilt), 0.0, math.cos(self.tilt)])
        e_lateral = np.array([0.0, 1.0, 0.0])
        radial = math.cos(azimuth) * e_up - math.sin(azimuth) * e_lateral
        return math.cos(self.cone) * radial - math.sin(self.cone) * self.shaft


def element_deflections(rotor_state: Mapping | None, n_blades: int, n_elements: int) -> np.ndarray:
    """(n_blades, n_elements) flap deflections (m) from rotor/state's `blade{b}_elem{i}`
    positions; NaN where an entry is missing."""
    out = np.full((n_blades, n_elements), math.nan)
    if not rotor_state:
        return out
    positions = list(rotor_state.get("position", ()))
    for k, name in enumerate(rotor_state.get("name", ())):
        match = _ELEMENT.match(name)
        if match and k < len(positions):
            b, i = int(match.group(1)) - 1, int(match.group(2)) - 1
            if 0 <= b < n_blades and 0 <= i < n_elements:
                out[b, i] = float(positions[k])
    return out


def n_elements_of(rotor_state: Mapping) -> int:
    """The number of elements per blade a rotor/state message carries (0 if none)."""
    found = [int(m.group(2)) for m in map(_ELEMENT.match, rotor_state.get("name", ())) if m]
    return max(found, default=0)


def _finite(value: float, default: float = 0.0) -> float:
    return float(value) if value is not None and math.isfinite(value) else default


def blade_points(geometry: TurbineGeometry, azimuth: float, deflections: np.ndarray,
                 tip: float | None = None) -> np.ndarray:
    """(n_elements + 2, 3) points of one blade, root to tip, undisplaced rotor centre; the tip's
    deflection `tip` where the twin gives it (the modal structure's OoPDefl), else the last
    segment's slope carried on."""
    radius = np.array([geometry.hub_radius, *geometry.element_radius])
    flap = np.concatenate([[0.0], np.nan_to_num(np.asarray(deflections, dtype=float))])
    slope = (flap[-1] - flap[-2]) / (radius[-1] - radius[-2])
    radius = np.append(radius, geometry.tip_radius)
    flap = np.append(flap, flap[-1] + slope * (geometry.tip_radius - radius[-2]) if tip is None else tip)
    axis = geometry.blade_axis(azimuth)
    return geometry.apex + radius[:, None] * axis + flap[:, None] * geometry.shaft


def cantilever_shape(xi: np.ndarray) -> np.ndarray:
    """The deflection of a uniform cantilever under a tip load, 1 at the tip (xi = 1): a
    drawing's shape between root and a deflected tip (Timoshenko and Gere, Mechanics of
    Materials, the tip-loaded cantilever: y(x) = P x^2 (3 L - x) / (6 E I))."""
    return xi**2 * (3.0 - xi) / 2.0


def modal_tips(rotor_state: Mapping | None, n_blades: int) -> list[float] | None:
    """The tip deflections of the modal structure's rotor/state (`blade{b}_tip` positions), or
    None where the message has none (the chain's)."""
    if not rotor_state:
        return None
    names, positions = list(rotor_state.get("name", ())), list(rotor_state.get("position", ()))
    entries, index = tip_entries(names), {name: k for k, name in enumerate(names)}
    tips = [index[entries[b]] if entries.get(b, "").endswith("_tip") else None for b in range(1, n_blades + 1)]
    if any(k is None or k >= len(positions) for k in tips):
        return None
    return [float(positions[k]) for k in tips]


def tower_points(geometry: TurbineGeometry, top_displacement: float) -> np.ndarray:
    """(TOWER_POINTS, 3) points of the tower line, base to top (cantilever tip-load shape)."""
    xi = np.linspace(0.0, 1.0, TOWER_POINTS)
    z = geometry.tower_top - geometry.tower_height * (1.0 - xi)
    x = top_displacement * cantilever_shape(xi)
    return np.column_stack([x, np.zeros_like(x), z])


@lru_cache(maxsize=None)
def marker_constant(name: str) -> int:
    """A constant of visualization_msgs/msg/Marker (CUBE, LINE_STRIP, ADD, ...), from its .msg."""
    return {c.name: c.value for c in get_msgdef(MARKER).constants}[name]


def _point(p) -> dict:
    return {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}


def _marker(header: dict, marker_id: int, kind: str, color: tuple, scale, position=(0.0, 0.0, 0.0),
            orientation=(0.0, 0.0, 0.0, 1.0), points=(), text: str = "") -> dict:
    return {"header": header, "ns": MARKER_NS, "id": marker_id, "type": marker_constant(kind),
            "action": marker_constant("ADD"),
            "pose": {"position": _point(position),
                     "orientation": dict(zip("xyzw", map(float, orientation)))},
            "scale": _point(scale), "color": dict(zip("rgba", color)),
            "points": [_point(p) for p in points], "text": text}


def readout(values: Mapping[str, float], t_s: float) -> str:
    parts = [f"t {t_s:.2f} s"]
    for name, spec in READOUT:
        value = values.get(name)
        if value is not None and math.isfinite(value):
            parts.append(f"{name} " + spec.format(value))
    return "   ".join(parts)


def checked_scale(deflection_scale: float) -> float:
    """The deflection scale, or one InputError if it is not a finite factor >= 0."""
    if isinstance(deflection_scale, bool) or not (isinstance(deflection_scale, (int, float))
                                                  and math.isfinite(deflection_scale) and deflection_scale >= 0):
        raise InputError("--deflection-scale", deflection_scale, "a finite factor >= 0 (1: true scale)")
    return float(deflection_scale)


def scene(geometry: TurbineGeometry, values: Mapping[str, float], rotor_state: Mapping | None,
          frame_id: str, stamp_ns: int, deflection_scale: float = 1.0) -> dict:
    """The MarkerArray (dict) of one step: tower, nacelle, hub, blades and a readout."""
    deflection_scale = checked_scale(deflection_scale)
    header = {"stamp": ros_stamp(stamp_ns), "frame_id": frame_id}
    top = deflection_scale * _finite(values.get("TTDspFA"))
    azimuth = math.radians(_finite(values.get("Azimuth")))
    n_elements = len(geometry.element_radius)
    tips = modal_tips(rotor_state, geometry.n_blades)
    if tips is None:
        flap = deflection_scale * element_deflections(rotor_state, geometry.n_blades, n_elements)
        tips = [None] * geometry.n_blades
    else:  # the modal structure gives the tips: drawn along the cantilever's shape
        tips = [deflection_scale * _finite(t) for t in tips]
        span = geometry.tip_radius - geometry.hub_radius
        shape = cantilever_shape((np.asarray(geometry.element_radius) - geometry.hub_radius) / span)
        flap = np.outer(tips, shape)
    shift = np.array([top, 0.0, 0.0])
    width = 2.0 * geometry.hub_radius
    half_tilt = geometry.tilt / 2.0
    markers = [
        _marker(header, TOWER_ID, "LINE_STRIP", COLORS["tower"], (width, 0, 0),
                points=tower_points(geometry, top)),
        _marker(header, NACELLE_ID, "CUBE", COLORS["nacelle"],
                (2.0 * abs(geometry.overhang), width, width), position=geometry.yaw_point + shift,
                orientation=(0.0, math.sin(half_tilt), 0.0, math.cos(half_tilt))),
        _marker(header, HUB_ID, "SPHERE", COLORS["hub"], (width, width, width),
                position=geometry.apex + shift),
        _marker(header, TEXT_ID, "TEXT_VIEW_FACING", COLORS["text"], (0, 0, geometry.tip_radius / 8),
                position=geometry.apex + shift + [0.0, 0.0, 1.25 * geometry.tip_radius],
                text=readout(values, stamp_ns / 1e9)),
    ]
    for b in range(geometry.n_blades):
        psi = azimuth + 2.0 * math.pi * b / geometry.n_blades
        color = COLORS["blade1"] if b == 0 else COLORS["blade"]
        markers.append(_marker(header, FIRST_BLADE_ID + b, "LINE_STRIP", color, (width / 2, 0, 0),
                               points=blade_points(geometry, psi, flap[b], tips[b]) + shift))
    return {"markers": markers}
