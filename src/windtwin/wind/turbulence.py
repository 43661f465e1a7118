"""Longitudinal turbulence at the hub point from the Kaimal spectrum (IEC NTM and ETM).

Spectrum: IEC 61400-1 ed. 3 Annex B (ed. 4: Annex C), the Kaimal model, longitudinal component,
one-sided in frequency f (Hz):

    S_1(f) = 4 sigma_1^2 (L_1 / V_hub) / (1 + 6 f L_1 / V_hub)^(5/3),   L_1 = 8.1 Lambda_1.

Synthesis (the spectral-representation method used by TurbSim, Jonkman 2009,
NREL/TP-500-46198 sec. 4): on the record of N samples at step dt (length T = N dt), the
component at f_k = k / T, k = 1 .. N/2 - 1, is a cosine of amplitude a_k = sqrt(2 S_1(f_k) / T)
and a random phase drawn from numpy's Generator(PCG64(seed)); an inverse real FFT gives the
record. The record is periodic over T, and its variance is exactly sum(S_1(f_k) / T), a little
below sigma_1^2 because the band below 1/(2T) and above the Nyquist frequency is not
represented (about 2 % of the variance for a one-hour record at 10 m/s; `expected_std` gives
the exact figure). With `random_amplitudes` the amplitudes are Rayleigh distributed
(complex Gaussian coefficients) instead, and with `scale_to_sigma` the fluctuation is
rescaled to the target standard deviation (like TurbSim's ScaleIEC option).

Between samples the record is linearly interpolated; time wraps around the record length
(the record is periodic), so any t, negative or beyond T, has a speed. A record is at most
MAX_SAMPLES long (windtwin.bounds `record_samples`, 58 h at 0.05 s): a longer duration asked
for by a run (one record covers the run) repeats it, so memory stays bounded however long it is.
"""

from __future__ import annotations

import math

import numpy as np

from windtwin.bounds import bound
from windtwin.errors import InputError
from windtwin.wind.base import WindInput, require_finite
from windtwin.wind.iec import IECSite

MAX_SAMPLES = int(bound("record_samples").hi)  # the record's memory bound (windtwin.bounds)


def kaimal_psd(f: np.ndarray, sigma: float, length_scale: float, mean_speed: float) -> np.ndarray:
    """One-sided Kaimal spectrum S(f) (m^2/s^2/Hz), IEC 61400-1 ed. 3 Annex B.

    length_scale is the integral scale L_k (L_1 = 8.1 Lambda_1 for the longitudinal part).
    """
    f = np.asarray(f, dtype=float)
    x = length_scale / mean_speed
    return 4.0 * sigma**2 * x / (1.0 + 6.0 * f * x) ** (5.0 / 3.0)


