"""Importer of an OpenFAST deck into a `Turbine`.

Follows the files the way OpenFAST does: the .fst main file names the ElastoDyn main file
(`EDFile`), the AeroDyn 15 file (`AeroFile`) and ServoDyn (`ServoFile`); ElastoDyn names the
blade (`BldFile(1)`) and tower (`TwrFile`) files; AeroDyn names the airfoil polars (`AFNames`)
and the blade file (`ADBlFile(1)`); ServoDyn's `DLL_InFile` may name a ROSCO DISCON.IN that
gives the rated power and speed. Quantities are converted to SI and radians; ElastoDyn's
adjustment factors (AdjBlMs, AdjFlSt, AdjEdSt, AdjTwMa, AdjFASt, AdjSSSt) are applied, as ElastoDyn
applies them (ElastoDyn input-file documentation; Jonkman and Buhl 2005, FAST User's Guide,
NREL/EL-500-38230). Tables are located by their column names, not positions. For the
assumed-modes structure the per-mode damping ratios, the mode-shape polynomial coefficients,
the side-to-side stiffness, the nacelle CM (NacCMxn, NacCMyn, NacCMzn) and the apex height
above the tower top (Twr2Shft + OverHang sin(ShftTilt)) are read too; the modal stiffness
tuners (FlStTunr, FAStTunr, SSStTunr) are not (1 in the NREL 5-MW deck).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from windtwin.errors import InputError
from windtwin.turbine.airfoilinfo import read_airfoilinfo
from windtwin.turbine.fastfile import FastFile, _tokens
from windtwin.turbine.model import (
    BladeAero, BladeStructure, Drivetrain, Operation, Tower, Turbine,
)


def _columns(fast: FastFile, header_label: str, n_rows: int, count_label: str) -> dict[str, np.ndarray]:
    """The table after the header line holding `header_label`, as {column name: values}."""
    header_index = fast.find(header_label, start=0, anywhere=True)
    names = _tokens(fast.lines[header_index])
    fast.cursor = 0
    rows, first = fast.table(count_label, len(names), start=0, header=header_label)
    if rows.shape[0] != n_rows:
        raise InputError(count_label, rows.shape[0], f"{n_rows} rows", where=fast.where(first))
    return {name.lower(): rows[:, i] for i, name in enumerate(names)}


def _need(columns: dict, name: str, fast: FastFile) -> np.ndarray:
    if name.lower() not in columns:
        raise InputError(name, None, f"a table column named {name} (found {list(columns)})", where=str(fast.path))
    return columns[name.lower()]


# ElastoDyn labels of the per-mode damping ratios (percent) and mode-shape coefficients.
BLADE_DAMPING = {"flap_1": "BldFlDmp(1)", "flap_2": "BldFlDmp(2)", "edge_1": "BldEdDmp(1)"}
BLADE_SHAPES = {"flap_1": "BldFl1Sh", "flap_2": "BldFl2Sh", "edge_1": "BldEdgSh"}
TOWER_DAMPING = {"fa_1": "TwrFADmp(1)", "fa_2": "TwrFADmp(2)", "ss_1": "TwrSSDmp(1)", "ss_2": "TwrSSDmp(2)"}
TOWER_SHAPES = {"fa_1": "TwFAM1Sh", "fa_2": "TwFAM2Sh", "ss_1": "TwSSM1Sh", "ss_2": "TwSSM2Sh"}


def _shape(fast: FastFile, label: str) -> list[float]:
    """ElastoDyn's mode-shape coefficients label(2) .. label(6) (of x^2 .. x^6)."""
    return [fast.float(f"{label}({power})", start=0) for power in range(2, 7)]


def read_discon(path: Path) -> dict[str, float]:
    """Numeric scalars of a ROSCO DISCON.IN file (`value ! Label - description`)."""
    values: dict[str, float] = {}
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return values
    for line in lines:
        if "!" not in line:
            continue
        head, _, tail = line.partition("!")
        parts = head.split()
        label = tail.split()
        if len(parts) != 1 or not label:
            continue
        try:
            values[label[0]] = float(parts[0])
        except ValueError:
            continue
    return values


