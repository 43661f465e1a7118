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
the one-entry dot products, so the same bits, without numpy's per-call cost). A bond of several
entries is one compiled call a step under the numba kernel (`windtwin.cosim.bonds_jitted`: the
products summed in index order), and numpy's `np.dot` under the numpy kernel; the two agree to
round-off, and every node and the offline master run the same kernel (it is in the plan digest).
"""

from __future__ import annotations

import operator

import numpy as np

from windtwin import compiled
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


def _vector(value) -> np.ndarray:
    """value as the compiled step takes it: a writable C-contiguous 1-D float64 array (itself
    when it is one, else a copy), so that no call compiles another specialization."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == 1:
        flags = value.flags
        if flags.c_contiguous and flags.writeable:
            return value
    return np.array(value, dtype=float).ravel()


def _item(value) -> float:
    """The one entry of a value of size 1 as a Python float."""
    return float(value.item()) if type(value) is np.ndarray else float(np.ravel(value)[0])


class BondAudit:
    """Running audit of one bond: feed it (e_k, f_k) once per step, in step order.

    `energy_residual` is the sum of |dE_k| so far (J); `energy_effort_side` and
    `energy_flow_side` are the energies each side saw pass through the bond (J); `steps` the
    steps added.
    """

    def __init__(self, bond: Bond, h: float):
        self.bond, self.h = bond, float(h)
        self._sums = [0.0, 0.0, 0.0, 0]   # residual, flow side, effort side, steps (numpy and scalars)
        self._last: tuple | None = None   # (e_k, f_k)
        self._kind: str | None = None
        self._compiled: tuple | None = None    # (bond_step, held e_k and f_k, sums) under numba
        self._first = True

    def __repr__(self) -> str:
        return (f"BondAudit({self.bond.name!r}, h={self.h}, energy_residual={self.energy_residual!r}, "
                f"steps={self.steps})")

    def _sum(self, i: int):
        return float(self._compiled[2][i]) if self._compiled is not None else self._sums[i]

    energy_residual = property(lambda self: self._sum(0))
    energy_flow_side = property(lambda self: self._sum(1))
    energy_effort_side = property(lambda self: self._sum(2))
    steps = property(lambda self: int(self._sum(3)))

    def update(self, e, f) -> float:
        """Add the sample of the next step end; returns this step's residual (0 for the first).

        A flow of one entry against an effort of several is repeated over the effort's entries
        (`windtwin.cosim.wiring.Bond`). The bond's shape is read from its first sample and held:
        a bond of one effort and one flow in Python floats; otherwise the compiled step under
        the numba kernel (it keeps its own copy of the samples), else copies (the caller's
        arrays may change) and np.dot."""
        kind = self._kind
        if kind is None:
            kind = self._kind = _kind_of(np.size(e), np.size(f))
            if kind != _SCALAR:
                self._compile(np.size(e))
        compiled_step = self._compiled
        if compiled_step is not None:
            bond_step, last, sums = compiled_step
            residual = bond_step(_vector(e), _vector(f), last, sums, self.h, self._first)
            self._first = False
            return residual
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
            sums = self._sums
            sums[1] += flow_side
            sums[2] += effort_side
            sums[0] += residual
            sums[3] += 1
        self._last = (e, f)
        return residual

    def _compile(self, size: int) -> None:
        """Under the numba kernel: the compiled step and its buffers (held samples, sums)."""
        if compiled.kernel_choice() != "numba":
            return
        jitted = compiled.load("windtwin.cosim.bonds_jitted")
        if jitted is not None:
            self._compiled = (jitted.bond_step, np.zeros((2, size)), np.zeros(4))

    def summary(self) -> dict[str, float]:
        return {
            "energy_residual_j": self.energy_residual,
            "energy_effort_side_j": self.energy_effort_side,
            "energy_flow_side_j": self.energy_flow_side,
            "steps": self.steps,
        }
