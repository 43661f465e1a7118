"""The modal structure's co-simulation units: the rotor of modal blades and the modal tower.

`structure.model: modal` (windtwin.cosim.config) runs the twin on MODAL_WIRING
(windtwin.cosim.wiring) with these two units in place of the flap chain and the single
fore-aft tower mode; the drivetrain stays the paper's (its first inertia becomes the rotor's
rigid spin inertia, J_rot). The graphs are windtwin.models.modal_turbine's
`modal_rotor_graph` and `modal_tower_graph`: the assumed-modes turbine cut where the causality
lets it be cut (docs/structure.md):

- rotor: modal blades (flap 1, flap 2, edge 1 per blade, each at its own azimuth, with gravity,
  centrifugal stiffening and spin softening), driven by the tower's modal velocities and the
  rotor speed (flows in) and answering with the generalized forces on the tower modes and the
  torque on the shaft (efforts out); the aero unit's element forces in and out of plane in,
  the elements' structural velocities out.
- tower: the tower's Ritz modes (fore-aft 1 and 2, side-to-side 1) carrying the rigid
  rotor-nacelle, driven by the rotor's generalized forces, publishing their velocities.

Both integrate `windtwin.linear.modulated.ModulatedLinear`: the rotor with numpy or its compiled
loops under the numba kernel (windtwin.compiled), the tower, which has no signals, in RK4's
closed form on numpy (`step_unmodulated`). The rotor turns its
azimuth with the held rotor speed: it steps with the signals at mid-step (psi + Omega h / 2)
and publishes its outputs at the step's end (psi + Omega h), so its periodic loads keep their
phase. Its linear inputs (element forces, tower velocities, rotor speed) are not held over the
step but extrapolated linearly from the last two samples, u(t) = u_k + (u_k - u_k-1)(t - t_k)/h,
as OpenFAST's glue code extrapolates each module's inputs over the step from their recent
values (the .fst's InterpOrder, 1 = linear; Jonkman 2013, "The new modularization framework for
the FAST wind turbine CAE tool", AIAA 2013-0202, NREL/CP-5000-57228). The reason is
the rotor's collective edge modes: with the rigid spin inertia on the drivetrain's side of the
bond they form a 3.8 Hz mode across it, and with the inputs held the exchange's one-step lag
feeds that mode (at 100 Hz its torque oscillation doubled every 5 to 10 s, docs/structure.md);
the extrapolation takes the lag's first-order part out and the mode decays at 100 Hz. A steady
input is not changed by it. Tower and drivetrain keep their inputs held (FMI's doStep).
"""

from __future__ import annotations

import numpy as np

from windtwin.cosim.subsystem import Port, Subsystem
from windtwin.linear.modulated import ModulatedLinear

NS = 1e-9


def _feedthrough(model: ModulatedLinear, outputs: dict, inputs: dict) -> dict:
    """Output port -> input ports it depends on directly (any monomial's D block non-zero).
    outputs: port -> output row indices; inputs: port -> linear input column indices."""
    n, m = model.n, model.m
    D = np.any(model.blocks[:, n:, n:n + m] != 0.0, axis=0)
    return {out: tuple(name for name, cols in inputs.items() if np.any(D[np.ix_(rows, cols)]))
            for out, rows in outputs.items()}


