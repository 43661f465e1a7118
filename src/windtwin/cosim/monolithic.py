"""The monolithic reference: the twin's physics as one tightly coupled system.

The same units as the co-simulated twin, assembled from their continuous-time form
(`Subsystem.derivatives` and `output_at`) and the wiring table, with every interface closed
inside one right-hand side and integrated by scipy at tight tolerance (DOP853, rtol 1e-10), so
nothing is held over a macro step. Comparing the Jacobi-coupled run with this one measures what
the fixed-rate coupling costs (docs/cosim.md, `windtwin study`).

Evaluation order (found once from the units' declared feedthrough, FMI's ModelStructure):
first every output that depends on the states alone (tower-top velocity, element velocities,
rotor and generator speeds), then each unit whose inputs are all known, in the table's node
order, until every input is known; an order that cannot be completed is an algebraic loop and
is refused. A unit without a continuous-time form (the discrete baseline controller) is refused
too: the reference runs with the `static` controller (torque law, fixed pitch), and the
co-simulated run it is compared with uses the same.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


class MonolithicTwin:
    """One ODE for all continuous states of a twin, its other units evaluated inside."""

    def __init__(self, twin):
        self.wiring = twin.wiring
        self.units = dict(twin.units)
        order = self.wiring.node_names
        self.continuous = [n for n in order if self.units[n].state_names]
        sizes = [len(self.units[n].state()) for n in self.continuous]
        edges = np.cumsum([0] + sizes)
        self.slices = {n: slice(int(a), int(b)) for n, a, b in zip(self.continuous, edges[:-1], edges[1:])}
        self.x0 = np.concatenate([self.units[n].state() for n in self.continuous])
        discrete = [n for n in order if self.units[n].discrete]
        if discrete:
            raise ValueError(f"the monolithic reference needs units with a continuous-time form; "
                             f"{', '.join(discrete)} is discrete (use the 'static' controller type)")
        self.sequence = self._evaluation_sequence()

    def _evaluation_sequence(self) -> list[str]:
        """Nodes in the order their full outputs can be computed."""
        known = {(n, p) for n in self.continuous for p in _state_only_outputs(self.units[n])}
        pending = list(self.wiring.node_names)
        sequence = []
        while pending:
            ready = [n for n in pending
                     if all(self.wiring.input_source(n, p.name).source in known for p in self.units[n].input_ports)]
            if not ready:
                raise ValueError(f"monolithic reference: algebraic loop among {', '.join(pending)}")
            n = ready[0]
            sequence.append(n)
            known |= {(n, p.name) for p in self.units[n].output_ports}
            pending.remove(n)
        return sequence

    def _inputs(self, node: str, known: dict) -> dict[str, np.ndarray]:
        u = {}
        for port in self.units[node].input_ports:
            c = self.wiring.input_source(node, port.name)
            value = known[c.source]
            u[port.name] = np.array([float(np.sum(value))]) if c.reduce == "sum" else value
        return u

    def evaluate(self, t: float, x: np.ndarray) -> tuple[dict, dict]:
        """(outputs node -> port -> value, inputs node -> port -> value) at (t, x)."""
        known: dict[tuple[str, str], np.ndarray] = {}
        for n in self.continuous:
            y = self.units[n].output_at(t, x[self.slices[n]], None)
            for p in _state_only_outputs(self.units[n]):
                known[(n, p)] = y[p]
        outputs, inputs = {}, {}
        for n in self.sequence:
            u = inputs[n] = self._inputs(n, known)
            xn = x[self.slices[n]] if n in self.slices else np.zeros(0)
            y = outputs[n] = self.units[n].output_at(t, xn, u)
            known.update({(n, p): v for p, v in y.items()})
        return outputs, inputs

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        _, inputs = self.evaluate(t, x)
        return np.concatenate([self.units[n].derivatives(t, x[self.slices[n]], inputs[n]) for n in self.continuous])

    def run(self, t_end: float, t_eval: np.ndarray, rtol: float = 1e-10, method: str = "DOP853"):
        """Integrate to t_end; returns (t, X, outputs node -> port -> array (len(t), size)).

        DOP853 (explicit, order 8). The drivetrain's high-speed-shaft pole near -6e3 1/s bounds
        its step to about 5e-4 s, which costs time but not accuracy. The absolute tolerance of
        each state is rtol times its trimmed size (momenta ~1e7 kg m^2/s next to deflections
        ~1e-3 m share no common scale).
        """
        atol = rtol * np.maximum(np.abs(self.x0), 1e-3)
        sol = solve_ivp(self.rhs, (0.0, t_end), self.x0, method=method, t_eval=t_eval, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"monolithic reference failed: {sol.message}")
        samples = [self.evaluate(t, sol.y[:, i])[0] for i, t in enumerate(sol.t)]
        outputs = {n: {p: np.array([np.asarray(s[n][p], dtype=float).ravel() for s in samples])
                       for p in samples[0][n]} for n in samples[0]}
        return sol.t, sol.y.T, outputs


def _state_only_outputs(unit) -> list[str]:
    """Outputs of a unit with states that depend on no input (valid from output_at(t, x, None))."""
    return [p.name for p in unit.output_ports if not unit.feedthrough.get(p.name, ())]
