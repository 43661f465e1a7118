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


_SCALAR, _REPEAT, _VECTOR = "scalar", "repeat", "vector"


def _kind_of(effort_size: int, flow_size: int) -> str:
    if effort_size == flow_size:
        return _SCALAR if effort_size == 1 else _VECTOR
    if flow_size == 1:
        return _REPEAT
    raise ValueError(f"a bond's flow has {flow_size} entries against {effort_size} of its effort: "
                     "expected as many, or one")


def _item(value) -> float:
    """The one entry of a value of size 1 as a Python float."""
    return float(value.item()) if type(value) is np.ndarray else float(np.ravel(value)[0])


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
    _kind: str | None = field(default=None, repr=False)

    def update(self, e, f) -> float:
        """Add the sample of the next step end; returns this step's residual (0 for the first).

        A flow of one entry against an effort of several is repeated over the effort's entries
        (`windtwin.cosim.wiring.Bond`). The bond's shape is read from its first sample and held:
        a bond of one effort and one flow in Python floats, otherwise copies (the caller's arrays
        may change) and np.dot."""
        kind = self._kind
        if kind is None:
            kind = self._kind = _kind_of(np.size(e), np.size(f))
        if kind == _SCALAR:
            e, f, dot = _item(e), _item(f), operator.mul
        else:
            e = np.array(e, dtype=float).ravel()
            f = np.full(e.size, np.ravel(f)[0], dtype=float) if kind == _REPEAT else np.array(f, dtype=float).ravel()
            dot = np.dot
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