class _ModalUnit(Subsystem):
    """What the two modal units share: a `ModulatedLinear` model (`self.model`), the inputs
    held over a step (`self.held`: port -> array), the parameters and the spec's round trip."""

    @classmethod
    def from_spec(cls, spec: dict):
        return cls(**spec)

    def parameters(self):
        return dict(self.params)

    def state(self):
        return self.model.x.copy()

    def _start_held(self, held: dict | None) -> None:
        """Zeros on every input port, then the values `held` gives (port -> array)."""
        self.held = {p.name: np.zeros(p.size) for p in self.input_ports}
        for name, value in (held or {}).items():
            self.held[name] = np.array(value, dtype=float).reshape(self.held[name].shape)
        self.held_vector = self._pack(self.held)

    def _hold(self, u) -> None:
        """Hold the inputs u (port -> array) over the coming step; `held_vector` is them as the
        model's input vector (packed once: the step and the outputs read it)."""
        self.held = {p.name: np.asarray(u[p.name], dtype=float).copy() for p in self.input_ports}
        self.held_vector = self._pack(self.held)

    def _gather_rows(self) -> None:
        """From `self._rows` (port -> output rows of the model): the rows in port order, taken
        from y at once, and each port's slice of them (`_unpack`)."""
        self._gather = np.array([r for rows in self._rows.values() for r in rows], dtype=np.intp)
        bounds = np.cumsum([0] + [len(rows) for rows in self._rows.values()])
        self._slices = [(port, slice(a, b)) for port, a, b in zip(self._rows, bounds[:-1], bounds[1:])]

    def _unpack(self, y: np.ndarray) -> dict[str, np.ndarray]:
        """The model's outputs y as port -> array: views of one new array."""
        taken = y[self._gather]
        return {port: taken[where] for port, where in self._slices}


