"""The tower's potential-flow influence on the inflow (AeroDyn's TwrPotent = 1).

AeroDyn (OpenFAST AeroDyn theory manual, "Tower influence models", "Tower potential-flow
model") treats the tower's cross section at each height as a two-dimensional cylinder in
potential flow: a uniform stream of speed W past a doublet, the classic solution with complex
potential F(zeta) = W (zeta + R^2 / zeta) (e.g. Anderson, Fundamentals of Aerodynamics,
"nonlifting flow over a circular cylinder"; Bak, Madsen and Johansen 2001 apply it to
blade-tower interaction, as the AeroDyn manual cites). In the local
tower frame (x_bar downstream along the undisturbed wind normal to the tower axis, y_bar
lateral so that x_bar, y_bar and the axis are right-handed, both divided by the tower radius
R = D / 2, r_bar^2 = x_bar^2 + y_bar^2) the disturbance is

    u_TwrPotent = (-x_bar^2 + y_bar^2) / r_bar^4,    v_TwrPotent = -2 x_bar y_bar / r_bar^4,

and the velocity added to the undisturbed inflow is W (u_TwrPotent e_x + v_TwrPotent e_y),
W the undisturbed wind speed normal to the tower axis at the tower. So the flow stops at the
upstream stagnation point (x_bar = -1: u = -1), doubles at the sides (y_bar = +-1: u = +1)
and is undisturbed far away (1 / r_bar^2).

AeroDyn's end and exclusion treatment, also applied here: the disturbance is zero where the
clearance |r| - R is at most 0.01 D (on or inside the tower) or more than 20 D; beyond a tower
end (|z_bar| = |axial offset| / R > 0) it is tapered by dividing x_bar and y_bar by
cos(pi z_bar / 2), i.e. multiplied by cos^2(pi z_bar / 2), and zero for |z_bar| >= 1.
Positions are relative to the nearest point of the tower axis (`tower_offsets` computes them
for a straight tower), so the axial part of the offset is nonzero only beyond an end.
"""

from __future__ import annotations

import numpy as np

from windtwin.errors import InputError
from windtwin.wind.field import as_points

NEAR_CUTOFF = 0.01  # no disturbance within 0.01 D of the surface (AeroDyn)
FAR_CUTOFF = 20.0   # nor beyond a clearance of 20 D (AeroDyn)
VERTICAL = (0.0, 0.0, 1.0)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def tower_offsets(points: object, base: object, top: object) -> np.ndarray:
    """Offsets (..., 3) of points from the nearest point of the straight tower axis base-top
    (m, ground frame): the projection onto the axis, clamped to the tower's ends."""
    p = as_points(points)
    base, top = np.asarray(base, dtype=float).reshape(3), np.asarray(top, dtype=float).reshape(3)
    axis = top - base
    length = float(np.linalg.norm(axis))
    if length == 0.0:
        raise InputError("tower", (base.tolist(), top.tolist()), "a base and a top apart")
    s = np.clip(_dot(p - base, axis) / length**2, 0.0, 1.0)
    return p - (base + s[..., None] * axis)


def tower_potential_flow(offset: object, diameter: object, inflow: object,
                         axis: object = VERTICAL) -> np.ndarray:
    """Velocity disturbance (..., 3) m/s of the tower's potential flow (module docstring).

    offset (..., 3): the point's position relative to the nearest point of the tower axis (m);
    diameter (...): the tower's diameter there (m); inflow (..., 3): the undisturbed
    velocity relative to the tower at that tower point (m/s; subtract the tower's own
    velocity to include its motion); axis: the tower's unit axis (default vertical).
    Add the result to the undisturbed velocity at the point.
    """
    r = as_points(offset)
    v = as_points(inflow)
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    radius = 0.5 * np.asarray(diameter, dtype=float)
    if np.any(~np.isfinite(radius)) or np.any(radius <= 0.0):
        raise InputError("tower diameter", diameter, "a diameter > 0 m")
    normal_wind = v - _dot(v, a)[..., None] * a
    w = np.linalg.norm(normal_wind, axis=-1)
    e_x = normal_wind / np.where(w > 0.0, w, 1.0)[..., None]
    e_y = np.stack([a[..., 1] * e_x[..., 2] - a[..., 2] * e_x[..., 1],      # a x e_x
                    a[..., 2] * e_x[..., 0] - a[..., 0] * e_x[..., 2],
                    a[..., 0] * e_x[..., 1] - a[..., 1] * e_x[..., 0]], axis=-1)
    z_bar = _dot(r, a) / radius
    taper = np.cos(0.5 * np.pi * np.clip(np.abs(z_bar), 0.0, 1.0))
    scale = radius * np.where(taper > 0.0, taper, 1.0)
    x_bar, y_bar = _dot(r, e_x) / scale, _dot(r, e_y) / scale
    r2 = x_bar**2 + y_bar**2
    clearance = np.linalg.norm(r, axis=-1) - radius
    active = ((w > 0.0) & (np.abs(z_bar) < 1.0) & (clearance > 2.0 * NEAR_CUTOFF * radius)
              & (clearance <= 2.0 * FAR_CUTOFF * radius) & (r2 > 0.0))
    r4 = np.where(active, r2, 1.0) ** 2
    u = np.where(active, (y_bar**2 - x_bar**2) / r4, 0.0)
    v_lat = np.where(active, -2.0 * x_bar * y_bar / r4, 0.0)
    return w[..., None] * (u[..., None] * e_x + v_lat[..., None] * e_y)
