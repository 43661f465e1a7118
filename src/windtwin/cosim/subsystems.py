"""The twin's six co-simulation units: wind, controller, aero, rotor, drivetrain, tower.

Each wraps one core model in the `Subsystem` shape (`windtwin.cosim.subsystem`). The
structural units are linear bond graphs (`windtwin.models`) stepped exactly by zero-order hold;
the aero unit is the warm-started BEM (`windtwin.aero`) whose states, when the run asks for
them, are Oye's dynamic inflow and an unsteady airfoil model (`windtwin.aero.unsteady`);
without them it has no state and its outputs follow the inputs it last held; the controller is the discrete baseline controller
(`windtwin.control`) or one of the other controller types (`windtwin.cosim.controllers`).

A unit is built from its spec (`from_spec`): plain numbers, strings and arrays that
`windtwin.cosim.plan` computes once (reduction, state spaces, zero-order-hold matrices, trim).
So a node process imports numpy and its own model only: no sympy, no scipy for the
structural units. Which output feeds which input is the wiring table's business
(`windtwin.cosim.wiring`), not the units'.
"""

from __future__ import annotations

import numpy as np

from windtwin.cosim.subsystem import Port, Subsystem

NS = 1e-9


def block_diag(*blocks: np.ndarray) -> np.ndarray:
    """The block-diagonal matrix of 2-D blocks (as scipy.linalg.block_diag, in numpy only)."""
    rows = sum(b.shape[0] for b in blocks)
    cols = sum(b.shape[1] for b in blocks)
    out = np.zeros((rows, cols))
    r = c = 0
    for b in blocks:
        out[r:r + b.shape[0], c:c + b.shape[1]] = b
        r, c = r + b.shape[0], c + b.shape[1]
    return out


class LinearUnit:
    """x' = A x + B u, y = C x + D u stepped exactly with u held (zero-order hold).

    Phi, Gamma: the exact discretisation for step h (`windtwin.linear.zoh.zoh_matrices`),
    computed here when not given.
    """

    def __init__(self, A, B, C, D, h: float, Phi=None, Gamma=None, x0=None):
        self.A, self.B, self.C, self.D = (np.asarray(m, dtype=float) for m in (A, B, C, D))
        if Phi is None or Gamma is None:
            from windtwin.linear.zoh import zoh_matrices

            Phi, Gamma = zoh_matrices(self.A, self.B, h)
        self.Phi, self.Gamma = np.asarray(Phi, dtype=float), np.asarray(Gamma, dtype=float)
        self.h = float(h)
        self.x = np.zeros(self.A.shape[0]) if x0 is None else np.array(x0, dtype=float)

    def step(self, u: np.ndarray) -> None:
        self.x = self.Phi @ self.x + self.Gamma @ u

    def output(self, u: np.ndarray) -> np.ndarray:
        return self.C @ self.x + self.D @ u

    def steady_state(self, u: np.ndarray, rows: np.ndarray | None = None, values: np.ndarray | None = None):
        """x with A x + B u = 0 (and rows x = values where the system has free modes)."""
        lhs, rhs = self.A, -self.B @ u
        if rows is not None:
            lhs = np.vstack([lhs, rows])
            rhs = np.concatenate([rhs, values])
        self.x = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        return self.x

    def spec(self) -> dict:
        return {"A": self.A, "B": self.B, "C": self.C, "D": self.D, "Phi": self.Phi, "Gamma": self.Gamma,
                "h": self.h, "x0": self.x.copy()}


def _feedthrough(D: np.ndarray, outputs: list[tuple[str, slice]], inputs: list[tuple[str, slice]]) -> dict:
    """Output port -> input ports it depends on directly (non-zero blocks of D)."""
    return {
        out: tuple(name for name, cols in inputs if np.any(D[rows, cols] != 0.0))
        for out, rows in outputs
    }


def _a(value: float) -> np.ndarray:
    return np.array([float(value)])


