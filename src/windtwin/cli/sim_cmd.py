"""`windtwin steady`, `simulate`, `plot` and `study`: the offline twin from the command line."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from windtwin.errors import InputError


def _finite_positive(name: str, value: float) -> float:
    if not math.isfinite(value) or value <= 0:
        raise InputError(name, value, "a positive, finite number")
    return value


def register(sub) -> None:
    p = sub.add_parser("steady", help="closed-loop steady operating point (or the power curve)")
    p.add_argument("--turbine", "--preset", dest="turbine", default="nrel5mw", metavar="NAME|FILE",
                   help="turbine preset (nrel5mw, iea15mw, paper) or windtwin turbine YAML file "
                        "(from windtwin import); default nrel5mw")
    p.add_argument("--wind", type=float, help="mean wind speed (m/s)")
    p.add_argument("--curve", action="store_true", help="the whole power curve 3-25 m/s")
    p.add_argument("--elements", type=int, default=3)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--out", default="out/power_curve", help="folder for the curve's table and plot")
    p.set_defaults(func=run_steady)

    p = sub.add_parser("simulate", help="offline run of the twin written to MCAP")
    p.add_argument("--config", help="run configuration YAML (default: the embedded default)")
    p.add_argument("--duration", type=float, help="simulated seconds (overrides the config)")
    p.add_argument("--out", help="MCAP file to write (default: outputs.bag or bags/simulate.mcap)")
    p.add_argument("--plots", help="folder for PNG plots of the run")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=run_simulate)

    p = sub.add_parser("plot", help="PNG plots of windtwin bags (several: overlaid), with --psd their spectra")
    p.add_argument("bags", nargs="+", metavar="FILE.mcap", help="one or more windtwin bags")
    p.add_argument("--out", required=True, help="folder for the PNGs")
    p.add_argument("--namespace", help="turbine namespace to plot (default: the first found)")
    p.add_argument("--psd", action="store_true", help="also power spectral densities (Welch) of every channel")
    p.add_argument("--start", type=float, default=0.0, metavar="S", help="plot from S seconds on")
    p.set_defaults(func=run_plot)

    p = sub.add_parser("study", help="coupling study: co-simulation error and energy residual against rate")
    p.add_argument("--out", default="out/study", help="folder for the table and plots")
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--rates", default="20,50,100,200,500,1000", help="coupling rates in Hz, comma separated")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run_study)


def run_steady(args) -> int:
    from windtwin.cosim.config import load_config
    from windtwin.cosim.twin import build_plant, trim_plant

    plant = build_plant(load_config({"turbine": args.turbine, "elements": args.elements}))
    if args.curve:
        from windtwin.cosim.steady import power_curve, write_power_curve

        rows = power_curve(plant)
        paths = write_power_curve(rows, args.out, plant.turbine.name)
        if args.json:
            print(json.dumps({"curve": rows, "files": [str(p) for p in paths]}, indent=2))
        else:
            from windtwin.cosim.steady import format_table

            print(format_table(rows))
            print("wrote " + ", ".join(str(p) for p in paths))
        return 0
    if args.wind is None:
        raise InputError("--wind", None, "a mean wind speed in m/s (or --curve)")
    _finite_positive("--wind", args.wind)
    from windtwin.cosim.steady import steady_row

    row = steady_row(plant, args.wind, trim_plant(plant, args.wind))
    if args.json:
        print(json.dumps(row, indent=2))
    else:
        for k, v in row.items():
            print(f"{k:24s} {v}")
    return 0


def run_simulate(args) -> int:
    from windtwin.cosim.config import load_config
    from windtwin.cosim.runs import simulate

    cfg = load_config(args.config, duration_s=args.duration)
    if cfg.turbines:
        raise InputError("turbines", len(cfg.turbines), "one turbine (simulate runs one; "
                         "windtwin up runs a farm)", args.config or "")
    out = args.out or cfg.outputs.bag or "bags/simulate.mcap"
    last = [-1]

    def progress(k, n):
        if args.quiet or n <= 0:
            return
        pct = int(100 * k / n)
        if pct >= last[0] + 10:
            last[0] = pct
            print(f"  {pct:3d} %  t = {k * cfg_step:.2f} s", file=sys.stderr)

    cfg_step = 1.0 / cfg.rate_hz
    result, twin = simulate(cfg, out, progress=progress)
    summary = {
        "bag": str(out),
        "simulated_s": result.t[-1] if len(result.t) else 0.0,
        "steps": result.steps,
        "wall_s": round(result.wall_s, 3),
        "real_time_factor": round((result.t[-1] if len(result.t) else 0.0) / max(result.wall_s, 1e-9), 1),
        "energy_residual_j": {k: a.energy_residual for k, a in result.audits.items()},
    }
    print(json.dumps(summary, indent=2))
    plots = args.plots or cfg.outputs.plots
    if plots and not getattr(result.stopped, "path", None):
        from windtwin.cosim.plots import plot_bag

        paths = plot_bag(out, plots)
        print(f"wrote {len(paths)} plots to {plots}")
    from windtwin.errors import RecordingError

    if isinstance(result.stopped, RecordingError):
        print(f"windtwin simulate: {result.stopped}", file=sys.stderr)
        return 6
    if result.stopped is not None:
        print(f"windtwin simulate: run stopped: {result.stopped}; the bag holds everything up to it", file=sys.stderr)
        return 3
    return 0


def run_plot(args) -> int:
    from windtwin.cosim.plots import plot_bags

    if not math.isfinite(args.start) or args.start < 0:
        raise InputError("--start", args.start, "a time in seconds >= 0")
    paths = plot_bags(args.bags, args.out, args.namespace, args.psd, args.start,
                      progress=lambda line: print(line, file=sys.stderr))
    for p in paths:
        print(p)
    return 0


def run_study(args) -> int:
    from windtwin.cosim.study import coupling_study, write_study

    try:
        rates = [float(r) for r in args.rates.split(",") if r.strip()]
    except ValueError:
        raise InputError("--rates", args.rates, "comma-separated rates in Hz") from None
    _finite_positive("--duration", args.duration)
    rows = coupling_study(rates, args.duration)
    paths = write_study(rows, args.out)
    if args.json:
        print(json.dumps({"rows": rows, "files": [str(p) for p in paths]}, indent=2))
    else:
        from windtwin.cosim.study import format_study

        print(format_study(rows))
        print("wrote " + ", ".join(str(p) for p in paths))
    return 0
