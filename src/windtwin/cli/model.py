"""`windtwin model` (one sub-model as a state space, with its checks) and
`windtwin paper-figures` (the seed paper's Figs. 15-20, bond graph against Lagrange).

`windtwin model {blade,drivetrain,tower,turbine} --preset paper|nrel5mw|iea15mw|FILE --json`
prints one JSON object (a turbine preset or file: its reduced parameters, as the twin runs
them): states, inputs, outputs, parameters {name: {value, unit, note}} (blade C{i} are
compliances, m/N), A, B, C, D, eigenfrequencies_hz and damping_ratios of the poles,
undamped_eigenfrequencies_hz (all dampers set to zero), causality per element,
lagrange_residual (0.0 when the bond graph and the independent Lagrange derivation are the
same equations), structurally_controllable, structurally_observable.

The report is windtwin.models.report.model_report; this module parses the arguments and prints.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from windtwin.argparsing import cli_number
from windtwin.errors import InputError

MODEL_NAMES = ("blade", "drivetrain", "tower", "turbine")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "model", help="a sub-model of the paper as a state space, with its checks",
        description=__doc__.split("\n\n")[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", choices=MODEL_NAMES, help="sub-model")
    p.add_argument("--preset", default="paper", metavar="NAME|FILE",
                   help="paper (Table 5, the default), a turbine preset (nrel5mw, iea15mw) or a windtwin "
                        "turbine file: the turbine's reduced parameters")
    p.add_argument("--params", metavar="FILE",
                   help="JSON or YAML file name -> value (or {value: v}); replaces the preset")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="override one parameter (SI units; repeatable)")
    p.add_argument("--elements", type=cli_number("elements"), default=3, metavar="N",
                   help="number of blade elements (blade, turbine; default 3)")
    p.add_argument("--blades", type=cli_number("n_blades"), default=3, metavar="B",
                   help="number of blades (turbine; default 3)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--dot", metavar="FILE", help="write the causal bond graph as Graphviz DOT")
    p.set_defaults(func=run_model)

    f = subparsers.add_parser("paper-figures",
                              help="the paper's Figs. 15-20: pulse responses, BG vs Lagrange")
    f.add_argument("--out", default="out/paper", metavar="DIR", help="output folder")
    f.set_defaults(func=run_paper_figures)


def parse_overrides(items: list[str]) -> dict[str, str]:
    """`--set NAME=VALUE` items as name -> value text (a later item wins over an earlier one)."""
    overrides = {}
    for item in items:
        if "=" not in item:
            raise InputError("--set", item, "NAME=VALUE")
        name, text = (s.strip() for s in item.split("=", 1))
        overrides[name] = text
    return overrides


def _write_dot(model: str, n_elements: int, n_blades: int, path: str) -> None:
    from windtwin import models

    graph = models.build(model, n_elements=n_elements, n_blades=n_blades)
    target = Path(path)
    if target.parent and not target.parent.exists():
        raise InputError("--dot", path, "a file in an existing folder")
    target.write_text(graph.to_dot())


def run_model(args) -> int:
    from windtwin.models.report import model_report

    info = model_report(args.name, args.preset, args.elements, args.blades,
                        parse_overrides(args.overrides), args.params)
    if args.dot:
        _write_dot(args.name, args.elements, args.blades, args.dot)
    if args.json:
        print(json.dumps(info, indent=1))
        return 0
    print(f"{info['model']}: {len(info['states'])} states, inputs {', '.join(info['inputs'])}")
    print(f"  states: {', '.join(info['states'])}")
    print(f"  outputs: {', '.join(info['outputs'])}")
    for f, z in zip(info["eigenfrequencies_hz"], info["damping_ratios"]):
        print(f"  pole |lambda|/2pi = {f:.6g} Hz, damping ratio {z:.4g}")
    print("  undamped eigenfrequencies (Hz): "
          + ", ".join(f"{f:.6g}" for f in info["undamped_eigenfrequencies_hz"]))
    print(f"  Lagrange residual {info['lagrange_residual']:.3g} (symbolic identity: "
          f"{info['lagrange_symbolic_identity']})")
    print(f"  structurally controllable {info['structurally_controllable']}, "
          f"observable {info['structurally_observable']}")
    if args.dot:
        print(f"  wrote {args.dot}")
    return 0


def run_paper_figures(args) -> int:
    from windtwin.models import experiments

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = experiments.run_all(out)
    worst = 0.0
    for r in results:
        e = r.experiment
        worst = max(worst, r.relative_difference)
        print(f"{e.figure} {e.model:10s} {e.output:8s} peak {np.max(np.abs(r.lagrange)):.4g} "
              f"{e.unit}: BG(ZOH) vs Lagrange(solve_ivp) rel. diff {r.relative_difference:.2e}, "
              f"ZOH vs solve_ivp on the BG {r.zoh_vs_ivp:.2e}")
    print(f"wrote {len(results)} PNG + CSV pairs and summary.csv to {out}")
    if worst > 1e-8:
        print(f"bond graph and Lagrange curves differ by {worst:.2e} (> 1e-8)")
        return 1
    return 0
