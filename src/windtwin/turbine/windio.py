"""Importer of a windIO turbine file (IEA Wind Task 37 ontology, windIO 2.x layout).

Read from the file (windIO 2.0 schema, turbine_schema.yaml of the windio package):
assembly (blades, hub height, rated power, cut-in/out), components.blade (reference_axis z for
the blade length, outer_shape chord/twist/airfoils at non-dimensional span, structure
elastic_properties: inertia_matrix mass, stiffness_matrix K44 and K55, the bending
stiffnesses; flapwise is taken as the smaller of the two over the outer 70 % of the span,
because the IEA-15 file's K44 is the larger although the schema text calls it flapwise),
components.hub (diameter, cone_angle, elastic_properties mass and inertia[0] about the
shaft), components.drivetrain (outer_shape uptilt, overhang and distance_tt_hub, gearbox gear_ratio and
efficiency, generator elastic_properties inertia[0] about the shaft, elastic_properties
mass, spring_constant and damping_coefficient of the shaft), components.yaw mass,
components.tower (reference_axis z, elastic_properties inertia_matrix mass and K44 EI),
airfoils (polars, first re_set of the "default" configuration), control (rated, min rotor
speed in rpm).

Assumptions (stated in the turbine's source): the tower is clamped at its lowest
reference-axis station (a monopile below it is left out); structural damping is
windIO's stiffness-proportional mu, converted to a first-mode ratio zeta = mu omega / 2 when
non-zero, else `default_damping_ratio`; blade stations are the outer-shape chord grid and the
airfoil at a station is the nearest airfoil_position label. Angles in the file are degrees
including airfoil polar angles of attack (degrees in windIO 2.x, converted to radians).

The file is read through `windtwin.yamlio.load_yaml` (size, depth, alias limits) and every
value is checked where it is taken: a missing entry, a text where a number belongs
(`number_of_blades: three`), a NaN, a `values` array shorter than its `grid`, a polar whose
angles of attack do not increase: each is one InputError naming the dotted entry, the value
(shortened) and what was expected. A polar is never repaired (no point is dropped).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from windtwin.errors import InputError, shown
from windtwin.turbine.model import (
    Airfoil, BladeAero, BladeStructure, Drivetrain, Operation, Polar, Tower, Turbine,
)
from windtwin.yamlio import load_yaml

_REQUIRED = object()


def _shown(value):
    """A value for a message: a number or short text as it is, anything else shortened."""
    if value is None or isinstance(value, (bool, int, float)) or (isinstance(value, str) and len(value) <= 60):
        return value
    return shown(value, 60)


def _get(data, dotted: str, where: str, default=_REQUIRED, prefix: str = ""):
    """The entry at `dotted` below the mapping `data` (`prefix`: where `data` sits, for the
    message); `default` when absent, if given."""
    node = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            if default is not _REQUIRED:
                return default
            raise InputError(prefix + dotted, None, "this windIO entry to be present", where)
        node = node[part]
    return node


def _mapping(data, dotted: str, where: str, prefix: str = "", default=_REQUIRED) -> dict:
    node = _get(data, dotted, where, default, prefix)
    if not isinstance(node, dict):
        raise InputError(prefix + dotted, _shown(node), "a mapping of windIO entries", where)
    return node


def _number(data, dotted: str, where: str, default=_REQUIRED, prefix: str = "") -> float:
    value = _get(data, dotted, where, default, prefix)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(prefix + dotted, _shown(value), "a finite number", where)
    return float(value)


def _count(data, dotted: str, where: str, prefix: str = "") -> int:
    value = _get(data, dotted, where, prefix=prefix)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(prefix + dotted, _shown(value), "a whole number >= 1", where)
    return value


def _array(data, dotted: str, where: str, prefix: str = "", size: int | None = None) -> np.ndarray:
    """A non-empty list of finite numbers (`size`: exactly that many)."""
    value = _get(data, dotted, where, prefix=prefix)
    name = prefix + dotted
    if not isinstance(value, list) or not value:
        raise InputError(name, _shown(value), "a non-empty list of numbers", where)
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
            raise InputError(f"{name}[{i}]", _shown(item), "a finite number", where)
    if size is not None and len(value) != size:
        raise InputError(name, f"{len(value)} values", f"{size}, as many as its grid", where)
    return np.asarray(value, dtype=float)


def _grid(data, dotted: str, where: str, prefix: str = "") -> np.ndarray:
    """A grid: finite numbers, strictly increasing (a repeated or falling station is refused,
    never dropped)."""
    grid = _array(data, dotted, where, prefix)
    steps = np.diff(grid)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise InputError(f"{prefix}{dotted}[{i}]", float(grid[i]),
                         f"values strictly increasing (the one before is {grid[i - 1]:g})", where)
    return grid


def _series(data, dotted: str, where: str, prefix: str = "") -> tuple[np.ndarray, np.ndarray]:
    """A {grid, values} pair of equal lengths, grid increasing."""
    _mapping(data, dotted, where, prefix)
    grid = _grid(data, f"{dotted}.grid", where, prefix)
    return grid, _array(data, f"{dotted}.values", where, prefix, size=grid.size)


def _positive(name: str, values: np.ndarray, where: str) -> None:
    bad = np.flatnonzero(~(values > 0))
    if bad.size:
        raise InputError(f"{name}[{bad[0]}]", float(values[bad[0]]), "a positive value", where)


def _damping_mu(elastic: dict, index: int, prefix: str, where: str) -> float:
    """mu[index] of windIO's stiffness-proportional structural damping (0 when absent)."""
    if "structural_damping" not in elastic:
        return 0.0
    mu = _array(elastic, "structural_damping.mu", where, prefix, size=6)
    return float(mu[index])