def _scalars(names, values) -> dict[str, np.ndarray]:
    """Output ports of size 1: name -> its one-entry array, the rows of one array of the values
    (a sequence, or a float64 array no one else holds: its rows are not copied)."""
    return dict(zip(names, np.asarray(values, dtype=float).reshape(-1, 1)))


# ---------------------------------------------------------------------------------------
class WindUnit(Subsystem):
    """Rotor-effective wind speed (m/s) from a `windtwin.wind` input, sampled at each step end.

    spec: wind (the configuration's wind section), hub_height and diameter (m), duration_s
    (the length a turbulence record must cover).
    """

    name = "wind"
    output_ports = (Port("wind_speed", "signal", "m/s", 1, "rotor-effective wind speed"),)

    def __init__(self, wind: dict, hub_height: float, diameter: float, duration_s: float = 600.0, t_ns: int = 0):
        from windtwin.wind import from_config

        self.config = {"wind": dict(wind), "hub_height": float(hub_height), "diameter": float(diameter),
                       "duration_s": float(duration_s)}
        wind = dict(wind)
        if wind.get("type") in ("ntm", "etm") and "duration" not in wind:
            wind["duration"] = max(600.0, float(duration_s))  # one record covers the run
        self.wind = from_config(wind, hub_height, diameter)
        self.t_ns = int(t_ns)

    def spec(self) -> dict:
        return dict(self.config, t_ns=self.t_ns)

    def parameters(self):
        return {k: v for k, v in self.config["wind"].items() if isinstance(v, (int, float)) and not isinstance(v, bool)}

    def outputs(self):
        return {"wind_speed": _a(self.wind.speed(self.t_ns * NS))}

    def do_step(self, t_ns, h_ns, u):
        self.t_ns = t_ns + h_ns

    def output_at(self, t, x, u):
        return {"wind_speed": _a(self.wind.speed(t))}


class ControllerUnit(Subsystem):
    """The generator-torque and collective-pitch controller, sampled at the coupling rate.

    spec: the controller description of `windtwin.cosim.controllers.controller_spec` (type,
    tuned parameters, library paths) and the initial (generator speed, pitch, torque).
    """

    name = "controller"
    input_ports = (Port("generator_speed", "flow", "rad/s", 1, "HSS generator speed"),
                   Port("wind_speed", "signal", "m/s", 1, "hub-height wind speed (a DISCON library's record 27)"),
                   Port("rotor_angle", "signal", "rad", 1, "azimuth of blade 1 (a DISCON library's record 60)"))
    output_ports = (
        Port("pitch", "signal", "rad", 1, "collective blade pitch command"),
        Port("pitch_rate", "signal", "rad/s", 1, "pitch rate"),
        Port("generator_torque", "effort", "N m", 1, "generator (electromagnetic) torque on the HSS"),
        Port("measured_generator_speed", "signal", "rad/s", 1, "filtered generator speed"),
        Port("electrical_power", "signal", "W", 1, "electrical power"),
    )
    _OUTPUTS = tuple(p.name for p in output_ports)

    def __init__(self, controller: dict, initial: dict | None = None):
        from windtwin.cosim.controllers import make_controller

        self.description = dict(controller)
        self.initial = dict(initial) if initial else None
        self.controller = make_controller(self.description)
        self.pitch = self.torque = self.pitch_rate = self.measured_speed = 0.0
        if self.initial:
            speed, pitch, torque = (float(self.initial[k]) for k in ("generator_speed", "pitch", "torque"))
            self.controller.initialize(speed, pitch, torque)
            self.pitch, self.torque, self.measured_speed = pitch, torque, speed
        static = getattr(self.controller, "is_static", False)
        self.discrete = not static
        self.feedthrough = {"generator_torque": ("generator_speed",) if static else (),
                            "measured_generator_speed": ("generator_speed",) if static else (),
                            "electrical_power": ("generator_speed",) if static else ()}

    def spec(self) -> dict:
        return {"controller": self.description, "initial": self.initial}

    def parameters(self):
        params = self.description.get("params") or {}
        return {k: v for k, v in params.items() if isinstance(v, (int, float))}

    def outputs(self):
        power = self.controller.electrical_power(self.torque, self.measured_speed)
        return _scalars(self._OUTPUTS, (self.pitch, self.pitch_rate, self.torque, self.measured_speed, power))

    def do_step(self, t_ns, h_ns, u):
        self.check_inputs(t_ns, u)
        speed = float(u["generator_speed"][0])
        previous = self.pitch
        measured = {"wind_speed": float(u["wind_speed"][0]), "azimuth": float(u["rotor_angle"][0])} \
            if getattr(self.controller, "reads_measurements", False) else {}
        self.pitch, self.torque = self.controller.step((t_ns + h_ns) * NS, h_ns * NS, speed, **measured)
        self.pitch_rate = (self.pitch - previous) / (h_ns * NS)
        self.measured_speed = speed

    def output_at(self, t, x, u):
        ctrl = self.controller
        if not getattr(ctrl, "is_static", False):
            raise ValueError("the monolithic reference needs a stateless controller (type static or fixed)")
        speed = float(u["generator_speed"][0]) if u is not None else 0.0
        torque = float(ctrl.torque_law(speed))
        return {"pitch": _a(ctrl.fixed_pitch), "pitch_rate": _a(0.0), "generator_torque": _a(torque),
                "measured_generator_speed": _a(speed), "electrical_power": _a(ctrl.electrical_power(torque, speed))}


