"""The one shape every co-simulation unit has: ports, states, parameters, step, outputs.

Taken from OpenFAST's module framework (inputs u, parameters p, continuous states x, outputs
y; `UpdateStates`, `CalcOutput` and `CalcContStateDeriv`) and from FMI 2.0 co-simulation
(`doStep(t, h)` with the inputs held over the step; `ModelStructure` naming the inputs each
output depends on directly). A unit declares its interface as data:

- `input_ports`, `output_ports`: `Port`s with name, kind (effort, flow or signal), unit, size
  and a one-line description;
- `state_names`: one name per continuous state (x), in the order of `state()`;
- `parameters()`: p, the numbers the unit was built from;
- `feedthrough`: for each output, the inputs it depends on directly (empty: the output is a
  function of the states alone), which is what the monolithic reference needs to order its
  evaluations without an algebraic loop.

Two calls step it: `do_step(t_ns, h_ns, u)` advances the states with u held, `outputs()` gives
y at the unit's present time. `do_step` checks its inputs (`check_inputs`) unless they come
as `CheckedInputs`, which only the offline master's own path makes. A continuous unit also gives `derivatives(t, x, u)` and
`output_at(t, x, u)`, so the same object serves the Jacobi master, the ROS nodes and the
monolithic reference. Which output feeds which input is not a unit's business: the wiring
table (`windtwin.cosim.wiring`) says it, once.

Each unit is rebuilt from a `spec` (plain numbers, strings and numpy arrays) by
`from_spec(spec)`: the bring-up computes every spec once (`windtwin.cosim.plan`) and a node
process builds only its own unit from it.

Time is an integer number of nanoseconds everywhere, so a run's stamps never drift.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Literal, Mapping

import numpy as np

from windtwin.errors import SimulationError

PortKind = Literal["effort", "flow", "signal"]
PORT_KINDS = ("effort", "flow", "signal")


@dataclass(frozen=True)
class Port:
    """A named input or output of a subsystem.

    name: identifier unique within the subsystem's inputs (or outputs), e.g. "rotor_speed".
    kind: "effort" or "flow" (one side of a power bond) or "signal" (information only).
    unit: SI unit string, e.g. "N", "N m", "m/s", "rad/s", "rad".
    size: number of scalar entries (e.g. 3 blades x N elements).
    description: one line for documentation and the topic table.
    """

    name: str
    kind: PortKind
    unit: str
    size: int = 1
    description: str = ""

    def __post_init__(self):
        if self.kind not in PORT_KINDS:
            raise ValueError(f"port {self.name}: kind {self.kind!r} is not one of {PORT_KINDS}")


Values = Mapping[str, np.ndarray]


class CheckedInputs(dict):
    """Inputs already checked for the unit `checked_for`: every input port present, each a
    float64 array of its port's size, all finite. Its `check_inputs` passes them at once.

    The topic codec makes them, in two ways. For the offline master (`TopicCodec.inputs(...,
    checked=True)`), which has checked every output finite before it decodes the next inputs
    from them. For a ROS node's stepper (`windtwin_ros.twin_io`, `inputs(..., verify_for=unit)`),
    after one isfinite over everything it decoded from the payloads the node received. Inputs
    from anywhere else (a caller's dict) are checked in full.
    """

    __slots__ = ("checked_for",)

    def __init__(self, checked_for: "Subsystem"):
        super().__init__()
        self.checked_for = checked_for


class Subsystem(ABC):
    """Base class of a co-simulation unit (u, p, x, y; `do_step`, `outputs`).

    Contract:
    - every value exchanged is a float64 numpy array of its port's size;
    - `outputs()` returns y at the unit's current time from its states and the inputs last
      held (CalcOutput). It has no side effect;
    - `do_step(t_ns, h_ns, u)` advances the states from t to t + h with the inputs u held
      constant over the step (UpdateStates); afterwards `outputs()` is y at t + h;
    - the result depends on nothing but the spec, the initial state and the sequence of
      inputs: no wall clock, no randomness that is not seeded from the spec.
    """

    name: str = "subsystem"
    input_ports: tuple[Port, ...] = ()
    output_ports: tuple[Port, ...] = ()
    state_names: tuple[str, ...] = ()
    feedthrough: Mapping[str, tuple[str, ...]] = {}
    discrete: bool = False  # True: no continuous-time form (output_at, derivatives)

    # -- building ---------------------------------------------------------------------------
    @classmethod
    def from_spec(cls, spec: dict) -> "Subsystem":
        """The unit described by `spec` (what `windtwin.cosim.plan` computed for it)."""
        return cls(**spec)

    # -- stepping (UpdateStates, CalcOutput) --------------------------------------------------
    @abstractmethod
    def outputs(self) -> dict[str, np.ndarray]:
        """y at the current time."""

    @abstractmethod
    def do_step(self, t_ns: int, h_ns: int, u: Values) -> None:
        """Advance from t_ns to t_ns + h_ns with inputs u held."""

    def parameters(self) -> dict[str, object]:
        """p: the unit's parameters, SI, for reports and ROS parameters."""
        return {}

    def state(self) -> np.ndarray:
        """x: the continuous states, in the order of `state_names` (empty for none)."""
        return np.zeros(0)

    # -- the continuous-time view (CalcContStateDeriv), for the monolithic reference ---------
    def derivatives(self, t: float, x: np.ndarray, u: Values) -> np.ndarray:
        """dx/dt at (t, x, u); a unit without continuous states returns an empty array."""
        if self.state_names:
            raise NotImplementedError(f"{self.name} has states but no derivatives")
        return np.zeros(0)

    def output_at(self, t: float, x: np.ndarray, u: Values | None) -> dict[str, np.ndarray]:
        """y at (t, x, u) without touching the unit's own state. With u None only the outputs
        without feedthrough are valid (the others may be computed from zero inputs)."""
        raise NotImplementedError(f"{self.name} has no continuous-time form (a discrete unit)")

    # -- checks -----------------------------------------------------------------------------
    def port(self, name: str, output: bool = True) -> Port:
        for port in self.output_ports if output else self.input_ports:
            if port.name == name:
                return port
        side = "output" if output else "input"
        raise KeyError(f"{self.name} has no {side} port {name!r}")

    def check_inputs(self, t_ns: int, u: Values) -> None:
        """Raise SimulationError naming the port when an input is missing or not finite."""
        if type(u) is CheckedInputs and u.checked_for is self:
            return
        ports = self.input_ports
        try:
            values = [u[port.name] for port in ports]
        except KeyError as exc:
            raise SimulationError(self.name, str(exc.args[0]), t_ns, "input missing") from None
        if _all_sized_and_finite(values, ports):
            return
        values = [np.asarray(v, dtype=float).ravel() for v in values]
        for value, port in zip(values, self.input_ports):
            if value.size != port.size:
                raise SimulationError(
                    self.name, port.name, t_ns, f"expected {port.size} entries, got {value.size}"
                )
            if not np.all(np.isfinite(value)):
                bad = int(np.flatnonzero(~np.isfinite(value))[0])
                raise SimulationError(
                    self.name, port.name, t_ns, f"entry {bad} is {value.flat[bad]} (not finite)"
                )


def _all_sized_and_finite(values: list, ports) -> bool:
    """The fast path of `Subsystem.check_inputs`: every value a float numpy array of its
    port's size, all finite (one isfinite over them all)."""
    for value, port in zip(values, ports):
        if type(value) is not np.ndarray or value.size != port.size or value.dtype.kind != "f":
            return False
    return entries_finite(values)


def entries_finite(values: list) -> bool:
    """Every entry of every array finite: one isfinite over them all (the inputs' check here and
    the codec's, the master's over its outputs)."""
    if not values:
        return True
    flat = values[0] if len(values) == 1 else np.concatenate(values, axis=None)
    return bool(np.isfinite(flat).all())