def _polar(re_set, prefix: str, where: str) -> Polar:
    """One re_set: cl on its own angle-of-attack grid (deg), cd and cm interpolated onto it."""
    if not isinstance(re_set, dict):
        raise InputError(prefix, _shown(re_set), "a mapping with cl, cd (and cm) tables", where)
    alpha_deg, cl = _series(re_set, "cl", where, prefix + ".")
    cd_grid, cd = _series(re_set, "cd", where, prefix + ".")
    alpha = np.radians(alpha_deg)
    cm = np.zeros_like(alpha)
    if "cm" in re_set:
        cm_grid, cm_values = _series(re_set, "cm", where, prefix + ".")
        cm = np.interp(alpha, np.radians(cm_grid), cm_values)
    return Polar(alpha=alpha, cl=cl, cd=np.interp(alpha, np.radians(cd_grid), cd), cm=cm,
                 re=_number(re_set, "re", where, 0.0, prefix + "."))


def _airfoils(data, used: list[str], path: Path, where: str) -> dict[str, Airfoil]:
    entries = _get(data, "airfoils", where)
    if not isinstance(entries, list):
        raise InputError("airfoils", _shown(entries), "a list of airfoils", where)
    airfoils = {}
    for k, entry in enumerate(entries):
        if not isinstance(entry, dict) or "name" not in entry:
            raise InputError(f"airfoils[{k}]", _shown(entry), "an airfoil mapping with a name", where)
        af_name = str(entry["name"])
        if af_name not in used:
            continue
        polars_node = entry.get("polars") or []
        if not isinstance(polars_node, list):
            raise InputError(f"airfoils.{af_name}.polars", _shown(polars_node), "a list of polar configurations",
                             where)
        index = next((i for i, p in enumerate(polars_node)
                      if isinstance(p, dict) and p.get("configuration", "default") == "default"), 0)
        config = polars_node[index] if polars_node else None
        if not isinstance(config, dict) or not isinstance(config.get("re_sets"), list) or not config["re_sets"]:
            raise InputError(f"airfoils.{af_name}.polars", None, "at least one re_set", where)
        prefix = f"airfoils.{af_name}.polars[{index}].re_sets"
        polars = [_polar(re_set, f"{prefix}[{i}]", where) for i, re_set in enumerate(config["re_sets"])]
        airfoils[af_name] = Airfoil(name=af_name, polars=polars,
                                    thickness=_number(entry, "rthick", where, 0.0, f"airfoils.{af_name}."),
                                    source=f"windIO file {path.name}, airfoils.{af_name}")
    for af_name in used:
        if af_name not in airfoils:
            raise InputError("components.blade.outer_shape.airfoils", af_name,
                             "an airfoil defined in the top-level airfoils list", where)
    return airfoils


def _station_airfoils(blade: dict, c_grid: np.ndarray, where: str) -> list[str]:
    """The nearest airfoil_position label at each chord station."""
    prefix = "components.blade."
    positions = _get(blade, "outer_shape.airfoils", where, prefix=prefix)
    if not isinstance(positions, list) or not positions:
        raise InputError(prefix + "outer_shape.airfoils", _shown(positions), "a list of airfoil positions", where)
    spans, names = [], []
    for i, entry in enumerate(positions):
        spans.append(_number(entry, "spanwise_position", where, prefix=f"{prefix}outer_shape.airfoils[{i}]."))
        names.append(str(_get(entry, "name", where, prefix=f"{prefix}outer_shape.airfoils[{i}].")))
    spans = np.asarray(spans)
    return [names[int(np.argmin(np.abs(spans - g)))] for g in c_grid]


