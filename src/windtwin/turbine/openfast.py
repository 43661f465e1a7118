"""Importer of an OpenFAST deck (v3 to v5) into a `Turbine`.

Follows the files the way OpenFAST does: the .fst main file names the ElastoDyn main file
(`EDFile`), the AeroDyn file (`AeroFile`) and ServoDyn (`ServoFile`); ElastoDyn names the
blade (`BldFile1`, or `BldFile(1)` in v3 decks) and tower (`TwrFile`) files; AeroDyn names
the airfoil polars (`AFNames`) and the blade file (`ADBlFile(1)`); ServoDyn's `DLL_InFile`
may name the controller's input file, which gives the rated power and speeds: a ROSCO
DISCON.IN (`VS_RtPwr`, `VS_RefSpd`, `VS_MinOMSpd`) or a DTU Basic Controller file
(`constant 1`, `2`, `3`: rated power kW, minimum and rated rotor speed rad/s; Hansen and
Henriksen 2013, "Basic DTU Wind Energy controller", DTU Wind Energy E-0028). Quantities are
converted to SI and radians; ElastoDyn's adjustment factors (AdjBlMs, AdjFlSt, AdjEdSt,
AdjTwMa, AdjFASt, AdjSSSt) are applied, as ElastoDyn applies them (ElastoDyn input-file
documentation; Jonkman and Buhl 2005, FAST User's Guide, NREL/EL-500-38230). Tables are
located by their column names, not positions; labels in any spelling OpenFAST accepts
(`windtwin.turbine.fastfile`). For the assumed-modes structure the per-mode damping ratios,
the mode-shape polynomial coefficients, the side-to-side stiffness, the nacelle CM (NacCMxn,
NacCMyn, NacCMzn) and the apex height above the tower top (Twr2Shft + OverHang sin(ShftTilt))
are read too; the modal stiffness tuners (FlStTunr, FAStTunr, SSStTunr) are not (1 in the
NREL 5-MW deck).

What the twin models, and so what is imported: an onshore turbine, or a fixed-bottom one
whose tower is clamped at ElastoDyn's TowerBsHt (the substructure of SubDyn or ExtPtfm below
it is left out, as the windIO importer leaves out the monopile). Refused with one line naming
the switch: a floating platform (a mooring system, or HydroDyn with platform degrees of
freedom and no substructure), a marine hydrokinetic turbine (MHK), more than one rotor,
Simplified ElastoDyn (no blade or tower structure) and aerodynamics other than AeroDyn.
With BeamDyn blades (CompElast = 2) the ElastoDyn blade file the deck also names is read.

Why not openfast-io's reader (`openfast_io.FAST_reader.InputReader_OpenFAST`, 5.0.0): it
reads every line at its position in one version's layout, so it fails on five of the nine
decks of the rosco package (the older .fst of 5MW_Land_Simulink, the BeamDyn file of
BAR_10, the HydroDyn files of the IEA-15 monopile decks), and a deck of another version
would be read shifted by a line without an error.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from windtwin.errors import InputError
from windtwin.turbine.airfoilinfo import read_airfoilinfo
from windtwin.turbine.fastfile import FastFile
from windtwin.turbine.model import (
    BladeAero, BladeStructure, Drivetrain, Operation, Tower, Turbine,
)

MOORING = {1: "MAP++", 2: "FEAMooring", 3: "MoorDyn", 4: "OrcaFlex"}
PLATFORM_DOFS = ("PtfmSgDOF", "PtfmSwDOF", "PtfmHvDOF", "PtfmRDOF", "PtfmPDOF", "PtfmYDOF")
ONLY = "the twin models onshore and fixed-bottom wind turbines"


def _need(columns: dict, name: str, fast: FastFile) -> np.ndarray:
    key = name.lower()
    if key not in columns:
        raise InputError(name, None, f"a table column named {name} (found {list(columns)})", where=str(fast.path))
    return columns[key]


def _table(fast: FastFile, header_label: str, count_label: str) -> dict[str, np.ndarray]:
    return fast.columns(header_label, count_label)[0]


def _switch(fst: FastFile, label: str, default: int) -> int:
    return fst.int(label, start=0) if fst.has(label) else default


def check_supported(fst: FastFile) -> None:
    """Refuse, with one line naming the switch, a deck the twin does not model."""
    def refuse(label, value, expected):
        index = fst.find(label, start=0)
        raise InputError(label, value, f"{expected}; {ONLY}", where=fst.where(index))

    mhk = _switch(fst, "MHK", 0)
    if mhk != 0:
        refuse("MHK", mhk, "0 (not an MHK turbine): this deck is a marine hydrokinetic turbine")
    if _switch(fst, "NRotors", 1) != 1:
        refuse("NRotors", _switch(fst, "NRotors", 1), "1 rotor")
    mooring = _switch(fst, "CompMooring", 0)
    if mooring != 0:
        refuse("CompMooring", mooring,
               f"0 (no mooring): this deck has a moored floating platform ({MOORING.get(mooring, 'mooring')})")
    elast = _switch(fst, "CompElast", 1)
    if elast not in (1, 2):
        refuse("CompElast", elast, "1 or 2 (ElastoDyn, with BeamDyn blades): Simplified ElastoDyn "
               "has no blade or tower structure")
    aero = _switch(fst, "CompAero", 2)
    if aero != 2:
        refuse("CompAero", aero, "2 (AeroDyn): the twin's BEM needs AeroDyn's blade and polars")


def check_fixed(fst: FastFile, ed: FastFile) -> None:
    """HydroDyn on a platform that moves and has no substructure model: a floating platform."""
    hydro, sub = _switch(fst, "CompHydro", 0), _switch(fst, "CompSub", 0)
    free = [dof for dof in PLATFORM_DOFS if ed.has(dof) and ed.bool(dof, start=0)]
    if hydro != 0 and sub == 0 and free:
        index = fst.find("CompHydro", start=0)
        raise InputError("CompHydro", hydro, f"0, or a substructure (CompSub): HydroDyn with the platform "
                         f"free in {', '.join(free)} is a floating platform; {ONLY}", where=fst.where(index))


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
    for line in FastFile(path, header_lines=0, field="DLL_InFile").lines:
        head, bang, tail = line.partition("!")
        parts, label = head.split(), tail.split()
        if not bang or len(parts) != 1 or not label:
            continue
        try:
            values[label[0]] = float(parts[0])
        except ValueError:
            continue
    return values


_DTU_CONSTANT = re.compile(r"^\s*constant\s+(\d+)\s+(\S+)", re.IGNORECASE)


def read_dtu_constants(path: Path) -> dict[int, float]:
    """`constant N value` lines of a DTU Basic Controller input file (HAWC2 DLL init block)."""
    values: dict[int, float] = {}
    for line in FastFile(path, header_lines=0, field="DLL_InFile").lines:
        match = _DTU_CONSTANT.match(line)
        if match:
            try:
                values[int(match.group(1))] = float(match.group(2))
            except ValueError:
                continue
    return values


def controller_facts(servo: FastFile, gearbox_ratio: float) -> dict[str, float]:
    """Rated power (W), rated and minimum rotor speed (rad/s) from the controller's input
    file; the keys present are those the file gives. Refuses a non-finite value."""
    pitch_mode, torque_mode = _switch(servo, "PCMode", 0), _switch(servo, "VSContrl", 0)
    facts: dict[str, float] = {}
    if torque_mode == 1:  # ServoDyn's simple variable-speed controller
        rated_speed = servo.float("VS_RtGnSp", start=0) * math.pi / 30.0
        facts = {"rated_power": servo.float("VS_RtTq", start=0) * rated_speed,
                 "rated_rotor_speed": rated_speed / gearbox_ratio}
    uses_dll = 5 in (pitch_mode, torque_mode)
    if servo.has("DLL_InFile") and (uses_dll or _names_a_file(servo, "DLL_InFile")):
        infile = servo.file_path("DLL_InFile", start=0)
        rosco = read_discon(infile)
        dtu = read_dtu_constants(infile)
        if "VS_RtPwr" in rosco:
            facts["rated_power"] = rosco["VS_RtPwr"]
            if "VS_RefSpd" in rosco:
                facts["rated_rotor_speed"] = rosco["VS_RefSpd"] / gearbox_ratio
            if "VS_MinOMSpd" in rosco:
                facts["min_rotor_speed"] = rosco["VS_MinOMSpd"] / gearbox_ratio
        elif 1 in dtu:
            facts["rated_power"] = dtu[1] * 1e3
            if 3 in dtu:
                facts["rated_rotor_speed"] = dtu[3]
            if 2 in dtu:
                facts["min_rotor_speed"] = dtu[2]
        for key, value in facts.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(key, value, "a finite value >= 0", where=str(infile))
    return facts


def _names_a_file(fast: FastFile, label: str) -> bool:
    token, _ = fast.raw(label, start=0)
    return (fast.path.parent / token.lstrip("@")).is_file()


def _blade_structure(ed: FastFile, blade_length: float) -> tuple[BladeStructure, FastFile]:
    blade_file = FastFile(ed.file_path("BldFile(1)", start=0))
    columns = _table(blade_file, "BMassDen", "NBlInpSt")
    structure = BladeStructure(
        span=_need(columns, "BlFract", blade_file) * blade_length,
        mass=_need(columns, "BMassDen", blade_file) * blade_file.float("AdjBlMs", start=0),
        flap_stiffness=_need(columns, "FlpStff", blade_file) * blade_file.float("AdjFlSt", start=0),
        edge_stiffness=_need(columns, "EdgStff", blade_file) * blade_file.float("AdjEdSt", start=0),
        damping_ratio=blade_file.float("BldFlDmp(1)", start=0) / 100.0,
        mode_damping={name: blade_file.float(label, start=0) / 100.0 for name, label in BLADE_DAMPING.items()},
        mode_shapes={name: _shape(blade_file, label) for name, label in BLADE_SHAPES.items()},
    )
    return structure, blade_file


def _tower(ed: FastFile, aero: FastFile, tower_base: float, tower_top: float) -> tuple[Tower, FastFile]:
    tower_file = FastFile(ed.file_path("TwrFile", start=0))
    columns = _table(tower_file, "TMassDen", "NTwInpSt")
    height = _need(columns, "HtFract", tower_file) * (tower_top - tower_base)
    tower = Tower(
        height=height,
        mass=_need(columns, "TMassDen", tower_file) * tower_file.float("AdjTwMa", start=0),
        fa_stiffness=_need(columns, "TwFAStif", tower_file) * tower_file.float("AdjFASt", start=0),
        damping_ratio=tower_file.float("TwrFADmp(1)", start=0) / 100.0,
        diameter=_tower_diameter(aero, height + tower_base),
        ss_stiffness=_need(columns, "TwSSStif", tower_file) * tower_file.float("AdjSSSt", start=0),
        mode_damping={name: tower_file.float(label, start=0) / 100.0 for name, label in TOWER_DAMPING.items()},
        mode_shapes={name: _shape(tower_file, label) for name, label in TOWER_SHAPES.items()},
    )
    return tower, tower_file


def _airfoil_paths(aero: FastFile) -> list[Path]:
    n_af = aero.int("NumAFfiles", start=0)
    if n_af < 1:
        raise InputError("NumAFfiles", n_af, "at least 1 airfoil file", where=str(aero.path))
    aero.cursor = aero.first_line
    paths = []
    for index, name in enumerate(aero.list_after("AFNames", n_af)):
        path = (aero.path.parent / name.strip('"')).resolve()
        if not path.is_file():
            raise InputError(f"AFNames[{index + 1}]", name, f"an existing file (not found: {path})",
                             where=str(aero.path))
        paths.append(path)
    return paths


def _blade_aero(aero: FastFile, hub_radius: float, af_names: list[str]) -> tuple[BladeAero, FastFile]:
    ad_blade = FastFile(aero.file_path("ADBlFile(1)", start=0))
    columns = _table(ad_blade, "BlSpn", "NumBlNds")
    ids = _need(columns, "BlAFID", ad_blade)
    for index, af_id in enumerate(ids):
        if af_id != int(af_id) or not 1 <= af_id <= len(af_names):
            raise InputError(f"BlAFID[{index + 1}]", float(af_id), f"an airfoil id 1..{len(af_names)}",
                             where=str(ad_blade.path))
    blade_aero = BladeAero(
        r=hub_radius + _need(columns, "BlSpn", ad_blade),
        chord=_need(columns, "BlChord", ad_blade),
        twist=np.radians(_need(columns, "BlTwist", ad_blade)),
        airfoil=[af_names[int(i) - 1] for i in ids],
    )
    return blade_aero, ad_blade


def _air_density(fst: FastFile, aero: FastFile) -> float:
    """The .fst's AirDens (OpenFAST v3+); AeroDyn's in older decks; 1.225 kg/m^3 if neither."""
    for fast in (fst, aero):
        if fast.has("AirDens"):
            token, _ = fast.raw("AirDens", start=0)
            if token.strip('"').lower() != "default":
                return fast.float("AirDens", start=0)
    return 1.225


def _length(fast: FastFile, label: str, positive: bool = True) -> float:
    value = fast.float(label, start=0)
    if positive and value <= 0:
        raise InputError(label, value, "a positive length (m)", where=fast.where(fast.cursor - 1))
    return value
def _tower_diameter(aero: FastFile, elevations: np.ndarray) -> np.ndarray | None:
    """AeroDyn 15's tower diameters (TwrElev, TwrDiam; "Tower Influence and Aerodynamics")
    interpolated linearly at the given elevations (m), or None when the deck has no tower nodes."""
    try:
        n_nodes = aero.int("NumTwrNds", start=0)
    except InputError:
        return None
    if n_nodes < 2:
        return None
    rows, _ = aero.table("NumTwrNds", 2, start=0, header="TwrElev")   # TwrElev, TwrDiam first
    if rows.shape[0] != n_nodes:
        raise InputError("NumTwrNds", rows.shape[0], f"{n_nodes} rows", where=str(aero.path))
    return np.interp(elevations, rows[:, 0], rows[:, 1])


def import_openfast(fst_path: str | Path, *, name: str | None = None, cut_in: float = 3.0,
                    rated_wind: float = 0.0, cut_out: float = 25.0,
                    rated_power: float | None = None) -> Turbine:
    """Read an OpenFAST deck (.fst) into a Turbine (see the module docstring).

    The deck does not hold the wind-speed envelope: `cut_in`, `rated_wind` (0 = unknown) and
    `cut_out` (m/s) are taken from the caller. `rated_power` (W) defaults to the controller
    input file's (ROSCO VS_RtPwr, DTU constant 1) or ServoDyn's simple variable-speed
    controller; without one of these it must be given.
    """
    from windtwin.turbine.turbinefile import validate

    fst = FastFile(fst_path, field="deck")
    check_supported(fst)
    ed = FastFile(fst.file_path("EDFile", start=0))
    check_fixed(fst, ed)
    aero = FastFile(fst.file_path("AeroFile", start=0))

    tip_radius, hub_radius = _length(ed, "TipRad"), _length(ed, "HubRad")
    if hub_radius >= tip_radius:
        raise InputError("HubRad", hub_radius, f"less than TipRad {tip_radius:g} m", where=str(ed.path))
    overhang = ed.float("OverHang", start=0)
    tilt = math.radians(ed.float("ShftTilt", start=0))
    tower_top, tower_base = _length(ed, "TowerHt"), ed.float("TowerBsHt", start=0)
    if tower_base >= tower_top:
        raise InputError("TowerBsHt", tower_base, f"below TowerHt {tower_top:g} m", where=str(ed.path))
    # ElastoDyn's hub height: tower top + Twr2Shft + OverHang sin(ShftTilt) (NREL 5-MW: 90.0 m)
    hub_height = tower_top + ed.float("Twr2Shft", start=0) + overhang * math.sin(tilt)

    blade, blade_file = _blade_structure(ed, tip_radius - hub_radius)
    tower, tower_file = _tower(ed, aero, tower_base, tower_top)
    af_paths = _airfoil_paths(aero)
    airfoils = {}
    for path in af_paths:
        airfoil = read_airfoilinfo(path)
        airfoils[airfoil.name] = airfoil
    blade_aero, ad_blade = _blade_aero(aero, hub_radius, [p.stem for p in af_paths])

    gearbox_ratio = ed.float("GBRatio", start=0)
    if gearbox_ratio <= 0:
        raise InputError("GBRatio", gearbox_ratio, "a gearbox ratio > 0", where=str(ed.path))
    generator_efficiency, facts = 1.0, {}
    if _switch(fst, "CompServo", 1) == 1:
        servo = FastFile(fst.file_path("ServoFile", start=0))
        generator_efficiency = servo.float("GenEff", start=0) / 100.0
        facts = controller_facts(servo, gearbox_ratio)
    drivetrain = Drivetrain(
        gearbox_ratio=gearbox_ratio,
        generator_inertia=ed.float("GenIner", start=0),
        hub_inertia=ed.float("HubIner", start=0),
        shaft_stiffness=ed.float("DTTorSpr", start=0),
        shaft_damping=ed.float("DTTorDmp", start=0),
        generator_efficiency=generator_efficiency,
    )
    if rated_power is None:
        if "rated_power" not in facts:
            raise InputError("rated_power", None, "a value in W (--rated-power): the deck's controller "
                             "input gives none (ROSCO VS_RtPwr, DTU constant 1)", where=str(fst.path))
        rated_power = facts["rated_power"]
    operation = Operation(
        rated_power=rated_power,
        rated_rotor_speed=facts.get("rated_rotor_speed", ed.float("RotSpeed", start=0) * math.pi / 30.0),
        cut_in=cut_in, rated_wind=rated_wind, cut_out=cut_out,
        min_rotor_speed=facts.get("min_rotor_speed", 0.0))

    files = ", ".join(p.name for p in (fst.path, ed.path, blade_file.path, tower_file.path, aero.path, ad_blade.path))
    notes = ""
    if tower_base > 0:
        notes += f"; tower clamped at TowerBsHt = {tower_base:g} m, the substructure below left out"
    if _switch(fst, "CompElast", 1) == 2:
        notes += "; BeamDyn blades (CompElast = 2): the ElastoDyn blade file is used"
    turbine = Turbine(
        name=name or fst.path.stem,
        n_blades=ed.int("NumBl", start=0),
        hub_radius=hub_radius,
        tip_radius=tip_radius,
        hub_height=hub_height,
        precone=math.radians(ed.float("PreCone(1)", start=0)),
        shaft_tilt=tilt,
        overhang=overhang,
        hub_mass=ed.float("HubMass", start=0),
        nacelle_mass=ed.float("NacMass", start=0),
        yaw_bearing_mass=ed.float("YawBrMass", start=0),
        nacelle_cm=(ed.float("NacCMxn", start=0), ed.float("NacCMyn", start=0), ed.float("NacCMzn", start=0)),
        apex_height=ed.float("Twr2Shft", start=0) + overhang * math.sin(tilt),
        blade_aero=blade_aero,
        blade_structure=blade,
        tower=tower,
        drivetrain=drivetrain,
        operation=operation,
        airfoils=airfoils,
        air_density=_air_density(fst, aero),
        source=f"OpenFAST deck {fst.path.name} ({files}; airfoils {', '.join(p.name for p in af_paths)}){notes}",
    )
    validate(turbine, where=str(fst.path))
    return turbine
