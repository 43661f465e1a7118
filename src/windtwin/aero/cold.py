"""The cold BEM solve: every station's inflow angle by bracketing, with guaranteed convergence.

Each blade station solves one equation in one unknown, R(phi) = 0 with the residual of
`aero.kernel` (Ning 2014, "A simple solution method for the blade element momentum equations
with guaranteed convergence", Wind Energy 17:1327-1345, eqs. 14-22; as CCBlade). R is
continuous inside each quadrant of phi, so a sign change brackets a root:

1. Quadrants: the four quadrants of phi (ends kept PHI_EPS off 0 and +-pi, Ning 2014 sec. 3)
   are searched in the order CCBlade.jl's theory notes give for the signs of Vx and Vy
   (Ning, BYU FLOW Lab: reverse flow, a parked rotor, negative rotor speed, propeller brake),
   from 0 / 180 deg, or from +-90 deg when Vy ~ 0.
2. Bracket: a grid of `n_bracket` intervals over the quadrant, all stations at once; the first
   interval with a sign change of R is the bracket [a, b].
3. Closing: a vectorised regula falsi that also steps past the root every iteration: it
   evaluates the regula falsi point x = a - R(a) (b - a) / (R(b) - R(a)) and x + d (d the
   last step, towards the far end), and keeps the sign-changing sub-interval of
   (near end, x, x + d, far end). The bracket so shrinks from both sides (the remedy of
   Dekker's 1969 and Brent's 1973 methods for a stagnant end), to |b - a| <= tol (1e-10 rad)
   superlinearly. Stations that are done are frozen, so each station's result depends on its
   own inputs only, and the solve is a pure function of its inputs.
4. A station with no sign change in any quadrant gets phi = atan2(Vx, Vy) and is reported not
   bracketed (the kernel then gives it the no-induction flow). Both Vx and Vy ~ 0: nothing to
   solve, reported converged.
"""

from __future__ import annotations

import numpy as np

from windtwin.aero.kernel import BEMResult, OperatingPoint, StationArgs, StationKernel, ZERO_VELOCITY
from windtwin.errors import InputError

PHI_EPS = 1e-6          # rad, quadrant end points kept off 0 and +-pi (Ning 2014, sec. 3)
QUADRANTS = np.array([[PHI_EPS, np.pi / 2], [-np.pi / 2, -PHI_EPS],
                      [np.pi / 2, np.pi - PHI_EPS], [-np.pi + PHI_EPS, -np.pi / 2]])


