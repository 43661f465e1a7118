"""Test turbines for the aero tests, built here from first principles or from the NREL 5-MW
deck's AeroDyn files (read directly, independent of the turbine loader), and checks of them."""

import sysconfig
from pathlib import Path

import numpy as np
import pytest

from windtwin.turbine.airfoilinfo import read_airfoilinfo
from windtwin.turbine.model import (Airfoil, BladeAero, BladeStructure, Drivetrain, Operation,
                                    Polar, Tower, Turbine)

# the site-packages of the interpreter running the tests (a worktree has no .venv of its own)
DECK = Path(sysconfig.get_paths()["purelib"]) / "Examples/Test_Cases/NREL-5MW"
AERODYN_BLADE = DECK / "NRELOffshrBsline5MW_AeroDyn_blade.dat"
CP_TABLE = DECK / "Cp_Ct_Cq.NREL5MW.txt"
needs_deck = pytest.mark.skipif(not AERODYN_BLADE.exists(), reason="rosco package data not installed")
# AeroDyn15 AFNames order of NRELOffshrBsline5MW_Onshore_AeroDyn15.dat (BlAFID 1..8)
NREL_AIRFOILS = ["Cylinder1", "Cylinder2", "DU40_A17", "DU35_A17", "DU30_A17", "DU25_A17",
                 "DU21_A17", "NACA64_A17"]


def _dummy_parts():
    structure = BladeStructure(span=np.array([0.0, 1.0]), mass=np.ones(2), flap_stiffness=np.ones(2),
                               edge_stiffness=np.ones(2), damping_ratio=0.0)
    tower = Tower(height=np.array([0.0, 1.0]), mass=np.ones(2), fa_stiffness=np.ones(2), damping_ratio=0.0)
    drivetrain = Drivetrain(gearbox_ratio=1.0, generator_inertia=1.0, hub_inertia=1.0,
                            shaft_stiffness=1.0, shaft_damping=0.0, generator_efficiency=1.0)
    operation = Operation(rated_power=1.0, rated_rotor_speed=1.0, cut_in=3.0, rated_wind=10.0, cut_out=25.0)
    return structure, tower, drivetrain, operation


def make_turbine(r, chord, twist, airfoils, airfoil_names, n_blades=3, hub_radius=None,
                 tip_radius=None, precone=0.0, shaft_tilt=0.0, name="test"):
    structure, tower, drivetrain, operation = _dummy_parts()
    r = np.asarray(r, float)
    return Turbine(name=name, n_blades=n_blades,
                   hub_radius=float(r[0] if hub_radius is None else hub_radius),
                   tip_radius=float(r[-1] if tip_radius is None else tip_radius),
                   hub_height=90.0, precone=precone, shaft_tilt=shaft_tilt, overhang=0.0,
                   hub_mass=0.0, nacelle_mass=0.0,
                   blade_aero=BladeAero(r=r, chord=np.asarray(chord, float),
                                        twist=np.asarray(twist, float), airfoil=list(airfoil_names)),
                   blade_structure=structure, tower=tower, drivetrain=drivetrain, operation=operation,
                   airfoils=airfoils)


def full_circle_polar(name, cl_fn, cd_fn, n=721, re=0.0):
    alpha = np.linspace(-np.pi, np.pi, n)
    return Airfoil(name=name, polars=[Polar(alpha=alpha, cl=cl_fn(alpha), cd=cd_fn(alpha),
                                            cm=np.zeros(n), re=re)])


def nrel5mw_from_deck(precone=np.radians(-2.5), shaft_tilt=np.radians(5.0)):
    """NREL 5-MW aerodynamic rotor read from the deck's AeroDyn 15 blade file and polars."""
    rows = np.loadtxt(AERODYN_BLADE, skiprows=6, max_rows=19)
    span, twist, chord, afid = rows[:, 0], np.radians(rows[:, 4]), rows[:, 5], rows[:, 6].astype(int)
    airfoils = {n: read_airfoilinfo(DECK / "Airfoils" / f"{n}.dat") for n in NREL_AIRFOILS}
    hub = 1.5  # ElastoDyn HubRad
    return make_turbine(hub + span, chord, twist, airfoils, [NREL_AIRFOILS[i - 1] for i in afid],
                        hub_radius=hub, tip_radius=63.0, precone=precone, shaft_tilt=shaft_tilt,
                        name="nrel5mw-deck")


def rosco_cp_table():
    """(tsr, pitch_deg, cp) of the deck's Cp_Ct_Cq.NREL5MW.txt (ROSCO toolbox, CCBlade)."""
    lines = CP_TABLE.read_text().splitlines()
    pitch = np.array(lines[4].split(), float)
    tsr = np.array(lines[6].split(), float)
    cp = np.array([line.split() for line in lines[12:12 + len(tsr)]], float)
    return tsr, pitch, cp


@needs_deck
def test_deck_rotor_has_ccblade_stations():
    """The 17 interior stations are CCBlade's NREL 5-MW example stations (r = 2.8667..61.6333)."""
    from windtwin.aero import BEM
    bem = BEM(nrel5mw_from_deck())
    assert bem.n_stations == 17
    assert bem.r[0] == pytest.approx(2.8667) and bem.r[-1] == pytest.approx(61.6333)
    assert bem.chord[4] == pytest.approx(4.652) and np.degrees(bem.twist[4]) == pytest.approx(11.48)


@needs_deck
def test_rosco_table_peak_is_where_the_deck_says():
    tsr, pitch, cp = rosco_cp_table()
    assert cp.shape == (26, 36)
    i, j = np.unravel_index(np.argmax(cp), cp.shape)
    assert (tsr[i], pitch[j]) == (7.5, 0.0)
