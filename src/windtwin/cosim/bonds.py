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

A bond of one effort and one flow is audited in Python floats (the same products and sums as
the one-entry dot products, so the same bits, without numpy's per-call cost).
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, field

import numpy as np

from windtwin.cosim.wiring import Bond

def energy_residual(e_k, e_k1, f_k, f_k1, h: float) -> float:
    """ECCO energy residual of one bond over one macro step (J), see the module docstring."""
    e_k = np.asarray(e_k, dtype=float).ravel()
    f_k = np.asarray(f_k, dtype=float).ravel()
    return _step_energies(e_k, np.asarray(e_k1, dtype=float).ravel(), f_k, np.asarray(f_k1, dtype=float).ravel(),
                          h, np.dot)[0]


def _step_energies(e_k, e_k1, f_k, f_k1, h: float, dot) -> tuple[float, float, float]:
    """(residual, energy the flow side saw, energy the effort side saw) of one step (J), with
    `dot` the product of an effort and a flow: np.dot for vectors, operator.mul for floats
    (a one-entry np.dot is that one product, so both give the same bits)."""
    residual = float(abs(dot(e_k, f_k1 - f_k) - dot(f_k, e_k1 - e_k)) * h / 2.0)
    flow_side = float(dot(e_k, f_k + f_k1)) * h / 2.0
    effort_side = float(dot(f_k, e_k + e_k1)) * h / 2.0
    return residual, flow_side, effort_side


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
    _last: tuple | None = field(default=None, repr=False)

    def update(self, e: np.ndarray, f: np.ndarray) -> float:
        """Add the sample of the next step end; returns this step's residual (0 for the first)."""
        e, f = np.asarray(e, dtype=float), np.asarray(f, dtype=float)
        if e.size == 1 and f.size == 1:     # a scalar bond: Python floats, same operations
            e, f, dot = e.item(), f.item(), operator.mul
        else:                               # copies: the caller's arrays may change
            e, f, dot = np.array(e).ravel(), np.array(f).ravel(), np.dot
        residual = 0.0
        if self._last is not None:
            e0, f0 = self._last
            residual, flow_side, effort_side = _step_energies(e0, e, f0, f, self.h, dot)
            self.energy_flow_side += flow_side
            self.energy_effort_side += effort_side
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
