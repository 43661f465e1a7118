"""The plausible range of every number a user gives windtwin, with the reason for each bound.

One table, `BOUNDS`, read by every check: the run configuration (windtwin.cosim.config), the
wind section (windtwin.wind.config), the turbine file (windtwin.turbine.schema), the `model`
parameters and the command line (`windtwin.argparsing.cli_number`, an argparse `type=`). A bound is not a design
limit of the model; it is the range outside which a value can only be a mistake (a typo, a
unit slip, a hostile file), chosen wide enough that every preset and every real machine fits
and narrow enough that what passes stays finite in float64 and small in memory. Each entry
names its unit and why its limits are where they are; `markdown_table()` prints them for
docs/reliability.md.

`check(name, value, field, where)` refuses a non-number, a bool, NaN, an infinity and a
value outside the bound with one `InputError(field, value, expected)`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from windtwin.errors import InputError

YEAR_S = 31_557_600.0  # one Julian year, 365.25 d


@dataclass(frozen=True)
class Bound:
    """lo..hi in `unit`; `lo_open`: lo itself excluded; `integer`: whole numbers only."""

    lo: float
    hi: float
    unit: str
    reason: str
    lo_open: bool = False
    integer: bool = False

    def contains(self, value: float) -> bool:
        above = value > self.lo if self.lo_open else value >= self.lo
        return above and value <= self.hi

    def expected(self) -> str:
        kind = "an integer" if self.integer else "a number"
        unit = f" {self.unit}" if self.unit not in ("", "-") else ""
        if self.lo_open:
            span = f"above {_num(self.lo)} and at most {_num(self.hi)}"
        else:
            span = f"from {_num(self.lo)} to {_num(self.hi)}"
        return f"{kind} {span}{unit} ({self.reason})"

    def check(self, value, field: str, where: str = ""):
        """The value (float, or int for an integer bound), or InputError."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(field, value, self.expected(), where)
        if self.integer and not isinstance(value, int):
            raise InputError(field, value, self.expected(), where)
        if not math.isfinite(value) or not self.contains(value):
            raise InputError(field, value, self.expected(), where)
        return int(value) if self.integer else float(value)


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e9 else f"{x:g}"


_V50 = "the IEC 61400-1 class I 50-year extreme gust, V_e50 = 1.4 V_ref = 70 m/s (ed. 3, 6.3.2.1)"

