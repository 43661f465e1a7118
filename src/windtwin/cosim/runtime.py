"""Settings that change a run while it goes, applied at a step boundary.

A twin node exposes these as ROS parameters (`windtwin_ros.node`); the offline master can
take the same settings through the same wrapper, so a run changed live can be reproduced
offline from the recorded changes:

- `wind_speed_override` (wind node, m/s): the rotor-effective wind speed the wind unit puts
  out, in place of the planned wind; a negative value (the default, -1) gives the planned
  wind back. The wind unit's own clock runs on meanwhile, so turning the override off
  continues the planned wind at the present time.
- `controller_mode` (controller node): the plan's controller (its type, e.g. `baseline`) or
  `fixed`: collective pitch and generator torque held at the values of the moment of the
  switch (a supervisory freeze). Switching back re-initialises the planned controller at the
  present generator speed, pitch and torque, the bumpless start the baseline controller uses
  for its trimmed start (`BaselineController.initialize`), so its filter and pitch integrator
  do not carry what they held before the freeze.

A requested setting is applied at the start of the unit's next `do_step(t_k, h)`, so it shows
first in the outputs of stamp t_{k+1} (the `applied` list says which, at which stamp). Same
settings at the same steps give the same bytes, live or offline.

The wrapper relies on the attributes of `windtwin.cosim.subsystems.ControllerUnit`
(`controller`, `pitch`, `torque`, `measured_speed`, `description`) and on the `wind_speed`
output port of a wind unit; a unit without them (the toy twin's controller) offers no
controller mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from windtwin.errors import InputError

NS = 1e-9
FIXED = "fixed"


@dataclass(frozen=True)
class RuntimeSetting:
    """One setting: its node, ROS parameter type, default, unit and meaning."""

    name: str
    node: str
    kind: type
    unit: str
    description: str


WIND_SPEED_OVERRIDE = RuntimeSetting(
    "wind_speed_override", "wind", float, "m/s",
    "rotor-effective wind speed in place of the planned wind from the next step on; < 0: the planned wind")
CONTROLLER_MODE = RuntimeSetting(
    "controller_mode", "controller", str, "",
    "the plan's controller (its type, e.g. baseline) or fixed (pitch and generator torque held from the next step on)")
SETTINGS = (WIND_SPEED_OVERRIDE, CONTROLLER_MODE)


def settings_for(node: str, unit) -> tuple[RuntimeSetting, ...]:
    """The settings a unit of node `node` offers."""
    out = []
    if node == WIND_SPEED_OVERRIDE.node and any(p.name == "wind_speed" for p in unit.output_ports):
        out.append(WIND_SPEED_OVERRIDE)
    if node == CONTROLLER_MODE.node and hasattr(unit, "controller") and hasattr(unit, "description"):
        out.append(CONTROLLER_MODE)
    return tuple(out)


class ControlledUnit:
    """A unit with its runtime settings (see the module docstring); otherwise the unit itself.

    `request(name, value)` checks and queues a setting; the next `do_step` applies it and
    appends (name, value, stamp of its first effect in ns) to `applied`.
    """

    def __init__(self, unit, node: str):
        self.unit = unit
        self.node = node
        self.offered = {s.name: s for s in settings_for(node, unit)}
        self.values: dict[str, object] = {s.name: self.default(s.name) for s in self.offered.values()}
        self.pending: dict[str, object] = {}
        self.applied: list[tuple[str, object, int]] = []
        self._planned = getattr(unit, "controller", None)

    def __getattr__(self, name):
        return getattr(self.unit, name)

    def default(self, name: str):
        if name == WIND_SPEED_OVERRIDE.name:
            return -1.0
        if name == CONTROLLER_MODE.name:
            return str(self.unit.description["type"])
        raise KeyError(name)

    # -- settings -------------------------------------------------------------------------------
    def check(self, name: str, value):
        """The setting's value as it will be applied; InputError for an unknown name or a bad value."""
        if name not in self.offered:
            raise InputError(name, value, f"a runtime setting of the {self.node} node "
                             f"({', '.join(self.offered) or 'it has none'})")
        if name == WIND_SPEED_OVERRIDE.name:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(name, value, "a finite wind speed in m/s (< 0: the planned wind)")
            return float(value)
        modes = (self.default(name), FIXED)
        if value not in modes:
            raise InputError(name, value, " or ".join(dict.fromkeys(modes)))
        return str(value)

    def request(self, name: str, value) -> None:
        self.pending[name] = self.check(name, value)

    def _apply(self, t_ns: int, h_ns: int) -> None:
        for name, value in self.pending.items():
            if value == self.values[name]:
                continue
            if name == CONTROLLER_MODE.name:
                self._switch_controller(str(value), t_ns)
            self.values[name] = value
            self.applied.append((name, value, t_ns + h_ns))
        self.pending.clear()

    def _switch_controller(self, mode: str, t_ns: int) -> None:
        from windtwin.cosim.controllers import make_controller

        unit = self.unit
        if mode == FIXED:
            # eta from the controller's own power law P = eta T omega (every controller type has it)
            efficiency = float(self._planned.electrical_power(1.0, 1.0))
            unit.controller = make_controller({"type": FIXED, "pitch": float(unit.pitch), "torque": float(unit.torque),
                                               "efficiency": efficiency})
            return
        unit.controller = self._planned
        initialize = getattr(self._planned, "initialize", None)
        if initialize is not None:
            initialize(float(unit.measured_speed), float(unit.pitch), float(unit.torque), t_ns * NS)

    # -- the unit's interface -------------------------------------------------------------------
    def do_step(self, t_ns: int, h_ns: int, u: Mapping[str, np.ndarray]) -> None:
        if self.pending:
            self._apply(t_ns, h_ns)
        self.unit.do_step(t_ns, h_ns, u)

    def outputs(self) -> dict[str, np.ndarray]:
        out = self.unit.outputs()
        override = self.values.get(WIND_SPEED_OVERRIDE.name, -1.0)
        if override >= 0.0:
            out = dict(out, wind_speed=np.array([override]))
        return out
