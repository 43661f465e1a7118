"""Parameter presets of the bond graph sub-models: `paper` is the seed paper's Table 5; any
turbine (`nrel5mw`, `iea15mw`, or a windtwin turbine file) gives its reduced parameters.

A turbine's values are those the twin runs with: `windtwin.turbine.reduction.reduce(turbine,
n_elements)`, whose blade, drivetrain and tower groups are keyed as these presets (see
docs/turbines.md for the method); each note names the turbine and its source.

Each preset is a dict name -> (value, unit, note), keyed as docs/design.md fixes (blade I{i},
C{i}, R{i}; drivetrain J_ls ... B_g; tower I_t, C_t, R_t, m_1, m_2). Table 5 of the paper is
printed with garbled exponents and units; every reading below says how it was read, and the
values the table does not give say where they come from. docs/paper-model.md repeats the
table with the consequences (natural frequencies).

Blade split over N lumped elements (the paper gives one mass, one stiffness and one damping
for the whole blade): I{i} = m_b / N (the masses add up to the blade mass); C{i} = 1 / (N K_b)
(N equal springs in series have the blade's total compliance 1 / K_b, so the static tip
deflection under a tip load is that of the paper's single spring); R{i} = N B_b (N equal
dampers in series give B_b).
"""

from __future__ import annotations

import math

from windtwin.errors import InputError
from windtwin.models.blade import check_n_elements

# Table 5 as printed -> value read (SI) -> how it was read.
TABLE5 = {
    "blade_inertia": ("7.5.107 Kg.m2", 7.5e7, "kg m^2", "'7.5.107' read as 7.5e7 (the '.' stands for "
                      "'x10^' throughout the table). Not used: the flapwise chain needs masses, not the "
                      "blade's moment of inertia (which also seems far too large for a 5250 kg blade)."),
    "blade_mass": ("5250Kg", 5250.0, "kg", "as printed"),
    "blade_stiffness": ("1.2738.109 N.m-1", 1.2738e9, "N/m", "'1.2738.109' read as 1.2738e9 N/m, the "
                        "lumped flapwise stiffness of the whole blade"),
    "blade_damping": ("25.69.105 Nmsrad-1", 2.569e6, "N s/m", "'25.69.105' read as 25.69e5; the unit "
                      "N m s/rad is taken as the translational N s/m of the flapwise chain"),
    "nacelle_length": ("3.3m", 3.3, "m", "not used by the structural models"),
    "tower_mass": ("1.6547e10^6 Kg", 1.6547e6, "kg", "'1.6547e10^6' read as 1.6547e6 kg"),
    "tower_inertia": ("8.10^9 Kg.m2", 8e9, "kg m^2", "8e9 kg m^2: inertia of the tower rotating about "
                      "its base"),
    "tower_stiffness": ("2.55.10^10 N.m-1", 2.55e10, "N m/rad", "2.55e10; read as a rotational stiffness "
                        "about the base (with the 8e9 kg m^2 inertia it gives 0.284 Hz, a normal first "
                        "fore-aft tower frequency; read as N/m with the 1.65e6 kg mass it would give "
                        "19.8 Hz, not a tower)"),
    "tower_damping": ("66.710^5 Nmsrad-1", 6.67e6, "N m s/rad", "'66.710^5' read as 66.7e5 N m s/rad "
                      "(rotational, as its unit says)"),
    "rotor_inertia": ("55.10^6 K.m2", 5.5e7, "kg m^2", "'55.10^6' read as 55e6 kg m^2"),
    "generator_inertia": ("390Kg.m2", 390.0, "kg m^2", "as printed"),
    "shaft_stiffness": ("2.710^9 N.m-1", 2.7e9, "N m/rad", "'2.710^9' read as 2.7e9; torsional, so N m/rad"),
    "shaft_damping": ("945.10^3 Nmsrad-1", 9.45e5, "N m s/rad", "945e3"),
    "rotor_damping": ("34600 Nmsrad-1", 34600.0, "N m s/rad", "as printed"),
    "generator_damping": ("3.034 Nmsrad-1", 3.034, "N m s/rad", "as printed"),
    "gearbox_ratio": ("857", 857.0, "-", "as printed (no exponent garbling visible). Note: with it the "
                      "generator referred to the rotor side, n_g^2 J_g = 2.86e8 kg m^2, is 5.2 times the "
                      "rotor inertia; 85.7 would be a more usual ratio but nothing in the text says so"),
}

# Tower height implied by the tower's inertia about the base and its mass, as a uniform rod:
# J = m H^2 / 3 (the paper gives no height).
TOWER_HEIGHT = math.sqrt(3 * TABLE5["tower_inertia"][1] / TABLE5["tower_mass"][1])


def _v(key):
    return TABLE5[key][1]


