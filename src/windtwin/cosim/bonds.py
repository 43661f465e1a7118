"""The energy audit of the power bonds that cross subsystem boundaries.

Which ports form a bond is declared in the wiring table (`windtwin.cosim.wiring.Bond`).

Every bond between two subsystems is an effort going one way and a flow coming back. In a
co-simulation each side holds the other's value over a macro step, so the two sides see
different powers; the difference times the step is energy the coupling created or lost.
This is the ECCO residual of Sadjina et al. (2017), "Energy conservation and power bonds in
co-simulations: non-iterative adaptive step size control and error estimation", Engineering
with Computers 33. With the outputs e_k, e_{k+1} of the effort side and f_k, f_{k+1} of the
flow side at the step ends, and each side's own output taken as varying linearly over the
step (trapezoidal rule):

    P_flow_side   = e_k . (f_k + f_{k+1}) / 2       (effort held, own flow varying)
    P_effort_side = f_k . (e_k + e_{k+1}) / 2       (flow held, own effort varying)
    dE_k = |P_flow_side - P_effort_side| h = |e_k . (f_{k+1} - f_k) - f_k . (e_{k+1} - e_k)| h / 2
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from windtwin.cosim.wiring import Bond

def energy_residual(e_k, e_k1, f_k, f_k1, h: float) -> float:
    """ECCO energy residual of one bond over one macro step (J), see the module docstring."""
    e_k = np.asarray(e_k, dtype=float)
    f_k = np.asarray(f_k, dtype=float)
    de = np.asarray(e_k1, dtype=float) - e_k
    df = np.asarray(f_k1, dtype=float) - f_k
    return float(abs(np.dot(e_k.ravel(), df.ravel()) - np.dot(f_k.ravel(), de.ravel())) * h / 2.0)


@dataclass
class BondAudit:
    """Running audit of one bond: feed it (e_k, f_k) once per step, in step order.

    `energy_residual` is the sum of |dE_k| so far (J); `energy_effort_side` and
    `energy_flow_side` are the energies each side saw pass through the bond (J).
    """

    bond: Bond
    h: float
    energy_residual: float = 0.0
    energy_flow_side: float = 0.0
    energy_effort_side: float = 0.0
    steps: int = 0
    _last: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    def update(self, e: np.ndarray, f: np.ndarray) -> float:
        """Add the sample of the next step end; returns this step's residual (0 for the first)."""
        e = np.array(e, dtype=float, copy=True).ravel()
        f = np.array(f, dtype=float, copy=True).ravel()
        residual = 0.0
        if self._last is not None:
            e0, f0 = self._last
            residual = energy_residual(e0, e, f0, f, self.h)
            self.energy_flow_side += float(np.dot(e0, f0 + f)) * self.h / 2.0
            self.energy_effort_side += float(np.dot(f0, e0 + e)) * self.h / 2.0
            self.energy_residual += residual
            self.steps += 1
        self._last = (e, f)
        return residual

    def summary(self) -> dict[str, float]:
        return {
            "energy_residual_j": self.energy_residual,
            "energy_effort_side_j": self.energy_effort_side,
            "energy_flow_side_j": self.energy_flow_side,
            "steps": self.steps,
        }
