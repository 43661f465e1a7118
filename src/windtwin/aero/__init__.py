"""Aerodynamics: airfoil polars and the steady BEM solver lumped onto the blade elements.

`BEM(turbine, n_elements=3, n_stations=None).solve(wind, omega, pitch, v_struct=0.0, rho=None)`
returns a `BEMResult` (design.md, "Aerodynamics contract"); `bem.loads_at_induction(...,
a=, ap=)` the loads at given inductions; `element_edges` gives the lumped segmentation shared
with the blade model; `BEM.linearize` the aerodynamic damping and rotor derivatives (the
modulated gyrator of the paper's Fig. 10, see docs/aero.md); `cp_curve` the rotor
coefficients against tip-speed ratio and pitch; `bem.warm_solver()` a `WarmBEM` whose `solve`
starts from the previous call's inflow angles (time stepping).

Modules: `polar` (polars), `rotor` (stations and quadrature), `kernel` (station equations),
`cold` and `warm` (the solvers), `linearization`, `curves`, and `bem` (the `BEM` facade).
"""

from windtwin.aero.bem import BEM
from windtwin.aero.cold import ColdSolver
from windtwin.aero.curves import CpCurve, cp_curve
from windtwin.aero.kernel import BEMResult, OperatingPoint, StationFlow, StationKernel
from windtwin.aero.linearization import AeroLinearization
from windtwin.aero.polar import StationPolars, extend_polar
from windtwin.aero.rotor import RotorStations, cone_and_tilt, element_edges, segment_weights
from windtwin.aero.warm import WarmBEM

__all__ = ["BEM", "WarmBEM", "ColdSolver", "BEMResult", "AeroLinearization", "CpCurve", "cp_curve",
           "element_edges", "segment_weights", "cone_and_tilt", "StationPolars", "extend_polar",
           "RotorStations", "StationKernel", "OperatingPoint", "StationFlow"]
