"""`RunConfig`, the typed run configuration, and `load_config`, the one way to get one.

`load_config(source, duration_s=, namespace=, turbines=)` takes a YAML path, a mapping, None
(the embedded default) or a RunConfig, lays it over the defaults, checks every key and
applies the command line's overrides; `simulate`, `steady`, `study`, `main`, `up`, `replay
--drive` and every ROS node call it. `to_dict()` / `RunConfig.from_dict()` convert to and
from plain nested data (the ROS nodes receive it as flattened parameters).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from windtwin import bounds
from windtwin.cosim.config.fields import (NS_PER_S, Section, Source, bounded, frozen, namespace, plain, rate,
                                          section, setting, step_ns_from_rate)
from windtwin.cosim.config.sections import (AeroSection, ControllerSection, InitialSection, OutputsSection,
                                            StructureSection, WindSection, turbine_name)
from windtwin.errors import InputError
from windtwin.yamlio import load_yaml

# The embedded default wind: IEC 61400-1 normal turbulence (Kaimal) near rated.
DEFAULT_WIND = WindSection("ntm", frozen({
    "speed": 11.4,  # mean hub-height wind speed (m/s), near rated
    "turbulence_category": "B",
    "seed": 1,
    "scale_to_sigma": True,  # a 600 s Kaimal record is ~5 % short of sigma_1 otherwise
}))

# A run configuration is a page of keys; a megabyte is thousands of turbines' worth.
CONFIG_MAX_BYTES = 1024 * 1024

# command-line flag of each key an override sets (for the error message)
_FLAGS = {"duration_s": "--duration", "namespace": "--namespace", "turbines": "--turbines"}


@dataclass(frozen=True)
class RunConfig(Section):
    """One run: the NREL 5-MW in turbulent wind near rated, the baseline controller, coupled at
    100 Hz (the rate the coupling study justifies, docs/cosim.md) unless a file says otherwise.

    `turbines` is the farm (each entry a complete RunConfig of one turbine; empty: this one
    alone); `extensions` holds top-level sections a custom twin factory declared
    (`config_sections`), as given.
    """

    turbine: str = setting("nrel5mw", turbine_name)
    elements: int = setting(3, bounded("elements"))
    rate_hz: float = setting(100.0, rate)
    duration_s: float = setting(60.0, bounded("duration_s"))
    namespace: str = setting("/wt1", namespace)
    wind: WindSection = setting(DEFAULT_WIND, section(WindSection))
    controller: ControllerSection = setting(ControllerSection(), section(ControllerSection))
    aero: AeroSection = setting(AeroSection(), section(AeroSection))
    initial: InitialSection = setting(InitialSection(), section(InitialSection))
    outputs: OutputsSection = setting(OutputsSection(), section(OutputsSection))
    structure: StructureSection = setting(StructureSection(), section(StructureSection))
    turbines: tuple[RunConfig, ...] = ()
    extensions: Mapping[str, Any] = dataclasses.field(default_factory=lambda: frozen({}))

    @property
    def step_ns(self) -> int:
        """The coupling step in whole nanoseconds."""
        return step_ns_from_rate(self.rate_hz)

    @property
    def n_steps(self) -> int:
        """Macro steps of the run (the duration rounded down to whole steps)."""
        return int(round(self.duration_s * NS_PER_S)) // self.step_ns

    def farm(self) -> list[RunConfig]:
        """The configuration of each turbine (this one when there is no `turbines:`)."""
        return list(self.turbines) or [self]

    @classmethod
    def keys(cls, data: Mapping) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls) if f.name != "extensions")

    @classmethod
    def from_dict(cls, data: Any, key: str = "", source: Source = Source(),
                  extensions: Iterable[str] = ()) -> RunConfig:
        """The configuration of complete data (as `to_dict` gives; `load_config` fills defaults in).

        extensions: top-level keys a custom twin factory owns, kept as given.
        """
        if not isinstance(data, Mapping):
            raise source.error(key or "configuration", data, "a mapping of keys to values")
        extensions = tuple(extensions)
        ext = {k: v for k, v in data.items() if k in extensions}
        own = {k: v for k, v in data.items() if k not in extensions}
        spec = own.pop("turbines", None)
        single = super().from_dict(own, key, source)
        farm = _farm(spec, own, ext, key, source, extensions)
        return dataclasses.replace(single, turbines=farm, extensions=frozen(ext))

    def to_dict(self) -> dict:
        out = {name: plain(getattr(self, name)) for name in self.keys({}) if name != "turbines"}
        out.update(plain(self.extensions))
        if self.turbines:
            out["turbines"] = [turbine.to_dict() for turbine in self.turbines]
        return out


def _farm(spec: Any, rest: dict, ext: dict, key: str, source: Source,
          extensions: tuple[str, ...]) -> tuple[RunConfig, ...]:
    """The turbines of `turbines:` (a number: copies in /wt1, /wt2, ...; a list: mappings laid
    over the rest of the configuration, namespace /wt<i> unless given)."""
    if spec is None:
        return ()
    where = f"{key}.turbines" if key else "turbines"
    most = int(bounds.bound("turbines").hi)
    if isinstance(spec, int) and not isinstance(spec, bool):
        entries = [{"namespace": f"/wt{i}"} for i in range(1, bounds.check("turbines", spec, where, source.where) + 1)]
    elif isinstance(spec, (list, tuple)) and 0 < len(spec) <= most and all(isinstance(e, Mapping) for e in spec):
        entries = [{"namespace": f"/wt{i}", **e} for i, e in enumerate(spec, 1)]
    else:
        raise source.error(where, spec if not isinstance(spec, (list, tuple)) else f"a list of {len(spec)}",
                           f"a number from 1 to {most} or a list of 1 to {most} mappings "
                           f"({bounds.bound('turbines').reason})")
    farm = []
    for i, entry in enumerate(entries, 1):
        if "turbines" in entry:
            raise source.error(f"{where}[{i}].turbines", entry["turbines"], "no farm inside a farm entry")
        farm.append(RunConfig.from_dict(merge({**rest, **ext}, entry), f"{where}[{i}]", source, extensions))
    names = [t.namespace for t in farm]
    if len(set(names)) != len(names):
        raise source.error(where, names, "distinct namespaces")
    clocks = {(t.rate_hz, t.duration_s) for t in farm}
    if len(clocks) > 1:
        raise source.error(where, sorted(clocks), "one rate_hz and duration_s for every turbine (one clock)")
    return tuple(farm)


def merge(base: Mapping, over: Mapping) -> dict:
    """`over` laid over `base`: mappings merge key by key, except one whose `type` changes,
    which replaces the base's (the keys of one wind or controller type do not apply to another)."""
    out = dict(base)
    for key, value in over.items():
        old = out.get(key)
        if isinstance(value, Mapping) and isinstance(old, Mapping) and value.get("type", old.get("type")) == old.get("type"):
            out[key] = merge(old, value)
        else:
            out[key] = value
    return out


