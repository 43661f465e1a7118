"""Oye's dynamic inflow, as AeroDyn's DBEMT: the induced velocities of every blade station as states.

The quasi-steady BEM solve gives, at each station, the induction the wake would have if it had
had time to settle. Oye's model lets the induced velocity follow it through two first-order
stages (Snel & Schepers 1995, "Joint investigation of dynamic inflow effects and
implementation of an engineering method", ECN-C--94-107, ch. 5; Hansen, "Aerodynamics of
Wind Turbines", 3rd ed. 2015, ch. 9; AeroDyn's DBEMT, OpenFAST documentation "AeroDyn
Theory", section "Dynamic BEM Theory"):

    W_int + tau1 dW_int/dt = W_qs + k tau1 dW_qs/dt,        W + tau2 dW/dt = W_int,   k = 0.6,

for the vector W = (-a Vx, a' Vy) of axial and tangential induced velocities (AeroDyn's
vind = (-a Vx, a' Vy), BEMT.f90 SetInputs_For_DBEMT). The time constants are Oye's:

    tau1 = 1.1 / (1 - 1.3 min(a_disk, 0.5)) R / U_disk,   tau2 = (0.39 - 0.26 (r / R)^2) tau1,

with, as AeroDyn's DBEMT_Mod 2 ("time-dependent tau1") takes them: R the largest radius of
the disc (the coned tip, R_tip cos(cone)), r / R the station's share of it (r / R_tip);
U_disk the disc-averaged normal velocity (here the mean of Vx over all stations, structural
velocity included; at least 0.1 m/s); a_disk the quasi-steady axial induction averaged with
AeroDyn's weights (a triweight kernel (1 - u^2)^3, u = (r / R - 0.7) / 0.1, normalised per
blade: the induction around 70 % span); tau1 at most 100 s (DBEMT.f90 ComputeTau1).

States (AeroDyn's DBEMT_Mod 3 form, Branlard et al. 2022, "Dynamic inflow and unsteady
aerodynamics models for modal and stability analyses in OpenFAST", J. Phys. Conf. Ser. 2265
032044, eq. 7): the reduced induction W_red = W_int - k W_qs, which is continuous when W_qs
jumps, and W:

    dW_red/dt = ((1 - k) W_qs - W_red) / tau1,      dW/dt = (W_red + k W_qs - W) / tau2.

`step` advances them over h with W_qs and the time constants held (zero-order hold, FMI's
doStep), by the exact solution of this linear system (D = W_red - (1 - k) W_qs):

    W_red(h) = (1 - k) W_qs + D e^(-h/tau1),
    W(h) = W_qs + (W - W_qs) e^(-h/tau2) + D tau1 (e^(-h/tau1) - e^(-h/tau2)) / (tau1 - tau2)

(tau2 / tau1 = 0.39 - 0.26 (r/R)^2 lies in [0.13, 0.39], so tau1 != tau2). AeroDyn's discrete
form (DBEMT_Mod 1, 2; DBEMT.f90 DBEMT_UpdateStates, after Damiani & Jonkman, "DBEMT Theory
Rev. 3", unpublished) is the exact solution for W_qs linear over the step instead; the two
agree to O(h / tau) and AeroDyn documents its discrete and continuous forms as giving the same
results. A jump of W_qs moves W_int by k times the jump at once, as Oye's derivative term
does. The start is the steady state W = W_qs, W_red = (1 - k) W_qs (DBEMT_InitStates).

AeroDyn v5.0.0 as released steps the filter with the wind frozen over each step (AeroDyn.f90
AD_UpdateStates passes the same inflow to both of BEMT's input times; OpenFAST issue #3447,
"AD_UpdateStates discards the wind it computes", open in 2026): its derivative term sees the
change of W_qs that the structure's motion makes within a step, never the change the wind
makes between steps, which reaches W_int only through the first lag. `hold_wind` reproduces
that (the value `oye_aerodyn5` of `aero.dynamic_inflow`, `windtwin.aero.unsteady`): before a
step whose wind differs from the previous step's, W_red takes back k times the part of the
jump of W_qs the wind made, so that W_int does not move with it. A wind step 8 -> 10 m/s on
the NREL 5-MW shows the size of it: OpenFAST v5.0.0's rotor speed overshoots 11.6 %, the same
OpenFAST with the one-line fix 4.95 %, the twin's `oye` 5.1 % (docs/aero.md).

The loads are then computed at the filtered inductions a = -W_x / Vx, a' = W_y / Vy
(`StationKernel.stations_at_induction`). Limit: where Vx or Vy ~ 0 (no wind; a parked rotor)
the factor is unbounded (0 x inf, docs/aero.md), and where the filtered factors leave
AeroDyn's bounds (-1 <= a <= 1.5, -1 <= a' <= 1, BEMTUncoupled.f90 limitInductionFactors) they
no longer describe the local flow: such a station takes the quasi-steady result and its
states are reset to the quasi-steady steady state (`regular` is False there).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from windtwin.aero.rotor import RotorStations

OYE_K = 0.6                  # Oye's coupling constant k (AeroDyn p%k_0ye)
TAU1_MAX = 100.0             # s, AeroDyn's cap on tau1
A_DISK_MAX = 0.5             # a_disk in Oye's tau1 is at most 0.5 (AeroDyn max_AxInd)
U_DISK_MIN = 0.1             # m/s, AeroDyn min_Un
SPAN_PEAK, SPAN_HALF_WIDTH = 0.7, 0.1   # AeroDyn's a_disk kernel: centre and half width in r / R
V_MIN = 1e-2                 # m/s: |Vx| or |Vy| below this is ~0 for the induction factors
A_BOUNDS = (-1.0, 1.5)       # AeroDyn BEMT_MinInduction(1), BEMT_MaxInduction(1)
AP_BOUNDS = (-1.0, 1.0)      # AeroDyn BEMT_MinInduction(2), BEMT_MaxInduction(2)


class InflowState(NamedTuple):
    """Oye's states of every station, each (2, n_blades, n_stations): [axial, tangential], m/s."""

    reduced: np.ndarray      # W_red = W_int - k W_qs
    induced: np.ndarray      # W, the dynamic induced velocity

    def vector(self) -> np.ndarray:
        return np.concatenate([self.reduced.ravel(), self.induced.ravel()])


