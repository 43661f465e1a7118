"""The BEM with aerodynamic states, for a caller that steps in time (the twin's aero unit).

`UnsteadyBEM(bem, dynamic_inflow="oye" | "oye_aerodyn5" | "off", unsteady_airfoil="off" | "hgm" | "bl_steady")`
couples, per blade station:

- the quasi-steady solve (`WarmBEM`, warm-started from the previous call): the inductions the
  wake would settle to at the held inputs, with the static polars (as AeroDyn's BEMT, which
  solves its induction without unsteady airfoil aerodynamics);
- `oye`: Oye's dynamic inflow (`aero.dynamic_inflow`, AeroDyn's DBEMT): the induced
  velocities follow the quasi-steady ones through two lags, and the flow the loads are computed
  from is the velocity triangle at the filtered inductions (`StationKernel.stations_at_induction`);
  a station where the factors are unbounded (Vx or Vy ~ 0) or leave AeroDyn's bounds takes the
  quasi-steady flow (counted in `stats["quasi_steady_stations"]`);
- `oye_aerodyn5`: the same filter stepped as AeroDyn v5.0.0 steps it, the wind frozen over each
  step (`OyeInflow.hold_wind`, OpenFAST issue #3447): for comparing with OpenFAST v5.0.0 runs.
  `step` then takes `held_wind`, the operating point at this step's structure and the previous
  step's wind, when the wind changed: the station velocities there (no solve) and the previous
  step's quasi-steady inductions give the part of the jump of W_qs that the wind's speed made at
  the held induction factors. There is no continuous form (`derivatives` refuses it);
- `bl_steady`: the steady state of AeroDyn's Beddoes-Leishman models (UA_Mod 2, 3) with the
  airfoil files' constants (`aero.bl_steady`): no states; the loads' lift and drag where the
  table rises above the files' attached-flow line are that line's;
- `hgm`: the Hansen-Gaunaa-Madsen unsteady airfoil model (`aero.unsteady_airfoil`, AeroDyn's
  UA_Mod 4), driven by the angle of attack and relative speed of that flow, replacing its
  static lift and drag.

One step of the twin (`step(op, h)`, inputs held from t to t + h as FMI's doStep): the
quasi-steady solve at the inputs; the inflow states advanced over h; the flow at the new
inflow states; the airfoil states advanced over h with that flow's alpha and W; the loads at
the new states and the same inputs (what the unit publishes at t + h). The continuous form
(`derivatives`, `loads`) is the same model as an ODE, for the monolithic reference. With both
models off the object is the warm-started quasi-steady BEM and `step` is `WarmBEM.solve_point`.

Deterministic: the result is a function of the construction, the start and the sequence of
calls; `state_vector()` / `set_state_vector()` carry the states between processes.

Under WINDTWIN_KERNEL=numba a step with Oye's model and the static polars is one compiled call
(`CompiledStep`, `aero.jitted.aero_step`: the same stages, equal to round-off).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from windtwin.aero.bl_steady import BLSteady
from windtwin.aero.dynamic_inflow import InflowState, OyeInflow
from windtwin.aero.kernel import BEMResult, OperatingPoint, StationArgs, StationFlow
from windtwin.aero.unsteady_airfoil import UA_MODELS, HGMAirfoil
from windtwin.errors import InputError

DYNAMIC_INFLOW_MODELS = ("oye", "oye_aerodyn5", "off")
HELD_WIND_MODEL = "oye_aerodyn5"     # Oye's filter with AeroDyn v5.0.0's frozen wind
BL_STEADY = "bl_steady"          # AeroDyn B-L's steady state with the files' constants (aero.bl_steady)
UNSTEADY_AIRFOIL_MODELS = ("off",) + UA_MODELS + (BL_STEADY,)
INFLOW_STATE_NAMES = ("w_reduced_axial", "w_reduced_tangential", "w_axial", "w_tangential")
AIRFOIL_STATE_NAMES = ("ua_x1", "ua_x2", "ua_x3", "ua_x4")


class AeroStates(NamedTuple):
    inflow: InflowState | None
    airfoil: np.ndarray | None      # (4, n_blades * n_stations)


def check_model(field: str, value, models: tuple[str, ...]) -> str:
    if value not in models:
        raise InputError(field, value, f"one of {', '.join(models)}")
    return value


def with_coefficients(flow: StationFlow, cl, cd) -> StationFlow:
    """The flow with other lift and drag coefficients (and their normal and tangential parts)."""
    s, c = np.sin(flow.phi), np.cos(flow.phi)
    return flow._replace(cl=cl, cd=cd, cn=cl * c + cd * s, ct=cl * s - cd * c)


class UnsteadyBEM:
    """The BEM of `bem` with dynamic inflow and unsteady airfoil states (module docstring)."""

    def __init__(self, bem, dynamic_inflow: str = "oye", unsteady_airfoil: str = "off"):
        self.dynamic_inflow = check_model("dynamic_inflow", dynamic_inflow, DYNAMIC_INFLOW_MODELS)
        self.unsteady_airfoil = check_model("unsteady_airfoil", unsteady_airfoil, UNSTEADY_AIRFOIL_MODELS)
        self.bem = bem
        self.kernel = bem.kernel
        self.shape = (bem.n_blades, bem.n_stations)
        self.solver = bem.warm_solver()
        self.inflow = OyeInflow(bem.rotor) if dynamic_inflow != "off" else None
        self.holds_wind = dynamic_inflow == HELD_WIND_MODEL
        self._held_factors = None       # oye_aerodyn5: the last quasi-steady (a, a'), each (B, S)
        stations = np.tile(np.arange(bem.n_stations), bem.n_blades)    # flat, blade-major
        self.airfoil = HGMAirfoil(bem.polars, stations, bem.kernel.chord) if unsteady_airfoil == "hgm" else None
        self.steady_airfoil = BLSteady(bem.rotor) if unsteady_airfoil == BL_STEADY else None
        self.states = AeroStates(None, None)
        self.stats = {"steps": 0, "quasi_steady_stations": 0}
        self._compiled = None
        if self.solver.tables is not None and self.inflow is not None and self.airfoil is None \
                and not self.holds_wind and self.steady_airfoil is None:
            self._compiled = CompiledStep(self)

    # -- the states as numbers --------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return (self.inflow.n_states if self.inflow else 0) + (self.airfoil.n_states if self.airfoil else 0)

    def state_names(self) -> tuple[str, ...]:
        """One name per entry of `state_vector()`: blade{b}.station{s}.<state>, 1-based."""
        B, S = self.shape
        per_station = [f"blade{b}.station{s}" for b in range(1, B + 1) for s in range(1, S + 1)]
        groups = (INFLOW_STATE_NAMES if self.inflow else ()) + (AIRFOIL_STATE_NAMES if self.airfoil else ())
        return tuple(f"{where}.{name}" for name in groups for where in per_station)

    def state_vector(self, states: AeroStates | None = None) -> np.ndarray:
        states = self.states if states is None else states
        parts = []
        if self.inflow:
            parts.append(states.inflow.vector())
        if self.airfoil:
            parts.append(states.airfoil.ravel())
        return np.concatenate(parts) if parts else np.zeros(0)

    def states_of(self, x) -> AeroStates:
        """The states of a vector laid out as `state_vector()`."""
        x = np.asarray(x, float)
        if x.shape != (self.n_states,):
            raise InputError("states", f"shape {x.shape}", f"({self.n_states},), the unit's states")
        n_in = self.inflow.n_states if self.inflow else 0
        inflow = self.inflow.from_vector(x[:n_in]) if self.inflow else None
        airfoil = x[n_in:].reshape(4, -1).copy() if self.airfoil else None
        return AeroStates(inflow, airfoil)

    def set_state_vector(self, x) -> None:
        self.states = self.states_of(x)

    # -- stepping ---------------------------------------------------------------------------
    def start(self, op: OperatingPoint) -> BEMResult:
        """Solve at op and put every state at rest there; the loads."""
        if not (self.inflow or self.airfoil):
            return self._stateless(op)
        args = self.kernel.inflow(op)
        qs = self.solver.solve_flow(args)
        inflow = self.inflow.steady(self._quasi_steady(args, qs)) if self.inflow else None
        self._hold_factors(qs)
        airfoil = None
        if self.airfoil:
            airfoil = self.airfoil.steady(qs.phi - args.theta, qs.cl)
        self.states = AeroStates(inflow, airfoil)
        return self._result(op, args, self.states, lambda: qs)

    def step(self, op: OperatingPoint, h: float, held_wind: OperatingPoint | None = None,
             loads_only: bool = False) -> BEMResult | RotorLoads:
        """Advance the states over h with op held; the loads at the new states (module docstring).
        held_wind (`oye_aerodyn5` only; ignored otherwise): op with the previous step's wind,
        given when the wind changed. loads_only: the caller reads only the element forces, the
        torque and the thrust, so the compiled step may return them as `RotorLoads` (the other
        paths return a BEMResult, which has the same four fields)."""
        self.stats["steps"] += 1
        if not (self.inflow or self.airfoil):
            return self._stateless(op)
        if self._compiled is not None and self.solver.started:
            return self._compiled.step(op, h, loads_only)
        held = None
        if held_wind is not None and self.holds_wind and self._held_factors is not None:
            held = self.kernel.inflow(held_wind)         # first: op's Reynolds numbers stay set
        args = self.kernel.inflow(op)
        wind_jump = None if held is None else self.inflow.quasi_steady(
            args.vx - held.vx, args.vy - held.vy, *self._held_factors)
        return self.advance(op, args, self.solver.solve_flow(args), h, wind_jump)

    def advance(self, op: OperatingPoint, args: StationArgs, qs: StationFlow, h: float,
                wind_jump: np.ndarray | None = None) -> BEMResult:
        """`step` after the quasi-steady solve qs at args: the states advanced over h, the loads.
        wind_jump: the part of the jump of W_qs the wind made (`OyeInflow.hold_wind`), or None."""
        inflow = self.states.inflow
        if self.inflow:
            w_qs = self._quasi_steady(args, qs)
            if wind_jump is not None:
                inflow = self.inflow.hold_wind(inflow, wind_jump)
            self._hold_factors(qs)
            tau1 = self.inflow.time_constant(qs.a.reshape(self.shape), args.vx)
            inflow = self.inflow.step(inflow, w_qs, tau1, h)
            _, _, regular = self.inflow.factors(inflow, args.vx, args.vy)
            inflow = self.inflow.reset(inflow, w_qs, ~regular)
        flow = self._static_flow(args, inflow, lambda: qs)
        airfoil = self.states.airfoil
        if self.airfoil:
            airfoil = self.airfoil.step(airfoil, flow.phi - args.theta, flow.W, flow.cl, h)
        self.states = AeroStates(inflow, airfoil)
        return self._result(op, args, self.states, lambda: qs, flow)

    def loads(self, op: OperatingPoint, states: AeroStates | None = None) -> BEMResult:
        """The loads at op and the states (default: the present ones), no state changes; the
        quasi-steady solve runs only where a station needs it."""
        states = self.states if states is None else states
        if not (self.inflow or self.airfoil):
            return self._stateless(op)
        args = self.kernel.inflow(op)
        return self._result(op, args, states, lambda: self.solver.solve_flow(args))

    def derivatives(self, op: OperatingPoint, states: AeroStates) -> np.ndarray:
        """d(state_vector)/dt at op and the states (the continuous form)."""
        if self.holds_wind:
            raise InputError("aero.dynamic_inflow", self.dynamic_inflow,
                             "oye or off: AeroDyn v5.0.0's frozen wind is a property of its time "
                             "steps and has no continuous form (the monolithic reference)")
        args = self.kernel.inflow(op)
        qs = self.solver.solve_flow(args)
        parts = []
        if self.inflow:
            tau1 = self.inflow.time_constant(qs.a.reshape(self.shape), args.vx)
            parts.append(self.inflow.derivatives(states.inflow, self._quasi_steady(args, qs), tau1).vector())
        if self.airfoil:
            flow = self._static_flow(args, states.inflow, lambda: qs)
            parts.append(self.airfoil.derivatives(states.airfoil, flow.phi - args.theta, flow.W).ravel())
        return np.concatenate(parts)

    # -- the flow ---------------------------------------------------------------------------
    def _quasi_steady(self, args: StationArgs, qs: StationFlow) -> np.ndarray:
        return self.inflow.quasi_steady(args.vx, args.vy, qs.a.reshape(self.shape), qs.ap.reshape(self.shape))

    def _static_flow(self, args: StationArgs, inflow: InflowState | None, quasi_steady) -> StationFlow:
        """The flow with the static polars: at the filtered inductions (the quasi-steady flow
        where they do not hold), or the quasi-steady flow without dynamic inflow."""
        if not self.inflow:
            return quasi_steady()
        a, ap, regular = self.inflow.factors(inflow, args.vx, args.vy)
        flow = self.kernel.stations_at_induction(args, a, ap)
        if regular.all():
            return flow
        irregular = ~regular.ravel()
        self.stats["quasi_steady_stations"] += int(irregular.sum())
        qs = quasi_steady()
        return StationFlow(*(np.where(irregular, q, f) for f, q in zip(flow, qs)))

    def _result(self, op, args, states: AeroStates, quasi_steady, flow: StationFlow | None = None) -> BEMResult:
        flow = self._static_flow(args, states.inflow, quasi_steady) if flow is None else flow
        if self.airfoil:
            cl, cd = self.airfoil.coefficients(states.airfoil, flow.phi - args.theta, flow.W, flow.cl, flow.cd)
            flow = with_coefficients(flow, cl, cd)
        if self.steady_airfoil:
            flow = with_coefficients(flow, *self.steady_airfoil.coefficients(flow.phi - args.theta, flow.cl, flow.cd))
        return self.kernel.rotor_result(op, args, flow)

    def _hold_factors(self, qs: StationFlow) -> None:
        """oye_aerodyn5: keep this solve's quasi-steady (a, a') for the next step's wind jump."""
        if self.holds_wind:
            self._held_factors = (qs.a.reshape(self.shape), qs.ap.reshape(self.shape))

    def _stateless(self, op: OperatingPoint) -> BEMResult:
        """Without states: the warm quasi-steady solve, its loads with `bl_steady`'s coefficients
        when that model is on."""
        if self.steady_airfoil is None:
            return self.solver.solve_point(op)
        with np.errstate(all="ignore"):
            args = self.kernel.inflow(op)
            qs = self.solver.solve_flow(args)
            return self._result(op, args, AeroStates(None, None), lambda: qs, qs)