class AeroUnit(Subsystem):
    """BEM aerodynamics: element forces, rotor torque and thrust from the held inputs.

    dynamic_inflow "oye" (Oye's model as AeroDyn's DBEMT), "oye_aerodyn5" (the same stepped
    with the wind frozen over each step, as AeroDyn v5.0.0 does) or "off" (quasi-steady), and
    unsteady_airfoil "off" or "hgm" (`windtwin.aero.unsteady`): with either on, the unit has
    states (the induced velocities and the airfoil states of every blade station), which
    `do_step` advances with the inputs held; with both off it has none and its outputs follow
    the inputs it last held.

    inflow "per_blade" (each blade at its own azimuth from `rotor_angle`, with the power-law
    shear `shear_exponent`, the tower's potential flow when `tower_potential`, and a TurbSim
    field sampled at every station when `wind` is a bts file) or "rotor_effective" (the
    paper's uniform wind, the blades held at their start azimuths): `windtwin.aero.inflow`.

    spec: turbine (preset name or file path), n_elements, rho (None: the turbine's air
    density), the inputs of the first evaluation (the trimmed start), which also warms the
    warm-started solver so that every process builds the same solver state, the two model
    names, the states (None: at rest at the first evaluation's inputs), the inflow model, the
    shear exponent, tower_potential and the wind section when it is a full field (else None).
    """

    name = "aero"
    _INPUTS = ("wind_speed", "rotor_speed", "pitch", "element_velocity", "rotor_angle")
    feedthrough = {"element_force": _INPUTS, "element_force_ip": _INPUTS, "rotor_torque": _INPUTS,
                   "thrust": _INPUTS}

    def __init__(self, turbine: str, n_elements: int, rho: float | None = None, initial_inputs: dict | None = None,
                 dynamic_inflow: str = "off", unsteady_airfoil: str = "off", states=None,
                 inflow: str = "rotor_effective", shear_exponent: float = 0.0, tower_potential: bool = False,
                 wind: dict | None = None):
        from windtwin.aero import BEM
        from windtwin.aero.inflow import StationInflow
        from windtwin.aero.unsteady import UnsteadyBEM
        from windtwin.turbine import load

        self.turbine_ref, self.n_elements, self.rho = str(turbine), int(n_elements), rho
        self.bem = BEM(load(self.turbine_ref), n_elements=self.n_elements)
        self.n_blades = self.bem.n_blades
        if self.rho is None:
            self.rho = float(self.bem.turbine.air_density)
        ne = self.n_blades * self.n_elements
        self.input_ports = (
            Port("wind_speed", "signal", "m/s", 1, "rotor-effective (hub-height) wind speed"),
            Port("rotor_speed", "flow", "rad/s", 1, "rotor (LSS) speed"),
            Port("pitch", "signal", "rad", 1, "collective pitch"),
            Port("element_velocity", "flow", "m/s", ne, "out-of-plane velocity of each blade element"),
            Port("rotor_angle", "signal", "rad", 1, "azimuth of blade 1 (0 = up)"),
        )
        self.output_ports = (
            Port("element_force", "effort", "N", ne, "aerodynamic out-of-plane force on each blade element"),
            Port("element_force_ip", "effort", "N", ne,
                 "aerodynamic in-plane force on each blade element, in the direction of rotation"),
            Port("rotor_torque", "effort", "N m", 1, "aerodynamic torque on the LSS"),
            Port("thrust", "signal", "N", 1, "rotor thrust"),
        )
        self.models = {"dynamic_inflow": dynamic_inflow, "unsteady_airfoil": unsteady_airfoil}
        self.inflow_options = {"inflow": str(inflow), "shear_exponent": float(shear_exponent),
                               "tower_potential": bool(tower_potential),
                               "wind": None if wind is None else dict(wind)}
        self.station_inflow = StationInflow(self.bem.rotor, inflow, shear_exponent, _full_field(wind, self.bem),
                                            tower_potential)
        # warm-started from the previous step: a deterministic function of the call sequence
        self.dynamics = UnsteadyBEM(self.bem, **self.models)
        self.solver = self.dynamics.solver
        self.state_names = self.dynamics.state_names()
        self._continuous = None
        self._last_wind = None      # (t, wind_speed) of the previous step, for oye_aerodyn5
        self.initial_inputs = {k: np.asarray(v, dtype=float) for k, v in (initial_inputs or {}).items()}
        self._y: dict[str, np.ndarray] = {}
        if self.initial_inputs:
            self._y = self._pack(self.dynamics.start(self._operating_point(self.initial_inputs, 0.0)))
        if states is not None:
            self.dynamics.set_state_vector(states)
            if self.initial_inputs:
                self._y = self._pack(self.dynamics.loads(self._operating_point(self.initial_inputs, 0.0)))

    def spec(self) -> dict:
        states = self.dynamics.state_vector() if self.state_names else None
        return {"turbine": self.turbine_ref, "n_elements": self.n_elements, "rho": self.rho,
                "initial_inputs": self.initial_inputs, **self.models, "states": states, **self.inflow_options}

    def parameters(self):
        t = self.bem.turbine
        options = {k: v for k, v in self.inflow_options.items() if k != "wind"}
        return {"air_density": self.rho, "n_blades": self.n_blades, "n_elements": self.n_elements,
                "hub_radius": float(t.hub_radius), "tip_radius": float(t.tip_radius), **self.models, **options}

    def _operating_point(self, u, t: float):
        v = np.asarray(u["element_velocity"], dtype=float).reshape(self.n_blades, self.n_elements)
        angle = float(np.asarray(u.get("rotor_angle", 0.0), dtype=float).ravel()[0])
        inflow = self.station_inflow
        wind = inflow.wind(t, float(u["wind_speed"][0]), angle)
        return self.bem.kernel.operating_point(wind, float(u["rotor_speed"][0]), float(u["pitch"][0]),
                                               v_struct=v, rho=self.rho, azimuth=inflow.azimuth(angle))

    @staticmethod
    def _pack(res) -> dict[str, np.ndarray]:
        return {
            "element_force": np.asarray(res.element_force, dtype=float).ravel().copy(),
            "element_force_ip": np.asarray(res.element_inplane_force, dtype=float).ravel().copy(),
            "rotor_torque": _a(res.torque),
            "thrust": _a(res.thrust),
        }

    def outputs(self):
        return {k: v.copy() for k, v in self._y.items()}

    def state(self):
        return self.dynamics.state_vector()

    def do_step(self, t_ns, h_ns, u):
        self.check_inputs(t_ns, u)
        t = t_ns * NS
        op = self._operating_point(u, t)
        held = None
        if self.dynamics.holds_wind:
            wind = (t if self.station_inflow.field is not None else None, float(u["wind_speed"][0]))
            if self._last_wind is not None and wind != self._last_wind:
                t_last = t if wind[0] is None else self._last_wind[0]
                held = self._operating_point({**u, "wind_speed": np.array([self._last_wind[1]])}, t_last)
            self._last_wind = wind
        self._y = self._pack(self.dynamics.step(op, h_ns * NS, held, loads_only=True))

    # -- the continuous form, with its own warm solver: the reference must not share the twin's
    def _reference(self):
        if self._continuous is None:
            from windtwin.aero.unsteady import UnsteadyBEM

            self._continuous = UnsteadyBEM(self.bem, **self.models)
        return self._continuous

    def derivatives(self, t, x, u):
        if not self.state_names:
            return np.zeros(0)
        ref = self._reference()
        return ref.derivatives(self._operating_point(u, t), ref.states_of(x))

    def output_at(self, t, x, u):
        if u is None:
            return {}
        ref = self._reference()
        states = ref.states_of(x) if self.state_names else None
        return self._pack(ref.loads(self._operating_point(u, t), states))


