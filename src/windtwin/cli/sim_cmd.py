"""`windtwin steady`, `simulate`, `plot` and `study`: the offline twin from the command line."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from windtwin.argparsing import cli_number
from windtwin.errors import InputError
from windtwin.terminal import Progress, add_progress_arguments


def register(sub) -> None:
    p = sub.add_parser("steady", help="closed-loop steady operating point (or the power curve)")
    p.add_argument("--turbine", "--preset", dest="turbine", default="nrel5mw", metavar="NAME|FILE",
                   help="turbine preset (nrel5mw, iea15mw, paper) or windtwin turbine YAML file "
                        "(from windtwin import); default nrel5mw")
    p.add_argument("--wind", type=cli_number("mean_wind_speed"), help="mean wind speed (m/s)")
    p.add_argument("--curve", action="store_true", help="the whole power curve 3-25 m/s")
    p.add_argument("--elements", type=cli_number("elements"), default=3)
    p.add_argument("--structure", choices=("auto", "chain", "modal"), default="auto",
                   help="structural model: the paper's flap chain or the modal structure, whose OpenFAST "
                        "channels (OoPDefl1, RootMyc1, TwrBsMyt, ...) the point then carries; default auto: "
                        "the chain for the paper preset and with --curve, the modes otherwise")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--out", default="out/power_curve", help="folder for the curve's table and plot")
    p.set_defaults(func=run_steady)

    p = sub.add_parser("simulate", help="offline run of the twin written to MCAP")
    p.add_argument("--config", help="run configuration YAML (default: the embedded default)")
    p.add_argument("--duration", type=cli_number("duration_s"), help="simulated seconds (overrides the config)")
    p.add_argument("--out", help="MCAP file to write (default: outputs.bag or bags/simulate.mcap)")
    p.add_argument("--turbines", type=cli_number("turbines"),
                   help="N turbines in /wt1 .. /wtN, stepped together into one bag")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.add_argument("--plots", help="folder for PNG plots of the run")
    p.add_argument("--start-epoch", metavar="TIME",
                   help="log time of stamp 0 in the bag: seconds since 1970, ISO 8601 (2024-06-01T12:00:00Z) or "
                        "now (overrides outputs.start_epoch; default: 0, log times = simulated time)")
    p.add_argument("--quiet", action="store_true", help="no progress (same as --no-progress)")
    add_progress_arguments(p)
    p.set_defaults(func=run_simulate, releases_collector=True)  # windtwin.collector

    p = sub.add_parser("plot", help="PNG plots of windtwin bags (several: overlaid), with --psd their spectra")
    p.add_argument("bags", nargs="+", metavar="FILE.mcap", help="one or more windtwin bags")
    p.add_argument("--out", required=True, help="folder for the PNGs")
    p.add_argument("--namespace", help="turbine namespace to plot (default: the first found)")
    p.add_argument("--psd", action="store_true", help="also power spectral densities (Welch) of every channel")
    p.add_argument("--start", type=cli_number("time_s"), default=0.0, metavar="S", help="plot from S seconds on")
    p.set_defaults(func=run_plot)

    p = sub.add_parser("study", help="coupling study: co-simulation error and energy residual against rate")
    p.add_argument("--out", default="out/study", help="folder for the table and plots")
    p.add_argument("--duration", type=cli_number("duration_s"), default=20.0,
                   help="simulated seconds per rate (default 20)")
    p.add_argument("--rates", default="20,50,100,200,500,1000", help="coupling rates in Hz, comma separated")
    p.add_argument("--json", action="store_true", help="print JSON")
    add_progress_arguments(p)
    p.set_defaults(func=run_study)


def run_steady(args) -> int:
    from windtwin.cosim.config import load_config
    from windtwin.cosim.twin import build_plant, trim_plant

    config = load_config({"turbine": args.turbine, "elements": args.elements, "structure": {"model": args.structure}})
    plant = build_plant(config)
    if args.curve and args.structure == "modal":
        raise InputError("--structure", args.structure, "chain with --curve (the modal structure gives single points)")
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
    from windtwin.cosim.steady import steady_row

    op = trim_plant(plant, args.wind)
    if config.structure.resolved(plant.turbine) == "modal":
        from windtwin.cosim.steady import modal_steady_row

        row = modal_steady_row(plant, args.wind, op)
    else:
        row = steady_row(plant, args.wind, op)
    if args.json:
        print(json.dumps(row, indent=2))
    else:
        from windtwin.outputs.channels import channel
        from windtwin.terminal import figure, format_record

        channels = row.pop("openfast", {})
        print("\n".join(format_record(row)))
        for name, value in channels.items():
            print(f"{name:<10s}  {figure(value, 5)} {channel(name).bare_unit}")
    return 0


def run_simulate(args) -> int:
    from windtwin.cosim.config import load_config
    from windtwin.cosim.runs import simulate_farm

    cfg = load_config(args.config, duration_s=args.duration, turbines=getattr(args, "turbines", None))
    if args.start_epoch is not None:
        from dataclasses import replace

        from windtwin.cosim.config.sections import start_epoch_ns

        cfg = replace(cfg, outputs=replace(cfg.outputs, start_epoch=start_epoch_ns(args.start_epoch, "--start-epoch")))
    out = args.out or cfg.outputs.bag or "bags/simulate.mcap"
    if Path(out).exists() and not args.overwrite:
        raise InputError("--out" if args.out else "outputs.bag", str(out), "a file that does not exist yet (or --overwrite)")
    bar = Progress("simulate", cfg.n_steps, enabled=False if args.quiet else args.progress)

    def progress(k, n):
        bar.update(k, f"t = {k / cfg.rate_hz:.2f} s")

    try:
        runs = simulate_farm(cfg, out, progress=progress, keep_history=False, overwrite=args.overwrite)
    finally:
        bar.close()
    summaries = []
    for result, twin in runs:
        simulated = result.steps * twin.step_ns * 1e-9
        summaries.append({
            "namespace": twin.namespace,
            "sim_time_s": simulated,
            "steps": result.steps,
            "wall_s": round(result.wall_s, 3),
            "real_time_factor": round(simulated / max(result.wall_s, 1e-9), 1),
            "energy_residual_j": {k: a.energy_residual for k, a in result.audits.items()},
        })
    summary = dict(summaries[0], bag=str(out)) if len(runs) == 1 else {"bag": str(out), "turbines": summaries}
    print(json.dumps(summary, indent=2))
    stopped = [r.stopped for r, _ in runs if r.stopped is not None]
    result = runs[0][0]
    if len(stopped) > 0 and result.stopped is None:
        result = next(r for r, _ in runs if r.stopped is not None)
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

    paths = plot_bags(args.bags, args.out, args.namespace, args.psd, args.start,
                      progress=lambda line: print(line, file=sys.stderr))
    for p in paths:
        print(p)
    return 0


def _rate(text: str) -> float:
    try:
        return cli_number("rate_hz")(text)
    except argparse.ArgumentTypeError as exc:
        raise InputError("--rates", text, str(exc).split("expected ", 1)[-1]) from None


def run_study(args) -> int:
    from windtwin.cosim.study import coupling_study, write_study

    rates = [_rate(r) for r in args.rates.split(",") if r.strip()]
    bar = Progress("study", enabled=args.progress)
    try:
        rows = coupling_study(rates, args.duration, progress=bar)
    finally:
        bar.close()
    paths = write_study(rows, args.out)
    if args.json:
        print(json.dumps({"rows": rows, "files": [str(p) for p in paths]}, indent=2))
    else:
        from windtwin.cosim.study import format_study

        print(format_study(rows))
        print("wrote " + ", ".join(str(p) for p in paths))
    return 0
