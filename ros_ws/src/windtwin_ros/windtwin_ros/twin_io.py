"""Bytes in, bytes out for a twin node: one core unit behind the topic codec.

The offline master (`windtwin.cosim.master`) encodes and decodes with the twin's
`TopicCodec`; a node does exactly the same, so the payloads of a live run are the master's
bytes. A node also audits the bonds the wiring table gives it (`Wiring.audited_by`): its own
output on the effort side and, through its inputs, the other side's flow, the same pairs and
values the master audits.

The unit is held through `windtwin.cosim.runtime.ControlledUnit`, which takes the runtime
settings the node exposes as ROS parameters (wind speed override, controller mode) and
applies them at a step boundary; `restart()` rebuilds the unit from its spec (a reset).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from windtwin.cosim.bonds import BondAudit
from windtwin.cosim.runtime import ControlledUnit
from windtwin.cosim.subsystem import CheckedInputs


class TwinStepper:
    """A core unit on bytes: decode, check, do_step, encode; audits its bonds.

    twin: a `windtwin.cosim.twin.Twin` holding at least this node's unit; node: its name in
    the wiring table.
    """

    def __init__(self, twin, node: str):
        self.twin = twin
        self.node = node
        self.codec = twin.codec
        self.unit = ControlledUnit(twin.units[node], node)
        self.step_ns = int(twin.step_ns)
        self.topic = twin.wiring.topic_of(node).name
        self._new_audits()
        self.outputs: dict[str, np.ndarray] = {}

    def _new_audits(self) -> None:
        h = self.step_ns * 1e-9
        self.audits = {bond.name: (BondAudit(bond, h), bond.effort[1], port)
                       for bond, port in self.twin.wiring.audited_by(self.node)}

    def restart(self) -> None:
        """Back to the plan's initial state: the unit rebuilt from its spec, settings at their
        defaults, the bond audits from zero."""
        self.unit = ControlledUnit(self.twin.plan.build(self.node), self.node)
        self._new_audits()

    def _encode(self, stamp_ns: int) -> dict[str, bytes]:
        return {self.topic: self.codec.encode(self.node, self.outputs, stamp_ns)}

    def initial(self) -> dict[str, bytes]:
        self.outputs = self.unit.outputs()
        return self._encode(0)

    def inputs(self, k: int, payloads: Mapping[str, bytes]) -> dict[str, np.ndarray]:
        """Decoded and checked inputs of stamp t_k (raises SimulationError naming the port),
        marked checked for the unit, so that its do_step does not check them a second time."""
        unit = self.unit.unit
        u = self.codec.inputs(self.node, payloads, verify_for=unit)
        if type(u) is CheckedInputs:     # all there, sized and finite
            return u
        self.unit.check_inputs(k * self.step_ns, u)     # raises, naming the port and the entry
        checked = CheckedInputs(unit)
        checked.update(u)
        return checked

    def audit(self, u: Mapping[str, np.ndarray]) -> None:
        """Feed the bond audits the values of one stamp (own outputs, inputs received)."""
        outputs = self.outputs
        for audit, own_port, input_port in self.audits.values():
            audit.update(outputs[own_port], u[input_port])

    def step(self, k: int, payloads: Mapping[str, bytes]) -> dict[str, bytes]:
        t_ns = k * self.step_ns
        u = self.inputs(k, payloads)
        self.audit(u)
        self.unit.do_step(t_ns, self.step_ns, u)
        self.outputs = self.unit.outputs()
        return self._encode(t_ns + self.step_ns)

    def final(self, k: int, payloads: Mapping[str, bytes]) -> None:
        """The inputs of the last stamp: only for the audit."""
        if self.audits:
            self.audit(self.inputs(k, payloads))

    def energy_residuals(self) -> dict[str, float]:
        return {name: a.energy_residual for name, (a, _, _) in self.audits.items()}