class RotorLoads(NamedTuple):
    """What a step's loads are to a caller that reads only them (`UnsteadyBEM.step(...,
    loads_only=True)`): the fields of `BEMResult` of the same names."""

    element_force: np.ndarray            # (n_blades, n_elements) N, + downwind
    element_inplane_force: np.ndarray    # (n_blades, n_elements) N, in the direction of rotation
    torque: float                        # N m on the low-speed shaft
    thrust: float                        # N along the shaft


class CompiledStep:
    """`UnsteadyBEM.step` with Oye's dynamic inflow and static polars as one call of
    `aero.jitted.aero_step` (WINDTWIN_KERNEL=numba): inflow, warm solve, flow, Oye's update and
    loads. A step where a station needs the cold search goes on from the warm loop's result with
    the numpy stages (`WarmBEM.finish_cold`, `UnsteadyBEM.advance`)."""

    def __init__(self, unsteady: UnsteadyBEM):
        from windtwin.aero import compiled

        self.unsteady = unsteady
        self.jitted = compiled.load()
        self.tables = compiled.rotor_tables(unsteady.kernel, unsteady.inflow)
        rotor = unsteady.kernel.rotor
        self._wind = np.empty(unsteady.shape)             # the inputs as the compiled call types them
        self._v_struct = np.empty((rotor.n_blades, rotor.n_elements))
        self._psi = np.empty(rotor.n_blades)
        self._ok = np.ones(rotor.n_blades * rotor.n_stations, bool)
        self._rows = {name: getattr(self.jitted, "OUT_" + name.upper())
                      for name in ("a", "ap", "alpha", "phi", "cl", "cd", "fn", "ft", "F", "W")}

    def step(self, op: OperatingPoint, h: float, loads_only: bool = False) -> BEMResult | RotorLoads:
        u, solver, kernel = self.unsteady, self.unsteady.solver, self.unsteady.kernel
        j = self.jitted
        field = isinstance(op.wind, np.ndarray)
        if field:
            np.copyto(self._wind, op.wind)
        else:
            self._wind.fill(op.wind)
        np.copyto(self._v_struct, op.v_struct)
        np.copyto(self._psi, kernel.blade_azimuths(op.azimuth))
        states = u.states.inflow
        scalars, out, elements, inflow, phi, segment, cold, gains, reduced, induced = j.aero_step(
            self._wind, field, op.omega, op.pitch, self._v_struct, self._psi, op.rho, h, *solver.previous(),
            states.reduced, states.induced, *self.tables, *solver.polar_tables, *solver.settings())
        solver.stats["calls"] += 1
        solver.stats["warm_calls"] += 1
        solver.stats["evaluations"] += int(scalars[j.SC_EVALUATIONS])
        args = StationArgs(inflow[0], inflow[1], inflow[2], kernel.sig4, inflow[3], kernel.offset, kernel.ntip,
                           kernel.nhub)
        if scalars[j.SC_STATUS] == j.STATUS_COLD:
            with np.errstate(all="ignore"):
                qs = solver.settle(args, *solver.finish_cold(args, phi, cold))
            return u.advance(op, args, qs, h)
        solver.keep(args, phi, segment, gains, self._ok)
        u.states = AeroStates(InflowState(reduced, induced), None)
        u.stats["quasi_steady_stations"] += int(scalars[j.SC_IRREGULAR])
        if loads_only:      # the BEMResult of every station's figures took 10-16 us a step to build
            return RotorLoads(elements[0], elements[1], float(scalars[j.SC_TORQUE]), float(scalars[j.SC_THRUST]))
        return self._result(op, scalars, out, elements)

    def _result(self, op: OperatingPoint, scalars, out, elements) -> BEMResult:
        j = self.jitted
        rows = {name: out[row] for name, row in self._rows.items()}
        station_converged = out[j.OUT_CONVERGED] != 0.0
        s = scalars.tolist()        # Python floats, one call
        return BEMResult(
            element_force=elements[0], torque=s[j.SC_TORQUE], thrust=s[j.SC_THRUST], power=s[j.SC_POWER],
            cp=s[j.SC_CP], ct=s[j.SC_CT], cq=s[j.SC_CQ], tsr=s[j.SC_TSR], converged=bool(station_converged.all()),
            r=self.unsteady.kernel.rotor.r.copy(), station_converged=station_converged,
            element_inplane_force=elements[1], element_torque=elements[2], v_rel=elements[3],
            wind=s[j.SC_WIND], omega=op.omega, pitch=op.pitch, rho=op.rho, **rows)
