"""The sections of a run configuration: `wind`, `controller`, `aero`, `initial`, `outputs`, `structure`.

Each is a frozen dataclass that owns its keys and their checks. A new key is one field with
its default and check (`setting(default, check)`); a new section is one such class plus one
field of `RunConfig` (windtwin.cosim.config.run). Paths given in a file resolve against that
file's folder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from windtwin import bounds
from windtwin.cosim.config.fields import (NS_PER_S, Section, Source, bounded, flag, frozen, path_or_none, plain,
                                          setting, text)
from windtwin.errors import InputError

# controller type -> the keys it takes besides `type`
CONTROLLER_KEYS: dict[str, tuple[str, ...]] = {
    "baseline": (),  # Jonkman et al. 2009 NREL 5-MW baseline (tuned per turbine otherwise)
    "static": ("pitch_deg",),  # the baseline's torque law, pitch held
    "fixed": ("pitch_deg", "generator_torque"),  # both held
    "discon": ("library", "infile"),  # a Bladed-style DISCON library (default: ROSCO's, NREL 5-MW)
}


@dataclass(frozen=True)
class WindSection(Section):
    """`wind:` a wind type and its keys, which the wind package checks (`windtwin.wind.config.parse`,
    docs/wind.md): a key the type does not take, a missing required key or a bad number is an
    error at load time. `options` holds the keys as given (the type's defaults are applied
    when the input is built)."""

    type: str
    options: Mapping[str, Any]

    @classmethod
    def from_dict(cls, data: Any, key: str = "wind", source: Source = Source()) -> WindSection:
        from windtwin.wind.config import parse

        if not isinstance(data, Mapping):
            raise source.error(key, data, "a mapping with a 'type' key")
        try:
            kind, _ = parse(data)
        except InputError as exc:  # the wind package names its keys `wind.*`
            raise source.error(key + exc.field.removeprefix("wind"), exc.value, exc.expected) from None
        options = {name: value for name, value in data.items() if name != "type"}
        if "duration" in options and kind in ("ntm", "etm"):
            _record_fits(options, key, source)
        if kind == "file":
            options["path"] = source.path(str(options["path"]))
        return cls(kind, frozen(options))

    def to_dict(self) -> dict:
        return {"type": self.type, **plain(self.options)}

    def get(self, name: str, default: Any = None) -> Any:
        """A key of the wind type (`speed`, `seed`, ...) as given, or `default`."""
        return self.options.get(name, default)


def _record_fits(options: Mapping, key: str, source: Source) -> None:
    """A turbulence record asked for (wind.duration / wind.dt samples) within its bound; the
    record a run makes for itself when none is asked for is capped there and repeats."""
    samples = round(options["duration"] / options.get("dt", 0.05))
    limit = bounds.bound("record_samples")
    if not limit.contains(samples):
        raise source.error(f"{key}.duration", options["duration"],
                           f"a record of at most {limit.hi:.0f} samples of dt ({limit.reason}); a longer "
                           "run repeats the record, which is periodic")


def _controller_type(value, key, source):
    if value not in CONTROLLER_KEYS:
        raise source.error(key, value, f"one of {', '.join(CONTROLLER_KEYS)}")
    return value


@dataclass(frozen=True)
class ControllerSection(Section):
    """`controller:` the type and the keys of that type (`CONTROLLER_KEYS`)."""

    type: str = setting("baseline", _controller_type)
    pitch_deg: float = setting(0.0, bounded("pitch_deg"))
    generator_torque: float = setting(0.0, bounded("generator_torque"))
    library: str | None = setting(None, path_or_none)  # None: ROSCO's libdiscon
    infile: str | None = setting(None, path_or_none)  # None: ROSCO's NREL 5-MW DISCON.IN

    @classmethod
    def from_dict(cls, data: Any, key: str = "controller", source: Source = Source()) -> ControllerSection:
        if isinstance(data, Mapping):
            _controller_type(data.get("type"), f"{key}.type", source)
        return super().from_dict(data, key, source)

    @classmethod
    def keys(cls, data: Mapping) -> tuple[str, ...]:
        return ("type",) + CONTROLLER_KEYS[data.get("type", "baseline")]

    @classmethod
    def unknown_key_expected(cls, data: Mapping, allowed: tuple[str, ...]) -> str:
        others = ", ".join(allowed[1:]) or "no other key"
        return f"{others} (for type {data.get('type', 'baseline')})"


def _model(kind: str):
    """The check of an aero model name (the names live with the models, `windtwin.aero.unsteady`)."""
    def check(value, key, source):
        from windtwin.aero import unsteady

        from windtwin.aero.inflow import INFLOW_MODELS

        models = {"dynamic_inflow": unsteady.DYNAMIC_INFLOW_MODELS,
                  "unsteady_airfoil": unsteady.UNSTEADY_AIRFOIL_MODELS, "inflow": INFLOW_MODELS}[kind]
        if value not in models:
            raise source.error(key, value, f"one of {', '.join(models)}")
        return value
    return check


def _model_or_none(kind: str):
    model = _model(kind)
    return lambda value, key, source: None if value is None else model(value, key, source)


def _flag_or_none(value, key, source):
    return None if value is None else flag(value, key, source)


@dataclass(frozen=True)
class AeroSection(Section):
    """`aero:` the aerodynamic states of the aero unit (docs/aero.md): Oye's dynamic inflow
    (`oye`, AeroDyn's DBEMT; `oye_aerodyn5`, the same with AeroDyn v5.0.0's frozen wind; `off`:
    quasi-steady BEM) and unsteady airfoil aerodynamics
    (`off`, or `hgm`: the Hansen-Gaunaa-Madsen 4-state model, AeroDyn's UA_Mod 4, or `bl_steady`:
    the steady state of AeroDyn's UA_Mod 3 with the airfoil files' constants); the inflow
    (`per_blade`: each blade at its azimuth with shear, tilt skew, tower potential flow and
    full fields; `rotor_effective`: the paper's uniform wind) and `tower_potential`."""

    dynamic_inflow: str = setting("oye", _model("dynamic_inflow"))
    unsteady_airfoil: str = setting("off", _model("unsteady_airfoil"))
    inflow: str | None = setting(None, _model_or_none("inflow"))       # None: per_blade (paper turbine: rotor_effective)
    tower_potential: bool | None = setting(None, _flag_or_none)  # None: on where the turbine gives tower.diameter


@dataclass(frozen=True)
class InitialSection(Section):
    """`initial:` how the run starts."""

    trim: bool = setting(True, flag)  # the steady operating point at the initial wind speed


def start_epoch_ns(value, key: str = "start_epoch", source: Source = Source()) -> int | None:
    """A bag's start epoch as integer nanoseconds since 1970-01-01 UTC, or None.

    Given as seconds since 1970-01-01 UTC (a number), as an ISO 8601 date and time
    ("2024-06-01T12:00:00Z"; UTC unless it names an offset) or as "now" (the wall clock)."""
    import datetime as dt
    import time
    from decimal import Decimal, InvalidOperation

    expected = "seconds since 1970-01-01 UTC, an ISO 8601 date and time (2024-06-01T12:00:00Z) or now"
    if value is None:
        return None
    if isinstance(value, str):
        text = value.strip()
        if text == "now":
            return time.time_ns()
        try:
            seconds = Decimal(text)  # exact: "1717243200.000000001" keeps its nanosecond
        except InvalidOperation:
            try:
                value = dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
            except ValueError:
                raise source.error(key, text, expected) from None
        else:
            if not seconds.is_finite() or seconds < 0:
                raise source.error(key, text, expected)
            return int(seconds * NS_PER_S)
    if isinstance(value, dt.datetime):
        stamp = value if value.tzinfo else value.replace(tzinfo=dt.timezone.utc)
        return (int(stamp.timestamp()) * NS_PER_S) + stamp.microsecond * 1000
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise source.error(key, value, expected)
    return int(round(float(value) * 1e9)) if isinstance(value, float) else int(value) * NS_PER_S


@dataclass(frozen=True)
class OutputsSection(Section):
    """`outputs:` where a run writes (null: the command's default or nothing)."""

    bag: str | None = setting(None, path_or_none)  # MCAP written by simulate, recorded by up and main
    plots: str | None = setting(None, path_or_none)  # folder for PNG plots (simulate, main)
    # log time of stamp 0 in a bag, ns since 1970 (null: 0, log times = simulated time); header stamps stay simulated
    start_epoch: int | None = setting(None, start_epoch_ns)

    def to_dict(self) -> dict:
        out = super().to_dict()
        if self.start_epoch is not None:  # exact decimal seconds, read back to the same nanosecond
            out["start_epoch"] = f"{self.start_epoch // NS_PER_S}.{self.start_epoch % NS_PER_S:09d}"
        return out


STRUCTURE_MODELS = ("auto", "chain", "modal")
# `auto` runs the paper's chain on the paper's turbine (the preset's name, kept by its copies)
# and ElastoDyn's modes on real turbines
PAPER_TURBINE = "paper"


def _structure_model(value, key, source):
    if value not in STRUCTURE_MODELS:
        raise source.error(key, value, f"one of {', '.join(STRUCTURE_MODELS)}")
    return value


@dataclass(frozen=True)
class StructureSection(Section):
    """`structure:` which structural model runs (docs/structure.md): `chain`, the paper's
    lumped flap chains and one fore-aft tower mode; `modal`, ElastoDyn's degrees of freedom
    (blade flap 1, flap 2, edge 1 at each blade's azimuth with gravity; tower fore-aft 1 and 2,
    side-to-side 1: windtwin.cosim.modal_units); `auto` (the default), the chain for the
    paper's turbine and the modes for every other turbine (`resolved`)."""

    model: str = setting("auto", _structure_model)

    def resolved(self, turbine) -> str:
        """The model that runs on `turbine` (a windtwin.turbine.model.Turbine): `auto` is the
        chain on the paper's turbine (named `paper`, as the preset and its copies are), the
        modes on any other."""
        if self.model != "auto":
            return self.model
        return "chain" if turbine.name == PAPER_TURBINE else "modal"


def turbine_name(value, key, source):
    """A preset name, or a turbine YAML path (relative: to the configuration file)."""
    from windtwin.turbine.turbinefile import PRESETS

    text("a preset name (nrel5mw, iea15mw, paper) or a turbine YAML path")(value, key, source)
    return value if value in PRESETS else source.path(value)
