"""The windtwin turbine file: every field, its SI unit, type and constraint, and the checks.

The file is YAML whose layout mirrors `windtwin.turbine.model.Turbine`; every quantity is in
SI units and angles are in radians (the same as in memory, so nothing is converted on the
way in or out). `FIELDS` is the table of record (it is also printed in docs/turbines.md);
`validate(data, where)` checks a parsed file against it and raises `InputError` naming the
file and the dotted field (for example `blade_structure.mass[3]`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from windtwin import bounds
from windtwin.errors import InputError

FORMAT = "windtwin-turbine 1"


@dataclass(frozen=True)
class Field:
    unit: str
    kind: str  # "str", "int", "float", "array", "names", "map"
    constraint: str  # "any", ">0", ">=0", "0..1", "(0,1]", "increasing", "increasing>=0"
    doc: str
    required: bool = True
    bound: str = ""  # the plausible range, a name in windtwin.bounds (numbers only)


FIELDS: dict[str, Field] = {
    "format": Field("-", "str", "any", f"file format tag, '{FORMAT}'"),
    "name": Field("-", "str", "any", "turbine name"),
    "source": Field("-", "str", "any", "where the data come from (package, file, report)", False),
    "n_blades": Field("-", "int", ">0", "number of blades", bound="n_blades"),
    "hub_radius": Field("m", "float", ">0", "rotor axis to blade root", bound="radius_m"),
    "tip_radius": Field("m", "float", ">0", "rotor axis to blade tip", bound="radius_m"),
    "hub_height": Field("m", "float", ">0", "ground to rotor centre", bound="hub_height_m"),
    "precone": Field("rad", "float", "any", "blade cone angle (negative: upwind, as ElastoDyn)", bound="angle_rad"),
    "shaft_tilt": Field("rad", "float", "any", "shaft tilt (ElastoDyn sign)", bound="angle_rad"),
    "overhang": Field("m", "float", "any", "yaw axis to rotor apex (negative: upwind)", bound="overhang_m"),
    "hub_mass": Field("kg", "float", ">=0", "hub mass", bound="mass_kg"),
    "nacelle_mass": Field("kg", "float", ">=0", "nacelle mass", bound="mass_kg"),
    "yaw_bearing_mass": Field("kg", "float", ">=0", "yaw bearing mass at the tower top", False, bound="mass_kg"),
    "air_density": Field("kg/m^3", "float", ">0", "air density", False, bound="air_density"),
    "published_frequencies": Field("Hz", "map", ">0", "published natural frequencies", False, bound="frequency_hz"),
    "nacelle_cm": Field("m", "array", "any", "nacelle centre of mass from the tower top (downwind, left, up)", False,
                        bound="overhang_m"),
    "apex_height": Field("m", "float", ">=0", "tower top to rotor apex, vertical (0: hub_height - tower height)",
                         False, bound="overhang_m"),
    "blade_aero.r": Field("m", "array", "increasing", "station radius from the rotor axis", bound="station_m"),
    "blade_aero.chord": Field("m", "array", ">0", "chord", bound="chord_m"),
    "blade_aero.twist": Field("rad", "array", "any", "twist, positive towards feather", bound="angle_rad"),
    "blade_aero.airfoil": Field("-", "names", "any", "airfoil name at each station (a key of airfoils)"),
    "blade_structure.span": Field("m", "array", "increasing>=0", "distance from the blade root", bound="station_m"),
    "blade_structure.mass": Field("kg/m", "array", ">0", "mass per unit length", bound="mass_per_length"),
    "blade_structure.flap_stiffness": Field("N m^2", "array", ">0", "flapwise EI", bound="bending_stiffness"),
    "blade_structure.edge_stiffness": Field("N m^2", "array", ">0", "edgewise EI", bound="bending_stiffness"),
    "blade_structure.damping_ratio": Field("-", "float", "0..1", "1st flap mode damping, fraction of critical", bound="damping_ratio"),
    "blade_structure.mode_damping": Field("-", "map", "0..1", "damping ratio per mode (flap_1, flap_2, edge_1)",
                                          False, bound="damping_ratio"),
    "blade_structure.mode_shapes": Field("-", "map", "any", "ElastoDyn mode-shape coefficients of x^2..x^6 per mode",
                                         False),
    "tower.height": Field("m", "array", "increasing>=0", "elevation above the tower base", bound="tower_station_m"),
    "tower.mass": Field("kg/m", "array", ">0", "mass per unit length", bound="mass_per_length"),
    "tower.fa_stiffness": Field("N m^2", "array", ">0", "fore-aft EI", bound="bending_stiffness"),
    "tower.damping_ratio": Field("-", "float", "0..1", "1st fore-aft mode damping, fraction of critical", bound="damping_ratio"),
    "tower.diameter": Field("m", "array", ">0", "outer diameter at each height (tower potential flow)", False,
                            bound="radius_m"),
    "tower.ss_stiffness": Field("N m^2", "array", ">0", "side-to-side EI (default: fa_stiffness)", False,
                                bound="bending_stiffness"),
    "tower.mode_damping": Field("-", "map", "0..1", "damping ratio per mode (fa_1, fa_2, ss_1, ss_2)", False,
                                bound="damping_ratio"),
    "tower.mode_shapes": Field("-", "map", "any", "ElastoDyn mode-shape coefficients of x^2..x^6 per mode", False),
    "drivetrain.gearbox_ratio": Field("-", "float", ">0", "gearbox ratio n_g (1: direct drive)", bound="gearbox_ratio"),
    "drivetrain.generator_inertia": Field("kg m^2", "float", ">0", "generator inertia about the HSS (J_g)", bound="inertia"),
    "drivetrain.hub_inertia": Field("kg m^2", "float", ">=0", "hub inertia about the shaft", bound="inertia"),
    "drivetrain.shaft_stiffness": Field("N m/rad", "float", ">0", "LSS-equivalent torsional spring (K_ls)", bound="torsional_stiffness"),
    "drivetrain.shaft_damping": Field("N m s/rad", "float", ">=0", "LSS-equivalent torsional damper (B_ls)", bound="torsional_damping"),
    "drivetrain.generator_efficiency": Field("-", "float", "(0,1]", "generator efficiency", bound="efficiency"),
    "drivetrain.rotor_inertia": Field("kg m^2", "float", ">=0", "hub + blades about the shaft (0: compute)", False, bound="inertia"),
    "drivetrain.rotor_damping": Field("N m s/rad", "float", ">=0", "B_r, rotor bearing friction (LSS)", False, bound="torsional_damping"),
    "drivetrain.gearbox_damping": Field("N m s/rad", "float", ">=0", "R_g, gearbox friction (LSS)", False, bound="torsional_damping"),
    "drivetrain.generator_damping": Field("N m s/rad", "float", ">=0", "B_g, generator friction (HSS)", False, bound="torsional_damping"),
    "drivetrain.gearbox_inertia_lss": Field("kg m^2", "float", ">=0", "J_G1 (0: small default)", False, bound="inertia"),
    "drivetrain.gearbox_inertia_hss": Field("kg m^2", "float", ">=0", "J_G2 (0: small default)", False, bound="inertia"),
    "drivetrain.hss_stiffness": Field("N m/rad", "float", ">=0", "K_hs (0: stiff default)", False, bound="torsional_stiffness"),
    "drivetrain.hss_damping": Field("N m s/rad", "float", ">=0", "B_hs (used when K_hs is given)", False, bound="torsional_damping"),
    "operation.rated_power": Field("W", "float", ">0", "rated electrical power", bound="power_w"),
    "operation.rated_rotor_speed": Field("rad/s", "float", ">0", "rated rotor speed", bound="rotor_speed"),
    "operation.cut_in": Field("m/s", "float", ">=0", "cut-in wind speed", bound="wind_speed"),
    "operation.rated_wind": Field("m/s", "float", ">=0", "rated wind speed (0: unknown)", bound="wind_speed"),
    "operation.cut_out": Field("m/s", "float", ">0", "cut-out wind speed", bound="wind_speed"),
    "operation.min_rotor_speed": Field("rad/s", "float", ">=0", "minimum rotor speed", False, bound="rotor_speed"),
    "airfoils": Field("-", "map", "any", "airfoil name -> {thickness, source, polars}"),
}

# Per-airfoil fields, checked for every entry of `airfoils`.
AIRFOIL_FIELDS: dict[str, Field] = {
    "thickness": Field("-", "float", ">=0", "relative thickness t/c (0: unknown)", False, bound="thickness"),
    "source": Field("-", "str", "any", "origin of the polar", False),
    "polars": Field("-", "list", "any", "one or more tables"),
}
POLAR_FIELDS: dict[str, Field] = {
    "re": Field("-", "float", ">=0", "Reynolds number (0: unknown)", False, bound="reynolds"),
    "alpha": Field("rad", "array", "increasing", "angle of attack", bound="polar_angle_rad"),
    "cl": Field("-", "array", "any", "lift coefficient", bound="lift_coefficient"),
    "cd": Field("-", "array", ">=0", "drag coefficient", bound="drag_coefficient"),
    "cm": Field("-", "array", "any", "pitching-moment coefficient (zeros if not given)", bound="moment_coefficient"),
    "ua_alpha0": Field("rad", "float", "any", "AeroDyn UA constant alpha0, zero-lift angle", False, bound="angle_rad"),
    "ua_cn_alpha": Field("1/rad", "float", ">0", "AeroDyn UA constant C_nalpha, normal-force slope", False),
    "ua_cd0": Field("-", "float", ">=0", "AeroDyn UA constant Cd0, drag at zero lift", False,
                    bound="drag_coefficient"),
}

SAME_LENGTH = {
    "blade_aero": ("r", "chord", "twist", "airfoil"),
    "blade_structure": ("span", "mass", "flap_stiffness", "edge_stiffness"),
    "tower": ("height", "mass", "fa_stiffness"),
}
OPTIONAL_SAME_LENGTH = {"tower": ("ss_stiffness",)}
MODE_NAMES = {"blade_structure": ("flap_1", "flap_2", "edge_1"), "tower": ("fa_1", "fa_2", "ss_1", "ss_2")}
N_SHAPE_COEFFICIENTS = 5  # ElastoDyn: coefficients of x^2 .. x^6
SHAPE_SUM_TOLERANCE = 0.0015  # ElastoDyn (ValidateModeShapeCoeffs): the coefficients add to 1 within 0.0015


def _lookup(data: dict, dotted: str):
    node = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return _MISSING
        node = node[part]
    return node


_MISSING = object()


def _check_number(value, name: str, field: Field, where: str, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(name, value, f"a number in {field.unit}", where)
    if integer and (not isinstance(value, int)):
        raise InputError(name, value, "an integer", where)
    if not math.isfinite(value):
        raise InputError(name, value, "a finite number", where)
    _check_constraint(float(value), name, field, where)
    if field.bound:
        bounds.check(field.bound, value, name, where)
    return value


def _check_constraint(value: float, name: str, field: Field, where: str) -> None:
    rule = field.constraint
    unit = f" {field.unit}" if field.unit not in ("-", "") else ""
    if rule == ">0" and not value > 0:
        raise InputError(name, value, f"a positive value{unit}", where)
    if rule in (">=0", "increasing>=0") and not value >= 0:
        raise InputError(name, value, f"a non-negative value{unit}", where)
    if rule == "0..1" and not 0 <= value <= 1:
        raise InputError(name, value, "a fraction between 0 and 1", where)
    if rule == "(0,1]" and not 0 < value <= 1:
        raise InputError(name, value, "a fraction in (0, 1]", where)


def _check_array(value, name: str, field: Field, where: str) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise InputError(name, value if not isinstance(value, list) else "[]",
                         f"a non-empty list of numbers in {field.unit}", where)
    for index, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
            raise InputError(f"{name}[{index}]", item, f"a finite number in {field.unit}", where)
        _check_constraint(float(item), f"{name}[{index}]", field, where)
        if field.bound:
            bounds.check(field.bound, item, f"{name}[{index}]", where)
    array = np.asarray(value, dtype=float)
    if field.constraint.startswith("increasing") and len(array) > 1:
        steps = np.diff(array)
        if np.any(steps <= 0):
            bad = int(np.argmax(steps <= 0)) + 1
            raise InputError(f"{name}[{bad}]", value[bad], f"values increasing along {name}", where)
    return array


def _check_field(value, name: str, field: Field, where: str):
    if field.kind == "str":
        if not isinstance(value, str):
            raise InputError(name, value, "a text string", where)
    elif field.kind == "int":
        _check_number(value, name, field, where, integer=True)
    elif field.kind == "float":
        _check_number(value, name, field, where)
    elif field.kind == "array":
        _check_array(value, name, field, where)
    elif field.kind == "names":
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            raise InputError(name, value, "a non-empty list of airfoil names", where)
    elif field.kind == "map":
        if not isinstance(value, dict):
            raise InputError(name, value, "a mapping", where)
    elif field.kind == "list":
        if not isinstance(value, list) or not value:
            raise InputError(name, value, "a non-empty list", where)


def validate(data, where: str = "") -> None:
    """Check a parsed turbine file; raise InputError naming `where` and the field."""
    if not isinstance(data, dict):
        raise InputError("turbine file", type(data).__name__, "a YAML mapping of turbine fields", where)
    known_top = {name.split(".")[0] for name in FIELDS}
    for key in data:
        if key not in known_top:
            raise InputError(str(key), None, f"one of the turbine fields {sorted(known_top)}", where)
    for name, field in FIELDS.items():
        value = _lookup(data, name)
        if value is _MISSING:
            if field.required:
                raise InputError(name, None, f"this field to be present ({field.doc}, {field.unit})", where)
            continue
        _check_field(value, name, field, where)
    if data["format"] != FORMAT:
        raise InputError("format", data["format"], f"'{FORMAT}'", where)
    for group, names in SAME_LENGTH.items():
        sizes = {n: len(data[group][n]) for n in names}
        first = names[0]
        for n in names[1:]:
            if sizes[n] != sizes[first]:
                raise InputError(f"{group}.{n}", f"{sizes[n]} values",
                                 f"{sizes[first]} values, as many as {group}.{first}", where)
        for n in OPTIONAL_SAME_LENGTH.get(group, ()):
            if n in data[group] and len(data[group][n]) != sizes[first]:
                raise InputError(f"{group}.{n}", f"{len(data[group][n])} values",
                                 f"{sizes[first]} values, as many as {group}.{first}", where)
        for key in data[group]:
            if f"{group}.{key}" not in FIELDS:
                raise InputError(f"{group}.{key}", None, f"one of {list(names)} or the scalar fields", where)
    for group, modes in MODE_NAMES.items():
        _check_mode_maps(data[group], group, modes, where)
    if "nacelle_cm" in data and len(data["nacelle_cm"]) != 3:
        raise InputError("nacelle_cm", data["nacelle_cm"], "3 values (downwind, left, up) in m", where)
    for key in data["drivetrain"]:
        if f"drivetrain.{key}" not in FIELDS:
            raise InputError(f"drivetrain.{key}", None, "a known drivetrain field", where)
    for key in data["operation"]:
        if f"operation.{key}" not in FIELDS:
            raise InputError(f"operation.{key}", None, "a known operation field", where)
    for key, value in data.get("published_frequencies", {}).items():
        _check_number(value, f"published_frequencies.{key}", FIELDS["published_frequencies"], where)

    if not data["tip_radius"] > data["hub_radius"]:
        raise InputError("tip_radius", data["tip_radius"], f"more than hub_radius = {data['hub_radius']}", where)
    r = data["blade_aero"]["r"]
    if r[0] < data["hub_radius"] * (1 - 1e-9):
        raise InputError("blade_aero.r[0]", r[0], f"at least hub_radius = {data['hub_radius']} m", where)
    if abs(r[-1] - data["tip_radius"]) > 1e-3 * data["tip_radius"]:
        raise InputError(f"blade_aero.r[{len(r) - 1}]", r[-1], f"the tip radius {data['tip_radius']} m", where)
    span = data["blade_structure"]["span"]
    if span[0] != 0:
        raise InputError("blade_structure.span[0]", span[0], "0 (the blade root)", where)
    length = data["tip_radius"] - data["hub_radius"]
    if abs(span[-1] - length) > 1e-3 * length:
        raise InputError(f"blade_structure.span[{len(span) - 1}]", span[-1],
                         f"the blade length tip_radius - hub_radius = {length} m", where)
    if len(span) < 2:
        raise InputError("blade_structure.span", span, "at least 2 stations", where)
    height = data["tower"]["height"]
    if "diameter" in data["tower"] and len(data["tower"]["diameter"]) != len(height):
        raise InputError("tower.diameter", f"{len(data['tower']['diameter'])} values",
                         f"{len(height)} values, as many as tower.height", where)
    if height[0] != 0 or len(height) < 2:
        raise InputError("tower.height", height[:3], "at least 2 stations starting at 0 (the base)", where)

    airfoils = data["airfoils"]
    if not airfoils:
        raise InputError("airfoils", {}, "at least one airfoil", where)
    for name, entry in airfoils.items():
        prefix = f"airfoils.{name}"
        if not isinstance(entry, dict):
            raise InputError(prefix, entry, "a mapping with thickness, source, polars", where)
        for key in entry:
            if key not in AIRFOIL_FIELDS:
                raise InputError(f"{prefix}.{key}", None, f"one of {list(AIRFOIL_FIELDS)}", where)
        for key, field in AIRFOIL_FIELDS.items():
            if key not in entry:
                if field.required:
                    raise InputError(f"{prefix}.{key}", None, "this field to be present", where)
                continue
            _check_field(entry[key], f"{prefix}.{key}", field, where)
        for index, polar in enumerate(entry["polars"]):
            ppre = f"{prefix}.polars[{index}]"
            if not isinstance(polar, dict):
                raise InputError(ppre, polar, "a mapping with re, alpha, cl, cd, cm", where)
            for key in polar:
                if key not in POLAR_FIELDS:
                    raise InputError(f"{ppre}.{key}", None, f"one of {list(POLAR_FIELDS)}", where)
            for key, field in POLAR_FIELDS.items():
                if key not in polar:
                    if field.required:
                        raise InputError(f"{ppre}.{key}", None, "this field to be present", where)
                    continue
                _check_field(polar[key], f"{ppre}.{key}", field, where)
            n_alpha = len(polar["alpha"])
            for key in ("cl", "cd", "cm"):
                if len(polar[key]) != n_alpha:
                    raise InputError(f"{ppre}.{key}", f"{len(polar[key])} values",
                                     f"{n_alpha} values, as many as alpha", where)
    for index, name in enumerate(data["blade_aero"]["airfoil"]):
        if name not in airfoils:
            raise InputError(f"blade_aero.airfoil[{index}]", name,
                             f"an airfoil id defined under airfoils ({', '.join(sorted(airfoils))})", where)


def _check_mode_maps(group_data: dict, group: str, modes: tuple, where: str) -> None:
    """mode_damping: mode -> ratio in 0..1; mode_shapes: mode -> 5 coefficients adding to 1."""
    for key, value in group_data.get("mode_damping", {}).items():
        name = f"{group}.mode_damping.{key}"
        if key not in modes:
            raise InputError(name, None, f"a mode name, one of {list(modes)}", where)
        _check_number(value, name, FIELDS[f"{group}.mode_damping"], where)
    for key, value in group_data.get("mode_shapes", {}).items():
        name = f"{group}.mode_shapes.{key}"
        if key not in modes:
            raise InputError(name, None, f"a mode name, one of {list(modes)}", where)
        if (not isinstance(value, list) or len(value) != N_SHAPE_COEFFICIENTS
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in value)):
            raise InputError(name, value, f"{N_SHAPE_COEFFICIENTS} finite coefficients of x^2 .. x^6", where)
        if abs(sum(value) - 1.0) > SHAPE_SUM_TOLERANCE:
            raise InputError(name, sum(value), "coefficients adding to 1 (shape normalised to 1 at the tip)", where)


def markdown_table() -> str:
    """The field table as Markdown (for docs/turbines.md); `bound` names the range of
    windtwin.bounds the values must lie in."""
    lines = ["| field | unit | type | constraint | bound | required | meaning |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    rows = [(name, f) for name, f in FIELDS.items()]
    rows += [(f"airfoils.<name>.{name}", f) for name, f in AIRFOIL_FIELDS.items()]
    rows += [(f"airfoils.<name>.polars[k].{name}", f) for name, f in POLAR_FIELDS.items()]
    for name, field in rows:
        limit = _bound_text(field.bound)
        lines.append(f"| `{name}` | {field.unit} | {field.kind} | {field.constraint} | {limit} | "
                     f"{'yes' if field.required else 'no'} | {field.doc} |")
    return "\n".join(lines)


def _bound_text(name: str) -> str:
    if not name:
        return ""
    b = bounds.bound(name)
    return f"{'(' if b.lo_open else '['}{b.lo:g}, {b.hi:g}]"