class ModalRotorUnit(_ModalUnit):
    """The rotor of modal blades (module docstring).

    spec: model (a ModulatedLinear spec of modal_rotor_graph at the turbine's numbers),
    n_blades, n_elements, tower_modes, held (the inputs held at the start: port -> array).
    """

    name = "rotor"

    def __init__(self, model: dict, n_blades: int, n_elements: int, tower_modes: list[str],
                 held: dict | None = None, parameters: dict | None = None):
        self.model = ModulatedLinear(**model)
        self.params = dict(parameters or {})
        self.n_blades, self.n_elements, self.tower_modes = int(n_blades), int(n_elements), list(tower_modes)
        nb, n, ntm = self.n_blades, self.n_elements, len(self.tower_modes)
        ne = nb * n
        self.state_names = tuple(self.model.states)
        self.input_ports = (
            Port("element_force", "effort", "N", ne, "aerodynamic out-of-plane force on each blade element"),
            Port("element_force_ip", "effort", "N", ne, "aerodynamic in-plane force on each blade element"),
            Port("tower_velocity", "flow", "m/s", ntm, "tower modal velocities (tower-top velocity per mode)"),
            Port("rotor_speed", "flow", "rad/s", 1, "rotor (LSS) speed"),
            Port("rotor_angle", "signal", "rad", 1, "azimuth of blade 1 (0 up)"),
            Port("pitch", "signal", "rad", 1, "collective pitch"),
        )
        self.output_ports = (
            Port("element_velocity", "flow", "m/s", ne, "out-of-plane structural velocity of each element"),
            Port("element_velocity_ip", "flow", "m/s", ne, "in-plane structural velocity of each element"),
            Port("tower_force", "effort", "N", ntm, "generalized force of the rotor on each tower mode"),
            Port("hub_torque", "effort", "N m", 1, "torque of the rotor on the low-speed shaft"),
            Port("OoPDefl", "signal", "m", nb, "blade tip deflection out of plane (OpenFAST OoPDefl)"),
            Port("IPDefl", "signal", "m", nb, "blade tip deflection in plane (OpenFAST IPDefl)"),
            Port("RootMyc", "signal", "N m", nb, "blade root out-of-plane bending moment (OpenFAST RootMyc)"),
            Port("RootMxc", "signal", "N m", nb, "blade root in-plane bending moment (OpenFAST RootMxc)"),
            Port("RotThrust", "signal", "N", 1, "force along the shaft on the hub (OpenFAST RotThrust)"),
            Port("base_moment_y", "signal", "N m", 1, "the rotor's part of the tower-base fore-aft moment"),
            Port("base_moment_x", "signal", "N m", 1, "the rotor's part of the tower-base side-side moment"),
        )
        self._rows = self._output_rows()
        self._cols = self._input_cols()
        self._gather_rows()
        # inputs: the linear ports concatenated in port order, then placed at their columns
        self._scatter = np.array([c for cols in self._cols.values() for c in cols], dtype=np.intp)
        self._start_held(held)
        self.feedthrough = _feedthrough(self.model, self._rows, self._cols)

    # -- names ---------------------------------------------------------------------------------
    def _output_rows(self) -> dict[str, list[int]]:
        out = self.model.outputs
        nb, n = self.n_blades, self.n_elements
        per_blade = lambda fmt: [out.index(fmt.format(b=b)) for b in range(1, nb + 1)]  # noqa: E731
        per_element = lambda axis: [out.index(f"blade{b}.v{axis}{i}") for b in range(1, nb + 1)  # noqa: E731
                                    for i in range(1, n + 1)]
        return {"element_velocity": per_element("oop"), "element_velocity_ip": per_element("ip"),
                "tower_force": [out.index(f"Q_{j}") for j in self.tower_modes],
                "hub_torque": [out.index("T_hub")],
                "OoPDefl": per_blade("OoPDefl{b}"), "IPDefl": per_blade("IPDefl{b}"),
                "RootMyc": per_blade("RootMyc{b}"), "RootMxc": per_blade("RootMxc{b}"),
                "RotThrust": [out.index("RotThrust")],
                "base_moment_y": [out.index("Mrot_y")], "base_moment_x": [out.index("Mrot_x")]}

    def _input_cols(self) -> dict[str, list[int]]:
        names = self.model.inputs
        elements = [(b, i) for b in range(1, self.n_blades + 1) for i in range(1, self.n_elements + 1)]
        return {"element_force": [names.index(f"blade{b}.Foop{i}") for b, i in elements],
                "element_force_ip": [names.index(f"blade{b}.Fip{i}") for b, i in elements],
                "tower_velocity": [names.index(f"v_{j}") for j in self.tower_modes],
                "rotor_speed": [names.index("w_spin")]}

    def _pack(self, u) -> np.ndarray:
        vector = np.zeros(self.model.m)
        vector[self._scatter] = np.concatenate([u[port] for port in self._cols], axis=None)
        return vector

    def _signals(self, u, ahead: float) -> tuple[float, float, float]:
        """The held signals (psi, pitch, Omega), the azimuth turned by `ahead` seconds."""
        omega = float(u["rotor_speed"][0])
        return float(u["rotor_angle"][0]) + omega * ahead, float(u["pitch"][0]), omega

    # -- Subsystem -------------------------------------------------------------------------------
    def spec(self) -> dict:
        return {"model": self.model.spec(), "n_blades": self.n_blades, "n_elements": self.n_elements,
                "tower_modes": list(self.tower_modes), "held": {k: v.copy() for k, v in self.held.items()},
                "parameters": dict(self.params)}

    def outputs(self, ahead: float | None = None):
        """Outputs at the step's end (the azimuth turned by h; `ahead` seconds if given)."""
        signals = self._signals(self.held, self.model.h if ahead is None else ahead)
        return self._unpack(self.model.output_at(*signals, self.held_vector))

    def do_step(self, t_ns, h_ns, u):
        """Step with the inputs extrapolated linearly from the last two samples (module
        docstring): from u(t_k) to u(t_k) + (u(t_k) - u(t_k-1)) over the step."""
        self.check_inputs(t_ns, u)
        previous = self.held_vector
        self._hold(u)
        now = self.held_vector
        self.model.step_at(*self._signals(self.held, 0.5 * h_ns * NS), now, now - previous)

    def trim(self, u) -> None:
        """The blades' equilibrium under these inputs with the signals frozen at their values."""
        self._hold(u)
        self.model.equilibrium(self.model.matrix(*self._signals(self.held, 0.0)), self.held_vector)


