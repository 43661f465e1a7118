"""Steady blade element momentum (BEM) aerodynamics of a rotor, lumped onto the blade elements.

`BEM` puts the pieces of `windtwin.aero` together behind one object:

- `aero.rotor`: the blade stations, polars, lumped elements and the quadrature
  (`bem.rotor`, a `RotorStations`);
- `aero.kernel`: the station equations stage by stage - inputs, inflow, residual, the flow at
  the solver's inflow angle or at given inductions, loads and their integrals (`bem.kernel`,
  a `StationKernel`; the equations and their sources are in that module's docstring);
- `aero.cold`: the guaranteed-convergence bracketing solve after Ning 2014 (`bem.cold`);
- `aero.warm`: the warm-started solve for time stepping (`bem.warm_solver()`);
- `aero.linearization`: the aerodynamic damping and rotor derivatives (`bem.linearize`);
- `aero.curves`: Cp, Ct, Cq against tip-speed ratio (`cp_curve`).

Induction is an explicit stage: `bem.solve` (or a warm solver) returns the loads at the
quasi-steady inductions it converged to (`res.a`, `res.ap`), and `bem.loads_at_induction`
the loads at inductions the caller gives (a dynamic-inflow model filtering the quasi-steady
ones). The staged form of the same, computing the inflow once:

    op = bem.kernel.operating_point(wind, omega, pitch, v_struct, rho, azimuth)
    args = bem.kernel.inflow(op)                       # Vx, Vy, theta per station
    quasi_steady = warm.solve_point(op, args)          # or bem.cold.solve_point(op, args)
    res = bem.kernel.rotor_result(op, args, bem.kernel.stations_at_induction(args, a, ap))
"""

from __future__ import annotations

from windtwin.aero.cold import ColdSolver
from windtwin.aero.curves import CpCurve, cp_curve
from windtwin.aero.kernel import (KINEMATIC_VISCOSITY_AIR, PITCH_LIMIT, ZERO_VELOCITY, BEMResult,
                                  StationKernel)
from windtwin.aero.linearization import AeroLinearization, linearize
from windtwin.aero.rotor import RotorStations, cone_and_tilt, element_edges, segment_weights
from windtwin.aero.warm import WarmBEM
from windtwin.turbine.model import Turbine

__all__ = ["BEM", "BEMResult", "WarmBEM", "AeroLinearization", "CpCurve", "cp_curve", "element_edges",
           "segment_weights", "cone_and_tilt", "KINEMATIC_VISCOSITY_AIR", "PITCH_LIMIT", "ZERO_VELOCITY"]


class BEM:
    """Steady BEM of a `Turbine`, loads lumped onto `n_elements` equal blade segments.

    n_stations None: the turbine's aerodynamic stations strictly between hub and tip (those
    within 1e-4 R of either end are dropped: the Prandtl factor vanishes there and the loads
    are zero), as CCBlade's 17 NREL 5-MW stations. An integer: that many stations at the
    midpoints of equal span intervals, chord and twist interpolated linearly and the polars
    blended between the neighbouring defined stations (`aero.rotor`).

    Attributes of the rotor (`RotorStations`) are repeated here: turbine, edges, n_elements,
    n_blades, n_stations, r_hub, r_tip, cone, tilt, r, chord, twist, polars, r_disk, area.
    """

    def __init__(self, turbine: Turbine, n_elements: int = 3, n_stations: int | None = None, *,
                 tip_loss: bool = True, hub_loss: bool = True, tangential_induction: bool = True,
                 kinematic_viscosity: float = KINEMATIC_VISCOSITY_AIR, cd_max: float = 1.3,
                 n_bracket: int = 8, tol: float = 1e-10, max_iter: int = 200):
        self.rotor = RotorStations(turbine, n_elements, n_stations, cd_max=cd_max)
        self.kernel = StationKernel(self.rotor, tip_loss=tip_loss, hub_loss=hub_loss,
                                    tangential_induction=tangential_induction,
                                    kinematic_viscosity=kinematic_viscosity)
        self.cold = ColdSolver(self.kernel, n_bracket=n_bracket, tol=tol, max_iter=max_iter)
        rotor = self.rotor
        self.turbine, self.edges, self.polars = rotor.turbine, rotor.edges, rotor.polars
        self.n_elements, self.n_blades, self.n_stations = rotor.n_elements, rotor.n_blades, rotor.n_stations
        self.r_hub, self.r_tip, self.cone, self.tilt = rotor.r_hub, rotor.r_tip, rotor.cone, rotor.tilt
        self.r, self.chord, self.twist = rotor.r, rotor.chord, rotor.twist
        self.r_disk, self.area = rotor.r_disk, rotor.area
        self.tol, self.max_iter = self.cold.tol, self.cold.max_iter

    def solve(self, wind, omega: float, pitch: float, v_struct=0.0, rho: float | None = None,
              azimuth=0.0) -> BEMResult:
        """Steady loads for wind U (m/s, along the horizontal, downwind; a number, or one per
        blade and station, broadcastable to (n_blades, n_stations)), rotor speed omega (rad/s),
        collective pitch (rad, + towards feather), element structural velocities v_struct
        (m/s, + downwind; scalar or (n_blades, n_elements)), air density rho (kg/m^3, default
        the turbine's) and the azimuth (rad, 0 = up) of blade 1, or of each blade (n_blades,).
        A cold solve: the result depends on these inputs only."""
        return self.cold.solve_point(self.kernel.operating_point(wind, omega, pitch, v_struct, rho, azimuth))

    def loads_at_induction(self, wind, omega: float, pitch: float, v_struct=0.0, rho: float | None = None,
                           azimuth=0.0, *, a, ap) -> BEMResult:
        """The loads at GIVEN axial and tangential inductions a, a' (numbers or arrays
        broadcastable to (n_blades, n_stations)) for the inputs of `solve`: the inflow angle
        and relative speed from the velocity triangle Vx (1 - a), Vy (1 + a') (`aero.kernel`),
        no solve. At a solve's own res.a, res.ap it gives that solve's loads (to its tolerance)."""
        return self.kernel.loads_at_induction(
            self.kernel.operating_point(wind, omega, pitch, v_struct, rho, azimuth), a, ap)

    def warm_solver(self, first_step: float = 1e-5, max_iter: int = 8) -> WarmBEM:
        """A `WarmBEM` for this rotor: solves warm-started from the previous call's inflow
        angles, for a caller that solves once per time step."""
        return WarmBEM(self, first_step=first_step, max_iter=max_iter)

    def linearize(self, wind: float, omega: float, pitch: float, v_struct=0.0, rho: float | None = None,
                  azimuth=0.0, rel_step: float = 1e-5) -> AeroLinearization:
        """Local linearisation of the steady loads about an operating point by central
        differences of `solve` (`aero.linearization`)."""
        return linearize(self, wind, omega, pitch, v_struct, rho, azimuth, rel_step)
