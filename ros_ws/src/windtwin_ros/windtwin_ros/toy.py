"""A toy twin: the real twin's nodes, ports, topics and codec around tiny linear dynamics.

For exercising the ROS plumbing (lockstep, barrier, recording, replay, faults) in a fraction
of a second per run, with no BEM or turbine data behind it: it is not a turbine model. Every
unit keeps the port names of `windtwin.cosim.subsystems`, so the topic codec, the offline
master and the nodes treat it exactly like the real twin. Select it with the node parameter
`twin_factory: windtwin_ros.toy:build_toy_twin` (or `bringup.run(..., twin_factory=...)`).

Toy dynamics (explicit Euler, step h): drivetrain J w' = T_a - n T_g, controller
T_g = k w_g^2 (k chosen so the steady speed is 1 rad/s at 8 m/s), aero T_a = c (U - 0.3 v)^2,
blade element m v' = F - d v - s x, tower like one element. Config key `toy.nan_at_s` makes
the aero unit emit NaN from that time on (for the fault tests).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from windtwin.cosim.config import load_config
from windtwin.cosim.plan import Plan
from windtwin.cosim.subsystem import Port, Subsystem
from windtwin.cosim.wiring import TWIN_WIRING

NB, NE = 3, 2
N = NB * NE


def _a(*values) -> np.ndarray:
    return np.array(values, dtype=float)


def _ports(kind_unit_size: dict) -> tuple[Port, ...]:
    return tuple(Port(name, kind, unit, size) for name, (kind, unit, size) in kind_unit_size.items())


class ToyWind(Subsystem):
    name = "wind"
    output_ports = _ports({"wind_speed": ("signal", "m/s", 1)})

    def __init__(self, t: float = 0.0):
        self.t = t

    def outputs(self):
        return {"wind_speed": _a(8.0 + np.sin(0.5 * self.t))}

    def do_step(self, t_ns, h_ns, u):
        self.t = (t_ns + h_ns) * 1e-9


class ToyController(Subsystem):
    name = "controller"
    input_ports = _ports({"generator_speed": ("flow", "rad/s", 1)})
    output_ports = _ports({"pitch": ("signal", "rad", 1), "pitch_rate": ("signal", "rad/s", 1),
                           "generator_torque": ("effort", "N m", 1),
                           "measured_generator_speed": ("signal", "rad/s", 1),
                           "electrical_power": ("signal", "W", 1)})

    def __init__(self, speed: float = 100.0):
        self.speed = speed

    def outputs(self):
        torque = 0.02 * self.speed ** 2
        return {"pitch": _a(0.0), "pitch_rate": _a(0.0), "generator_torque": _a(torque),
                "measured_generator_speed": _a(self.speed), "electrical_power": _a(torque * self.speed)}

    def do_step(self, t_ns, h_ns, u):
        self.speed = float(u["generator_speed"][0])


class ToyAero(Subsystem):
    name = "aero"
    input_ports = _ports({"wind_speed": ("signal", "m/s", 1), "rotor_speed": ("flow", "rad/s", 1),
                          "pitch": ("signal", "rad", 1), "element_velocity": ("flow", "m/s", N)})
    output_ports = _ports({"element_force": ("effort", "N", N), "rotor_torque": ("effort", "N m", 1),
                           "thrust": ("signal", "N", 1)})

    def __init__(self, nan_at_ns: int = -1):
        self.nan_at_ns = nan_at_ns
        self.t_ns = 0
        self.u = {"wind_speed": _a(8.0), "rotor_speed": _a(1.0), "pitch": _a(0.0), "element_velocity": np.zeros(N)}

    def outputs(self):
        rel = self.u["wind_speed"][0] - 0.3 * self.u["element_velocity"]
        force = 50.0 * rel ** 2
        torque = 2.0 * 1.0e3 * (self.u["wind_speed"][0] ** 2) / 64.0
        if 0 <= self.nan_at_ns <= self.t_ns:
            torque = float("nan")
        return {"element_force": force, "rotor_torque": _a(torque), "thrust": _a(force.sum())}

    def do_step(self, t_ns, h_ns, u):
        self.u = {k: np.array(v, dtype=float) for k, v in u.items()}
        self.t_ns = t_ns + h_ns


class ToyRotor(Subsystem):
    name = "rotor"
    input_ports = _ports({"element_force": ("effort", "N", N), "hub_velocity": ("flow", "m/s", 1)})
    output_ports = _ports({"element_position": ("signal", "m", N), "element_velocity": ("flow", "m/s", N),
                           "element_load": ("signal", "N", N), "root_force": ("signal", "N", NB),
                           "hub_force": ("effort", "N", 1), "hub_velocity": ("signal", "m/s", 1)})

    def __init__(self):
        self.x, self.v, self.f = np.zeros(N), np.zeros(N), np.full(N, 3200.0)
        self.hub = 0.0

    def outputs(self):
        root = (200.0 * self.x).reshape(NB, NE).sum(axis=1)
        return {"element_position": self.x.copy(), "element_velocity": self.v.copy(), "element_load": self.f.copy(),
                "root_force": root, "hub_force": _a(root.sum()), "hub_velocity": _a(self.hub)}

    def do_step(self, t_ns, h_ns, u):
        h = h_ns * 1e-9
        self.f = np.array(u["element_force"], dtype=float)
        self.hub = float(u["hub_velocity"][0])
        acc = (self.f - 20.0 * (self.v - self.hub) - 200.0 * self.x) / 10.0
        self.x = self.x + h * self.v
        self.v = self.v + h * acc


class ToyDrivetrain(Subsystem):
    name = "drivetrain"
    input_ports = _ports({"aero_torque": ("effort", "N m", 1), "generator_torque": ("effort", "N m", 1)})
    output_ports = _ports({"rotor_speed": ("flow", "rad/s", 1), "generator_speed": ("flow", "rad/s", 1),
                           "rotor_angle": ("signal", "rad", 1), "generator_angle": ("signal", "rad", 1),
                           "lss_torque": ("signal", "N m", 1), "hss_torque": ("signal", "N m", 1)})

    def __init__(self):
        self.w, self.angle, self.ta = 1.0, 0.0, 0.0

    def outputs(self):
        return {"rotor_speed": _a(self.w), "generator_speed": _a(100.0 * self.w), "rotor_angle": _a(self.angle),
                "generator_angle": _a(100.0 * self.angle), "lss_torque": _a(self.ta), "hss_torque": _a(self.ta / 100.0)}

    def do_step(self, t_ns, h_ns, u):
        h = h_ns * 1e-9
        self.ta = float(u["aero_torque"][0])
        self.angle += h * self.w
        self.w += h * (self.ta - 100.0 * float(u["generator_torque"][0])) / 500.0


class ToyTower(Subsystem):
    name = "tower"
    input_ports = _ports({"top_force": ("effort", "N", 1)})
    output_ports = _ports({"top_velocity": ("flow", "m/s", 1), "top_displacement": ("signal", "m", 1),
                           "top_force": ("signal", "N", 1)})

    def __init__(self):
        self.x = self.v = self.f = 0.0

    def outputs(self):
        return {"top_velocity": _a(self.v), "top_displacement": _a(self.x), "top_force": _a(self.f)}

    def do_step(self, t_ns, h_ns, u):
        h = h_ns * 1e-9
        self.f = float(u["top_force"][0])
        acc = (self.f - 50.0 * self.v - 1.0e3 * self.x) / 100.0
        self.x += h * self.v
        self.v += h * acc


# The twin's own table with the toy classes behind its nodes.
TOY_WIRING = replace(TWIN_WIRING, nodes=tuple(
    replace(node, unit=f"windtwin_ros.toy:Toy{node.name.capitalize()}") for node in TWIN_WIRING.nodes))


def plan_toy_twin(config=None) -> Plan:
    """The toy twin's plan for a run configuration (rate, duration and namespace are used;
    `toy: {nan_at_s: T}` makes the aero unit emit NaN from T on)."""
    config = load_config(config, extensions=CONFIG_SECTIONS)
    nan_at = dict(config.extensions.get("toy") or {}).get("nan_at_s")
    specs = {node: {} for node in TOY_WIRING.node_names}
    specs["aero"] = {"nan_at_ns": int(round(nan_at * 1e9)) if nan_at is not None else -1}
    return Plan(config, "windtwin_ros.toy:TOY_WIRING", {"blades": NB, "elements": NE},
                config.step_ns, config.n_steps, config.namespace, specs)


def build_toy_twin(config=None):
    """The toy twin of a run configuration, every unit built."""
    return plan_toy_twin(config).twin()


CONFIG_SECTIONS = ("toy",)  # the run configuration's `toy:` section is these factories'
plan_toy_twin.config_sections = build_toy_twin.config_sections = CONFIG_SECTIONS