BOUNDS: dict[str, Bound] = {
    # -- time ------------------------------------------------------------------------------
    "duration_s": Bound(0.0, YEAR_S, "s", "at most a year: a design-load record is 10 min to 1 h "
                        "(IEC 61400-1); a run streams to its bag, so memory does not grow with it", lo_open=True),
    "time_s": Bound(0.0, YEAR_S, "s", "a time within the longest run, one year"),
    "rate_hz": Bound(2.0, 10_000.0, "Hz", "2 Hz samples the NREL 5-MW's first blade flap mode "
                     "(0.70 Hz, Jonkman 2009 Table 9-1) above its Nyquist rate; 10 kHz is ten times "
                     "the coupling study's finest rate"),
    "gust_period_s": Bound(0.0, 3600.0, "s", "IEC gusts last 6 to 12 s; an hour-long gust is no gust",
                           lo_open=True),
    "record_dt_s": Bound(0.001, 10.0, "s", "1 ms resolves 500 Hz, far above every turbine mode; "
                         "above 10 s the Kaimal spectrum is cut below 0.05 Hz"),
    "record_samples": Bound(4, 2**22, "samples", "a turbulence record of at most 4 Mi samples "
                            "(58 h at 0.05 s) keeps its synthesis below 200 MB", integer=True),
    # -- wind -------------------------------------------------------------------------------
    "wind_speed": Bound(0.0, 70.0, "m/s", _V50),
    "mean_wind_speed": Bound(0.0, 70.0, "m/s", _V50, lo_open=True),
    "turbulence_intensity": Bound(0.0, 1.0, "-", "IEC categories A+ to C have I_ref 0.18 to 0.12; "
                                  "above 100 % the Kaimal model is no longer turbulence about a mean",
                                  lo_open=True),
    "shear_exponent": Bound(-1.0, 1.0, "-", "IEC's normal profile uses 0.2 and its extreme 0.11; "
                            "measured exponents lie within about -0.3 to 0.8"),
    "seed": Bound(0, 2**63 - 1, "-", "a ROS int64 parameter carries the seed to the nodes", integer=True),
    # -- run and controller -----------------------------------------------------------------
    "elements": Bound(1, 20, "-", "the lumped blade chain: 3 reproduce the paper, more than 20 are "
                      "finer than the NREL 5-MW's 17 aerodynamic stations", integer=True),
    "turbines": Bound(1, 16, "-", "six node processes each: 16 turbines are about 100 DDS participants, "
                      "near the 120 per domain ROS 2 supports on Linux (ROS 2 docs, About Domain ID)",
                      integer=True),
    "pitch_deg": Bound(-90.0, 90.0, "deg", "between reverse and full feather"),
    "generator_torque": Bound(0.0, 1e8, "N m", "five times the IEA 15-MW direct-drive generator's "
                              "rated 19 MN m (15 MW / 0.79 rad/s)"),
    "tip_speed_ratio": Bound(0.0, 30.0, "-", "rotors run near 7 to 10; 30 is beyond any"),
    "rotor_speed_rpm": Bound(0.0, 200.0, "rpm", "utility rotors turn below 20 rpm, small ones below 200"),
    "bem_stations": Bound(2, 1000, "-", "the presets have 17 to 50; 1000 is beyond any blade table",
                          integer=True),
    # -- ROS and command line ---------------------------------------------------------------
    "domain_id": Bound(0, 232, "-", "the highest domain whose DDS ports fit in 16 bits "
                       "(port 7400 + 250 x domain, ROS 2 docs, About Domain ID)", integer=True),
    "timeout_s": Bound(0.0, 3600.0, "s", "the stall watchdog must be on: a node silent for an hour "
                       "is hung", lo_open=True),
    "pace_factor": Bound(0.0, 1000.0, "x real time", "the twin runs a few times real time on two "
                         "cores; use max for as fast as it goes", lo_open=True),
    "play_rate": Bound(0.0, 1000.0, "x recorded pace", "as the pace factor", lo_open=True),
    "wall_s": Bound(0.0, YEAR_S, "s", "a wall-clock duration of at most a year", lo_open=True),
    "wall_or_zero_s": Bound(0.0, YEAR_S, "s", "0 for until stopped, else at most a year"),
    "refresh_s": Bound(0.01, 3600.0, "s", "a redraw between 100 per second and one an hour"),
    "namespace_chars": Bound(0, 200, "characters", "rmw's topic names are at most 247 characters "
                             "(RMW_TOPIC_MAX_NAME_LENGTH, rmw/validate_topic_name.h); 200 leave room for "
                             "the twin's own names under the namespace", integer=True),
    "port": Bound(0, 65535, "-", "a TCP port, 0 for any free one", integer=True),
    "subscribers": Bound(0, 1000, "-", "a count of subscribers to wait for; a thousand is beyond any "
                         "monitoring setup", integer=True),
    "clock_hz": Bound(0.0, 10_000.0, "Hz", "ros2 bag play publishes /clock at 40 Hz by default; above "
                      "10 kHz the clock is faster than any step", lo_open=True),
    "refresh_hz": Bound(0.0, 1000.0, "Hz", "a view refreshed at most a thousand times per second",
                        lo_open=True),
    "deflection_scale": Bound(0.0, 1000.0, "-", "1 draws true scale; a thousand magnifies millimetres to "
                              "metres", lo_open=True),
    # -- turbine file -------------------------------------------------------------------------
    "n_blades": Bound(1, 10, "-", "rotors have one to three blades; ten leaves room", integer=True),
    "radius_m": Bound(0.0, 200.0, "m", "the largest rotors are about 260 m across", lo_open=True),
    "station_m": Bound(0.0, 200.0, "m", "a station along a blade of at most 200 m"),
    "hub_height_m": Bound(0.0, 500.0, "m", "twice the tallest towers built", lo_open=True),
    "tower_station_m": Bound(0.0, 500.0, "m", "a station along a tower of at most 500 m"),
    "chord_m": Bound(0.0, 20.0, "m", "three times the IEA 15-MW's largest chord (5.8 m)", lo_open=True),
    "angle_rad": Bound(-math.pi / 2, math.pi / 2, "rad", "cone, tilt and twist within a quarter turn"),
    "polar_angle_rad": Bound(-math.pi, math.pi, "rad", "a polar spans -180 to 180 deg"),
    "overhang_m": Bound(-50.0, 50.0, "m", "four times the IEA 15-MW's 12 m"),
    "mass_kg": Bound(0.0, 1e7, "kg", "15 times the IEA 15-MW nacelle (645 t)"),
    "mass_per_length": Bound(0.0, 1e6, "kg/m", "16 times the paper's equivalent tower (62.7 t/m)",
                             lo_open=True),
    "bending_stiffness": Bound(0.0, 1e17, "N m^2", "18 times the paper's equivalent tower "
                               "(5.6e15 N m^2), the stiffest preset", lo_open=True),
    "damping_ratio": Bound(0.0, 1.0, "-", "a fraction of critical damping"),
    "air_density": Bound(0.5, 1.5, "kg/m^3", "standard air is 0.74 at 5 km and 1.42 at -25 C at sea level"),
    "frequency_hz": Bound(0.0, 100.0, "Hz", "structural modes of a turbine lie below 100 Hz", lo_open=True),
    "gearbox_ratio": Bound(1.0, 2000.0, "-", "1 for direct drive; the paper prints 857, geared "
                           "turbines have 50 to 150"),
    "inertia": Bound(0.0, 1e11, "kg m^2", "300 times the IEA 15-MW rotor (3.1e8 kg m^2)"),
    "torsional_stiffness": Bound(0.0, 1e13, "N m/rad", "140 times the IEA 15-MW shaft (7e10 N m/rad)"),
    "torsional_damping": Bound(0.0, 1e12, "N m s/rad", "20 000 times the IEA 15-MW shaft's"),
    "efficiency": Bound(0.0, 1.0, "-", "a fraction of the mechanical power", lo_open=True),
    "power_w": Bound(0.0, 1e8, "W", "100 MW, four times the largest turbines built", lo_open=True),
    "rotor_speed": Bound(0.0, 20.0, "rad/s", "utility rotors turn below 2 rad/s, small ones below 20"),
    "thickness": Bound(0.0, 1.0, "-", "relative thickness t/c, 1 for a cylinder"),
    "reynolds": Bound(0.0, 1e9, "-", "the IEA 15-MW blade's polars are for 1e7"),
    "lift_coefficient": Bound(-10.0, 10.0, "-", "airfoils stay within +-3"),
    "drag_coefficient": Bound(0.0, 10.0, "-", "a flat plate across the flow has 2"),
    "moment_coefficient": Bound(-10.0, 10.0, "-", "airfoils stay within +-1"),
    # -- bond-graph parameters (windtwin model) -----------------------------------------------
    "model_parameter": Bound(0.0, 1e15, "SI", "the paper's parameters span 1e-10 (compliances) to "
                             "3e9 (shaft stiffness); within 1e15 the state matrix stays finite"),
}


def bound(name: str) -> Bound:
    return BOUNDS[name]


def check(name: str, value, field: str, where: str = ""):
    """`value` checked against bound `name`, refused with InputError naming `field`."""
    return BOUNDS[name].check(value, field, where)


def markdown_table() -> str:
    """The table as Markdown: name, range, unit, reason."""
    lines = ["| bound | range | unit | reason |", "| --- | --- | --- | --- |"]
    for name, b in BOUNDS.items():
        low = f"({_num(b.lo)}" if b.lo_open else f"[{_num(b.lo)}"
        kind = " integer" if b.integer else ""
        lines.append(f"| `{name}` | {low}, {_num(b.hi)}]{kind} | {b.unit} | {b.reason} |")
    return "\n".join(lines)