class KaimalTurbulence(WindInput):
    """V(t) = V_hub + u(t), u a periodic Kaimal-spectrum record (see the module docstring)."""

    def __init__(self, mean_speed: float, sigma: float, length_scale: float, *,
                 seed: int = 0, duration: float = 600.0, dt: float = 0.05,
                 random_amplitudes: bool = False, scale_to_sigma: bool = False,
                 label: str = "kaimal"):
        self.mean_speed = require_finite("speed", mean_speed, positive=True)
        self.sigma = require_finite("sigma", sigma, nonnegative=True)
        self.length_scale = require_finite("length_scale", length_scale, positive=True)
        self.duration = require_finite("duration", duration, positive=True)
        self.dt = require_finite("dt", dt, positive=True)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError("seed", seed, "an integer >= 0")
        self.seed = int(seed)
        self.random_amplitudes = bool(random_amplitudes)
        self.scale_to_sigma = bool(scale_to_sigma)
        self.label = label
        n = int(round(self.duration / self.dt))
        if n < 4:
            raise InputError("duration", duration, f"at least 4 steps of dt = {self.dt:g} s")
        n = min(n + n % 2, MAX_SAMPLES)  # a longer run repeats the (periodic) record
        self.n_samples = n
        self.period = n * self.dt
        self.fluctuation = self._synthesize()
        self.times = np.arange(n) * self.dt

    def _synthesize(self) -> np.ndarray:
        n = self.n_samples
        k = np.arange(n // 2 + 1)
        f = k / self.period
        psd = kaimal_psd(f, self.sigma, self.length_scale, self.mean_speed)
        variance = psd / self.period          # S(f_k) df, df = 1/T
        variance[0] = 0.0                     # the mean is V_hub
        variance[-1] = 0.0                    # no Nyquist component (it would be real only)
        self.component_variance = variance
        rng = np.random.Generator(np.random.PCG64(self.seed))
        phases = rng.uniform(0.0, 2.0 * np.pi, size=k.size)
        amplitude = np.sqrt(2.0 * variance)
        if self.random_amplitudes:
            # |X| Rayleigh with E[a^2] = 2 S df: a = sqrt(S df (g1^2 + g2^2)).
            gauss = rng.standard_normal(size=(2, k.size))
            amplitude = np.sqrt(variance * (gauss[0] ** 2 + gauss[1] ** 2))
        coefficients = 0.5 * n * amplitude * np.exp(1j * phases)
        u = np.fft.irfft(coefficients, n=n)
        if self.scale_to_sigma and self.sigma > 0.0:
            std = float(np.std(u))
            if std > 0.0:
                u *= self.sigma / std
        return u

    @property
    def expected_std(self) -> float:
        """Standard deviation the discrete spectrum carries, sqrt(sum S(f_k) df) (m/s)."""
        if self.scale_to_sigma:
            return self.sigma
        return float(np.sqrt(np.sum(self.component_variance)))

    def speeds(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        position = np.mod(t, self.period) / self.dt
        index = np.floor(position).astype(np.int64) % self.n_samples
        weight = position - np.floor(position)
        following = (index + 1) % self.n_samples
        u = (1.0 - weight) * self.fluctuation[index] + weight * self.fluctuation[following]
        return self.mean_speed + u

    def speed(self, t: float) -> float:
        """`speeds` at one time in Python floats (the wind unit asks once a step): the same
        operations, so the same bits, without numpy's cost per call on one number."""
        position = (float(t) % self.period) / self.dt
        start = math.floor(position)
        index = start % self.n_samples
        weight = position - start
        fluctuation = self.fluctuation
        u = (1.0 - weight) * float(fluctuation[index]) + weight * float(fluctuation[(index + 1) % self.n_samples])
        return self.mean_speed + u

    def profile_speeds(self, t: np.ndarray) -> np.ndarray:
        """V_hub: the fluctuation is added to the mean profile (as TurbSim's IEC models)."""
        return np.full(np.shape(t), self.mean_speed, dtype=float)

    def describe(self) -> dict[str, object]:
        return {"type": self.label, "speed": self.mean_speed, "sigma": self.sigma,
                "length_scale": self.length_scale, "seed": self.seed,
                "duration": self.period, "dt": self.dt,
                "random_amplitudes": self.random_amplitudes,
                "scale_to_sigma": self.scale_to_sigma}


def normal_turbulence(site: IECSite, v_hub: float, **options) -> KaimalTurbulence:
    """NTM at the hub point: sigma_1 = I_ref (0.75 V_hub + 5.6), L_1 = 8.1 Lambda_1
    (IEC 61400-1 ed. 3 6.3.1.3 eq. (11), Annex B)."""
    v_hub = require_finite("speed", v_hub, positive=True)
    return KaimalTurbulence(v_hub, site.sigma_ntm(v_hub), 8.1 * site.turbulence_scale,
                            label="ntm", **options)


def extreme_turbulence(site: IECSite, v_hub: float, **options) -> KaimalTurbulence:
    """ETM at the hub point: sigma_1 of ed. 3 6.3.2.3 eq. (19), L_1 = 8.1 Lambda_1."""
    v_hub = require_finite("speed", v_hub, positive=True)
    return KaimalTurbulence(v_hub, site.sigma_etm(v_hub), 8.1 * site.turbulence_scale,
                            label="etm", **options)