def first_quadrant(vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of the quadrant of phi the cold search tries first for these signs of Vx, Vy
    (both nonzero): Vx, Vy > 0 the first, Vx < 0 < Vy the second, and so on (CCBlade.jl)."""
    vx_pos, vy_pos = vx > 0, vy > 0
    lo = np.where(vx_pos, np.where(vy_pos, PHI_EPS, np.pi / 2), np.where(vy_pos, -np.pi / 2, -np.pi + PHI_EPS))
    return lo, lo + (np.pi / 2 - PHI_EPS)


def quadrant_order(vx, vy, theta):
    """Per station the order in which the four phi quadrants are searched, whether each search
    starts from +-90 deg (Vy ~ 0) instead of from 0 / 180 deg, and whether there is anything to
    solve (not both Vx and Vy ~ 0)."""
    M = len(vx)
    order = np.empty((M, 4), dtype=int)
    xz = np.abs(vx) < ZERO_VELOCITY
    yz = np.abs(vy) < ZERO_VELOCITY
    xp, yp, tp = vx > 0, vy > 0, theta > 0
    small_t = np.abs(theta) < np.pi / 2
    cases = [
        (~xz & ~yz & xp & yp, (0, 1, 2, 3)), (~xz & ~yz & ~xp & yp, (1, 0, 3, 2)),
        (~xz & ~yz & xp & ~yp, (2, 3, 0, 1)), (~xz & ~yz & ~xp & ~yp, (3, 2, 1, 0)),
        (xz & ~yz & yp & tp, (0, 1, 2, 3)), (xz & ~yz & yp & ~tp, (1, 0, 3, 2)),
        (xz & ~yz & ~yp & tp, (2, 3, 0, 1)), (xz & ~yz & ~yp & ~tp, (3, 2, 1, 0)),
        (yz & ~xz & xp & small_t, (0, 2, 1, 3)), (yz & ~xz & xp & ~small_t, (2, 0, 3, 1)),
        (yz & ~xz & ~xp & small_t, (1, 3, 0, 2)), (yz & ~xz & ~xp & ~small_t, (3, 1, 2, 0)),
        (xz & yz, (0, 1, 2, 3)),
    ]
    for mask, seq in cases:
        order[mask] = seq
    return order, yz & ~xz, ~(xz & yz)


class ColdSolver:
    """The bracketing solve of a `StationKernel` (module docstring)."""

    def __init__(self, kernel: StationKernel, n_bracket: int = 8, tol: float = 1e-10, max_iter: int = 200):
        if isinstance(n_bracket, bool) or not isinstance(n_bracket, (int, np.integer)) or n_bracket < 1:
            raise InputError("n_bracket", n_bracket, "an integer >= 1")
        self.kernel = kernel
        self.tol, self.max_iter = float(tol), int(max_iter)
        self._t_grid = np.linspace(0.0, 1.0, int(n_bracket) + 1)

    def solve_point(self, op: OperatingPoint, args: StationArgs | None = None) -> BEMResult:
        """The quasi-steady loads at a checked operating point (`args`: its inflow, if the
        caller has it already)."""
        kernel = self.kernel
        # quadrant ends and fallbacks divide by zero on purpose; results are checked
        with np.errstate(all="ignore"):
            args = kernel.inflow(op) if args is None else args
            phi, converged, bracketed = self.inflow_angle(args)
            _, terms = kernel.residual(phi, args)
            return kernel.rotor_result(op, args, kernel.stations_at_phi(args, phi, terms, converged, bracketed))

    def inflow_angle(self, args: StationArgs):
        """(phi, converged, bracketed) of every station of `args` (module docstring, steps
        1-4); run it under np.errstate(all="ignore")."""
        lo, hi, flo, fhi, bracketed, solvable = self._bracket(args)
        return self._close(args, lo, hi, flo, fhi, bracketed, solvable)

    def _bracket(self, args: StationArgs):
        """The first sign change of R on the grid of each quadrant, in the search order."""
        vx, vy, theta = args.vx, args.vy, args.theta
        M = len(vx)
        order, from90, solvable = quadrant_order(vx, vy, theta)
        lo = np.zeros(M)
        hi = np.zeros(M)
        flo = np.zeros(M)
        fhi = np.zeros(M)
        pending = solvable.copy()
        t = self._t_grid
        for j in range(4):
            idx = np.nonzero(pending)[0]
            if len(idx) == 0:
                break
            q = order[idx, j]
            qlo, qhi = QUADRANTS[q, 0], QUADRANTS[q, 1]
            # search direction: from 0/180 deg normally (q1 up from 0, q2 down from 0, q3 up
            # from 90, q4 down from -90); from +-90 deg when Vy ~ 0
            start_hi = np.where(from90[idx], q == 0, (q == 1) | (q == 3))
            start = np.where(start_hi, qhi, qlo)
            end = np.where(start_hi, qlo, qhi)
            phis = start[:, None] + (end - start)[:, None] * t[None, :]
            R = self.kernel.residual(phis, args.take(idx))[0]
            change = (R[:, :-1] * R[:, 1:] <= 0) & np.isfinite(R[:, :-1]) & np.isfinite(R[:, 1:])
            found = change.any(axis=1)
            first = np.argmax(change, axis=1)
            rows = np.nonzero(found)[0]
            sel = idx[rows]
            lo[sel] = phis[rows, first[rows]]
            hi[sel] = phis[rows, first[rows] + 1]
            flo[sel] = R[rows, first[rows]]
            fhi[sel] = R[rows, first[rows] + 1]
            pending[sel] = False
        return lo, hi, flo, fhi, solvable & ~pending, solvable

    def _close(self, args: StationArgs, a, b, fa, fb, bracketed, solvable):
        """Regula falsi with a step past the root (module docstring, step 3)."""
        tol = self.tol
        cols = args.take(None)
        width = np.abs(b - a)
        x_last = 0.5 * (a + b)
        active = bracketed & (width > tol) & (fa != 0) & (fb != 0)
        for _ in range(self.max_iter):
            if not active.any():
                break
            x = a - fa * (b - a) / np.where(fb != fa, fb - fa, 1.0)
            mid = 0.5 * (a + b)
            x = np.where((fb != fa) & ((x - a) * (x - b) < 0), x, mid)
            near_a = np.abs(x - a) <= np.abs(x - b)
            near, f_near = np.where(near_a, a, b), np.where(near_a, fa, fb)
            far, f_far = np.where(near_a, b, a), np.where(near_a, fb, fa)
            step = np.maximum(np.abs(x - x_last), 0.25 * tol)
            room = np.abs(far - x)
            x2 = x + np.sign(far - x) * np.minimum(step, 0.5 * room)
            pts = np.stack([x, x2], axis=1)
            f = self.kernel.residual(pts, cols)[0]
            fx, fx2 = f[:, 0], f[:, 1]
            c0 = f_near * fx <= 0
            c1 = ~c0 & (fx * fx2 <= 0)
            new_a = np.where(c0, near, np.where(c1, x, x2))
            new_fa = np.where(c0, f_near, np.where(c1, fx, fx2))
            new_b = np.where(c0, x, np.where(c1, x2, far))
            new_fb = np.where(c0, fx, np.where(c1, fx2, f_far))
            a = np.where(active, new_a, a)
            fa = np.where(active, new_fa, fa)
            b = np.where(active, new_b, b)
            fb = np.where(active, new_fb, fb)
            x_last = np.where(active, x, x_last)
            width = np.abs(b - a)
            active = active & (width > tol) & (fa != 0) & (fb != 0)
        converged = (bracketed & ((width <= tol) | (fa == 0) | (fb == 0))) | ~solvable
        phi = np.where(fa == 0, a, np.where(fb == 0, b, 0.5 * (a + b)))
        phi = np.where(bracketed, phi, np.arctan2(args.vx, args.vy))
        return phi, converged, bracketed