def _read(source: Any, where: str) -> tuple[Any, Source]:
    """The data of a source and where it is from (a file anchors relative paths)."""
    if source is None:
        return {}, Source(where)
    if isinstance(source, RunConfig):
        return source.to_dict(), Source(where)
    if isinstance(source, Mapping):
        return dict(source), Source(where)
    path = Path(source)
    if not path.is_file():
        raise InputError("--config", str(path), "an existing YAML file")
    data = load_yaml(path, "--config", max_bytes=CONFIG_MAX_BYTES)
    return ({} if data is None else data), Source(where or str(path), path.resolve().parent)


def load_config(source: str | Path | Mapping | RunConfig | None = None, *, duration_s: float | None = None,
                namespace: str | None = None, turbines: int | None = None, where: str = "",
                extensions: Iterable[str] = ()) -> RunConfig:
    """The run configuration of a YAML path, a mapping, None (the embedded default) or a RunConfig.

    The source is laid over the defaults (`merge`) and checked; relative paths in a file
    resolve against its folder. Then the command line's overrides: `duration_s` (every
    turbine), `namespace` (the single turbine's), `turbines` (a number replaces the farm).
    where: names the source in messages (default: the file's path). extensions: top-level
    keys a custom twin factory owns (`config_sections`).
    """
    extensions = tuple(extensions)
    overridden = any(value is not None for value in (duration_s, namespace, turbines))
    if isinstance(source, RunConfig) and not overridden:
        return source
    data, origin = _read(source, where)
    if not isinstance(data, Mapping):
        raise origin.error("configuration", data, "a YAML mapping of keys to values")
    config = RunConfig.from_dict(merge(RunConfig().to_dict(), data), "", origin, extensions)
    if not overridden:
        return config
    return _override(config, duration_s, namespace, turbines, extensions)


def _override(config: RunConfig, duration_s, namespace, turbines, extensions) -> RunConfig:
    """The configuration with the command line's values (named by their flags when wrong)."""
    data = config.to_dict()
    farm = data.pop("turbines", None)
    if duration_s is not None:
        data["duration_s"] = duration_s
        farm = farm and [dict(turbine, duration_s=duration_s) for turbine in farm]
    if namespace is not None:
        data["namespace"] = namespace
    if turbines is not None:
        farm = turbines
    if farm is not None:
        data["turbines"] = farm
    try:
        return RunConfig.from_dict(data, "", Source(), extensions)
    except InputError as exc:
        raise InputError(_FLAGS.get(exc.field, exc.field), exc.value, exc.expected) from None