class ModalTowerUnit(_ModalUnit):
    """The modal tower (module docstring).

    spec: model (a ModulatedLinear spec of modal_tower_graph, no signals), tower_modes, held.
    """

    name = "tower"

    def __init__(self, model: dict, tower_modes: list[str], held: dict | None = None,
                 parameters: dict | None = None):
        self.model = ModulatedLinear(**model)
        self.params = dict(parameters or {})
        self.tower_modes = list(tower_modes)
        ntm = len(self.tower_modes)
        self.state_names = tuple(self.model.states)
        self.input_ports = (
            Port("tower_force", "effort", "N", ntm, "generalized force of the rotor on each tower mode"),
            Port("base_moment_y", "signal", "N m", 1, "the rotor's part of the tower-base fore-aft moment"),
            Port("base_moment_x", "signal", "N m", 1, "the rotor's part of the tower-base side-side moment"),
        )
        self.output_ports = (
            Port("tower_velocity", "flow", "m/s", ntm, "tower modal velocities (tower-top velocity per mode)"),
            Port("tower_displacement", "signal", "m", ntm, "tower modal displacements (tower-top, per mode)"),
            Port("tower_force", "signal", "N", ntm, "generalized force held"),
            Port("TTDspFA", "signal", "m", 1, "tower-top fore-aft displacement (OpenFAST TTDspFA)"),
            Port("TTDspSS", "signal", "m", 1, "tower-top side-to-side displacement (OpenFAST TTDspSS)"),
            Port("TwrBsMyt", "signal", "N m", 1, "tower-base fore-aft moment (OpenFAST TwrBsMyt)"),
            Port("TwrBsMxt", "signal", "N m", 1, "tower-base side-to-side moment (OpenFAST TwrBsMxt)"),
        )
        out, names = self.model.outputs, self.model.inputs
        self._rows = {"tower_velocity": [out.index(f"v_{j}") for j in self.tower_modes],
                      "TTDspFA": [out.index("TTDspFA")], "TTDspSS": [out.index("TTDspSS")],
                      "TwrBsMyt": [out.index("TwrBsMyt")], "TwrBsMxt": [out.index("TwrBsMxt")]}
        self._cols = [names.index(f"Q_{j}") for j in self.tower_modes]
        self._q = np.array([self.model.states.index(f"q_K_{j}") for j in self.tower_modes], dtype=np.intp)
        self._gather_rows()
        self._start_held(held)
        self.K = self.model.matrix(0.0, 0.0, 0.0)  # no signals: one matrix
        ft = _feedthrough(self.model, self._rows, {"tower_force": self._cols})
        self.feedthrough = dict(ft, tower_displacement=(), tower_force=("tower_force",),
                                TwrBsMyt=ft["TwrBsMyt"] + ("base_moment_y",),
                                TwrBsMxt=ft["TwrBsMxt"] + ("base_moment_x",))

    def spec(self) -> dict:
        return {"model": self.model.spec(), "tower_modes": list(self.tower_modes),
                "held": {k: v.copy() for k, v in self.held.items()}, "parameters": dict(self.params)}

    def _pack(self, u) -> np.ndarray:
        vector = np.zeros(self.model.m)
        vector[self._cols] = np.asarray(u["tower_force"], dtype=float)
        return vector

    def outputs(self):
        out = self._unpack(self.model.output_unmodulated(self.held_vector))
        out["TwrBsMyt"] = out["TwrBsMyt"] + self.held["base_moment_y"]
        out["TwrBsMxt"] = out["TwrBsMxt"] + self.held["base_moment_x"]
        out["tower_displacement"] = self.model.x[self._q]
        out["tower_force"] = self.held["tower_force"].copy()
        return out

    def do_step(self, t_ns, h_ns, u):
        self.check_inputs(t_ns, u)
        self._hold(u)
        self.model.step_unmodulated(self.held_vector)

    def trim(self, u) -> None:
        self._hold(u)
        self.model.equilibrium(self.K, self.held_vector)
