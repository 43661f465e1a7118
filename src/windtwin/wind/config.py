"""Build a wind input from a configuration mapping (the `wind:` block of a run file).

`from_config({"type": ..., ...}, hub_height, rotor_diameter)`; `parse(mapping)` only checks it
(the run configuration's wind section calls it when it loads). Types and their keys (SI units;
defaults in brackets):

- steady: speed
- step: speed, final_speed, t_start [0]
- ramp: speed, final_speed, t_start [0], duration [10]
- eog: speed, t_start [0], period [10.5], iec keys
- ecd: speed, t_start [0], period [10], sign [+1], gust [15]
- edc: speed, t_start [0], period [6], sign [+1], iec keys
- ews: speed, t_start [0], period [12], sign [+1], orientation [vertical], iec keys
- ntm, etm: speed, seed [0], duration [600], dt [0.05], random_amplitudes [false],
  scale_to_sigma [false], iec keys
- file: path, format [from the extension: csv | hh | bts], time_column, speed_column (csv)

IEC keys: iec_class ['I'] ('I', 'II', 'III'), turbulence_category ['B'] ('A+', 'A', 'B', 'C'),
v_ref and i_ref (override the class tables, for class S). Every type but a TurbSim field
also takes shear_exponent [0], the power-law exponent of the vertical profile with the hub
height as reference (InflowWind's PLExp with RefHt); it shapes the field over the rotor
(`field_from_config`), not the rotor-effective speed, which stays the hub-height speed. A
key that the type does not use is an error, so a misspelt key never goes unnoticed.

`from_config` gives the rotor-effective input (a `WindInput`): for a TurbSim field
(format bts) the velocity averaged over the rotor disc (`RotorAverage`). `field_from_config`
gives the wind over the rotor (a `WindField`, see `windtwin.wind.field`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from windtwin import bounds
from windtwin.errors import InputError
from windtwin.wind.base import Ramp, Steady, Step, WindInput
from windtwin.wind.field import RotorAverage, UniformField, UniformWindFileField, WindField
from windtwin.wind.files import FileWind
from windtwin.wind.full_field import FullField
from windtwin.wind.iec import (ExtremeCoherentGustDirectionChange, ExtremeDirectionChange,
                               ExtremeOperatingGust, ExtremeWindShear, IECSite)
from windtwin.wind.turbulence import extreme_turbulence, normal_turbulence

IEC_KEYS = {"iec_class", "turbulence_category", "v_ref", "i_ref"}
KEYS = {
    "steady": {"speed"},
    "step": {"speed", "final_speed", "t_start"},
    "ramp": {"speed", "final_speed", "t_start", "duration"},
    "eog": {"speed", "t_start", "period"} | IEC_KEYS,
    "ecd": {"speed", "t_start", "period", "sign", "gust", "iec_class", "turbulence_category",
            "v_ref", "i_ref"},
    "edc": {"speed", "t_start", "period", "sign"} | IEC_KEYS,
    "ews": {"speed", "t_start", "period", "sign", "orientation"} | IEC_KEYS,
    "ntm": {"speed", "seed", "duration", "dt", "random_amplitudes", "scale_to_sigma"} | IEC_KEYS,
    "etm": {"speed", "seed", "duration", "dt", "random_amplitudes", "scale_to_sigma"} | IEC_KEYS,
    "file": {"path", "format", "time_column", "speed_column"},
}
KEYS = {kind: keys | {"shear_exponent"} for kind, keys in KEYS.items()}
FILE_FORMATS = ("csv", "hh", "wnd", "bts")
PERIODS = {"eog": 10.5, "ecd": 10.0, "edc": 6.0, "ews": 12.0}  # default gust periods (s)
REQUIRED = {"steady": {"speed"}, "step": {"speed", "final_speed"},
            "ramp": {"speed", "final_speed"}, "file": {"path"}}


def _flag(field: str, value: object) -> bool:
    if isinstance(value, bool):
        return value
    raise InputError(field, value, "true or false")


def _sign(value: object) -> float:
    if isinstance(value, bool) or value not in (1, -1):
        raise InputError("wind.sign", value, "+1 or -1 (the direction of the gust's change)")
    return float(value)


def parse(config: Mapping[str, object]) -> tuple[str, dict]:
    """The wind type and its checked values (defaults filled in), without building anything.

    Checks what can be checked without the turbine: the type, that every key belongs to it,
    the required keys, numbers finite and in range, flags, the seed. The IEC class and
    category letters are checked when the input is built (`IECSite.from_class`).
    """
    if not isinstance(config, Mapping):
        raise InputError("wind", config, "a mapping with a 'type' key")
    kind = str(config.get("type", "")).strip().lower()
    if kind not in KEYS:
        raise InputError("wind.type", config.get("type"), "one of " + ", ".join(sorted(KEYS)))
    allowed = KEYS[kind] | {"type"}
    for key in config:
        if key not in allowed:
            raise InputError(f"wind.{key}", config[key],
                             f"a key of wind type '{kind}': {', '.join(sorted(allowed))}")
    for key in REQUIRED.get(kind, {"speed"}):
        if key not in config:
            raise InputError(f"wind.{key}", None, f"a value (required for wind type '{kind}')")
    c = dict(config)

    def num(key: str, bound: str, default: float | None = None) -> float:
        return bounds.check(bound, c.get(key, default), f"wind.{key}")

    shear = {} if "shear_exponent" not in c else {"shear_exponent": num("shear_exponent", "shear_exponent")}
    if kind == "steady":
        return kind, {"speed": num("speed", "wind_speed"), **shear}
    if kind in ("step", "ramp"):
        values = {"speed": num("speed", "wind_speed"), "final_speed": num("final_speed", "wind_speed"),
                  "t_start": num("t_start", "time_s", 0.0)}
        if kind == "ramp":
            values["duration"] = num("duration", "duration_s", 10.0)
        return kind, {**values, **shear}
    if kind == "file":
        return kind, {"path": str(c["path"]), "format": _file_format(c),
                      "time_column": c.get("time_column"), "speed_column": c.get("speed_column"), **shear}

    values = {"iec_class": str(c.get("iec_class", "I")),
              "turbulence_category": str(c.get("turbulence_category", "B")),
              "v_ref": None if "v_ref" not in c else num("v_ref", "mean_wind_speed"),
              "i_ref": None if "i_ref" not in c else num("i_ref", "turbulence_intensity"),
              "speed": num("speed", "mean_wind_speed"), **shear}
    if kind in ("eog", "ecd", "edc", "ews"):
        values.update(t_start=num("t_start", "time_s", 0.0), period=num("period", "gust_period_s", PERIODS[kind]))
        if kind != "eog":
            values["sign"] = _sign(c.get("sign", 1.0))
        if kind == "ecd":
            values["gust"] = num("gust", "wind_speed", 15.0)
        if kind == "ews":
            values["orientation"] = str(c.get("orientation", "vertical"))
        return kind, values
    values.update(seed=bounds.check("seed", c.get("seed", 0), "wind.seed"),
                  duration=num("duration", "duration_s", 600.0), dt=num("dt", "record_dt_s", 0.05),
                  random_amplitudes=_flag("wind.random_amplitudes", c.get("random_amplitudes", False)),
                  scale_to_sigma=_flag("wind.scale_to_sigma", c.get("scale_to_sigma", False)))
    return kind, values


def _file_format(c: dict[str, object]) -> str:
    fmt = c.get("format")
    fmt = (Path(str(c["path"])).suffix.lstrip(".") if fmt is None else str(fmt)).lower()
    if fmt not in FILE_FORMATS:
        raise InputError("wind.format", fmt or c["path"],
                         "'csv', 'hh' or 'bts' (from the file extension or the 'format' key)")
    if fmt == "bts":
        for key in ("time_column", "speed_column", "shear_exponent"):
            if key in c:
                raise InputError(f"wind.{key}", c[key], "no such key for a TurbSim field "
                                 "(format bts: its grid carries the wind profile)")
    return fmt


def _path(c: dict[str, object], base_dir: str | Path | None) -> Path:
    path = Path(str(c["path"]))
    if base_dir is not None and not path.is_absolute():
        path = Path(base_dir) / path
    return path


def _full_field(c: dict[str, object], base_dir: str | Path | None, hub_height: float,
                rotor_diameter: float) -> FullField:
    """The TurbSim field, checked to cover the rotor disc."""
    field = FullField.from_file(str(_path(c, base_dir)))
    field.disc_series(np.array([0.0, 0.0, hub_height]), 0.5 * rotor_diameter)
    return field


def from_config(config: Mapping[str, object], hub_height: float, rotor_diameter: float,
                base_dir: str | Path | None = None) -> WindInput:
    """The rotor-effective wind input the mapping describes; relative file paths resolve
    against base_dir. For a TurbSim field the velocity averaged over the rotor disc."""
    kind, v = parse(config)
    if kind == "file" and v["format"] == "bts":
        field = _full_field(v, base_dir, hub_height, rotor_diameter)
        return RotorAverage(field, hub_height, 0.5 * rotor_diameter)
    return _uniform_input(kind, v, hub_height, rotor_diameter, base_dir)


def field_from_config(config: Mapping[str, object], hub_height: float, rotor_diameter: float,
                      base_dir: str | Path | None = None) -> WindField:
    """The wind over the rotor the mapping describes (ground frame of `windtwin.wind.field`).

    A TurbSim file gives its full field; a .hh file InflowWind's uniform wind with every
    column; any other input a `UniformField` with the power law of `shear_exponent`."""
    kind, v = parse(config)
    shear = v.get("shear_exponent", 0.0)
    if kind == "file" and v["format"] == "bts":
        return _full_field(v, base_dir, hub_height, rotor_diameter)
    wind = _uniform_input(kind, v, hub_height, rotor_diameter, base_dir)
    if isinstance(wind, FileWind) and wind.hh_columns is not None:
        if shear != 0.0 and np.any(wind.hh_columns["vert_shear"] != 0.0):
            raise InputError("wind.shear_exponent", shear,
                             "no shear exponent: the .hh file has its own vertical shear "
                             "column; set the exponent in one place")
        return UniformWindFileField(wind, hub_height, rotor_diameter, shear)
    return UniformField(wind, hub_height, shear)


def _uniform_input(kind: str, v: dict, hub_height: float, rotor_diameter: float,
                   base_dir: str | Path | None) -> WindInput:
    """The WindInput of checked values (`parse`)."""
    if kind == "steady":
        return Steady(v["speed"])
    if kind == "step":
        return Step(v["speed"], v["final_speed"], v["t_start"])
    if kind == "ramp":
        return Ramp(v["speed"], v["final_speed"], v["t_start"], v["duration"])
    if kind == "file":
        return FileWind.from_file(_path(v, base_dir), v["format"], v["time_column"], v["speed_column"])

    site = IECSite.from_class(v["iec_class"], v["turbulence_category"], hub_height=hub_height,
                              rotor_diameter=rotor_diameter, v_ref=v["v_ref"], i_ref=v["i_ref"])
    speed = v["speed"]
    if kind == "eog":
        return ExtremeOperatingGust(site, speed, v["t_start"], v["period"])
    if kind == "ecd":
        return ExtremeCoherentGustDirectionChange(speed, v["t_start"], v["period"], v["sign"], v["gust"])
    if kind == "edc":
        return ExtremeDirectionChange(site, speed, v["t_start"], v["period"], v["sign"])
    if kind == "ews":
        return ExtremeWindShear(site, speed, v["t_start"], v["period"], v["sign"], v["orientation"])
    options = {key: v[key] for key in ("seed", "duration", "dt", "random_amplitudes", "scale_to_sigma")}
    if kind == "ntm":
        return normal_turbulence(site, speed, **options)
    return extreme_turbulence(site, speed, **options)
