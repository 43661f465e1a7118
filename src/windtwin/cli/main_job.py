"""`windtwin main`: the project's default job (`make run`).

The live twin on the embedded default (NREL 5-MW, turbulent wind near rated, baseline
controller, 100 Hz): the six ROS 2 nodes each in their own process, brought up without
`ros2 launch`, recorded the way rosbag2 records, then plotted. The bag is `--bag`, else the
configuration's `outputs.bag`, else bags/default.mcap; the plots go to `--out`, else
`outputs.plots`, else out/main. It prints the bring-up summary and where the bag and plots are; a run that
stopped before its first step is not plotted (its problem line says why) and exits with the
bring-up's status.
"""

from __future__ import annotations

import argparse

from windtwin.argparsing import cli_number

DEFAULT_BAG = "bags/default.mcap"
DEFAULT_PLOTS = "out/main"


def register(subparsers) -> None:
    p = subparsers.add_parser("main", help="default job: the live ROS 2 twin on the embedded default, recorded and plotted")
    p.add_argument("--config", help="run configuration YAML (default: the embedded default)")
    p.add_argument("--duration", type=cli_number("duration_s"), help="simulated seconds (default: the configuration's)")
    p.add_argument("--layout", default="processes", choices=("processes", "single"))
    p.add_argument("--bag", help=f"the MCAP recording (default: outputs.bag, else {DEFAULT_BAG})")
    p.add_argument("--out", metavar="DIR", help=f"folder for the plots (default: outputs.plots, else {DEFAULT_PLOTS})")
    p.set_defaults(func=run, releases_collector=True)  # windtwin.collector


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from windtwin.cosim.config import load_config
    from windtwin.cosim.plots import plot_bag
    from windtwin_ros.bringup import run as bring_up

    config = load_config(args.config, duration_s=args.duration)
    bag = args.bag or config.outputs.bag or DEFAULT_BAG
    out = args.out or config.outputs.plots or DEFAULT_PLOTS
    summary = bring_up(config, layout=args.layout, pace="max", record=bag, overwrite=True)
    if summary.steps == 0:
        print("no plots: the twin did not take a step (the bring-up's problem line above says why)")
    elif Path(bag).is_file():
        paths = plot_bag(bag, out)
        print(f"wrote {len(paths)} plots to {out}")
    return summary.exit_code
