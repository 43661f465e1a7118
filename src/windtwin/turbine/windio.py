"""Importer of a windIO turbine file (IEA Wind Task 37 ontology, windIO 2.x layout).

Read from the file (windIO 2.0 schema, turbine_schema.yaml of the windio package):
assembly (blades, hub height, rated power, cut-in/out), components.blade (reference_axis z for
the blade length, outer_shape chord/twist/airfoils at non-dimensional span, structure
elastic_properties: inertia_matrix mass, stiffness_matrix K44 and K55, the bending
stiffnesses; flapwise is taken as the smaller of the two over the outer 70 % of the span,
because the IEA-15 file's K44 is the larger although the schema text calls it flapwise), components.hub (diameter, cone_angle, elastic_properties mass and inertia[0] about the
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
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

from windtwin.errors import InputError
from windtwin.turbine.model import (
    Airfoil, BladeAero, BladeStructure, Drivetrain, Operation, Polar, Tower, Turbine,
)


def _get(data, dotted: str, where: str):
    node = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise InputError(dotted, None, "this windIO entry to be present", where)
        node = node[part]
    return node


def _series(data, dotted: str, where: str) -> tuple[np.ndarray, np.ndarray]:
    node = _get(data, dotted, where)
    if "grid" not in node or "values" not in node:
        raise InputError(dotted, None, "a {grid, values} pair", where)
    grid = np.asarray(node["grid"], dtype=float)
    values = np.asarray(node["values"], dtype=float)
    if grid.shape != values.shape:
        raise InputError(f"{dotted}.values", f"{values.size} values", f"{grid.size}, as many as grid", where)
    return grid, values


def _positive(name: str, values: np.ndarray, where: str) -> None:
    bad = np.flatnonzero(~(values > 0))
    if bad.size:
        raise InputError(f"{name}[{bad[0]}]", float(values[bad[0]]), "a positive value", where)


def import_windio(path: str | Path, *, name: str | None = None, rated_wind: float = 0.0,
                  default_damping_ratio: float = 0.01) -> Turbine:
    """Read a windIO 2.x turbine file into a Turbine (see the module docstring)."""
    path = Path(path)
    where = str(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError("windio file", where, f"a readable file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise InputError("windio file", where, f"valid YAML ({exc})") from None
    version = str(data.get("windIO_version", ""))
    if not version.startswith("2"):
        raise InputError("windIO_version", version or None, "2.x (the windIO 2 layout)", where)
    asm = _get(data, "assembly", where)
    comp = _get(data, "components", where)
    n_blades = int(_get(asm, "number_of_blades", where))
    hub_height = float(_get(asm, "hub_height", where))

    hub = comp["hub"]
    hub_radius = 0.5 * float(_get(hub, "diameter", where))
    precone = -math.radians(float(hub.get("cone_angle", 0.0)))  # windIO cone > 0 tilts blades upwind = ElastoDyn PreCone < 0
    blade = comp["blade"]
    z_grid, z = _series(blade, "reference_axis.z", where)
    blade_length = float(z[-1] - z[0])
    tip_radius = hub_radius + blade_length

    # aerodynamic stations: chord grid; twist interpolated onto it
    c_grid, chord = _series(blade, "outer_shape.chord", where)
    t_grid, twist_deg = _series(blade, "outer_shape.twist", where)
    twist = np.radians(np.interp(c_grid, t_grid, twist_deg))
    positions = blade["outer_shape"].get("airfoils")
    if not positions:
        raise InputError("components.blade.outer_shape.airfoils", None, "airfoil positions", where)
    pos_span = np.array([float(p["spanwise_position"]) for p in positions])
    pos_name = [str(p["name"]) for p in positions]
    station_af = [pos_name[int(np.argmin(np.abs(pos_span - g)))] for g in c_grid]
    _positive("components.blade.outer_shape.chord.values", chord, where)

    # structure
    ep = _get(blade, "structure.elastic_properties", where)
    s_grid = np.asarray(_get(ep, "inertia_matrix.grid", where), dtype=float)
    mass = np.asarray(_get(ep, "inertia_matrix.mass", where), dtype=float)
    k_grid = np.asarray(_get(ep, "stiffness_matrix.grid", where), dtype=float)
    k44 = np.interp(s_grid, k_grid, np.asarray(_get(ep, "stiffness_matrix.K44", where), dtype=float))
    k55 = np.interp(s_grid, k_grid, np.asarray(_get(ep, "stiffness_matrix.K55", where), dtype=float))
    # The schema text calls K44 flapwise, but in the IEA-15 file K44 is the larger bending
    # stiffness over the outer blade (edgewise, by the blade's shape); the flapwise EI is the
    # smaller one there, whichever index carries it.
    outer = s_grid >= 0.3
    flap, edge = (k44, k55) if np.mean(k44[outer]) <= np.mean(k55[outer]) else (k55, k44)
    _positive("blade inertia_matrix.mass", mass, where)
    _positive("blade stiffness_matrix.K44", flap, where)
    mu_blade = float(ep.get("structural_damping", {}).get("mu", [0.0] * 6)[3 if flap is k44 else 4])

    # tower
    tower = comp["tower"]
    tz_grid, tz = _series(tower, "reference_axis.z", where)
    tep = _get(tower, "structure.elastic_properties", where)
    tm_grid = np.asarray(_get(tep, "inertia_matrix.grid", where), dtype=float)
    t_mass = np.asarray(_get(tep, "inertia_matrix.mass", where), dtype=float)
    tk_grid = np.asarray(_get(tep, "stiffness_matrix.grid", where), dtype=float)
    t_ei = np.interp(tm_grid, tk_grid, np.asarray(_get(tep, "stiffness_matrix.K44", where), dtype=float))
    t_height = np.interp(tm_grid, tz_grid, tz) - tz[0]
    _positive("tower inertia_matrix.mass", t_mass, where)
    _positive("tower stiffness_matrix.K44", t_ei, where)
    mu_tower = float(tep.get("structural_damping", {}).get("mu", [0.0] * 6)[3])

    # drivetrain
    dtc = comp["drivetrain"]
    gear_ratio = float(dtc.get("gearbox", {}).get("gear_ratio", 1.0))
    gen_ep = _get(dtc, "generator.elastic_properties", where)
    dt_ep = _get(dtc, "elastic_properties", where)
    hub_ep = _get(hub, "elastic_properties", where)
    efficiency = float(dtc.get("generator", {}).get("efficiency", dtc.get("gearbox", {}).get("efficiency", 1.0)))
    shaft_tilt = math.radians(float(_get(dtc, "outer_shape.uptilt", where)))
    overhang = -float(_get(dtc, "outer_shape.overhang", where))  # ElastoDyn sign: upwind negative
    drivetrain = Drivetrain(
        gearbox_ratio=gear_ratio,
        generator_inertia=float(gen_ep["inertia"][0]) / gear_ratio**2,  # about the shaft -> HSS
        hub_inertia=float(hub_ep["inertia"][0]),
        shaft_stiffness=float(_get(dt_ep, "spring_constant", where)),
        shaft_damping=float(dt_ep.get("damping_coefficient", 0.0)),
        generator_efficiency=min(1.0, max(efficiency, 1e-6)),
    )
    nacelle_mass = float(_get(dt_ep, "mass", where))
    apex_height = float(dtc["outer_shape"].get("distance_tt_hub", 0.0))  # tower top to hub centre, vertical
    yaw_mass = float(comp.get("yaw", {}).get("elastic_properties", {}).get("mass", 0.0))

    control = data.get("control", {})
    rpm = 2 * math.pi / 60
    operation = Operation(
        rated_power=float(control.get("rated_power", _get(asm, "rated_power", where))),
        rated_rotor_speed=float(_get(control, "rated_rotor_speed", where)) * rpm,
        cut_in=float(asm.get("cut_in_wind_speed", 3.0)),
        rated_wind=rated_wind,
        cut_out=float(asm.get("cut_out_wind_speed", 25.0)),
        min_rotor_speed=float(control.get("min_rotor_speed", 0.0)) * rpm,
    )

    used = sorted(set(station_af))
    airfoils = {}
    for entry in data.get("airfoils", []):
        af_name = str(entry.get("name"))
        if af_name not in used:
            continue
        polars_node = entry.get("polars") or []
        config = next((p for p in polars_node if p.get("configuration", "default") == "default"),
                      polars_node[0] if polars_node else None)
        if not config or not config.get("re_sets"):
            raise InputError(f"airfoils.{af_name}.polars", None, "at least one re_set", where)
        polars = []
        for re_set in config["re_sets"]:
            # windIO 2.x gives angles of attack in degrees (turbine_schema.yaml, grid_aoa)
            alpha = np.radians(np.asarray(re_set["cl"]["grid"], dtype=float))
            cl = np.asarray(re_set["cl"]["values"], dtype=float)
            cd = np.interp(alpha, np.radians(np.asarray(re_set["cd"]["grid"], dtype=float)),
                           np.asarray(re_set["cd"]["values"], dtype=float))
            cm = np.interp(alpha, np.radians(np.asarray(re_set["cm"]["grid"], dtype=float)),
                           np.asarray(re_set["cm"]["values"], dtype=float)) if "cm" in re_set else np.zeros_like(alpha)
            keep = np.concatenate([[True], np.diff(alpha) > 0])
            polars.append(Polar(alpha=alpha[keep], cl=cl[keep], cd=cd[keep], cm=cm[keep],
                                re=float(re_set.get("re", 0.0))))
        airfoils[af_name] = Airfoil(name=af_name, polars=polars, thickness=float(entry.get("rthick", 0.0)),
                                    source=f"windIO file {path.name}, airfoils.{af_name}")
    for af_name in used:
        if af_name not in airfoils:
            raise InputError("components.blade.outer_shape.airfoils", af_name,
                             "an airfoil defined in the top-level airfoils list", where)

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
    return Turbine(
        name=name or str(data.get("name", path.stem)),
        n_blades=n_blades,
        hub_radius=hub_radius,
        tip_radius=tip_radius,
        hub_height=hub_height,
        precone=precone,
        shaft_tilt=shaft_tilt,
        overhang=overhang,
        hub_mass=float(_get(hub_ep, "mass", where)),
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
