"""The aero step compiled with numba: residual, warm solver, flow, Oye's dynamic inflow and loads.

Imported only under `WINDTWIN_KERNEL=numba` (`aero.compiled.load`), so the numpy default never
imports numba. Every function here is the station-by-station form of a numpy stage, the same
expressions in the same order (the numpy stage named in each docstring is the reference and the
documentation of the equations), so the two paths differ only where libm's sin, cos, exp, acos,
atan2 and hypot round differently from numpy's SIMD loops, and where numpy's matmul (BLAS) sums in
another order (one unit in the last place; docs/performance.md gives the effect on a run).

Entry points (the only calls Python makes, one per use):

- `residual_2d`: `StationKernel.residual` on a (rows, cols) grid (the cold search's calls).
- `warm_solve`: the warm solver's predictor and whole stencil loop (`WarmBEM._predict`,
  `WarmBEM._warm`): phi per station, the stations that need the cold search, the kernel terms
  at the converged centres and the slopes; for the solver's other callers.
- `aero_step`: one whole step of `UnsteadyBEM` with Oye's dynamic inflow and static polars (the
  twin's default): inflow, warm solve, predictor gains, quasi-steady flow, Oye's update, the
  flow at the filtered inductions and the loads. When a station needs the cold search it stops
  after the warm loop (status COLD) and Python finishes the step with the numpy stages.
- `station_wind`: `StationInflow.wind` without a full field (shear, tower potential).

Arrays a caller passes are packed per kind (`aero.compiled.rotor_tables` and `polar_tables`
build them once per rotor): rows of the (7, M) station table, the rotor's scalars, the span
vectors, the quadrature matrices and the polar's segment table, named by the integer
constants below.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from windtwin.wind import tower

jit = numba.njit(cache=True, error_model="numpy", nogil=True)

# rows of the (7, M) station table (flat, blade-major stations m = b * S + s)
ST_SIG4, ST_SIG4X, ST_NTIP, ST_NHUB, ST_TWIST, ST_CHORD, ST_VY_R = range(7)
# entries of the rotor's scalars
(RO_TIP_LOSS, RO_HUB_LOSS, RO_LOSS_SCALE, RO_MOMENTUM_LIMIT, RO_ZERO_VELOCITY, RO_PHI_EPS, RO_TILT, RO_CONE,
 RO_VX_GAIN, RO_R_DISK, RO_AREA, RO_OYE_K, RO_OYE_RADIUS, RO_A_DISK_MAX, RO_U_DISK_MIN, RO_TAU1_MAX, RO_V_MIN,
 RO_A_MIN, RO_A_MAX, RO_AP_MIN, RO_AP_MAX) = range(21)
N_ROTOR = 21
# rows of the (4, S) span vectors
SP_DISC_WEIGHT, SP_TAU2_RATIO, SP_OYE_GAIN, SP_OYE_WEIGHT = range(4)
# matrices of the (4, S, E) quadrature: element -> station, W^T, torque weights, station -> element (T)
QU_ELEM_TO_STATION, QU_W_ELEM_T, QU_W_TORQUE, QU_STATION_TO_ELEM_T = range(4)
# rows of the (4, N) polar segment table: value at the segment start and slope, cl and cd
PO_CL, PO_DCL, PO_CD, PO_DCD = range(4)
# rows of the (12, M) kernel terms (KernelTerms without seg, R first)
N_TERMS = 12
# rows of aero_step's (11, B, S) station outputs
OUT_PHI, OUT_A, OUT_AP, OUT_W, OUT_CL, OUT_CD, OUT_F, OUT_ALPHA, OUT_FN, OUT_FT, OUT_CONVERGED = range(11)
N_OUT = 11
# entries of aero_step's scalar outputs, and its status
SC_STATUS, SC_EVALUATIONS, SC_IRREGULAR, SC_TORQUE, SC_THRUST, SC_WIND, SC_POWER, SC_CP, SC_CT, SC_CQ, SC_TSR = \
    range(11)
N_SCALARS = 11
STATUS_DONE, STATUS_COLD = 0.0, 1.0
TOWER_NEAR, TOWER_FAR = tower.NEAR_CUTOFF, tower.FAR_CUTOFF
# rows of the (9, M) flow (StationFlow without converged)
FL_PHI, FL_A, FL_AP, FL_W, FL_CL, FL_CD, FL_CN, FL_CT, FL_F = range(9)
N_FLOW = 9


# ---------------------------------------------------------------- numpy's elementwise semantics
@jit
def np_max(a, b):
    """np.maximum of two floats (NaN if either is NaN)."""
    return a if a >= b or a != a else b


@jit
def np_min(a, b):
    """np.minimum of two floats (NaN if either is NaN)."""
    return a if a <= b or a != a else b


@jit
def pairwise_sum(x):
    """np.sum of a contiguous 1-D float array, in numpy's order (pairwise_sum in numpy's
    loops_utils: eight accumulators per block of 128, halves above that)."""
    n = len(x)
    if n < 8:
        res = 0.0
        for i in range(n):
            res += x[i]
        return res
    if n <= 128:
        r = np.empty(8)
        for j in range(8):
            r[j] = x[j]
        i = 8
        while i < n - n % 8:
            for j in range(8):
                r[j] += x[i + j]
            i += 8
        res = (r[0] + r[1] + (r[2] + r[3])) + (r[4] + r[5] + (r[6] + r[7]))
        while i < n:
            res += x[i]
            i += 1
        return res
    half = n // 2
    half -= half % 8
    return pairwise_sum(x[:half]) + pairwise_sum(x[half:])


# ---------------------------------------------------------------- polar (StationPolars)
@jit
def segment_index(alpha, ext_grid, inv_h, bucket_segment, bucket_next):
    """`StationPolars.segment_index` of one angle of attack (bucket table). The bucket index is
    clamped to the table (numpy would raise on an alpha outside +-3 pi; here memory stays safe)."""
    b = int((alpha - ext_grid[0]) * inv_h)
    b = min(max(b, 0), len(bucket_segment) - 1)
    j = bucket_segment[b]
    if alpha >= bucket_next[b]:
        j += 1
    return j


@jit
def segment_value(alpha, j, offset, ext_grid, polar):
    """cl, cd of station piece j at alpha (`StationPolars.segment_lookup` with the piece given)."""
    d = alpha - ext_grid[j]
    flat = j + offset
    return polar[PO_DCL, flat] * d + polar[PO_CL, flat], polar[PO_DCD, flat] * d + polar[PO_CD, flat]


# ---------------------------------------------------------------- 3. residual (StationKernel.residual)
@jit
def prandtl(abs_s, ntip, nhub, tip_loss, hub_loss, loss_scale):
    """`kernel.prandtl_loss` at one station."""
    F = 1.0
    n_loss = 0
    if tip_loss:
        F = math.acos(math.exp(ntip / abs_s))
        n_loss = 1
    if hub_loss:
        f = math.acos(math.exp(nhub / abs_s))
        F = f if n_loss == 0 else F * f
        n_loss += 1
    if n_loss > 0:
        F *= loss_scale
        if F < 1e-300:
            F = 1e-300
    return F


@jit
def buhl(F, k):
    """`kernel.buhl_induction` at one station."""
    two_fk = F * k * 2.0
    g1 = two_fk + F - 10.0 / 9.0
    g2 = two_fk - (4.0 / 3.0 - F) * F
    if g2 < 0.0:
        g2 = 0.0
    sq = math.sqrt(g2)
    den = g1 + sq
    a = (two_fk - 4.0 / 9.0) / den
    if abs(den) <= 1e-9:
        a = (g1 - sq) / (2 * F * k - (25.0 / 9.0 - 2 * F))
    return a


@jit
def station_terms(p, j, vx, vy, theta, sig4, sig4x, offset, ntip, nhub, ext_grid, polar,
                  tip_loss, hub_loss, loss_scale, momentum_limit):
    """R and the kernel terms (R, s, c, cl, cd, cn, ct, F, k, k' cos phi, 1 / (1 - a), Buhl's a)
    of one station at phi = p on polar piece j (`StationKernel.residual`)."""
    cl, cd = segment_value(p - theta, j, offset, ext_grid, polar)
    s = math.sin(p)
    c = math.cos(p)
    cn = cl * c + cd * s
    ct = cl * s - cd * c
    abs_s = abs(s)
    F = prandtl(abs_s, ntip, nhub, tip_loss, hub_loss, loss_scale)
    Fs = F * s
    k = cn / (Fs * abs_s) * sig4
    kp = ct / Fs * sig4x
    a_buhl = buhl(F, k)              # evaluated everywhere, as the numpy path does when any k is big
    if k > momentum_limit:
        one_m_a = 1.0 - a_buhl
        if one_m_a < 1e-300:
            one_m_a = 1e-300
        inv1ma = 1.0 / one_m_a
    else:
        inv1ma = 1.0 + k
    R = vy * s * inv1ma - vx * (c - kp)
    return R, s, c, cl, cd, cn, ct, F, k, kp, inv1ma, a_buhl


@jit
def _pick(x, i, j):
    """x[i, j] with a dimension of length 1 broadcast."""
    return x[i if x.shape[0] > 1 else 0, j if x.shape[1] > 1 else 0]


@jit
def residual_2d(phi, vx, vy, theta, sig4, sig4x, offset, ntip, nhub, segment, use_segment,
                ext_grid, inv_h, bucket_segment, bucket_next, polar, tip_loss, hub_loss, loss_scale,
                momentum_limit):
    """`StationKernel.residual` on a (rows, cols) grid; every argument is 2-D with each of its
    dimensions either the grid's or 1 (broadcast). Returns the terms stacked (12, rows, cols)
    (one array to hand back to Python, not twelve), the segment index and whether any k is
    above momentum_limit (the numpy path's a_buhl is None otherwise)."""
    rows, cols = phi.shape
    shapes = (vx.shape, vy.shape, theta.shape, sig4.shape, sig4x.shape, offset.shape, ntip.shape,
              nhub.shape, segment.shape)
    for shape in shapes:
        if (shape[0] != 1 and shape[0] != rows) or (shape[1] != 1 and shape[1] != cols):
            raise ValueError("an argument does not broadcast to phi's shape")
    terms = np.empty((N_TERMS, rows, cols))
    seg = np.empty((rows, cols), dtype=np.intp)
    any_big = False
    for i in range(rows):
        for j in range(cols):
            p = phi[i, j]
            th = _pick(theta, i, j)
            jj = _pick(segment, i, j) if use_segment else segment_index(p - th, ext_grid, inv_h, bucket_segment,
                                                                         bucket_next)
            t = station_terms(p, jj, _pick(vx, i, j), _pick(vy, i, j), th, _pick(sig4, i, j), _pick(sig4x, i, j),
                              _pick(offset, i, j), _pick(ntip, i, j), _pick(nhub, i, j), ext_grid, polar,
                              tip_loss, hub_loss, loss_scale, momentum_limit)
            for n in range(N_TERMS):
                terms[n, i, j] = t[n]
            any_big |= t[8] > momentum_limit
            seg[i, j] = jj
    return terms, seg, any_big


# ---------------------------------------------------------------- 2. inflow (StationKernel.inflow)
@jit
def station_inflow(wind, omega, pitch, v_struct, psi, station, rotor, quad):
    """Vx, Vy, theta and the signed sigma'/4 of k' of every station (`StationKernel.inflow`);
    wind (B, S) m/s, v_struct (B, E) m/s, psi (B,) rad."""
    B, S = wind.shape
    E = v_struct.shape[1]
    tau, beta = rotor[RO_TILT], rotor[RO_CONE]
    M = B * S
    vx, vy, theta, sig4x = np.empty(M), np.empty(M), np.empty(M), np.empty(M)
    e2s = quad[QU_ELEM_TO_STATION]
    for b in range(B):
        if tau == 0.0:
            gain, cross = rotor[RO_VX_GAIN], 0.0
        else:
            gain = math.cos(tau) * math.cos(beta) + math.sin(tau) * math.sin(beta) * math.cos(psi[b])
            cross = math.sin(psi[b])
        for s in range(S):
            m = b * S + s
            v_station = 0.0
            for e in range(E):
                v_station += v_struct[b, e] * e2s[s, e]
            U = wind[b, s]
            vx[m] = U * gain - v_station
            vy[m] = omega * station[ST_VY_R, m]
            if tau != 0.0:
                vy[m] += U * math.sin(tau) * cross
            theta[m] = station[ST_TWIST, m] + pitch
            sig4x[m] = -station[ST_SIG4X, m] if vx[m] < 0 else station[ST_SIG4X, m]
    return vx, vy, theta, sig4x


# ---------------------------------------------------------------- the warm solver (WarmBEM)
@jit
def first_quadrant(vx, vy, phi_eps):
    """`cold.first_quadrant` of one station: (lo, hi)."""
    if vx > 0:
        lo = phi_eps if vy > 0 else math.pi / 2
    else:
        lo = -math.pi / 2 if vy > 0 else -math.pi + phi_eps
    return lo, lo + (math.pi / 2 - phi_eps)


@jit
def piece_bounds(j, theta, q_lo, q_hi, ext_grid):
    """(lo, hi, half width) of phi in polar piece j and the quadrant (`WarmBEM._warm`)."""
    lo = np_max(ext_grid[j] + theta, q_lo)
    hi = np_min(ext_grid[j + 1] + theta, q_hi)
    return lo, hi, 0.5 * (hi - lo)


@jit
def predict(m, phi_prev, gains, has_gains, vx_prev, vy_prev, theta_prev, vx, vy, theta0):
    """`WarmBEM._predict` at station m, from the previous call's phi, gains, Vx, Vy, theta."""
    x = phi_prev[m]
    if has_gains:
        x += gains[0, m] * (vx - vx_prev[m])
        x += gains[1, m] * (vy - vy_prev[m])
        x += gains[2, m] * (theta0 - theta_prev[0])
        if not math.isfinite(x):
            x = phi_prev[m]
    return x


@jit
def stencil_solve(m, x, j, eta, lo, hi, half_width, q_lo, q_hi, cold, vx, vy, theta, sig4, sig4x, offset, ntip,
                  nhub, ext_grid, inv_h, bucket_segment, bucket_next, polar, rotor, tol, max_iter, terms):
    """The stencil iterations of one station (`WarmBEM._warm`'s loop, which runs every station
    until all are done; a station's sequence depends on its own inputs only, so it is run here
    station by station). Writes the terms at the last centre into terms[:, m]; returns
    (phi, piece, cold, slope, stencils the numpy loop needs for this station)."""
    tip_loss, hub_loss = rotor[RO_TIP_LOSS] != 0.0, rotor[RO_HUB_LOSS] != 0.0
    loss_scale, momentum_limit = rotor[RO_LOSS_SCALE], rotor[RO_MOMENTUM_LIMIT]
    needed = max_iter
    slope = 0.0
    done = cold
    for it in range(max_iter):
        fm = station_terms(x - eta, j, vx, vy, theta, sig4, sig4x, offset, ntip, nhub, ext_grid, polar,
                           tip_loss, hub_loss, loss_scale, momentum_limit)[0]
        t0 = station_terms(x, j, vx, vy, theta, sig4, sig4x, offset, ntip, nhub, ext_grid, polar,
                           tip_loss, hub_loss, loss_scale, momentum_limit)
        fp = station_terms(x + eta, j, vx, vy, theta, sig4, sig4x, offset, ntip, nhub, ext_grid, polar,
                           tip_loss, hub_loss, loss_scale, momentum_limit)[0]
        for n in range(N_TERMS):
            terms[n, m] = t0[n]
        slope = (fp - fm) / (2 * eta)
        f0 = t0[0]
        if done or (fm * fp <= 0 and eta <= tol):
            needed = it + 1
            break
        g1 = (fp - fm) * 0.5
        g2 = (fp + fm) * 0.5 - f0
        q = f0 / g1
        ratio = g2 / g1
        tau = q / (ratio * q - 1.0)
        if not math.isfinite(tau):       # handed to the cold search; the loop runs once more
            cold = done = True
            needed = min(it + 2, max_iter)
            continue
        t = tau * eta
        x_new = x + t
        error = ratio * ratio + 9.0 * eta * eta
        error *= abs(tau)
        error *= tau * tau + 1.0
        error *= eta
        eta_new = np_min(np_max(4.0 * error, tol), half_width)
        x_in = np_min(np_max(x_new, lo + eta_new), hi - eta_new)
        if x_in != x_new:
            # the estimate left the pinned piece (or the quadrant): take the piece it is in
            x_new = np_min(np_max(x_new, q_lo), q_hi)
            j = segment_index(x_new - theta, ext_grid, inv_h, bucket_segment, bucket_next)
            lo, hi, half_width = piece_bounds(j, theta, q_lo, q_hi, ext_grid)
            eta_new = np_min(np_max(eta_new, abs(t)), half_width)
            x_in = np_min(np_max(x_new, lo + eta_new), hi - eta_new)
        x, eta = x_in, eta_new
    else:
        cold = True
    return x, j, cold, slope, needed


@jit
def warm_solve(vx, vy, theta, sig4x, station, offset, phi_prev, ok_prev, gains, has_gains, vx_prev, vy_prev,
               theta_prev, ext_grid, inv_h, bucket_segment, bucket_next, polar, rotor, first_step, tol, max_iter):
    """The warm solver's predictor and stencil loop for every station (`WarmBEM._predict`,
    `WarmBEM._warm`). Returns phi, piece, cold mask, terms at the centres (12, M), slope dR/dphi there,
    and the number of stencil evaluations the numpy loop makes."""
    M = len(vx)
    phi = np.empty(M)
    segment = np.empty(M, dtype=np.intp)
    cold = np.empty(M, dtype=np.bool_)
    slope = np.empty(M)
    terms = np.empty((N_TERMS, M))
    zero_velocity, phi_eps = rotor[RO_ZERO_VELOCITY], rotor[RO_PHI_EPS]
    evaluations = 1
    for m in range(M):
        x = predict(m, phi_prev, gains, has_gains, vx_prev, vy_prev, theta_prev, vx[m], vy[m], theta[0])
        q_lo, q_hi = first_quadrant(vx[m], vy[m], phi_eps)
        x = np_min(np_max(x, q_lo), q_hi)
        j = segment_index(x - theta[m], ext_grid, inv_h, bucket_segment, bucket_next)
        lo, hi, half_width = piece_bounds(j, theta[m], q_lo, q_hi, ext_grid)
        eta = np_min(first_step, half_width)
        x = np_min(np_max(x, lo + eta), hi - eta)
        p = phi_prev[m]
        cold_m = not (ok_prev[m] and p >= q_lo and p <= q_hi and abs(vx[m]) >= zero_velocity
                      and abs(vy[m]) >= zero_velocity)
        phi[m], segment[m], cold[m], slope[m], needed = stencil_solve(
            m, x, j, eta, lo, hi, half_width, q_lo, q_hi, cold_m, vx[m], vy[m], theta[m],
            station[ST_SIG4, m], sig4x[m], offset[m], station[ST_NTIP, m], station[ST_NHUB, m],
            ext_grid, inv_h, bucket_segment, bucket_next, polar, rotor, tol, max_iter, terms)
        evaluations = max(evaluations, needed)
    return phi, segment, cold, terms, slope, evaluations


# ---------------------------------------------------------------- after the solve (WarmBEM._remember)
@jit
def predictor_gains(vx, vy, sig4, sig4x, offset, segment, terms, slope, polar):
    """dphi/dVx, dphi/dVy, dphi/dtheta (3, M) at the converged centres (`WarmBEM._remember`)."""
    M = len(vx)
    gains = np.empty((3, M))
    for m in range(M):
        flat = segment[m] + offset[m]
        dcl, dcd = polar[PO_DCL, flat], polar[PO_DCD, flat]
        s, c, F, kp, inv1ma = terms[1, m], terms[2, m], terms[7, m], terms[9, m], terms[10, m]
        Fs = F * s
        dk = sig4[m] * (c * dcl + s * dcd) / (Fs * abs(s))
        dkp = sig4x[m] * (s * dcl - c * dcd) / Fs
        r_theta = -(vy[m] * s * dk + vx[m] * dkp)
        inv_slope = -1.0 / slope[m]
        gains[0, m] = (kp - c) * inv_slope
        gains[1, m] = s * inv1ma * inv_slope
        gains[2, m] = r_theta * inv_slope
    return gains


# ---------------------------------------------------------------- 4. flow (stations_at_phi, stations_at_induction)
@jit
def flow_at_phi(vx, vy, theta, offset, phi, terms, ext_grid, inv_h, bucket_segment, bucket_next, polar, rotor):
    """`StationKernel.stations_at_phi` with every station bracketed and converged (the warm
    solve without a cold hand-off): flow (9, M) and converged (M,)."""
    M = len(vx)
    flow = np.empty((N_FLOW, M))
    converged = np.ones(M, dtype=np.bool_)
    momentum_limit, zero_velocity = rotor[RO_MOMENTUM_LIMIT], rotor[RO_ZERO_VELOCITY]
    for m in range(M):
        s, c, cl, cd, cn, ct = terms[1, m], terms[2, m], terms[3, m], terms[4, m], terms[5, m], terms[6, m]
        k, kp_cos, inv1ma, a_buhl = terms[8, m], terms[9, m], terms[10, m], terms[11, m]
        p = phi[m]
        a = a_buhl if k > momentum_limit else k / (1.0 + k)
        kp = kp_cos / c
        one_m_kp = 1.0 - kp
        ap = kp / one_m_kp
        w_ax = abs(vx[m] / inv1ma / s)
        w_tg = abs(vy[m] / one_m_kp / c)
        W = w_ax if abs(s) >= abs(c) else w_tg
        if not math.isfinite(W):
            W = w_ax if math.isfinite(w_ax) else w_tg
        bad = not (math.isfinite(W) and math.isfinite(a) and math.isfinite(ap))
        if bad and math.hypot(vx[m], vy[m]) >= zero_velocity:       # the no-induction flow
            p = math.atan2(vx[m], vy[m])
            alpha = p - theta[m]
            j = segment_index(alpha, ext_grid, inv_h, bucket_segment, bucket_next)
            cl, cd = segment_value(alpha, j, offset[m], ext_grid, polar)
            cn = cl * math.cos(p) + cd * math.sin(p)
            ct = cl * math.sin(p) - cd * math.cos(p)
            W = math.hypot(vx[m], vy[m])
            a = ap = 0.0
            converged[m] = False
        if not (math.isfinite(a) and math.isfinite(ap)):
            a = ap = 0.0
        row = (p, a, ap, W, cl, cd, cn, ct, terms[7, m])
        for n in range(N_FLOW):
            flow[n, m] = row[n]
    return flow, converged


@jit
def flow_at_induction(m, a, ap, vx, vy, theta, station, offset, ext_grid, inv_h, bucket_segment, bucket_next,
                      polar, rotor, flow):
    """`StationKernel.stations_at_induction` at station m: the velocity triangle at the given
    inductions, written into flow[:, m]."""
    ux = vx * (1.0 - a)
    uy = vy * (1.0 + ap)
    p = math.atan2(ux, uy)
    alpha = p - theta
    j = segment_index(alpha, ext_grid, inv_h, bucket_segment, bucket_next)
    cl, cd = segment_value(alpha, j, offset[m], ext_grid, polar)
    s, c = math.sin(p), math.cos(p)
    F = prandtl(abs(s), station[ST_NTIP, m], station[ST_NHUB, m], rotor[RO_TIP_LOSS] != 0.0,
                rotor[RO_HUB_LOSS] != 0.0, rotor[RO_LOSS_SCALE])
    row = (p, a, ap, math.hypot(ux, uy), cl, cd, cl * c + cd * s, cl * s - cd * c, F)
    for n in range(N_FLOW):
        flow[n, m] = row[n]


# ---------------------------------------------------------------- Oye's dynamic inflow (aero.dynamic_inflow)
@jit
def induction_factors(induced, b, s, vx, vy, rotor):
    """`OyeInflow.factors` at one station: (a, a', regular), a = a' = 0 where not regular."""
    regular = abs(vx) >= rotor[RO_V_MIN] and abs(vy) >= rotor[RO_V_MIN]
    a = -induced[0, b, s] / vx
    ap = induced[1, b, s] / vy
    regular = regular and a >= rotor[RO_A_MIN] and a <= rotor[RO_A_MAX] and ap >= rotor[RO_AP_MIN] \
        and ap <= rotor[RO_AP_MAX]
    if not regular:
        a = ap = 0.0
    return a, ap, regular


@jit
def time_constant(a_qs, vx, span, rotor):
    """`OyeInflow.time_constant`: Oye's tau1 (s) from the quasi-steady a (M,) and Vx (M,)."""
    M = len(vx)
    S = span.shape[1]
    weighted = np.empty(M)
    for m in range(M):
        a = a_qs[m] if math.isfinite(a_qs[m]) else 0.0
        weighted[m] = a * span[SP_OYE_WEIGHT, m % S]
    a_disk = pairwise_sum(weighted)
    if rotor[RO_A_DISK_MAX] < a_disk:
        a_disk = rotor[RO_A_DISK_MAX]
    u_disk = pairwise_sum(vx) / M
    if rotor[RO_U_DISK_MIN] > u_disk:
        u_disk = rotor[RO_U_DISK_MIN]
    tau1 = 1.1 * rotor[RO_OYE_RADIUS] / ((1.0 - 1.3 * a_disk) * u_disk)
    return rotor[RO_TAU1_MAX] if rotor[RO_TAU1_MAX] < tau1 else tau1


@jit
def oye_step(reduced, induced, qs, vx, vy, span, rotor, h):
    """`OyeInflow.quasi_steady`, `time_constant`, `step`, `factors` and `reset` of one step of
    `UnsteadyBEM.step`: the new states (2, B, S) each, from the quasi-steady flow qs."""
    _, B, S = reduced.shape
    k = rotor[RO_OYE_K]
    tau1 = time_constant(qs[FL_A], vx, span, rotor)
    c1 = math.exp(-h / tau1)
    new_reduced, new_induced = np.empty_like(reduced), np.empty_like(induced)
    w_qs = np.empty(2)
    for b in range(B):
        for s in range(S):
            m = b * S + s
            w_qs[0] = -qs[FL_A, m] * vx[m]
            w_qs[1] = qs[FL_AP, m] * vy[m]
            c2 = math.exp(-h / (span[SP_TAU2_RATIO, s] * tau1))
            for n in range(2):
                w = w_qs[n] if math.isfinite(w_qs[n]) else 0.0
                target_red = (1.0 - k) * w
                d = reduced[n, b, s] - target_red
                new_reduced[n, b, s] = target_red + d * c1
                new_induced[n, b, s] = w + (induced[n, b, s] - w) * c2 + d * (span[SP_OYE_GAIN, s] * (c1 - c2))
                w_qs[n] = w
            if not induction_factors(new_induced, b, s, vx[m], vy[m], rotor)[2]:
                for n in range(2):
                    new_reduced[n, b, s] = (1.0 - k) * w_qs[n]
                    new_induced[n, b, s] = w_qs[n]
    return new_reduced, new_induced


@jit
def static_flow(induced, qs, qs_converged, vx, vy, theta, station, offset, ext_grid, inv_h, bucket_segment,
                bucket_next, polar, rotor):
    """`UnsteadyBEM._static_flow`: the flow at the filtered inductions, the quasi-steady flow
    where they do not hold; (flow (9, M), converged (M,), number of such stations)."""
    _, B, S = induced.shape
    flow = np.empty_like(qs)
    converged = np.ones(B * S, dtype=np.bool_)
    irregular = 0
    for b in range(B):
        for s in range(S):
            m = b * S + s
            a, ap, regular = induction_factors(induced, b, s, vx[m], vy[m], rotor)
            flow_at_induction(m, a, ap, vx[m], vy[m], theta[m], station, offset, ext_grid, inv_h, bucket_segment,
                              bucket_next, polar, rotor, flow)
            if not regular:
                irregular += 1
                flow[:, m] = qs[:, m]
                converged[m] = qs_converged[m]
    return flow, converged, irregular


# ---------------------------------------------------------------- 5. loads (StationKernel.rotor_result)
@jit
def wrap_angle(x):
    """np.mod(x + pi, 2 pi) - pi: x wrapped to [-pi, pi)."""
    return np.mod(x + math.pi, 2 * math.pi) - math.pi


@jit
def rotor_loads(flow, converged, theta, wind, wind_is_field, omega, v_struct, rho, station, span, quad, rotor,
                out, elements, scalars):
    """`StationKernel.rotor_result`: fn, ft (1/2 rho W^2 c (cn, ct)) and the flow into
    out (11, M), the element loads and v_rel into elements (4, B, E), torque, thrust, disc
    wind, power, cp, ct, cq and tsr into scalars."""
    B, S = wind.shape
    E = v_struct.shape[1]
    half_rho = 0.5 * rho
    for m in range(B * S):
        q = flow[FL_W, m] * flow[FL_W, m] * station[ST_CHORD, m] * half_rho
        row = (flow[FL_PHI, m], flow[FL_A, m], flow[FL_AP, m], flow[FL_W, m], flow[FL_CL, m], flow[FL_CD, m],
               flow[FL_F, m], wrap_angle(flow[FL_PHI, m] - theta[m]), q * flow[FL_CN, m], q * flow[FL_CT, m],
               1.0 if converged[m] else 0.0)
        for n in range(N_OUT):
            out[n, m] = row[n]
    force, inplane, torque, v_rel = elements[0], elements[1], elements[2], elements[3]
    w_elem_t, w_torque, s2e_t = quad[QU_W_ELEM_T], quad[QU_W_TORQUE], quad[QU_STATION_TO_ELEM_T]
    U = wind[0, 0]
    for b in range(B):
        for e in range(E):
            f = fi = tq = mean = 0.0
            for s in range(S):
                m = b * S + s
                f += out[OUT_FN, m] * w_elem_t[s, e]
                fi += out[OUT_FT, m] * w_elem_t[s, e]
                tq += out[OUT_FT, m] * w_torque[s, e]
                mean += wind[b, s] * s2e_t[s, e]
            force[b, e], inplane[b, e], torque[b, e] = f, fi, tq
            v_rel[b, e] = (mean if wind_is_field else U) * rotor[RO_VX_GAIN] - v_struct[b, e]
    if wind_is_field:
        weighted = np.empty(B * S)
        for m in range(B * S):
            weighted[m] = wind[m // S, m % S] * span[SP_DISC_WEIGHT, m % S]
        U = pairwise_sum(weighted)
    shaft_torque = pairwise_sum(torque.ravel())
    thrust = pairwise_sum(force.ravel()) * math.cos(rotor[RO_CONE])
    power = shaft_torque * omega
    qdisc = 0.5 * rho * U * U * rotor[RO_AREA]
    cp = ctr = cq = tsr = 0.0
    if U > 0:
        cp = power / (qdisc * U)
        ctr = thrust / qdisc
        cq = shaft_torque / (qdisc * rotor[RO_R_DISK])
        tsr = omega * rotor[RO_R_DISK] / U
    for n, value in enumerate((shaft_torque, thrust, U, power, cp, ctr, cq, tsr)):
        scalars[SC_TORQUE + n] = value


# ---------------------------------------------------------------- one step of UnsteadyBEM (Oye, static polars)
@jit
def aero_step(wind, wind_is_field, omega, pitch, v_struct, psi, rho, h,
              phi_prev, ok_prev, gains_prev, has_gains, vx_prev, vy_prev, theta_prev,
              reduced, induced, station, offset, rotor, span, quad,
              ext_grid, inv_h, bucket_segment, bucket_next, polar, first_step, tol, max_iter):
    """One `UnsteadyBEM.step` with Oye's dynamic inflow (module docstring). Returns
    (scalars, out (11, B, S), elements (4, B, E), inflow (4, M): Vx, Vy, theta, signed sigma'/4,
    phi, piece, cold mask, gains (3, M), new reduced and induced states); with status COLD
    only scalars' status and evaluations, inflow, phi and the cold mask are set."""
    B, S = wind.shape
    M = B * S
    scalars = np.zeros(N_SCALARS)
    out = np.empty((N_OUT, B, S))
    elements = np.empty((4, B, v_struct.shape[1]))
    inflow = np.empty((4, M))
    inflow[0], inflow[1], inflow[2], inflow[3] = station_inflow(wind, omega, pitch, v_struct, psi, station, rotor,
                                                                quad)
    vx, vy, theta, sig4x = inflow[0], inflow[1], inflow[2], inflow[3]
    phi, segment, cold, terms, slope, evaluations = warm_solve(
        vx, vy, theta, sig4x, station, offset, phi_prev, ok_prev, gains_prev, has_gains, vx_prev, vy_prev, theta_prev,
        ext_grid, inv_h, bucket_segment, bucket_next, polar, rotor, first_step, tol, max_iter)
    scalars[SC_EVALUATIONS] = evaluations
    if cold.any():
        scalars[SC_STATUS] = STATUS_COLD
        return scalars, out, elements, inflow, phi, segment, cold, gains_prev, reduced, induced
    gains = predictor_gains(vx, vy, station[ST_SIG4], sig4x, offset, segment, terms, slope, polar)
    qs, qs_converged = flow_at_phi(vx, vy, theta, offset, phi, terms, ext_grid, inv_h, bucket_segment,
                                   bucket_next, polar, rotor)
    new_reduced, new_induced = oye_step(reduced, induced, qs, vx, vy, span, rotor, h)
    flow, converged, irregular = static_flow(new_induced, qs, qs_converged, vx, vy, theta, station, offset,
                                             ext_grid, inv_h, bucket_segment, bucket_next, polar, rotor)
    scalars[SC_IRREGULAR] = irregular
    rotor_loads(flow, converged, theta, wind, wind_is_field, omega, v_struct, rho, station, span, quad, rotor,
                out.reshape((N_OUT, M)), elements, scalars)
    return scalars, out, elements, inflow, phi, segment, cold, gains, new_reduced, new_induced


# ---------------------------------------------------------------- the wind at the stations (aero.inflow)
@jit
def tower_flow_x(offset, radius, u):
    """The along-x part of `wind.tower._vertical_tower_flow` at one point: offset (3,) from the
    tower axis, the tower radius there, the undisturbed wind (u, 0, 0)."""
    w = math.hypot(u, 0.0)
    ex = u / (w if w > 0.0 else 1.0)
    ey = 0.0 / (w if w > 0.0 else 1.0)
    z_bar = offset[2] / radius
    taper = math.cos(0.5 * math.pi * min(abs(z_bar), 1.0))
    scale = radius * (taper if taper > 0.0 else 1.0)
    x_bar = (offset[0] * ex + offset[1] * ey) / scale
    y_bar = (offset[1] * ex - offset[0] * ey) / scale
    r2 = x_bar * x_bar + y_bar * y_bar
    clearance = math.sqrt(offset[0] ** 2 + offset[1] ** 2 + offset[2] ** 2) - radius
    active = (w > 0.0 and abs(z_bar) < 1.0 and clearance > 2.0 * TOWER_NEAR * radius
              and clearance <= 2.0 * TOWER_FAR * radius and r2 > 0.0)
    if not active:
        return 0.0 * ex - 0.0 * ey
    r4 = r2 ** 2
    u_d = (y_bar * y_bar - x_bar * x_bar) / r4 * w
    v_lat = -2.0 * x_bar * y_bar / r4 * w
    return u_d * ex - v_lat * ey


@jit
def station_wind(rotor_angle, wind_speed, shear_exponent, frame, r_cos, r_sin, azimuth_offsets, has_tower,
                 heights, diameters):
    """`StationInflow.wind` without a full field: the power-law shear and the tower's potential
    flow at every station (B, S); frame (4, 3): the hub and e_s, e_up, e_y."""
    B, S = len(azimuth_offsets), len(r_cos)
    hub, e_s, e_up, e_y = frame[0], frame[1], frame[2], frame[3]
    top = heights[len(heights) - 1]
    u = np.empty((B, S))
    p = np.empty(3)
    offset = np.empty(3)
    for b in range(B):
        psi = rotor_angle + azimuth_offsets[b]
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        for s in range(S):
            for i in range(3):
                e_r = cos_psi * e_up[i] - sin_psi * e_y[i]
                p[i] = hub[i] + r_cos[s] * e_r - r_sin[s] * e_s[i]
            z = max(p[2], 0.0)
            value = wind_speed * (z / hub[2]) ** shear_exponent
            if has_tower:
                along = min(max(p[2] * top / top ** 2, 0.0), 1.0)    # tower_offsets: projection on the axis
                offset[0], offset[1], offset[2] = p[0], p[1], p[2] - along * top
                diameter = np.interp(min(max(p[2], heights[0]), top), heights, diameters)
                value = value + tower_flow_x(offset, 0.5 * diameter, value)
            u[b, s] = max(value, 0.0)
    return u
