"""Reading and writing windtwin turbine files (YAML, SI units, radians; see schema.py).

`load(name_or_path)` accepts a preset name (`nrel5mw`, `iea15mw`, `paper`: YAML files under
presets/, made from the installed packages' data by presets/build.py) or a path.
`save(turbine, path)` writes a file that `load` reads back to an identical Turbine (floats
are written with Python's shortest round-trip repr).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from windtwin.errors import InputError
from windtwin.yamlio import load_yaml
from windtwin.turbine import schema
from windtwin.turbine.model import (
    Airfoil, BladeAero, BladeStructure, Drivetrain, Operation, Polar, Tower, Turbine,
)

PRESET_DIR = Path(__file__).resolve().parent / "presets"
PRESETS = ("nrel5mw", "iea15mw", "paper")


def _floats(values) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float)]


def _optional(data: dict, values: dict) -> dict:
    """`data` with the optional entries of `values` that are set (not None, not empty)."""
    for key, value in values.items():
        if value is not None and value != {}:
            data[key] = value
    return data


def _mode_maps(part) -> dict:
    return {"mode_damping": {k: float(v) for k, v in part.mode_damping.items()} or None,
            "mode_shapes": {k: _floats(v) for k, v in part.mode_shapes.items()} or None}


def to_dict(turbine: Turbine) -> dict:
    """The file layout of a Turbine (plain Python types only); optional fields only when set."""
    dt = turbine.drivetrain
    op = turbine.operation
    geometry = {"nacelle_cm": _floats(turbine.nacelle_cm) if any(turbine.nacelle_cm) else None,
                "apex_height": float(turbine.apex_height) if turbine.apex_height > 0 else None}
    data = {}
    for key, value in _top_fields(turbine, dt, op).items():
        data[key] = value
        if key == "published_frequencies":  # the optional geometry follows the scalar fields
            _optional(data, geometry)
    _optional(data["blade_structure"], _mode_maps(turbine.blade_structure))
    ss = turbine.tower.ss_stiffness
    _optional(data["tower"], {"ss_stiffness": None if ss is None else _floats(ss)} | _mode_maps(turbine.tower))
    return data


def _top_fields(turbine: Turbine, dt, op) -> dict:
    return {
        "format": schema.FORMAT,
        "name": turbine.name,
        "source": turbine.source,
        "n_blades": int(turbine.n_blades),
        "hub_radius": float(turbine.hub_radius),
        "tip_radius": float(turbine.tip_radius),
        "hub_height": float(turbine.hub_height),
        "precone": float(turbine.precone),
        "shaft_tilt": float(turbine.shaft_tilt),
        "overhang": float(turbine.overhang),
        "hub_mass": float(turbine.hub_mass),
        "nacelle_mass": float(turbine.nacelle_mass),
        "yaw_bearing_mass": float(turbine.yaw_bearing_mass),
        "air_density": float(turbine.air_density),
        "published_frequencies": {k: float(v) for k, v in turbine.published_frequencies.items()},
        "blade_aero": {
            "r": _floats(turbine.blade_aero.r),
            "chord": _floats(turbine.blade_aero.chord),
            "twist": _floats(turbine.blade_aero.twist),
            "airfoil": [str(a) for a in turbine.blade_aero.airfoil],
        },
        "blade_structure": {
            "span": _floats(turbine.blade_structure.span),
            "mass": _floats(turbine.blade_structure.mass),
            "flap_stiffness": _floats(turbine.blade_structure.flap_stiffness),
            "edge_stiffness": _floats(turbine.blade_structure.edge_stiffness),
            "damping_ratio": float(turbine.blade_structure.damping_ratio),
        },
        "tower": {
            "height": _floats(turbine.tower.height),
            "mass": _floats(turbine.tower.mass),
            "fa_stiffness": _floats(turbine.tower.fa_stiffness),
            "damping_ratio": float(turbine.tower.damping_ratio),
            **({} if turbine.tower.diameter is None else {"diameter": _floats(turbine.tower.diameter)}),
        },
        "drivetrain": {name: float(getattr(dt, name)) for name in dt.__dataclass_fields__},
        "operation": {name: float(getattr(op, name)) for name in op.__dataclass_fields__},
        "airfoils": {
            name: {
                "thickness": float(af.thickness),
                "source": af.source,
                "polars": [
                    {"re": float(p.re), "alpha": _floats(p.alpha), "cl": _floats(p.cl),
                     "cd": _floats(p.cd), "cm": _floats(p.cm),
                     **({"ua_alpha0": float(p.ua_alpha0), "ua_cn_alpha": float(p.ua_cn_alpha),
                         "ua_cd0": float(p.ua_cd0)} if p.has_ua else {})}
                    for p in af.polars
                ],
            }
            for name, af in turbine.airfoils.items()
        },
    }


def _read_mode_maps(group: dict) -> dict:
    return {"mode_damping": {k: float(v) for k, v in group.get("mode_damping", {}).items()},
            "mode_shapes": {k: [float(c) for c in v] for k, v in group.get("mode_shapes", {}).items()}}


def from_dict(data: dict, where: str = "") -> Turbine:
    """Validate a parsed file (schema.validate) and build the Turbine."""
    schema.validate(data, where)
    arr = lambda v: np.asarray(v, dtype=float)  # noqa: E731
    ba, bs, tw = data["blade_aero"], data["blade_structure"], data["tower"]
    airfoils = {
        name: Airfoil(
            name=name,
            thickness=float(entry.get("thickness", 0.0)),
            source=str(entry.get("source", "")),
            polars=[Polar(alpha=arr(p["alpha"]), cl=arr(p["cl"]), cd=arr(p["cd"]), cm=arr(p["cm"]),
                          re=float(p.get("re", 0.0)),
                          **{k: float(p[k]) for k in ("ua_alpha0", "ua_cn_alpha", "ua_cd0") if k in p})
                    for p in entry["polars"]],
        )
        for name, entry in data["airfoils"].items()
    }
    return Turbine(
        name=data["name"],
        n_blades=int(data["n_blades"]),
        hub_radius=float(data["hub_radius"]),
        tip_radius=float(data["tip_radius"]),
        hub_height=float(data["hub_height"]),
        precone=float(data["precone"]),
        shaft_tilt=float(data["shaft_tilt"]),
        overhang=float(data["overhang"]),
        hub_mass=float(data["hub_mass"]),
        nacelle_mass=float(data["nacelle_mass"]),
        yaw_bearing_mass=float(data.get("yaw_bearing_mass", 0.0)),
        air_density=float(data.get("air_density", 1.225)),
        source=str(data.get("source", "")),
        published_frequencies={k: float(v) for k, v in data.get("published_frequencies", {}).items()},
        nacelle_cm=tuple(float(v) for v in data.get("nacelle_cm", (0.0, 0.0, 0.0))),
        apex_height=float(data.get("apex_height", 0.0)),
        blade_aero=BladeAero(r=arr(ba["r"]), chord=arr(ba["chord"]), twist=arr(ba["twist"]),
                             airfoil=list(ba["airfoil"])),
        blade_structure=BladeStructure(span=arr(bs["span"]), mass=arr(bs["mass"]),
                                       flap_stiffness=arr(bs["flap_stiffness"]),
                                       edge_stiffness=arr(bs["edge_stiffness"]),
                                       damping_ratio=float(bs["damping_ratio"]), **_read_mode_maps(bs)),
        tower=Tower(height=arr(tw["height"]), mass=arr(tw["mass"]), fa_stiffness=arr(tw["fa_stiffness"]),
                    damping_ratio=float(tw["damping_ratio"]),
                    diameter=arr(tw["diameter"]) if "diameter" in tw else None,
                    ss_stiffness=arr(tw["ss_stiffness"]) if "ss_stiffness" in tw else None, **_read_mode_maps(tw)),
        drivetrain=Drivetrain(**{k: float(v) for k, v in data["drivetrain"].items()}),
        operation=Operation(**{k: float(v) for k, v in data["operation"].items()}),
        airfoils=airfoils,
    )


class _FlowListDumper(yaml.SafeDumper):
    """Writes lists of scalars on one line (compact numeric tables), mappings in block style."""


def _represent_list(dumper, data):
    flow = all(not isinstance(item, (list, dict)) for item in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowListDumper.add_representer(list, _represent_list)


def dumps(turbine: Turbine) -> str:
    header = ("# windtwin turbine file: SI units, angles in radians (fields: docs/turbines.md,\n"
              "# windtwin/turbine/schema.py).\n")
    return header + yaml.dump(to_dict(turbine), Dumper=_FlowListDumper, sort_keys=False,
                              width=100, allow_unicode=True)


def validate(turbine: Turbine, where: str = "") -> None:
    """Check a Turbine against the turbine-file schema (an importer's result, before use)."""
    schema.validate(to_dict(turbine), where=where)


def save(turbine: Turbine, path: str | Path) -> Path:
    """Write `turbine` to a windtwin turbine file at `path` (validated first)."""
    path = Path(path)
    validate(turbine, where=str(path))
    try:
        path.write_text(dumps(turbine), encoding="utf-8")
    except OSError as exc:
        raise InputError("out", str(path), f"a writable file path ({exc.strerror})") from None
    return path


def load(name_or_path: str | Path) -> Turbine:
    """A preset by name (`nrel5mw`, `iea15mw`, `paper`) or a windtwin turbine file by path."""
    text_name = str(name_or_path)
    if text_name in PRESETS:
        path = PRESET_DIR / f"{text_name}.yaml"
    else:
        path = Path(name_or_path)
        if not path.exists():
            raise InputError("turbine", text_name,
                             f"a preset ({', '.join(PRESETS)}) or an existing turbine file")
    if path.suffix.lower() == ".fst":
        raise InputError("turbine", text_name, "a windtwin turbine file (this is an OpenFAST deck: "
                         f"convert it first, windtwin import openfast {text_name} --out TURBINE.yaml)")
    data = load_yaml(path, "turbine")
    if isinstance(data, dict) and "windIO_version" in data:
        raise InputError("turbine", text_name, "a windtwin turbine file (this is a windIO file: "
                         f"convert it first, windtwin import windio {text_name} --out TURBINE.yaml)")
    return from_dict(data, where=str(path))
