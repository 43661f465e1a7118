"""`windtwin turbine` (reduced lumped parameters of a turbine) and `windtwin import`
(OpenFAST deck or windIO file -> windtwin turbine file)."""

from __future__ import annotations

import json

from windtwin.argparsing import cli_number
from windtwin.errors import InputError


def _turbine(args):
    from windtwin.turbine import DEFAULT_PRESET, load
    if args.file and args.preset:
        raise InputError("--file", args.file, "either --preset or --file, not both")
    return load(args.file or args.preset or DEFAULT_PRESET)


def _run_turbine(args) -> int:
    from windtwin.turbine.reduction import reduce
    reduced = reduce(_turbine(args), n_elements=args.elements)
    if args.json:
        print(json.dumps(reduced.as_dict(), indent=2))
        return 0
    print(f"turbine {reduced.turbine}, {reduced.n_elements} blade elements")
    for group in ("blade", "drivetrain", "tower"):
        values = getattr(reduced, group)
        print(f"  {group}: " + ", ".join(f"{k} = {v:.6g}{_unit(group, k)}" for k, v in values.items()))
    print("  frequencies (Hz): reduced / reference [/ published]")
    for name, f in reduced.frequencies.items():
        extra = f" / {f['published_hz']:.4g}" if "published_hz" in f else ""
        print(f"    {name}: {f['reduced_hz']:.4g} / {f['reference_hz']:.4g}{extra}")
    for note in reduced.notes:
        print(f"  note: {note}")
    return 0


# Units of the lumped parameters (docs/design.md, "Sub-model parameter names"): by group and the
# letter the name starts with; the transformer moduli n_g, m_1, m_2 are pure numbers.
PARAMETER_UNITS = {
    "blade": {"I": "kg", "C": "m/N", "R": "N s/m"},
    "drivetrain": {"J": "kg m^2", "B": "N m s/rad", "K": "N m/rad", "R": "N m s/rad"},
    "tower": {"I": "kg", "C": "m/N", "R": "N s/m"},
}


def _unit(group: str, name: str) -> str:
    unit = PARAMETER_UNITS[group].get(name[0], "")
    return f" {unit}" if unit else ""


def _run_import(args) -> int:
    from windtwin.turbine import save
    if args.format == "openfast":
        from windtwin.turbine.openfast import import_openfast
        turbine = import_openfast(args.source, name=args.name, cut_in=args.cut_in,
                                  rated_wind=args.rated_wind, cut_out=args.cut_out,
                                  rated_power=args.rated_power)
    else:
        from windtwin.turbine.windio import import_windio
        turbine = import_windio(args.source, name=args.name, rated_wind=args.rated_wind)
    path = save(turbine, args.out)
    print(f"wrote {path}: {turbine.name}, rotor radius {turbine.tip_radius:g} m, "
          f"{len(turbine.airfoils)} airfoils")
    return 0


def register(subparsers) -> None:
    turbine = subparsers.add_parser("turbine", help="reduced lumped parameters and frequencies of a turbine")
    turbine.add_argument("--preset", choices=("nrel5mw", "iea15mw", "paper"), help="preset (default nrel5mw)")
    turbine.add_argument("--file", help="windtwin turbine YAML file")
    turbine.add_argument("--elements", type=cli_number("elements"), default=3, help="blade elements (default 3)")
    turbine.add_argument("--json", action="store_true", help="print JSON")
    turbine.set_defaults(func=_run_turbine)

    imp = subparsers.add_parser("import", help="convert an OpenFAST deck or windIO file to a windtwin turbine file")
    imp.add_argument("format", choices=("openfast", "windio"))
    imp.add_argument("source", help="OpenFAST .fst main file or windIO turbine YAML")
    imp.add_argument("--out", required=True, help="windtwin turbine YAML to write")
    imp.add_argument("--name", help="turbine name (default from the source)")
    imp.add_argument("--rated-wind", type=cli_number("wind_speed"), default=0.0, help="rated wind speed m/s (0: unknown)")
    imp.add_argument("--cut-in", type=cli_number("wind_speed"), default=3.0, help="cut-in wind speed m/s (OpenFAST)")
    imp.add_argument("--cut-out", type=cli_number("wind_speed"), default=25.0, help="cut-out wind speed m/s (OpenFAST)")
    imp.add_argument("--rated-power", type=cli_number("power_w"), default=None,
                     help="rated power W (OpenFAST; default ROSCO DISCON.IN VS_RtPwr)")
    imp.set_defaults(func=_run_import)
