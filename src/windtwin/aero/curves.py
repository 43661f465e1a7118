"""Rotor coefficients against tip-speed ratio and pitch (Cp, Ct, Cq curves).

lambda = omega R cos(cone) / U; Cp = P / (1/2 rho U^3 A), Ct = T / (1/2 rho U^2 A),
Cq = Q / (1/2 rho U^2 A R cos(cone)), A = pi (R cos(cone))^2 (CCBlade's nondim), each from a
cold steady solve with rigid blades. The wind speed only sets the Reynolds number.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from windtwin.aero.kernel import finite_scalar
from windtwin.errors import InputError

if TYPE_CHECKING:
    from windtwin.aero.bem import BEM


@dataclass
class CpCurve:
    """Rotor coefficients on a grid: arrays (n_pitch, n_tsr); pitch in rad."""

    tsr: np.ndarray
    pitch: np.ndarray
    cp: np.ndarray
    ct: np.ndarray
    cq: np.ndarray
    converged: np.ndarray

    def peak(self) -> tuple[float, float, float]:
        """(cp_max, tsr at cp_max, pitch at cp_max)."""
        i, j = np.unravel_index(int(np.argmax(self.cp)), self.cp.shape)
        return float(self.cp[i, j]), float(self.tsr[j]), float(self.pitch[i])


def cp_curve(bem: "BEM", tsr, pitch=0.0, wind: float = 8.0, rho: float | None = None) -> CpCurve:
    """Cp, Ct, Cq against tip-speed ratio (omega R cos(cone) / U) for one or several pitch
    angles (rad), rigid blades, at wind speed `wind` (sets the Reynolds number only)."""
    tsr_arr = np.atleast_1d(np.asarray(tsr, float))
    pitch_arr = np.atleast_1d(np.asarray(pitch, float))
    if not np.all(np.isfinite(tsr_arr)) or np.any(tsr_arr < 0):
        raise InputError("tsr", tsr, "finite tip-speed ratios >= 0")
    U = finite_scalar("wind", wind, "a finite wind speed > 0 m/s")
    if U <= 0:
        raise InputError("wind", wind, "a finite wind speed > 0 m/s")
    shape = (len(pitch_arr), len(tsr_arr))
    cp, ct, cq = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    conv = np.zeros(shape, bool)
    for i, p in enumerate(pitch_arr):
        for j, lam in enumerate(tsr_arr):
            res = bem.solve(U, lam * U / bem.r_disk, p, 0.0, rho)
            cp[i, j], ct[i, j], cq[i, j], conv[i, j] = res.cp, res.ct, res.cq, res.converged
    return CpCurve(tsr=tsr_arr, pitch=pitch_arr, cp=cp, ct=ct, cq=cq, converged=conv)
