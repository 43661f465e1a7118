"""The in-memory description of a turbine, in SI units and radians.

Everything downstream (model reduction, BEM aerodynamics, control tuning, the twin) reads a
`Turbine`; the YAML turbine file, the OpenFAST importer and the windIO importer all produce
one. Field names and units here are the contract; extend, do not rename.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Polar:
    """One airfoil polar table: coefficients against angle of attack (rad, increasing).

    re: Reynolds number of the table (0 if unknown); thickness: relative thickness t/c
    (0 if unknown). cm may be all zeros when the source gives none. ua_alpha0 (rad),
    ua_cn_alpha (1/rad), ua_cd0: the table's unsteady-aerodynamics constants alpha0, C_nalpha
    and Cd0 as an AeroDyn AirfoilInfo file gives them (None where the source gives none; used
    by `aero.unsteady_airfoil: bl_steady`).
    """

    alpha: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    re: float = 0.0
    ua_alpha0: float | None = None
    ua_cn_alpha: float | None = None
    ua_cd0: float | None = None

    @property
    def has_ua(self) -> bool:
        return None not in (self.ua_alpha0, self.ua_cn_alpha, self.ua_cd0)


@dataclass
class Airfoil:
    """A named airfoil with one or more polar tables (several Reynolds numbers possible)."""

    name: str
    polars: list[Polar]
    thickness: float = 0.0
    source: str = ""


@dataclass
class BladeAero:
    """Aerodynamic blade definition at stations along the blade.

    r: distance from the rotor axis (m), increasing, r[0] >= hub radius, r[-1] = tip radius.
    chord (m), twist (rad, positive towards feather, as AeroDyn's BlTwist), airfoil: the name
    of the airfoil at each station (a key of Turbine.airfoils).
    """

    r: np.ndarray
    chord: np.ndarray
    twist: np.ndarray
    airfoil: list[str]


@dataclass
class BladeStructure:
    """Distributed flapwise structural properties along the blade.

    span: distance from the blade root (m), increasing from 0 to the blade length.
    mass: mass per unit length (kg/m); flap_stiffness: EI flapwise (N m^2);
    edge_stiffness: EI edgewise (N m^2); damping_ratio: structural damping of the first flap
    mode as a fraction of critical.

    Added for the assumed-modes structure (both optional, empty when not given):
    mode_damping: damping ratio per mode, keys of BLADE_MODE_NAMES ("flap_1", "flap_2",
    "edge_1"; ElastoDyn's BldFlDmp(1), BldFlDmp(2), BldEdDmp(1)); a missing key takes
    damping_ratio. mode_shapes: ElastoDyn's mode-shape polynomial coefficients of x^2 .. x^6
    (x = span / blade length, the five summing to 1) per mode, same keys (BldFl1Sh, BldFl2Sh,
    BldEdgSh). A turbine whose mode_shapes are given is read as coming from an ElastoDyn deck.
    """

    span: np.ndarray
    mass: np.ndarray
    flap_stiffness: np.ndarray
    edge_stiffness: np.ndarray
    damping_ratio: float
    mode_damping: dict[str, float] = field(default_factory=dict)
    mode_shapes: dict[str, list[float]] = field(default_factory=dict)


BLADE_MODE_NAMES = ("flap_1", "flap_2", "edge_1")
TOWER_MODE_NAMES = ("fa_1", "fa_2", "ss_1", "ss_2")


@dataclass
class Tower:
    """Distributed fore-aft tower properties.

    height: elevation above the tower base (m), increasing from 0 to the tower height;
    mass (kg/m), fa_stiffness: fore-aft EI (N m^2), damping_ratio of the first fore-aft mode.
    diameter (m, at each height; None: not given): the outer diameter, for the tower's
    potential-flow influence on the rotor's inflow (`windtwin.aero.inflow`).

    Added for the assumed-modes structure (optional): ss_stiffness: side-to-side EI (N m^2,
    None: equal to fa_stiffness); mode_damping and mode_shapes as in BladeStructure, keys of
    TOWER_MODE_NAMES ("fa_1", "fa_2", "ss_1", "ss_2"; ElastoDyn's TwrFADmp, TwrSSDmp,
    TwFAM1Sh, TwFAM2Sh, TwSSM1Sh, TwSSM2Sh; x = height / tower height).
    """

    height: np.ndarray
    mass: np.ndarray
    fa_stiffness: np.ndarray
    damping_ratio: float
    diameter: np.ndarray | None = None
    ss_stiffness: np.ndarray | None = None
    mode_damping: dict[str, float] = field(default_factory=dict)
    mode_shapes: dict[str, list[float]] = field(default_factory=dict)


@dataclass
class Drivetrain:
    """Drivetrain: gearbox ratio n_g, inertias (kg m^2), shaft stiffness (N m/rad) and damping
    (N m s/rad), both referred to the low-speed shaft, generator efficiency (0..1).
    hub_inertia is about the shaft axis; rotor_inertia (hub + blades) may be 0 when it is to
    be computed from the blades.

    Added for the paper's three-mass drivetrain (all default 0): rotor_damping B_r (N m s/rad,
    LSS), gearbox_damping R_g (N m s/rad, LSS side of the gearbox), generator_damping B_g
    (N m s/rad, HSS), gearbox_inertia_lss J_G1 (kg m^2, LSS), gearbox_inertia_hss J_G2
    (kg m^2, HSS), hss_stiffness K_hs (N m/rad, HSS) and hss_damping B_hs (N m s/rad, HSS).
    A 0 for J_G1, J_G2 or K_hs means "not given": the reduction then uses small documented
    values (windtwin.turbine.reduction)."""

    gearbox_ratio: float
    generator_inertia: float
    hub_inertia: float
    shaft_stiffness: float
    shaft_damping: float
    generator_efficiency: float
    rotor_inertia: float = 0.0
    rotor_damping: float = 0.0
    gearbox_damping: float = 0.0
    generator_damping: float = 0.0
    gearbox_inertia_lss: float = 0.0
    gearbox_inertia_hss: float = 0.0
    hss_stiffness: float = 0.0
    hss_damping: float = 0.0


@dataclass
class Operation:
    """Operating envelope: rated power (W, electrical), rated rotor speed (rad/s), cut-in,
    rated and cut-out wind speeds (m/s), min rotor speed (rad/s)."""

    rated_power: float
    rated_rotor_speed: float
    cut_in: float
    rated_wind: float
    cut_out: float
    min_rotor_speed: float = 0.0


@dataclass
class Turbine:
    """A complete turbine. Angles in rad; lengths in m; masses in kg.

    Added: yaw_bearing_mass (kg, carried at the tower top with nacelle and hub);
    published_frequencies: natural frequencies (Hz) published for this turbine, keyed as the
    reduction's `frequencies` (e.g. "tower_fa_1_full_rotor", "blade_flap_1"), with their
    source named in `source`.

    Added for the assumed-modes structure (optional): nacelle_cm: nacelle centre of mass from
    the tower top (m; downwind, lateral to the left looking downwind, up: ElastoDyn's NacCMxn,
    NacCMyn, NacCMzn); apex_height: vertical distance from the tower top to the rotor apex (m;
    ElastoDyn's Twr2Shft + OverHang sin(ShftTilt); 0: hub_height minus the tower height, a tower
    standing on the ground).
    """

    name: str
    n_blades: int
    hub_radius: float
    tip_radius: float
    hub_height: float
    precone: float
    shaft_tilt: float
    overhang: float
    hub_mass: float
    nacelle_mass: float
    blade_aero: BladeAero
    blade_structure: BladeStructure
    tower: Tower
    drivetrain: Drivetrain
    operation: Operation
    airfoils: dict[str, Airfoil] = field(default_factory=dict)
    air_density: float = 1.225
    source: str = ""
    yaw_bearing_mass: float = 0.0
    published_frequencies: dict[str, float] = field(default_factory=dict)
    nacelle_cm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    apex_height: float = 0.0
