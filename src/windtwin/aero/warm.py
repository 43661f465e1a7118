"""The warm-started BEM solve, for a caller that solves once per time step (the twin's aero unit).

`warm = bem.warm_solver(); res = warm.solve(wind, omega, pitch, v_struct, rho)` returns the
same `BEMResult` as `bem.solve` (every phi within the solver tolerance of the cold solve's),
starting each station from the inflow angle it converged to at the previous call. It uses the
kernel's residual (`aero.kernel`) and hands what it cannot certify to the cold search
(`aero.cold`):

1. Predictor: the previous root moved by the first-order change of the residual with the
   inputs (implicit function theorem on R(phi; Vx, Vy, theta) = 0):
       dphi = -(R_Vx dVx + R_Vy dVy + R_theta dtheta) / R_phi,
       R_Vx = -(cos phi - k' cos phi),   R_Vy = sin phi / (1 - a),
       R_theta = -(Vy sin phi dk/dalpha + Vx d(k' cos phi)/dalpha)   (momentum region),
   with dk/dalpha, dk'/dalpha from the polar's segment slopes and R_phi the slope on the
   previous call's final stencil. After a cold solve the predictor is dphi = 0.
2. Each station's polar is pinned to the linear piece j that holds the predicted angle of
   attack (`StationPolars.segment_lookup`), so the residual R_j(phi) is smooth (no table
   breakpoints) and equals R(phi) wherever phi - theta lies in piece j.
3. R_j is evaluated on a three-point stencil x - eta, x, x + eta (x the prediction,
   eta = `first_step`), all stations in one kernel call. In the stencil variable
   tau = (phi - x) / eta the local quadratic is R0 + g1 tau + g2 tau^2, g1 = (R+ - R-) / 2,
   g2 = (R+ + R-) / 2 - R0; one Halley-type step (Traub 1964, Iterative methods for the
   solution of equations) tau = q / (q g2 / g1 - 1), q = R0 / g1 (the Newton step -q
   corrected by the curvature) gives the next centre, kept inside piece j and the quadrant.
   The next eta is 4 times the step's error estimate |t| (t^2 + eta^2) ((f2 / f1)^2 + 9)
   (t = tau eta, f2 / f1 = g2 / (g1 eta), the cubic and central-difference terms), never
   below tol, so it shrinks superlinearly and grows again when an estimate was wrong.
4. A station is converged when R changes sign between x - eta and x + eta with eta <= tol,
   the stencil inside piece j and inside the quadrant the cold search tries first for the
   signs of Vx, Vy (R is continuous there, Ning 2014; a station whose previous root is not in
   that quadrant goes to the cold search, so a change of flow regime is never followed onto
   another branch): the root is within tol of the centre x, which is the returned phi and
   where the loads are computed. If the root of R_j leaves piece j, the station moves to the
   piece of the new estimate.
5. A station not converged after `max_iter` stencils, with a non-finite residual, with Vx or
   Vy ~ 0, or not converged at the previous call, is solved by the cold bracketing search, so
   convergence stays guaranteed.

The state is the previous call's inputs, phi and pieces: the result is a deterministic function
of the sequence of calls since construction or `reset()`. Where a station's residual has
several roots the warm path stays on the branch it follows, while the cold search takes the
first sign change in its quadrant order; for the NREL 5-MW in operation each station has one
root (docs/aero.md).

Under WINDTWIN_KERNEL=numba steps 1-4 are one compiled call (`aero.jitted.warm_solve`, the same
operations station by station, equal to round-off, the same `stats`); step 5 stays numpy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from windtwin.aero import compiled
from windtwin.aero.cold import first_quadrant
from windtwin.aero.kernel import (ZERO_VELOCITY, BEMResult, KernelTerms, OperatingPoint, StationArgs,
                                  StationFlow, finite_scalar)
from windtwin.errors import InputError

if TYPE_CHECKING:
    from windtwin.aero.bem import BEM


class WarmBEM:
    """Warm-started BEM of one rotor (module docstring). `stats` counts calls, warm calls,
    kernel evaluations and stations handed to the cold search."""

    def __init__(self, bem: "BEM", first_step: float = 1e-5, max_iter: int = 8):
        self.bem = bem
        self.kernel = bem.kernel
        self.cold = bem.cold
        self.first_step = finite_scalar("first_step", first_step, "a step in phi > 0 rad")
        if self.first_step <= 0:
            raise InputError("first_step", first_step, "a step in phi > 0 rad")
        if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
            raise InputError("max_iter", max_iter, "an integer >= 1")
        self.max_iter = int(max_iter)
        kernel = self.kernel
        self._shape = (3, len(kernel.sig4))
        self._stencil = np.empty(self._shape)
        # (3, M) arguments of the stencil kernel; vx, vy, theta, sig4x are filled per call
        self._args3 = StationArgs(*(np.empty(self._shape) for _ in range(5)),
                                  *(np.broadcast_to(a, self._shape).copy()
                                    for a in (kernel.offset, kernel.ntip, kernel.nhub)))
        self._args3.sig4[...] = kernel.sig4
        self.stats = {"calls": 0, "warm_calls": 0, "evaluations": 0, "cold_stations": 0}
        # the compiled stencil loop (`aero.jitted.warm_solve`) under WINDTWIN_KERNEL=numba
        self.polar_tables = compiled.polar_tables(kernel.polars) if kernel.implementation == "numba" else None
        self.tables = compiled.rotor_tables(kernel, None) if self.polar_tables is not None else None
        self._no_gains = np.zeros(self._shape)
        self.reset()

    def reset(self) -> None:
        """Forget the previous solution: the next call is a cold solve."""
        self._phi = None
        self._segment = None
        self._ok = None
        self._gains = None

    def solve(self, wind, omega: float, pitch: float, v_struct=0.0, rho: float | None = None,
              azimuth=0.0) -> BEMResult:
        """As `BEM.solve`, warm-started from the previous call (module docstring)."""
        return self.solve_point(self.kernel.operating_point(wind, omega, pitch, v_struct, rho, azimuth))

    def solve_point(self, op: OperatingPoint, args: StationArgs | None = None) -> BEMResult:
        """As `ColdSolver.solve_point`, warm-started from the previous call."""
        kernel = self.kernel
        with np.errstate(all="ignore"):
            args = kernel.inflow(op) if args is None else args
            return kernel.rotor_result(op, args, self.solve_flow(args))

    def solve_flow(self, args: StationArgs) -> StationFlow:
        """The quasi-steady flow at every station of `args` (`StationKernel.stations_at_phi`
        at the converged roots), warm-started from the previous call; `solve_point` without
        the loads, for a caller that only needs the inductions (dynamic inflow)."""
        kernel = self.kernel
        self.stats["calls"] += 1
        with np.errstate(all="ignore"):
            slope = None
            if self._phi is None:
                phi, conv, bracketed = self.cold.inflow_angle(args)
                _, terms = kernel.residual(phi, args)
                segment = terms.seg
            else:
                self.stats["warm_calls"] += 1
                warm = self._warm if self.tables is None else self._warm_compiled
                phi, conv, bracketed, terms, segment, slope = warm(args)
            return self.settle(args, phi, conv, bracketed, terms, segment, slope)

    def settle(self, args: StationArgs, phi, conv, bracketed, terms: KernelTerms, segment, slope) -> StationFlow:
        """Keep the solution for the next call; the flow at it (`StationKernel.stations_at_phi`)."""
        self._remember(args, phi, conv & bracketed, terms, segment, slope)
        return self.kernel.stations_at_phi(args, phi, terms, conv, bracketed)

    @property
    def started(self) -> bool:
        """Whether there is a previous solution to start from (the next call is warm)."""
        return self._phi is not None

    def previous(self) -> tuple:
        """The previous call's solution as the compiled functions take it (`aero.jitted`):
        phi, its stations' convergence, the predictor gains (3, M), whether there are gains, and
        the previous Vx, Vy, theta."""
        gains, prev = self._gains, self._args
        if gains is None:
            gains, has_gains = self._no_gains, False
        else:
            gains, has_gains = (gains if isinstance(gains, np.ndarray) else np.array(gains)), True
        return self._phi, self._ok, gains, has_gains, prev.vx, prev.vy, prev.theta

    def settings(self) -> tuple[float, float, int]:
        """(first_step, tol, max_iter) of the stencil loop."""
        return self.first_step, self.cold.tol, self.max_iter

    def keep(self, args: StationArgs, phi, segment, gains, ok) -> None:
        """Remember a solution every station of which converged warm (a compiled step's)."""
        self._phi, self._segment, self._ok, self._args, self._gains = phi, segment, ok, args, gains

    def _remember(self, args: StationArgs, phi, ok, t: KernelTerms, segment, slope) -> None:
        """Keep phi, the pieces and the predictor gains dphi/dVx, dphi/dVy, dphi/dtheta."""
        self._phi, self._segment, self._ok = phi, segment, ok
        self._args = args
        if slope is None:
            self._gains = None
            return
        dcl, dcd = self.kernel.polars.segment_slopes(args.offset, segment)
        s, c = t.s, t.c
        Fs = t.F * s
        dk = args.sig4 * (c * dcl + s * dcd) / (Fs * np.abs(s))
        dkp = args.sig4x * (s * dcl - c * dcd) / Fs
        r_theta = -(args.vy * s * dk + args.vx * dkp)
        inv_slope = -1.0 / slope
        self._gains = ((t.kp - c) * inv_slope, s * t.inv1ma * inv_slope, r_theta * inv_slope)

    def _predict(self, args: StationArgs) -> np.ndarray:
        """The previous roots moved by the predictor (module docstring, step 1)."""
        prev = self._args
        x = self._phi.copy()
        if self._gains is not None:
            g_vx, g_vy, g_theta = self._gains
            x += g_vx * (args.vx - prev.vx)
            x += g_vy * (args.vy - prev.vy)
            x += g_theta * (args.theta[0] - prev.theta[0])   # theta - twist is the pitch
            x = np.where(np.isfinite(x), x, self._phi)
        return x

    def _warm(self, args: StationArgs):
        polars = self.kernel.polars
        tol = self.cold.tol
        x = self._predict(args)
        # the quadrant the cold search tries first for these signs of Vx, Vy (CCBlade.jl):
        # a warm root elsewhere could differ from the cold one, so that station goes cold
        q_lo, q_hi = first_quadrant(args.vx, args.vy)
        np.maximum(x, q_lo, out=x)
        np.minimum(x, q_hi, out=x)
        theta = args.theta
        segment = polars.segment_index(x - theta)
        a_lo, a_hi = polars.segment_bounds(segment)
        lo = np.maximum(a_lo + theta, q_lo)
        hi = np.minimum(a_hi + theta, q_hi)
        half_width = 0.5 * (hi - lo)
        eta = np.minimum(self.first_step, half_width)
        np.maximum(x, lo + eta, out=x)
        np.minimum(x, hi - eta, out=x)
        cold = ~(self._ok & (self._phi >= q_lo) & (self._phi <= q_hi)
                 & (np.abs(args.vx) >= ZERO_VELOCITY) & (np.abs(args.vy) >= ZERO_VELOCITY))
        done = cold.copy()
        args3 = self._args3
        args3.vx[...] = args.vx
        args3.vy[...] = args.vy
        args3.theta[...] = theta
        args3.sig4x[...] = args.sig4x
        X = self._stencil
        for _ in range(self.max_iter):
            np.subtract(x, eta, out=X[0])
            X[1] = x
            np.add(x, eta, out=X[2])
            R, T = self.kernel.residual(X, args3, segment)
            self.stats["evaluations"] += 1
            fm, f0, fp = R
            sign_change = fm * fp <= 0
            done |= sign_change & (eta <= tol)
            if done.all():
                break
            g1 = fp - fm
            g1 *= 0.5
            g2 = fp + fm
            g2 *= 0.5
            g2 -= f0
            q = f0 / g1
            ratio = g2 / g1
            tau = ratio * q
            tau -= 1.0
            np.divide(q, tau, out=tau)
            invalid = ~np.isfinite(tau)
            if invalid.any():
                invalid &= ~done
                cold |= invalid
                done |= invalid
                tau[invalid] = 0.0
            # error estimate |t| (t^2 + eta^2) ((f2/f1)^2 + 9), t = tau eta, f2/f1 = ratio / eta
            t = tau * eta
            x_new = x + t
            error = ratio * ratio
            error += 9.0 * eta * eta
            error *= np.abs(tau)
            error *= tau * tau + 1.0
            error *= eta
            eta_new = np.maximum(4.0 * error, tol)
            np.minimum(eta_new, half_width, out=eta_new)
            x_in = np.maximum(x_new, lo + eta_new)
            np.minimum(x_in, hi - eta_new, out=x_in)
            moved = x_in != x_new
            if moved.any():
                # the estimate left the pinned piece (or the quadrant): take the piece it is in
                moved &= ~done
                x_new = np.minimum(np.maximum(x_new, q_lo), q_hi)
                segment = np.where(moved, polars.segment_index(x_new - theta), segment)
                a_lo, a_hi = polars.segment_bounds(segment)
                lo = np.maximum(a_lo + theta, q_lo)
                hi = np.minimum(a_hi + theta, q_hi)
                half_width = 0.5 * (hi - lo)
                eta_new = np.where(moved, np.maximum(eta_new, np.abs(t)), eta_new)
                np.minimum(eta_new, half_width, out=eta_new)
                x_in = np.maximum(x_new, lo + eta_new)
                np.minimum(x_in, hi - eta_new, out=x_in)
            x_new = x_in
            active = ~done
            np.copyto(x, x_new, where=active)
            np.copyto(eta, eta_new, where=active)
        else:
            cold |= ~done
        if not cold.any():
            terms = KernelTerms(*(f[1] if f is not None and f.ndim == 2 else f for f in T))
            slope = (fp - fm) / (2 * eta)
            ones = np.ones(len(x), bool)
            return X[1].copy(), ones, ones, terms, segment, slope
        return self.finish_cold(args, X[1].copy(), cold)

    def _warm_compiled(self, args: StationArgs):
        """`_warm` as one call of the compiled predictor and stencil loop (`aero.jitted`)."""
        t = self.tables
        phi, segment, cold, terms, slope, evaluations = compiled.load().warm_solve(
            args.vx, args.vy, args.theta, args.sig4x, t.station, t.offset, *self.previous(), *self.polar_tables,
            t.rotor, *self.settings())
        self.stats["evaluations"] += evaluations
        if cold.any():
            return self.finish_cold(args, phi, cold)
        ones = np.ones(len(phi), bool)
        return phi, ones, ones, KernelTerms(*terms[1:], segment), segment, slope

    def finish_cold(self, args: StationArgs, phi, cold):
        """The cold bracketing search for the stations `cold`; every station's terms at its
        final phi."""
        n = len(phi)
        conv = np.ones(n, bool)
        bracketed = np.ones(n, bool)
        idx = np.nonzero(cold)[0]
        self.stats["cold_stations"] += len(idx)
        phi[idx], conv[idx], bracketed[idx] = self.cold.inflow_angle(args.subset(idx))
        _, terms = self.kernel.residual(phi, args)
        return phi, conv, bracketed, terms, terms.seg, None