def paper(n_elements: int = 3) -> dict:
    """The `paper` preset for an N-element blade: name -> (value, unit, note)."""
    n = check_n_elements(n_elements)
    m_b, k_b, b_b = _v("blade_mass"), _v("blade_stiffness"), _v("blade_damping")
    out = {}
    for i in range(1, n + 1):
        out[f"I{i}"] = (m_b / n, "kg", f"blade mass {m_b:g} kg / N (Table 5)")
        out[f"C{i}"] = (1.0 / (n * k_b), "m/N", f"1 / (N K_b), K_b = {k_b:g} N/m (Table 5): N springs in series")
        out[f"R{i}"] = (n * b_b, "N s/m", f"N B_b, B_b = {b_b:g} (Table 5): N dampers in series")
    k_shaft, b_shaft = _v("shaft_stiffness"), _v("shaft_damping")
    out.update({
        "J_ls": (_v("rotor_inertia"), "kg m^2", "Table 5 rotor inertia (rotor + low-speed shaft)"),
        "B_r": (_v("rotor_damping"), "N m s/rad", "Table 5 rotor external damping"),
        "K_ls": (k_shaft, "N m/rad", "Table 5 shaft stiffness"),
        "B_ls": (b_shaft, "N m s/rad", "Table 5 shaft damping"),
        "J_G1": (0.01 * _v("rotor_inertia"), "kg m^2", "not in Table 5: assumed 1 % of the rotor inertia "
                 "(gearbox input stage; windtwin's choice, no source)"),
        "n_g": (_v("gearbox_ratio"), "-", "Table 5 gearbox ratio"),
        "J_G2": (0.01 * _v("generator_inertia"), "kg m^2", "not in Table 5: assumed 1 % of the generator "
                 "inertia (gearbox output stage; windtwin's choice, no source); referred to the rotor "
                 "side it is n_g^2 J_G2 = 2.9e6 kg m^2"),
        "R_g": (0.0, "N m s/rad", "not in Table 5: no gearbox loss"),
        "K_hs": (k_shaft, "N m/rad", "not in Table 5 separately: the table's single shaft stiffness is used "
                 "for both shafts (the high-speed shaft is then effectively rigid: its mode is overdamped, "
                 "real poles up to 2e5 1/s)"),
        "B_hs": (b_shaft, "N m s/rad", "the table's single shaft damping, used for both shafts"),
        "J_g": (_v("generator_inertia"), "kg m^2", "Table 5 generator inertia"),
        "B_g": (_v("generator_damping"), "N m s/rad", "Table 5 generator external damping"),
    })
    h = TOWER_HEIGHT
    out.update({
        "I_t": (_v("tower_inertia") / h ** 2, "kg", f"J_t / H^2 with J_t = 8e9 kg m^2 and H = {h:.2f} m "
                "(from J_t = m_t H^2 / 3, m_t = 1.6547e6 kg): the base-pivot inertia seen at the top"),
        "C_t": (h ** 2 / _v("tower_stiffness"), "m/N", "H^2 / K_t with K_t = 2.55e10 N m/rad (rotational "
                "reading, see TABLE5)"),
        "R_t": (_v("tower_damping") / h ** 2, "N s/m", "c_t / H^2 with c_t = 6.67e6 N m s/rad"),
        "m_1": (1.0, "-", "not in Table 5: mode normalised at the tower top"),
        "m_2": (1.0, "-", "not in Table 5: mode normalised at the tower top"),
    })
    return out


PRESETS = {"paper": paper}

# Units of the reduced parameters, by the name's stem (as the paper preset gives them).
REDUCED_UNITS = {"I": "kg", "C": "m/N", "R": "N s/m", "J_ls": "kg m^2", "J_G1": "kg m^2", "J_G2": "kg m^2",
                 "J_g": "kg m^2", "B_r": "N m s/rad", "B_ls": "N m s/rad", "B_hs": "N m s/rad",
                 "B_g": "N m s/rad", "R_g": "N m s/rad", "K_ls": "N m/rad", "K_hs": "N m/rad", "n_g": "-",
                 "I_t": "kg", "C_t": "m/N", "R_t": "N s/m", "m_1": "-", "m_2": "-"}


def turbine_preset(name: str, n_elements: int = 3) -> dict:
    """A turbine's reduced parameters (a turbine preset name or a turbine file): name ->
    (value, unit, note)."""
    from pathlib import Path

    from windtwin.turbine import PRESETS as TURBINES, load
    from windtwin.turbine.reduction import reduce

    if name not in TURBINES and not Path(name).is_file():
        raise InputError("--preset", name, "paper (Table 5), a turbine preset (" + ", ".join(
            t for t in TURBINES if t != "paper") + ") or a windtwin turbine file")
    turbine = load(name)
    reduced = reduce(turbine, n_elements=check_n_elements(n_elements))
    note = f"reduced from turbine {turbine.name} ({n_elements} blade elements; windtwin.turbine.reduction)"
    out = {}
    for group in (reduced.blade, reduced.drivetrain, reduced.tower):
        for key, value in group.items():
            unit = REDUCED_UNITS.get(key, REDUCED_UNITS.get(key.rstrip("0123456789"), ""))
            out[key] = (float(value), unit, note)
    return out


def preset(name: str, n_elements: int = 3) -> dict:
    """A preset by name (`paper`) or a turbine's reduced parameters (`nrel5mw`, `iea15mw`, a
    turbine file): dict parameter -> (value, unit, note)."""
    if name in PRESETS:
        return PRESETS[name](n_elements)
    return turbine_preset(name, n_elements)


def values(name: str = "paper", n_elements: int = 3) -> dict:
    """The preset's plain numbers: parameter -> value (SI)."""
    return {k: v[0] for k, v in preset(name, n_elements).items()}
