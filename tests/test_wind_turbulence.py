"""Kaimal turbulence (NTM, ETM): reproducibility, standard deviation and spectrum.

The spectrum is checked with scipy's Welch estimate against the Kaimal formula of IEC 61400-1
(ed. 3 Annex B), and the standard deviation against the closed-form integral of that spectrum
over the band the record can carry.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from windtwin.wind import IECSite, KaimalTurbulence, from_config, kaimal_psd

HUB, DIAMETER = 90.0, 126.0


def ntm(**extra):
    return from_config({"type": "ntm", "speed": 10.0, **extra}, HUB, DIAMETER)


def test_same_seed_same_record_other_seed_other_record():
    a, b, c = ntm(seed=7), ntm(seed=7), ntm(seed=8)
    np.testing.assert_array_equal(a.fluctuation, b.fluctuation)
    assert np.max(np.abs(a.fluctuation - c.fluctuation)) > 0.5
    assert abs(np.corrcoef(a.fluctuation, c.fluctuation)[0, 1]) < 0.2


def test_record_is_periodic_and_interpolated():
    wind = ntm(seed=1, duration=120.0, dt=0.1)
    t = np.array([0.0, 3.3, 57.25, 119.95])
    np.testing.assert_allclose(wind.speeds(t + wind.period), wind.speeds(t), atol=1e-12)
    np.testing.assert_allclose(wind.speeds(t - 3 * wind.period), wind.speeds(t), atol=1e-12)
    np.testing.assert_allclose(wind.speed(0.3), 10.0 + wind.fluctuation[3], atol=1e-12)
    midway = 0.5 * (wind.fluctuation[3] + wind.fluctuation[4])
    assert wind.speed(0.35) == pytest.approx(10.0 + midway)
    assert abs(np.mean(wind.fluctuation)) < 1e-12


def test_one_time_gives_the_bits_of_the_array_path():
    """`speed(t)` (Python floats, the wind unit's call) is `speeds` to the last bit, on the
    samples, between them, across the wrap and before zero."""
    wind = ntm(seed=3, duration=60.0, dt=0.05)
    t = np.concatenate([np.arange(0.0, 130.0, 0.01), [-0.01, -59.999, 59.99, 60.0, 60.025, 1e6 + 0.013]])
    assert [wind.speed(x) for x in t] == list(wind.speeds(t))


def test_std_matches_spectrum_integral_and_target_over_an_hour():
    wind = ntm(seed=3, duration=3600.0)
    sigma = IECSite.from_class("I", "B", hub_height=HUB, rotor_diameter=DIAMETER).sigma_ntm(10.0)
    assert wind.sigma == pytest.approx(sigma)
    std = float(np.std(wind.fluctuation))
    # fixed amplitudes, random phases: the variance is the discrete sum exactly (Parseval)
    assert std == pytest.approx(wind.expected_std, rel=1e-9)
    # the closed form of the Kaimal integral from f_lo = df/2 to f_hi = f_Nyquist - df/2:
    # sigma^2 [(1 + 6 f_lo L/V)^(-2/3) - (1 + 6 f_hi L/V)^(-2/3)]
    x = wind.length_scale / wind.mean_speed
    df = 1.0 / wind.period
    f_lo, f_hi = 0.5 * df, 0.5 / wind.dt - 0.5 * df
    band = sigma**2 * ((1 + 6 * f_lo * x) ** (-2 / 3) - (1 + 6 * f_hi * x) ** (-2 / 3))
    assert std == pytest.approx(np.sqrt(band), rel=5e-3)
    assert std == pytest.approx(sigma, rel=0.03)              # within 3 % of sigma_1


def test_random_amplitudes_and_scaling():
    # Rayleigh amplitudes: each component's variance a_k^2/2 is exponential with mean v_k,
    # so the record variance has mean sum(v_k) and standard deviation sqrt(sum(v_k^2)).
    for seed in (5, 6, 7):
        wild = ntm(seed=seed, duration=3600.0, random_amplitudes=True)
        v = wild.component_variance
        z = (np.var(wild.fluctuation) - v.sum()) / np.sqrt(np.sum(v**2))
        assert abs(z) < 4.0
    scaled = ntm(seed=5, duration=600.0, scale_to_sigma=True)
    assert np.std(scaled.fluctuation) == pytest.approx(scaled.sigma, rel=1e-9)


def test_welch_psd_follows_kaimal_in_band():
    wind = ntm(seed=11, duration=3600.0, dt=0.05)
    f, pxx = welch(wind.fluctuation, fs=1.0 / wind.dt, nperseg=8192)
    target = kaimal_psd(f, wind.sigma, wind.length_scale, wind.mean_speed)
    band = (f >= 0.01) & (f <= 2.0)
    ratio = pxx[band] / target[band]
    assert np.mean(ratio) == pytest.approx(1.0, abs=0.08)
    # per octave, the average stays within 25 % of the target
    edges = 0.01 * 2.0 ** np.arange(0, 8)
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (f >= lo) & (f < hi)
        assert np.mean(pxx[sel] / target[sel]) == pytest.approx(1.0, abs=0.25), (lo, hi)


def test_etm_is_stronger_than_ntm_and_uses_vref():
    etm = from_config({"type": "etm", "speed": 15.0, "iec_class": "II"}, HUB, DIAMETER)
    # 2*0.14*(0.072*(8.5/2 + 3)*(7.5 - 4) + 10), V_ave = 0.2*42.5 = 8.5
    assert etm.sigma == pytest.approx(2 * 0.14 * (0.072 * (4.25 + 3) * 3.5 + 10))
    assert etm.sigma > ntm().sigma


def test_bad_turbulence_options():
    from windtwin.errors import InputError
    with pytest.raises(InputError, match="duration"):
        KaimalTurbulence(10.0, 1.0, 340.0, duration=0.1, dt=0.05)
    with pytest.raises(InputError, match="random_amplitudes"):
        ntm(random_amplitudes="yes")