def import_openfast(fst_path: str | Path, *, name: str | None = None, cut_in: float = 3.0,
                    rated_wind: float = 0.0, cut_out: float = 25.0,
                    rated_power: float | None = None) -> Turbine:
    """Read an OpenFAST deck (.fst) into a Turbine.

    The deck does not hold the wind-speed envelope: `cut_in`, `rated_wind` (0 = unknown) and
    `cut_out` (m/s) are taken from the caller. `rated_power` (W) defaults to ROSCO's
    `VS_RtPwr` when ServoDyn names a DISCON.IN, else it must be given.
    """
    fst = FastFile(fst_path)
    ed = FastFile(fst.file_path("EDFile"))
    aero = FastFile(fst.file_path("AeroFile"))
    air_density = fst.float("AirDens", start=0)

    n_blades = ed.int("NumBl", start=0)
    tip_radius = ed.float("TipRad", start=0)
    hub_radius = ed.float("HubRad", start=0)
    precone = math.radians(ed.float("PreCone(1)", start=0))
    overhang = ed.float("OverHang", start=0)
    tilt = math.radians(ed.float("ShftTilt", start=0))
    tower_top = ed.float("TowerHt", start=0)
    tower_base = ed.float("TowerBsHt", start=0)
    twr2shft = ed.float("Twr2Shft", start=0)
    # ElastoDyn's hub height: tower top + Twr2Shft + OverHang sin(ShftTilt) (NREL 5-MW: 90.0 m)
    hub_height = tower_top + twr2shft + overhang * math.sin(tilt)
    rotor_speed = ed.float("RotSpeed", start=0) * 2 * math.pi / 60

    for label, value in (("TipRad", tip_radius), ("HubRad", hub_radius), ("TowerHt", tower_top)):
        if value <= 0:
            raise InputError(label, value, "a positive length (m)", where=str(ed.path))

    # blade structure (ElastoDyn blade file)
    blade_file = FastFile(ed.file_path("BldFile(1)", start=0))
    n_bl = blade_file.int("NBlInpSt", start=0)
    flap_damping = blade_file.float("BldFlDmp(1)", start=0) / 100.0
    adj_mass = blade_file.float("AdjBlMs", start=0)
    adj_flap = blade_file.float("AdjFlSt", start=0)
    adj_edge = blade_file.float("AdjEdSt", start=0)
    bcols = _columns(blade_file, "BMassDen", n_bl, "NBlInpSt")
    blade_length = tip_radius - hub_radius
    span = _need(bcols, "BlFract", blade_file) * blade_length
    blade = BladeStructure(
        span=span,
        mass=_need(bcols, "BMassDen", blade_file) * adj_mass,
        flap_stiffness=_need(bcols, "FlpStff", blade_file) * adj_flap,
        edge_stiffness=_need(bcols, "EdgStff", blade_file) * adj_edge,
        damping_ratio=flap_damping,
        mode_damping={name: blade_file.float(label, start=0) / 100.0 for name, label in BLADE_DAMPING.items()},
        mode_shapes={name: _shape(blade_file, label) for name, label in BLADE_SHAPES.items()},
    )

    # tower (ElastoDyn tower file)
    tower_file = FastFile(ed.file_path("TwrFile", start=0))
    n_tw = tower_file.int("NTwInpSt", start=0)
    tower_damping = tower_file.float("TwrFADmp(1)", start=0) / 100.0
    adj_tmass = tower_file.float("AdjTwMa", start=0)
    adj_fa = tower_file.float("AdjFASt", start=0)
    tcols = _columns(tower_file, "TMassDen", n_tw, "NTwInpSt")
    tower = Tower(
        height=_need(tcols, "HtFract", tower_file) * (tower_top - tower_base),
        mass=_need(tcols, "TMassDen", tower_file) * adj_tmass,
        fa_stiffness=_need(tcols, "TwFAStif", tower_file) * adj_fa,
        damping_ratio=tower_damping,
        ss_stiffness=_need(tcols, "TwSSStif", tower_file) * tower_file.float("AdjSSSt", start=0),
        mode_damping={name: tower_file.float(label, start=0) / 100.0 for name, label in TOWER_DAMPING.items()},
        mode_shapes={name: _shape(tower_file, label) for name, label in TOWER_SHAPES.items()},
    )

    # aerodynamics (AeroDyn 15 main + blade file + AirfoilInfo polars)
    n_af = aero.int("NumAFfiles", start=0)
    af_paths = [(aero.path.parent / name.strip('"')).resolve() for name in aero.list_after("AFNames", n_af)]
    airfoils = {}
    af_names = []
    for path in af_paths:
        airfoil = read_airfoilinfo(path)
        airfoils[airfoil.name] = airfoil
        af_names.append(airfoil.name)
    ad_blade = FastFile(aero.file_path("ADBlFile(1)", start=0))
    n_nodes = ad_blade.int("NumBlNds", start=0)
    acols = _columns(ad_blade, "BlSpn", n_nodes, "NumBlNds")
    ids = _need(acols, "BlAFID", ad_blade).astype(int)
    for index, af_id in enumerate(ids):
        if not 1 <= af_id <= n_af:
            raise InputError(f"BlAFID[{index + 1}]", int(af_id), f"an airfoil id 1..{n_af}", where=str(ad_blade.path))
    blade_aero = BladeAero(
        r=hub_radius + _need(acols, "BlSpn", ad_blade),
        chord=_need(acols, "BlChord", ad_blade),
        twist=np.radians(_need(acols, "BlTwist", ad_blade)),
        airfoil=[af_names[i - 1] for i in ids],
    )

    # drivetrain and generator
    generator_efficiency = 1.0
    discon: dict[str, float] = {}
    servo_path = fst.file_path("ServoFile", start=0)
    if servo_path.exists():
        servo = FastFile(servo_path)
        generator_efficiency = servo.float("GenEff", start=0) / 100.0
        dll_in = servo.find("DLL_InFile", start=0, required=False)
        if dll_in is not None:
            discon = read_discon(servo.file_path("DLL_InFile", start=0))
    gearbox_ratio = ed.float("GBRatio", start=0)
    drivetrain = Drivetrain(
        gearbox_ratio=gearbox_ratio,
        generator_inertia=ed.float("GenIner", start=0),
        hub_inertia=ed.float("HubIner", start=0),
        shaft_stiffness=ed.float("DTTorSpr", start=0),
        shaft_damping=ed.float("DTTorDmp", start=0),
        generator_efficiency=generator_efficiency,
    )
    if rated_power is None:
        if "VS_RtPwr" not in discon:
            raise InputError("rated_power", None, "a value in W (the deck names no DISCON.IN with VS_RtPwr)",
                             where=str(fst.path))
        rated_power = discon["VS_RtPwr"]
    rated_speed = discon["VS_RefSpd"] / gearbox_ratio if "VS_RefSpd" in discon else rotor_speed
    min_speed = discon.get("VS_MinOMSpd", 0.0) / gearbox_ratio
    operation = Operation(rated_power=rated_power, rated_rotor_speed=rated_speed, cut_in=cut_in,
                          rated_wind=rated_wind, cut_out=cut_out, min_rotor_speed=min_speed)

    files = ", ".join(p.name for p in (fst.path, ed.path, blade_file.path, tower_file.path, aero.path, ad_blade.path))
    return Turbine(
        name=name or fst.path.stem,
        n_blades=n_blades,
        hub_radius=hub_radius,
        tip_radius=tip_radius,
        hub_height=hub_height,
        precone=precone,
        shaft_tilt=tilt,
        overhang=overhang,
        hub_mass=ed.float("HubMass", start=0),
        nacelle_mass=ed.float("NacMass", start=0),
        yaw_bearing_mass=ed.float("YawBrMass", start=0),
        nacelle_cm=(ed.float("NacCMxn", start=0), ed.float("NacCMyn", start=0), ed.float("NacCMzn", start=0)),
        apex_height=twr2shft + overhang * math.sin(tilt),
        blade_aero=blade_aero,
        blade_structure=blade,
        tower=tower,
        drivetrain=drivetrain,
        operation=operation,
        airfoils=airfoils,
        air_density=air_density,
        source=f"OpenFAST deck {fst.path.name} ({files}; airfoils {', '.join(p.name for p in af_paths)})",
    )
