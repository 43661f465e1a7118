"""Statistics of a run's channels: mean, std, min, max and the short-term damage-equivalent load.

The damage-equivalent load (DEL) of a channel is the range of the constant-amplitude load that,
applied N_eq times, does the damage of the rainflow-counted load history under Miner's rule
with an S-N curve of slope m (Woehler exponent):

    DEL = (sum_i n_i S_i^m / N_eq)^(1/m),   N_eq = T x f_eq,

with S_i the cycle ranges, n_i their counts (1 for a full cycle, 0.5 for a half cycle of the
residue), T = t_end - t_start the length of the analysed record and f_eq = 1 Hz (a "1 Hz
equivalent" DEL: the short-term DEL of G. Hayman, MLife Theory Manual v1.00, NREL 2012).
Cycles are counted with the `rainflow` package (ASTM E1049-85 section 5.4.4). m comes from the
channel table (10 blades, 4 tower, 3 otherwise); a channel with no m (Azimuth) has no DEL.
std is the population standard deviation (ddof 0).
"""

from __future__ import annotations

import math

import numpy as np

from windtwin.outputs.channels import CHANNELS_BY_NAME, ChannelData

EQUIVALENT_FREQUENCY_HZ = 1.0
STAT_KEYS = ("mean", "std", "min", "max", "del", "m")


def damage_equivalent_load(values, duration_s: float, m: float,
                           frequency_hz: float = EQUIVALENT_FREQUENCY_HZ) -> float:
    """DEL of a load history of duration_s seconds for Woehler exponent m (module docstring)."""
    import rainflow

    if duration_s <= 0 or m <= 0:
        raise ValueError(f"duration_s ({duration_s}) and m ({m}) must be positive")
    damage = math.fsum(count * rng**m for rng, count in rainflow.count_cycles(np.asarray(values, dtype=float)))
    return (damage / (duration_s * frequency_hz)) ** (1.0 / m)


def channel_stats(data: ChannelData, start_s: float = 0.0, channels=None) -> dict[str, dict]:
    """{channel: {mean, std, min, max, del, m, unit}} from start_s seconds on (Time left out)."""
    if start_s:
        data = data.window(start_s)
    if channels:
        data = data.select(channels)
    duration = float(data.time[-1] - data.time[0]) if len(data.time) > 1 else 0.0
    out: dict[str, dict] = {}
    for name, unit in zip(data.names[1:], data.units[1:]):
        values = data.column(name)
        m = CHANNELS_BY_NAME[name].woehler_m if name in CHANNELS_BY_NAME else None
        load = damage_equivalent_load(values, duration, m) if m is not None and duration > 0 else None
        out[name] = {"mean": float(np.mean(values)), "std": float(np.std(values)),
                     "min": float(np.min(values)), "max": float(np.max(values)),
                     "del": load, "m": m, "unit": unit.strip("()")}
    return out


def rounded(stats: dict[str, dict], digits: int = 6) -> dict[str, dict]:
    """The same statistics with every figure to `digits` significant digits (for JSON)."""
    def r(v):
        return float(f"{v:.{digits}g}") if isinstance(v, float) else v
    return {name: {k: r(v) for k, v in row.items()} for name, row in stats.items()}


def format_stats(stats: dict[str, dict], title: str = "") -> str:
    """A text table: channel, unit, mean, std, min, max, DEL and m, 4 significant digits."""
    def g(v):
        return "-" if v is None else f"{v:.4g}"
    header = f"{'channel':10s} {'unit':6s} {'mean':>10s} {'std':>10s} {'min':>10s} {'max':>10s} {'DEL':>10s} {'m':>3s}"
    lines = [title] if title else []
    lines += [header, "-" * len(header)]
    for name, row in stats.items():
        m = "-" if row["m"] is None else f"{row['m']:g}"
        lines.append(f"{name:10s} {row['unit']:6s} " + " ".join(f"{g(row[k]):>10s}" for k in STAT_KEYS[:5])
                     + f" {m:>3s}")
    return "\n".join(lines)