class OyeInflow:
    """Oye's dynamic inflow for the stations of one rotor (module docstring)."""

    def __init__(self, rotor: RotorStations, k: float = OYE_K):
        self.shape = (rotor.n_blades, rotor.n_stations)
        self.k = float(k)
        self.radius = float(rotor.r_disk)
        span = rotor.r / rotor.r_tip
        self.tau2_ratio = 0.39 - 0.26 * span ** 2                                  # (S,)
        self._gain = 1.0 / (1.0 - self.tau2_ratio)                                  # tau1 / (tau1 - tau2)
        u = np.clip((span - SPAN_PEAK) / SPAN_HALF_WIDTH, -1.0, 1.0)
        w = (1.0 - u ** 2) ** 3
        self.disc_weights = w / (w.sum() * rotor.n_blades) if w.sum() > 0 else np.full_like(w, 1.0 / w.size)
        self.n_states = 4 * rotor.n_blades * rotor.n_stations

    # -- inputs -----------------------------------------------------------------------------
    def quasi_steady(self, vx: np.ndarray, vy: np.ndarray, a: np.ndarray, ap: np.ndarray) -> np.ndarray:
        """W_qs = (-a Vx, a' Vy), (2, n_blades, n_stations), from flat Vx, Vy and (B, S) a, a';
        0 where a product is not finite (a factor without bound at Vx or Vy = 0)."""
        w = np.stack([-a * vx.reshape(self.shape), ap * vy.reshape(self.shape)])
        return np.where(np.isfinite(w), w, 0.0)

    def time_constant(self, a_qs: np.ndarray, vx: np.ndarray) -> float:
        """Oye's tau1 (s) from the quasi-steady axial induction (B, S) and the stations' Vx."""
        a_disk = min(float(np.sum(np.where(np.isfinite(a_qs), a_qs, 0.0) * self.disc_weights)), A_DISK_MAX)
        u_disk = max(float(np.mean(vx)), U_DISK_MIN)
        return min(1.1 * self.radius / ((1.0 - 1.3 * a_disk) * u_disk), TAU1_MAX)

    # -- states ------------------------------------------------------------------------------
    def steady(self, w_qs: np.ndarray) -> InflowState:
        """The states at rest with W_qs held: W = W_qs, W_red = (1 - k) W_qs."""
        return InflowState((1.0 - self.k) * w_qs, w_qs.copy())

    def from_vector(self, x: np.ndarray) -> InflowState:
        half = self.n_states // 2
        shape = (2,) + self.shape
        return InflowState(np.asarray(x[:half], float).reshape(shape), np.asarray(x[half:], float).reshape(shape))

    def step(self, state: InflowState, w_qs: np.ndarray, tau1: float, h: float) -> InflowState:
        """The states after h seconds with W_qs and tau1 held (module docstring: the exact
        solution of the linear system)."""
        tau2 = self.tau2_ratio * tau1
        c1 = np.exp(-h / tau1)
        c2 = np.exp(-h / tau2)
        target_red = (1.0 - self.k) * w_qs
        d = state.reduced - target_red
        reduced = target_red + d * c1
        induced = w_qs + (state.induced - w_qs) * c2 + d * (self._gain * (c1 - c2))
        return InflowState(reduced, induced)

    def hold_wind(self, state: InflowState, wind_jump: np.ndarray) -> InflowState:
        """The states with the part of the jump of W_qs that the wind made (wind_jump, as
        `quasi_steady` gives it) kept out of Oye's derivative term: W_int = W_red + k W_qs does
        not move with it (AeroDyn v5.0.0's frozen wind, module docstring)."""
        return InflowState(state.reduced - self.k * wind_jump, state.induced)

    def derivatives(self, state: InflowState, w_qs: np.ndarray, tau1: float) -> InflowState:
        """dW_red/dt, dW/dt at W_qs and tau1 (the continuous form, module docstring)."""
        tau2 = self.tau2_ratio * tau1
        d_reduced = ((1.0 - self.k) * w_qs - state.reduced) / tau1
        d_induced = (state.reduced + self.k * w_qs - state.induced) / tau2
        return InflowState(d_reduced, d_induced)

    def reset(self, state: InflowState, w_qs: np.ndarray, irregular: np.ndarray) -> InflowState:
        """The states with the stations `irregular` ((B, S) bool) at the steady state of W_qs."""
        if not irregular.any():
            return state
        rest = self.steady(w_qs)
        return InflowState(np.where(irregular, rest.reduced, state.reduced),
                           np.where(irregular, rest.induced, state.induced))

    # -- outputs -----------------------------------------------------------------------------
    def factors(self, state: InflowState, vx: np.ndarray, vy: np.ndarray):
        """(a, a', regular): the induction factors of the dynamic induced velocity,
        a = -W_x / Vx, a' = W_y / Vy, each (B, S), and where they hold (module docstring);
        a = a' = 0 where they do not (the caller takes the quasi-steady flow there)."""
        vx = vx.reshape(self.shape)
        vy = vy.reshape(self.shape)
        regular = (np.abs(vx) >= V_MIN) & (np.abs(vy) >= V_MIN)
        with np.errstate(divide="ignore", invalid="ignore"):
            a = -state.induced[0] / vx
            ap = state.induced[1] / vy
        regular &= (a >= A_BOUNDS[0]) & (a <= A_BOUNDS[1]) & (ap >= AP_BOUNDS[0]) & (ap <= AP_BOUNDS[1])
        if not regular.all():
            a = np.where(regular, a, 0.0)
            ap = np.where(regular, ap, 0.0)
        return a, ap, regular