def _full_field(wind: dict | None, bem):
    """The TurbSim field of a `wind: {type: file, format: bts}` section, else None."""
    if not wind or wind.get("type") != "file" or wind.get("format") != "bts":
        return None
    from windtwin.wind.config import field_from_config

    turbine = bem.turbine
    return field_from_config(wind, float(turbine.hub_height), 2.0 * float(turbine.tip_radius))


class _LinearSubsystem(Subsystem):
    """A unit around one LinearUnit: packs named inputs into u, unpacks y into named outputs.

    Subclasses give `in_layout` (input port -> slice of u) via `_pack`, and `_unpack(y, u)`.
    """

    unit: LinearUnit

    def _pack(self, u) -> np.ndarray:
        raise NotImplementedError

    def _unpack(self, y: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def outputs(self):
        return self._unpack(self.unit.output(self.u), self.u)

    def do_step(self, t_ns, h_ns, u):
        self.check_inputs(t_ns, u)
        self.u = self._pack(u)
        self.unit.step(self.u)

    def state(self):
        return self.unit.x.copy()

    def derivatives(self, t, x, u):
        return self.unit.A @ x + self.unit.B @ self._pack(u)

    def output_at(self, t, x, u):
        uu = self._pack(u) if u is not None else np.zeros(self.unit.B.shape[1])
        return self._unpack(self.unit.C @ x + self.unit.D @ uu, uu)

    def spec(self) -> dict:
        return {"linear": self.unit.spec(), "u0": self.u.copy(), "parameters": dict(self.params)}

    def parameters(self):
        return dict(self.params)


class RotorUnit(_LinearSubsystem):
    """The flexible blades: n_blades copies of the lumped blade bond graph, roots on the hub.

    spec: linear (the block-diagonal A, B, C, D and their zero-order hold Phi, Gamma, x0 of all
    blades, inputs per blade [v_root, F1..FN], outputs per blade [v1..vN, x1..xN, F_root]),
    n_blades, n_elements, state_names of one blade, u0 (the inputs held at the start).
    """

    name = "rotor"

    def __init__(self, linear: dict, n_blades: int, n_elements: int, blade_states: list[str] | None = None,
                 u0=None, parameters: dict | None = None):
        self.params = dict(parameters or {})
        self.n_blades, self.n_elements = int(n_blades), int(n_elements)
        nb, n = self.n_blades, self.n_elements
        ne = nb * n
        self.unit = LinearUnit(**linear)
        self.u = np.zeros(nb * (n + 1)) if u0 is None else np.array(u0, dtype=float)
        self.blade_states = list(blade_states or [f"x{k}" for k in range(self.unit.A.shape[0] // nb)])
        # where each output is in y (per blade [v1..vN, x1..xN, F_root]) and u (per blade [v_root, F1..FN])
        y_rows = np.arange(nb * (2 * n + 1)).reshape(nb, 2 * n + 1)
        self._velocity_rows, self._position_rows = y_rows[:, :n].ravel(), y_rows[:, n:2 * n].ravel()
        self._root_rows = y_rows[:, 2 * n].copy()
        self._force_columns = np.arange(nb * (n + 1)).reshape(nb, n + 1)[:, 1:].ravel()
        self.state_names = tuple(f"blade{b}.{s}" for b in range(1, nb + 1) for s in self.blade_states)
        self.input_ports = (
            Port("element_force", "effort", "N", ne, "aerodynamic force on each blade element"),
            Port("hub_velocity", "flow", "m/s", 1, "hub (tower-top) fore-aft velocity"),
        )
        self.output_ports = (
            Port("element_position", "signal", "m", ne, "flap deflection relative to the root"),
            Port("element_velocity", "flow", "m/s", ne, "absolute out-of-plane velocity"),
            # issue 10's contract: the flap chain has no in-plane motion
            Port("element_velocity_ip", "flow", "m/s", ne, "in-plane structural velocity (0: flap only)"),
            Port("element_load", "signal", "N", ne, "aerodynamic force held"),
            Port("root_force", "signal", "N", nb, "root force on the hub"),
            Port("hub_force", "effort", "N", 1, "sum of the root forces, on the tower top"),
            Port("hub_velocity", "signal", "m/s", 1, "hub velocity held"),
        )
        rows = self.unit.D.reshape(nb, 2 * n + 1, nb, n + 1)[0, :, 0, :]  # one blade (blocks are equal)
        velocity = np.any(rows[:n] != 0.0)
        position = np.any(rows[n:2 * n] != 0.0)
        root = tuple(name for name, cols in (("hub_velocity", slice(0, 1)), ("element_force", slice(1, n + 1)))
                     if np.any(rows[2 * n, cols] != 0.0))
        self.feedthrough = {
            "element_velocity": ("element_force", "hub_velocity") if velocity else (),
            "element_velocity_ip": (),
            "element_position": ("element_force", "hub_velocity") if position else (),
            "element_load": ("element_force",), "root_force": root, "hub_force": root,
            "hub_velocity": ("hub_velocity",),
        }

    @classmethod
    def from_blade(cls, blade_ss, n_blades: int, n_elements: int, h: float, parameters=None) -> "RotorUnit":
        """The rotor of n_blades copies of one blade's NumericStateSpace (zero state);
        parameters: the blade's lumped parameters (I1, C1, R1, ...)."""
        n = n_elements
        ins = _index(blade_ss.inputs, ["v_root"] + [f"F{i}" for i in range(1, n + 1)], "blade inputs")
        outs = _index(blade_ss.outputs, [f"v{i}" for i in range(1, n + 1)] + [f"x{i}" for i in range(1, n + 1)]
                      + ["F_root"], "blade outputs")
        A, B, C, D = (np.asarray(m, dtype=float) for m in (blade_ss.A, blade_ss.B, blade_ss.C, blade_ss.D))
        B, C, D = B[:, ins], C[outs, :], D[np.ix_(outs, ins)]
        unit = LinearUnit(block_diag(*[A] * n_blades), block_diag(*[B] * n_blades),
                          block_diag(*[C] * n_blades), block_diag(*[D] * n_blades), h)
        return cls(unit.spec(), n_blades, n_elements, list(blade_ss.states), parameters=parameters)

    def spec(self) -> dict:
        return dict(super().spec(), n_blades=self.n_blades, n_elements=self.n_elements,
                    blade_states=self.blade_states)

    def _pack(self, u) -> np.ndarray:
        nb, n = self.n_blades, self.n_elements
        packed = np.empty((nb, n + 1))
        packed[:, 0] = float(u["hub_velocity"][0])
        packed[:, 1:] = np.asarray(u["element_force"], dtype=float).reshape(nb, n)
        return packed.ravel()

    def _unpack(self, y, u):
        root = y.take(self._root_rows)
        return {
            "element_velocity": y.take(self._velocity_rows),
            "element_velocity_ip": np.zeros(self.n_blades * self.n_elements),
            "element_position": y.take(self._position_rows),
            "element_load": u.take(self._force_columns),
            "root_force": root,
            "hub_force": np.add.reduce(root, keepdims=True),   # np.sum(root) as a 1-entry array
            "hub_velocity": u[:1].copy(),
        }

    def trim(self, u) -> None:
        self.u = self._pack(u)
        self.unit.steady_state(self.u)


class DrivetrainUnit(_LinearSubsystem):
    """The drivetrain bond graph (paper Fig. 12) plus the rotor and generator angles.

    spec: linear (A, B, C, D of the bond graph augmented by the two angle integrators, inputs
    [T_a, T_em], outputs [omega_r, omega_g, rotor angle, generator angle, T_ls, T_hs]), n_bg
    (states of the bond graph proper), state_names, u0.
    """

    name = "drivetrain"
    input_ports = (
        Port("aero_torque", "effort", "N m", 1, "aerodynamic torque on the LSS"),
        Port("generator_torque", "effort", "N m", 1, "generator torque on the HSS"),
    )
    output_ports = (
        Port("rotor_speed", "flow", "rad/s", 1, "rotor (LSS) speed"),
        Port("generator_speed", "flow", "rad/s", 1, "generator (HSS) speed"),
        Port("rotor_angle", "signal", "rad", 1, "rotor azimuth"),
        Port("generator_angle", "signal", "rad", 1, "generator angle"),
        Port("lss_torque", "signal", "N m", 1, "low-speed shaft torque"),
        Port("hss_torque", "signal", "N m", 1, "high-speed shaft torque"),
    )
    _OUTPUTS = ("rotor_speed", "generator_speed", "rotor_angle", "generator_angle", "lss_torque", "hss_torque")

    def __init__(self, linear: dict, n_bg: int, state_names: list[str] | None = None, u0=None,
                 parameters: dict | None = None):
        self.params = dict(parameters or {})
        self.unit = LinearUnit(**linear)
        self.n_bg = int(n_bg)
        self.u = np.zeros(2) if u0 is None else np.array(u0, dtype=float)
        self.state_names = tuple(state_names or [f"x{k}" for k in range(self.n_bg)]) + ("rotor_angle",
                                                                                          "generator_angle")
        self.feedthrough = _feedthrough(self.unit.D, [(n, slice(i, i + 1)) for i, n in enumerate(self._OUTPUTS)],
                                        [("aero_torque", slice(0, 1)), ("generator_torque", slice(1, 2))])

    @classmethod
    def from_bond_graph(cls, drivetrain_ss, h: float, parameters=None) -> "DrivetrainUnit":
        ss = drivetrain_ss
        ins = _index(ss.inputs, ["T_a", "T_em"], "drivetrain inputs")
        outs = _index(ss.outputs, ["omega_r", "omega_g", "T_ls", "T_hs"], "drivetrain outputs")
        A, B, C, D = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
        B, C, D = B[:, ins], C[outs, :], D[np.ix_(outs, ins)]
        n = A.shape[0]
        # angles: two integrators of the speeds, appended to the state
        Aa = np.zeros((n + 2, n + 2))
        Aa[:n, :n] = A
        Aa[n:, :n] = C[:2]
        Ba = np.vstack([B, D[:2]])
        Ca = np.zeros((6, n + 2))
        Ca[:2, :n] = C[:2]
        Ca[2, n], Ca[3, n + 1] = 1.0, 1.0
        Ca[4:, :n] = C[2:]
        Da = np.vstack([D[:2], np.zeros((2, 2)), D[2:]])
        return cls(LinearUnit(Aa, Ba, Ca, Da, h).spec(), n, list(ss.states), parameters=parameters)

    def spec(self) -> dict:
        return dict(super().spec(), n_bg=self.n_bg, state_names=list(self.state_names[:self.n_bg]))

    def _pack(self, u) -> np.ndarray:
        return np.array([float(u["aero_torque"][0]), float(u["generator_torque"][0])])

    def _unpack(self, y, u):
        return _scalars(self._OUTPUTS, y)

    def trim(self, aero_torque: float, generator_torque: float, rotor_speed: float) -> None:
        """Steady state at rotor_speed with these torques (their balance is the caller's).

        The drivetrain has a free rigid-body mode, so A x + B u = 0 fixes x only up to that
        mode; x = x_p + a n with n spanning the null space of A and a set by the speed.
        """
        self.u = np.array([aero_torque, generator_torque])
        n = self.n_bg
        A = self.unit.A[:n, :n]
        B = self.unit.B[:n]
        speed_row = self.unit.C[0, :n]
        x_p = np.linalg.lstsq(A, -B @ self.u, rcond=None)[0]
        null = np.linalg.svd(A)[2][-1]
        a = (rotor_speed - speed_row @ x_p) / (speed_row @ null)
        self.unit.x = np.concatenate([x_p + a * null, [0.0, 0.0]])


class TowerUnit(_LinearSubsystem):
    """The tower's first fore-aft mode (paper section 6) driven by the hub force.

    spec: linear (A, B, C, D, inputs [F_top], outputs [v_top, x_top]), state_names, u0.
    """

    name = "tower"
    input_ports = (Port("top_force", "effort", "N", 1, "fore-aft force on the tower top"),)
    output_ports = (
        Port("top_velocity", "flow", "m/s", 1, "tower-top fore-aft velocity"),
        Port("top_displacement", "signal", "m", 1, "tower-top fore-aft displacement"),
        Port("top_force", "signal", "N", 1, "force held on the tower top"),
    )

    def __init__(self, linear: dict, state_names: list[str] | None = None, u0=None, parameters: dict | None = None):
        self.params = dict(parameters or {})
        self.unit = LinearUnit(**linear)
        self.u = np.zeros(1) if u0 is None else np.array(u0, dtype=float)
        self.state_names = tuple(state_names or [f"x{k}" for k in range(self.unit.A.shape[0])])
        ft = _feedthrough(self.unit.D, [("top_velocity", slice(0, 1)), ("top_displacement", slice(1, 2))],
                          [("top_force", slice(0, 1))])
        self.feedthrough = dict(ft, top_force=("top_force",))

    @classmethod
    def from_bond_graph(cls, tower_ss, h: float, parameters=None) -> "TowerUnit":
        ss = tower_ss
        ins = _index(ss.inputs, ["F_top"], "tower inputs")
        outs = _index(ss.outputs, ["v_top", "x_top"], "tower outputs")
        A, B, C, D = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
        return cls(LinearUnit(A, B[:, ins], C[outs, :], D[np.ix_(outs, ins)], h).spec(), list(ss.states),
                   parameters=parameters)

    def spec(self) -> dict:
        return dict(super().spec(), state_names=list(self.state_names))

    def _pack(self, u) -> np.ndarray:
        return np.array([float(u["top_force"][0])])

    def _unpack(self, y, u):
        return dict(_scalars(("top_velocity", "top_displacement"), y), top_force=u.copy())

    def trim(self, top_force: float) -> None:
        self.u = np.array([top_force])
        self.unit.steady_state(self.u)


def _index(names: list[str], wanted: list[str], what: str) -> list[int]:
    missing = [w for w in wanted if w not in names]
    if missing:
        raise KeyError(f"{what}: {missing} not among {names}")
    return [names.index(w) for w in wanted]