def import_windio(path: str | Path, *, name: str | None = None, rated_wind: float = 0.0,
                  default_damping_ratio: float = 0.01) -> Turbine:
    """Read a windIO 2.x turbine file into a Turbine (see the module docstring)."""
    from windtwin.turbine.turbinefile import validate

    path = Path(path)
    where = str(path)
    data = load_yaml(path, "windio file")
    if not isinstance(data, dict):
        found = "an empty file" if data is None else f"a YAML {type(data).__name__}"
        raise InputError("windio file", found,
                         "a YAML mapping (a windIO turbine: windIO_version, assembly, components, airfoils)",
                         where)
    version = str(data.get("windIO_version", ""))
    if not version.startswith("2"):
        raise InputError("windIO_version", _shown(version) if version else None, "2.x (the windIO 2 layout)", where)
    asm = _mapping(data, "assembly", where)
    comp = _mapping(data, "components", where)
    n_blades = _count(asm, "number_of_blades", where, "assembly.")
    hub_height = _number(asm, "hub_height", where, prefix="assembly.")

    hub = _mapping(comp, "hub", where, "components.")
    hub_radius = 0.5 * _number(hub, "diameter", where, prefix="components.hub.")
    # windIO cone > 0 tilts blades upwind = ElastoDyn PreCone < 0
    precone = -math.radians(_number(hub, "cone_angle", where, 0.0, "components.hub."))
    blade = _mapping(comp, "blade", where, "components.")
    bp = "components.blade."
    z_grid, z = _series(blade, "reference_axis.z", where, bp)
    blade_length = float(z[-1] - z[0])
    tip_radius = hub_radius + blade_length

    # aerodynamic stations: chord grid; twist interpolated onto it
    c_grid, chord = _series(blade, "outer_shape.chord", where, bp)
    t_grid, twist_deg = _series(blade, "outer_shape.twist", where, bp)
    twist = np.radians(np.interp(c_grid, t_grid, twist_deg))
    station_af = _station_airfoils(blade, c_grid, where)
    _positive(bp + "outer_shape.chord.values", chord, where)

    # structure
    ep = _mapping(blade, "structure.elastic_properties", where, bp)
    ep_prefix = bp + "structure.elastic_properties."
    s_grid = _grid(ep, "inertia_matrix.grid", where, ep_prefix)
    mass = _array(ep, "inertia_matrix.mass", where, ep_prefix, size=s_grid.size)
    k_grid = _grid(ep, "stiffness_matrix.grid", where, ep_prefix)
    k44 = np.interp(s_grid, k_grid, _array(ep, "stiffness_matrix.K44", where, ep_prefix, size=k_grid.size))
    k55 = np.interp(s_grid, k_grid, _array(ep, "stiffness_matrix.K55", where, ep_prefix, size=k_grid.size))
    # The schema text calls K44 flapwise, but in the IEA-15 file K44 is the larger bending
    # stiffness over the outer blade (edgewise, by the blade's shape); the flapwise EI is the
    # smaller one there, whichever index carries it.
    outer = s_grid >= 0.3
    flap, edge = (k44, k55) if np.mean(k44[outer]) <= np.mean(k55[outer]) else (k55, k44)
    _positive("blade inertia_matrix.mass", mass, where)
    _positive("blade stiffness_matrix.K44", flap, where)
    mu_blade = _damping_mu(ep, 3 if flap is k44 else 4, ep_prefix, where)

    # tower
    tower = _mapping(comp, "tower", where, "components.")
    tp = "components.tower."
    tz_grid, tz = _series(tower, "reference_axis.z", where, tp)
    tep = _mapping(tower, "structure.elastic_properties", where, tp)
    tep_prefix = tp + "structure.elastic_properties."
    tm_grid = _grid(tep, "inertia_matrix.grid", where, tep_prefix)
    t_mass = _array(tep, "inertia_matrix.mass", where, tep_prefix, size=tm_grid.size)
    tk_grid = _grid(tep, "stiffness_matrix.grid", where, tep_prefix)
    t_ei = np.interp(tm_grid, tk_grid, _array(tep, "stiffness_matrix.K44", where, tep_prefix, size=tk_grid.size))
    t_height = np.interp(tm_grid, tz_grid, tz) - tz[0]
    _positive("tower inertia_matrix.mass", t_mass, where)
    _positive("tower stiffness_matrix.K44", t_ei, where)
    mu_tower = _damping_mu(tep, 3, tep_prefix, where)

    # drivetrain
    dp = "components.drivetrain."
    dtc = _mapping(comp, "drivetrain", where, "components.")
    gear_ratio = _number(dtc, "gearbox.gear_ratio", where, 1.0, dp)
    if gear_ratio <= 0:
        raise InputError(dp + "gearbox.gear_ratio", gear_ratio, "a gear ratio > 0", where)
    gen_inertia = _array(dtc, "generator.elastic_properties.inertia", where, dp)
    dt_ep = _mapping(dtc, "elastic_properties", where, dp)
    hub_inertia = _array(hub, "elastic_properties.inertia", where, "components.hub.")
    efficiency = _number(dtc, "generator.efficiency", where,
                         _number(dtc, "gearbox.efficiency", where, 1.0, dp), dp)
    drivetrain = Drivetrain(
        gearbox_ratio=gear_ratio,
        generator_inertia=float(gen_inertia[0]) / gear_ratio**2,  # about the shaft -> HSS
        hub_inertia=float(hub_inertia[0]),
        shaft_stiffness=_number(dt_ep, "spring_constant", where, prefix=dp + "elastic_properties."),
        shaft_damping=_number(dt_ep, "damping_coefficient", where, 0.0, dp + "elastic_properties."),
        generator_efficiency=min(1.0, max(efficiency, 1e-6)),
    )
    shaft_tilt = math.radians(_number(dtc, "outer_shape.uptilt", where, prefix=dp))
    overhang = -_number(dtc, "outer_shape.overhang", where, prefix=dp)  # ElastoDyn sign: upwind negative
    nacelle_mass = _number(dt_ep, "mass", where, prefix=dp + "elastic_properties.")
    yaw_mass = _number(comp, "yaw.elastic_properties.mass", where, 0.0, "components.")
    # tower top to hub centre, vertical
    apex_height = _number(dtc, "outer_shape.distance_tt_hub", where, 0.0, dp)

    control = _mapping(data, "control", where, default={})
    rpm = 2 * math.pi / 60
    rated_power = (_number(control, "rated_power", where, prefix="control.") if "rated_power" in control
                   else _number(asm, "rated_power", where, prefix="assembly."))
    operation = Operation(
        rated_power=rated_power,
        rated_rotor_speed=_number(control, "rated_rotor_speed", where, prefix="control.") * rpm,
        cut_in=_number(asm, "cut_in_wind_speed", where, 3.0, "assembly."),
        rated_wind=rated_wind,
        cut_out=_number(asm, "cut_out_wind_speed", where, 25.0, "assembly."),
        min_rotor_speed=_number(control, "min_rotor_speed", where, 0.0, "control.") * rpm,
    )
    airfoils = _airfoils(data, sorted(set(station_af)), path, where)

    def zeta(mu: float, stiff, mass_d, station) -> float:
        if mu <= 0:
            return default_damping_ratio
        from windtwin.turbine.reduction import cantilever_modes
        omega = cantilever_modes(station, mass_d, stiff, n_masses=80, n_modes=1).omega[0]
        return mu * omega / 2.0

    span = s_grid * blade_length
    blade_structure = BladeStructure(span=span, mass=mass, flap_stiffness=flap, edge_stiffness=edge,
                                     damping_ratio=zeta(mu_blade, flap, mass, span))
    tower_model = Tower(height=t_height, mass=t_mass, fa_stiffness=t_ei,
                        damping_ratio=zeta(mu_tower, t_ei, t_mass, t_height))
    try:
        from importlib.metadata import version as package_version
        windio_version = package_version("windio")
    except Exception:  # the package may not be installed: the file is read all the same
        windio_version = "unknown"
    notes = []
    if mu_blade <= 0:
        notes.append(f"blade bending damping not given (mu = 0): {default_damping_ratio:g} of critical assumed")
    if mu_tower <= 0:
        notes.append(f"tower bending damping not given (mu = 0): {default_damping_ratio:g} of critical assumed")
    turbine = Turbine(
        name=name or str(data.get("name", path.stem)),
        n_blades=n_blades,
        hub_radius=hub_radius,
        tip_radius=tip_radius,
        hub_height=hub_height,
        precone=precone,
        shaft_tilt=shaft_tilt,
        overhang=overhang,
        hub_mass=_number(hub, "elastic_properties.mass", where, prefix="components.hub."),
        nacelle_mass=nacelle_mass,
        yaw_bearing_mass=yaw_mass,
        apex_height=apex_height,
        blade_aero=BladeAero(r=hub_radius + c_grid * blade_length, chord=chord, twist=twist,
                             airfoil=station_af),
        blade_structure=blade_structure,
        tower=tower_model,
        drivetrain=drivetrain,
        operation=operation,
        airfoils=airfoils,
        source=(f"windIO {version} file {path.name} (windio package {windio_version}); tower clamped at "
                f"z = {tz[0]:g} m, monopile left out; " + "; ".join(notes)),
    )
    validate(turbine, where=where)
    return turbine
