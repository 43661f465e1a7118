"""Which controller a run uses (the `controller:` block of a configuration).

- `baseline`: the NREL 5-MW baseline controller (Jonkman et al. 2009 ch. 7). The `nrel5mw`
  preset uses the published constants; any other turbine is tuned with the same rules
  (`windtwin.control.tuning`) from its own BEM rotor model, built here.
- `static`: the baseline's steady torque law T(omega_g), without filter or rate limit, and a
  fixed pitch (`pitch_deg`, default 0). Stateless, so the monolithic reference can contain it;
  used by the coupling study.
- `fixed`: constant pitch (`pitch_deg`) and generator torque (`generator_torque`, N m).
- `discon`: a compiled Bladed-style DISCON library (`library`, `infile`; default ROSCO's
  libdiscon.so and DISCON.IN from the rosco package).

`controller_for(cfg, turbine, bem)` returns a description of the controller as plain data
(tuned parameters included, so a node process never tunes again) and the facts the trim
needs: the torque law, the speed reference of the pitch loop, the torque above rated and the
generator efficiency. `make_controller(description)` builds a fresh controller object from it
(each node or run gets its own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from windtwin.control import BaselineController, BaselineParams
from windtwin.errors import InputError


@dataclass
class StaticController:
    """Generator torque from a static law of the measured speed; pitch held fixed."""

    law: object
    fixed_pitch: float
    efficiency: float
    is_static: bool = True
    pitch: float = 0.0
    torque: float = 0.0
    pitch_rate: float = 0.0

    def torque_law(self, generator_speed: float) -> float:
        return float(self.law(generator_speed))

    def initialize(self, generator_speed, pitch, torque, t=0.0):
        self.pitch, self.torque = self.fixed_pitch, float(torque)

    def step(self, t, h, generator_speed):
        self.pitch = self.fixed_pitch
        self.torque = self.torque_law(generator_speed)
        return self.pitch, self.torque

    def electrical_power(self, torque, speed):
        return self.efficiency * float(torque) * float(speed)


class BEMRotorModel:
    """The rotor facts the tuning rules need (`windtwin.control.tuning`), from the BEM.

    cp_max, tsr_opt: the peak of Cp(TSR) at the minimum pitch. power_sensitivity(pitch):
    dP/dtheta at rated rotor speed, at the wind speed where that pitch gives rated
    aerodynamic power (the trimmed region-3 point), by central difference.
    """

    def __init__(self, bem, turbine):
        from windtwin.aero.bem import cp_curve

        self.bem, self.turbine = bem, turbine
        curve = cp_curve(bem, np.linspace(3.0, 12.0, 91), 0.0)
        self.cp_max, self.tsr_opt, _ = curve.peak()
        self.omega = float(turbine.operation.rated_rotor_speed)
        self.rated_aero_power = float(turbine.operation.rated_power) / float(turbine.drivetrain.generator_efficiency)
        # Fit dP/dtheta over 4..23 deg: near 0 deg the BEM's Cp(theta) is flat at rated wind
        # (dP/dtheta ~ -2.5 MW/rad for the 5-MW against Jonkman's -25.5 MW/rad from FAST
        # linearization), and a fit through that flat part gives gains ten times too high.
        self.region3_pitch = np.radians(np.linspace(4.0, 23.0, 12))

    def power_sensitivity(self, pitch: float) -> float:
        from scipy.optimize import brentq

        def excess(u):
            return self.bem.solve(u, self.omega, pitch).power - self.rated_aero_power

        u_rated = brentq(excess, float(self.turbine.operation.rated_wind) * 0.8, 60.0, xtol=1e-6)
        dp = 1e-4
        hi = self.bem.solve(u_rated, self.omega, pitch + dp).power
        lo = self.bem.solve(u_rated, self.omega, pitch - dp).power
        return (hi - lo) / (2 * dp)


def baseline_params(turbine, bem) -> BaselineParams:
    if turbine.name == "nrel5mw":
        return BaselineParams.nrel5mw()
    inertia = turbine.drivetrain.rotor_inertia or None
    if inertia is None:
        from windtwin.turbine.reduction import reduce

        inertia = reduce(turbine, n_elements=3).drivetrain["J_ls"]
    return BaselineParams.from_turbine(turbine, BEMRotorModel(bem, turbine), rotor_inertia=inertia)


def controller_for(cfg, turbine, bem) -> tuple[dict, dict]:
    """(description, trim facts) of the controller section (windtwin.cosim.config.ControllerSection).

    description: plain data (`make_controller(description)` builds a fresh controller from it,
    in any process); trim facts: torque_law, speed_reference, rated_torque, efficiency,
    pitch_min (and params for the baseline types).
    """
    kind = cfg.type
    eta_default = float(turbine.drivetrain.generator_efficiency)
    if kind in ("baseline", "static", "discon"):
        params = baseline_params(turbine, bem)
        law = BaselineController(params).torque_law

        def efficiency(torque, speed, _eta=params.generator_efficiency):
            return _eta

        info = {
            "torque_law": law,
            "speed_reference": params.reference_speed,
            "rated_torque": params.rated_torque,
            "efficiency": efficiency,
            "pitch_min": params.min_pitch,
            "params": params,
        }
        if kind == "baseline":
            return {"type": "baseline", "params": params.as_dict()}, info
        if kind == "static":
            pitch = math.radians(cfg.pitch_deg)
            # no pitch loop: never "above rated"
            info.update(speed_reference=10.0 * params.reference_speed, pitch_min=pitch)
            return {"type": "static", "params": params.as_dict(), "pitch": pitch}, info
        lib, infile = cfg.library, cfg.infile
        description = {"type": "discon", "library": lib, "infile": infile,
                       "gearbox_ratio": float(turbine.drivetrain.gearbox_ratio),
                       "efficiency": eta_default, "n_blades": int(turbine.n_blades)}
        make_controller(description)  # fail early, with one line, on a bad library or input file
        info["efficiency"] = lambda t, s: eta_default
        del info["params"]
        return description, info
    if kind == "fixed":
        pitch = math.radians(cfg.pitch_deg)
        torque = float(cfg.generator_torque)  # >= 0, checked by the section

        def law(speed, _t=torque):
            return _t

        info = {"torque_law": law, "speed_reference": 1e9, "rated_torque": torque,
                "efficiency": lambda t, s: eta_default, "pitch_min": pitch}
        return {"type": "fixed", "pitch": pitch, "torque": torque, "efficiency": eta_default}, info
    raise InputError("controller.type", kind, "one of baseline, static, fixed, discon")


def make_controller(description: dict):
    """A fresh controller object from a `controller_for` description."""
    kind = description["type"]
    if kind in ("baseline", "static"):
        params = BaselineParams.from_dict(description["params"])
        if kind == "baseline":
            return BaselineController(params)
        return StaticController(BaselineController(params).torque_law, float(description["pitch"]),
                                params.generator_efficiency)
    if kind == "fixed":
        torque = float(description["torque"])

        def law(speed, _t=torque):
            return _t

        return StaticController(law, float(description["pitch"]), float(description["efficiency"]))
    if kind == "discon":
        from windtwin.control.discon import DisconController

        return DisconController(description["library"], description["infile"],
                                gearbox_ratio=description["gearbox_ratio"],
                                generator_efficiency=description["efficiency"], n_blades=description["n_blades"])
    raise InputError("controller.type", kind, "one of baseline, static, fixed, discon")
