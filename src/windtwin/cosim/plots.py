"""PNG plots of twin runs from windtwin bags (offline or recorded live), one run or several.

Each panel is one OpenFAST channel of the channel table (windtwin.outputs.channels), drawn in
its engineering unit (rpm, deg, kW, kN-m, ...) with one line per run, the bags' file names in
the legend; the last panel is the cumulative coupling energy residual from the bags'
diagnostics. With psd=True every channel also gets its one-sided power spectral density,
estimated with Welch's method (scipy.signal.welch: Hann window, segments of a power of two
about a quarter of the record (64 samples at least), 50 % overlap, mean removed), on log axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from windtwin.outputs.channels import ChannelData, channel, read_channels

# (file stem, channel); the stems are the file names `windtwin plot` has always written
PANELS = (
    ("wind", "Wind1VelX"),
    ("rotor_speed", "RotSpeed"),
    ("generator_speed", "GenSpeed"),
    ("pitch", "BldPitch1"),
    ("generator_torque", "GenTq"),
    ("power", "GenPwr"),
    ("thrust", "RotThrust"),
    ("tower_top_fa", "TTDspFA"),
    ("blade_tip_flap", "OoPDefl1"),
    ("lss_torque", "RotTorq"),
)
RESIDUAL_STEM = "energy_residual"
MIN_SEGMENT = 64


@dataclass
class Run:
    """One bag's channels and its coupling energy residual (time s, J) for plotting."""

    label: str
    channels: ChannelData
    residual: tuple[np.ndarray, np.ndarray]


def run_labels(bags) -> list[str]:
    """The bags' file names, or their paths where two runs share a file name."""
    names = [Path(b).name for b in bags]
    return names if len(set(names)) == len(names) else [str(b) for b in bags]


def load_run(bag: str | Path, label: str, namespace: str | None = None, start_s: float = 0.0) -> Run:
    from windtwin.cosim.runs import bag_series

    data = read_channels(bag, namespace)
    if start_s:
        data = data.window(start_s)
    series = bag_series(bag, data.namespace.strip("/"))
    t, e = series.get("t_residual", np.array([])), series.get("energy_residual", np.array([]))
    keep = t >= start_s - 1e-9
    return Run(label, data, (t[keep], e[keep]))


def welch_psd(time: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(frequency Hz, one-sided PSD in unit^2/Hz) of a uniformly sampled signal."""
    from scipy.signal import welch

    n = len(values)
    segment = min(n, max(MIN_SEGMENT, 2 ** int(np.log2(max(n / 4, 1)))))
    fs = (n - 1) / float(time[-1] - time[0])
    return welch(values, fs=fs, nperseg=segment, noverlap=segment // 2, detrend="constant")


def _figure(title: str, xlabel: str, ylabel: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.2))
    fig.subplots_adjust(left=0.11, right=0.98, bottom=0.15, top=0.9)  # fixed: tight_layout doubles the cost
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title)
    return plt, fig, ax


def _plain_log_labels(ax) -> None:
    """Decade labels as 1e-05 rather than mathtext (whose parsing is most of a PNG's time)."""
    from matplotlib.ticker import LogFormatter, NullFormatter

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(LogFormatter(labelOnlyBase=True))
        axis.set_minor_formatter(NullFormatter())


def _save(plt, fig, ax, path: Path, legend: bool) -> Path:
    if legend:
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _panel(runs: list[Run], out: Path, stem: str, name: str, psd: bool) -> list[Path]:
    row = channel(name)
    having = [r for r in runs if name in r.channels.names and len(r.channels.time) > 1]
    if not having:
        return []
    title = f"{runs[0].label}: {row.meaning}" if len(runs) == 1 else row.meaning
    plt, fig, ax = _figure(title, "simulated time (s)", f"{name} {row.unit}")
    for run in having:
        ax.plot(run.channels.time, run.channels.column(name), lw=1.0, label=run.label)
    written = [_save(plt, fig, ax, out / f"{stem}.png", len(runs) > 1)]
    if psd:
        plt, fig, ax = _figure(title, "frequency (Hz)", f"PSD of {name} ({row.bare_unit})^2/Hz")
        for run in having:
            f, p = welch_psd(run.channels.time, run.channels.column(name))
            ax.loglog(f[1:], p[1:], lw=1.0, label=run.label)
        _plain_log_labels(ax)
        written.append(_save(plt, fig, ax, out / f"psd_{stem}.png", len(runs) > 1))
    return written


def _residual_panel(runs: list[Run], out: Path) -> list[Path]:
    having = [r for r in runs if len(r.residual[0])]
    if not having:
        return []
    title = "Coupling energy residual, cumulative" + (f": {runs[0].label}" if len(runs) == 1 else "")
    plt, fig, ax = _figure(title, "simulated time (s)", "residual (J)")
    for run in having:
        ax.plot(*run.residual, lw=1.0, label=run.label)
    return [_save(plt, fig, ax, out / f"{RESIDUAL_STEM}.png", len(runs) > 1)]


def plot_runs(runs: list[Run], out_dir: str | Path, psd: bool = False) -> list[Path]:
    """Every panel (and its PSD) with the runs overlaid; the PNGs written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, name in PANELS:
        written += _panel(runs, out, stem, name, psd)
    return written + _residual_panel(runs, out)


def plot_bags(bags, out_dir: str | Path, namespace: str | None = None, psd: bool = False,
              start_s: float = 0.0, progress=None) -> list[Path]:
    """Overlaid plots of several bags (legend: file names); progress(message) per bag read."""
    runs = []
    for bag, label in zip(bags, run_labels(bags)):
        if progress is not None:
            progress(f"reading {bag}")
        runs.append(load_run(bag, label, namespace, start_s))
    return plot_runs(runs, out_dir, psd)


def plot_bag(bag: str | Path, out_dir: str | Path, namespace: str | None = None) -> list[Path]:
    return plot_bags([bag], out_dir, namespace)
