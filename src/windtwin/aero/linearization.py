"""Local linearisation of the steady aerodynamic loads (the paper's modulated gyrator, Fig. 10).

The loads are differentiated by central differences of the cold solve (`BEM.solve`, converged
to 1e-10 rad, so the differences are accurate to about 1e-5 relative), with steps
h = rel_step max(1, |x|) in the element velocities, rotor speed and wind, and rel_step in pitch
(one-sided where pitch would pass +-pi/2 or the wind 0):

- dF_dv[b, i, j] = d(element force i of blade b) / d(structural velocity of element j), N s/m;
  neighbouring elements share stations, so the matrix is full per blade;
- damping[b, i] = -dF_dv[b, i, i]: the aerodynamic damping the blade sees (> 0 in attached
  flow), a resistor on the element's 1-junction once the gyrator is linearised;
- the gyrator moduli, with the element's relative wind v_rel = U cos(tilt) cos(cone) - v:
  gyrator_tangent = dF/dv_rel = damping (the linear model), gyrator_secant = F / v_rel (the
  nonlinear model F = r(v_rel) v_rel, re-evaluated by BEM every step);
- rotor level: dtorque_domega (N m s/rad, negative above the Cp peak), and the derivatives of
  torque, thrust and element forces with respect to rotor speed, wind and pitch for the
  controller's linear studies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from windtwin.aero.kernel import PITCH_LIMIT, ZERO_VELOCITY, BEMResult
from windtwin.errors import InputError

if TYPE_CHECKING:
    from windtwin.aero.bem import BEM


@dataclass
class AeroLinearization:
    """Local linearisation of the aerodynamic loads (module docstring for the fields)."""

    base: BEMResult
    dF_dv: np.ndarray
    damping: np.ndarray
    dtorque_dv: np.ndarray
    dtorque_domega: float
    dthrust_domega: float
    dF_domega: np.ndarray
    dtorque_dwind: float
    dthrust_dwind: float
    dF_dwind: np.ndarray
    dtorque_dpitch: float
    dthrust_dpitch: float
    dF_dpitch: np.ndarray
    gyrator_secant: np.ndarray
    gyrator_tangent: np.ndarray


def linearize(bem: "BEM", wind: float, omega: float, pitch: float, v_struct=0.0, rho: float | None = None,
              azimuth=0.0, rel_step: float = 1e-5) -> AeroLinearization:
    """The linearisation of `bem`'s loads about one operating point (uniform wind)."""
    if np.ndim(wind) != 0:
        raise InputError("wind", f"shape {np.shape(wind)}", "one wind speed for the whole rotor (m/s)")
    base = bem.solve(wind, omega, pitch, v_struct, rho, azimuth)
    U, om, p, v, rho_v, psi = bem.kernel.operating_point(wind, omega, pitch, v_struct, rho, azimuth)
    dF_dv, dT_dv = _velocity_derivatives(bem, U, om, p, v, rho_v, psi, rel_step * max(1.0, abs(U)))

    def diff(name, h):
        args = dict(wind=U, omega=om, pitch=p)
        lo_args, hi_args = dict(args), dict(args)
        hi_args[name] += h
        lo_args[name] -= h
        if name == "pitch":
            hi_args[name] = min(hi_args[name], PITCH_LIMIT)
            lo_args[name] = max(lo_args[name], -PITCH_LIMIT)
        if name == "wind":
            lo_args[name] = max(lo_args[name], 0.0)
        span = hi_args[name] - lo_args[name]
        rh = bem.solve(hi_args["wind"], hi_args["omega"], hi_args["pitch"], v, rho_v, psi)
        rl = bem.solve(lo_args["wind"], lo_args["omega"], lo_args["pitch"], v, rho_v, psi)
        return ((rh.torque - rl.torque) / span, (rh.thrust - rl.thrust) / span,
                (rh.element_force - rl.element_force) / span)

    dQ_dw, dTh_dw, dF_dw = diff("omega", rel_step * max(1.0, abs(om)))
    dQ_dU, dTh_dU, dF_dU = diff("wind", rel_step * max(1.0, U))
    dQ_dp, dTh_dp, dF_dp = diff("pitch", rel_step)
    damping = -np.einsum("bii->bi", dF_dv)
    with np.errstate(divide="ignore", invalid="ignore"):
        secant = np.where(np.abs(base.v_rel) > ZERO_VELOCITY, base.element_force / base.v_rel, 0.0)
    return AeroLinearization(
        base=base, dF_dv=dF_dv, damping=damping, dtorque_dv=dT_dv, dtorque_domega=dQ_dw,
        dthrust_domega=dTh_dw, dF_domega=dF_dw, dtorque_dwind=dQ_dU, dthrust_dwind=dTh_dU,
        dF_dwind=dF_dU, dtorque_dpitch=dQ_dp, dthrust_dpitch=dTh_dp, dF_dpitch=dF_dp,
        gyrator_secant=secant, gyrator_tangent=damping)


def _velocity_derivatives(bem: "BEM", U, om, p, v, rho, psi, dv):
    """dF/dv (n_blades, n_elements, n_elements) and d(blade torque)/dv (n_blades, n_elements)
    by central differences of step dv in each element's velocity, all blades at once."""
    E, B = bem.n_elements, bem.n_blades
    dF_dv = np.zeros((B, E, E))
    dT_dv = np.zeros((B, E))
    for j in range(E):
        vp, vm = v.copy(), v.copy()
        vp[:, j] += dv
        vm[:, j] -= dv
        rp = bem.solve(U, om, p, vp, rho, psi)
        rm = bem.solve(U, om, p, vm, rho, psi)
        dF_dv[:, :, j] = (rp.element_force - rm.element_force) / (2 * dv)
        dT_dv[:, j] = (rp.element_torque.sum(axis=1) - rm.element_torque.sum(axis=1)) / (2 * dv)
    return dF_dv, dT_dv
