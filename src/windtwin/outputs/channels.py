"""OpenFAST output channels of a windtwin run: the channel table, and reading it from a bag.

`CHANNELS` is the one place that says which OpenFAST channels windtwin gives and how each is
obtained from the contract topics (README "Topics"): the OpenFAST name (OutListParameters,
as `openfast_io.FAST_vars_out` lists them), the unit string as OpenFAST writes it, the
meaning, a note where windtwin's quantity is only an approximation of OpenFAST's, the topic
(relative to the turbine's namespace), JointState entry and field it comes from, the factor
from SI to the channel's unit, and the Woehler exponent used for its damage-equivalent load
(10 for blade channels, 4 for tower channels, 3 otherwise; none for Time and Azimuth).
Adding a channel is adding one row.

`ChannelCollector` turns decoded contract messages of one turbine into rows, one per step
(the stamps that every used topic has); `read_channels(bag)` does it for a bag and gives a
`ChannelData` (Time first, then every channel the bag provides, in table order);
`step_values(messages)` does it for the messages of one step, which is what the live
channels topic (windtwin_ros.view) publishes: the export and the live topic share this table
and its conversions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable

import numpy as np

from windtwin.bag.cdr import stamp_ns as join_stamp
from windtwin.cosim.wiring import TWIN_WIRING
from windtwin.errors import InputError

# the topic of each node, from the wiring table
WIND, CONTROL, AERO, ROTOR, DRIVETRAIN, TOWER = (TWIN_WIRING.topic_of(n).name for n in (
    "wind", "controller", "aero", "rotor", "drivetrain", "tower"))
RPM_PER_RAD_S = 30.0 / math.pi
DEG_PER_RAD = 180.0 / math.pi
KILO = 1e-3  # N -> kN, W -> kW, N m -> kN-m

OUTER = "{outer}"  # in an entry name: the index of the outermost blade element in the message

# Woehler (S-N) exponents of the damage-equivalent loads: issue 11's defaults, within the usual
# ranges (3-5 for steel, 8-12 for composites: J. Jonkman on NREL's forum, on MLife, 2018).
M_BLADE, M_TOWER, M_OTHER = 10.0, 4.0, 3.0


@dataclass(frozen=True)
class Source:
    """Where a channel comes from: topic (relative), JointState entry (None: the Vector3's x),
    field (position / velocity / effort, or x), SI -> channel unit factor, optional wrap period
    in the channel's unit (angles shown as 0..360 deg)."""

    topic: str
    entry: str | None
    field: str
    scale: float = 1.0
    wrap: float | None = None


@dataclass(frozen=True)
class Channel:
    """One OpenFAST channel. `modal`: where the modal structure (structure.model: modal,
    MODAL_WIRING) gives it, when not from `source` (the chain structure's). A run gives the
    channel from the modal entries when its messages carry them, else from `source` (a chain
    run has no modal entries)."""

    name: str
    unit: str
    meaning: str
    source: Source | None  # None: Time (the header stamps)
    woehler_m: float | None
    note: str = ""
    modal: Source | None = None
    modal_note: str = ""

    @property
    def sources(self) -> tuple[Source, ...]:
        return tuple(s for s in (self.modal, self.source) if s is not None)

    @property
    def bare_unit(self) -> str:
        """The unit without OpenFAST's parentheses: "rpm"."""
        return self.unit.strip("()")


_OOP_NOTE = ("windtwin: flap displacement of the outer lumped blade element relative to the root, "
             "at that element's mass centre (about 49 m of 61.5 m span on the NREL 5-MW with 3 "
             "elements), not the tip")
_ROOT_NOTE = "windtwin: flapwise force the blade root exerts on the hub (the rotor/tower bond)"
_MODAL_TIP_NOTE = "windtwin (modal): at the tip, from the blade's mode shapes (flap 1, flap 2, edge 1)"
_MODAL_ROOT_NOTE = ("windtwin (modal): the blade's load on the hub about the root, in the coned, pitched "
                    "frame; without the rigid blade's share of the hub's acceleration")
_MODAL_BASE_NOTE = ("windtwin (modal): the moments of the loads and the displaced weights about the base, "
                    "less the rate of angular momentum (not the spinning rotor's)")
_PITCH_NOTE = "windtwin: the collective pitch command; the actuator is ideal, so blades 1-3 are equal"

CHANNELS: tuple[Channel, ...] = (
    Channel("Time", "(s)", "Simulated time", None, None, "the messages' header stamps"),
    Channel("Wind1VelX", "(m/s)", "Wind speed along the shaft (downwind)", Source(WIND, None, "x"), M_OTHER,
            "windtwin: the rotor-effective (disk-averaged) wind speed, not the hub-point value"),
    Channel("RotSpeed", "(rpm)", "Rotor speed", Source(DRIVETRAIN, "rotor", "velocity", RPM_PER_RAD_S), M_OTHER),
    Channel("GenSpeed", "(rpm)", "Generator (high-speed shaft) speed",
            Source(DRIVETRAIN, "generator", "velocity", RPM_PER_RAD_S), M_OTHER),
    Channel("BldPitch1", "(deg)", "Blade 1 pitch angle", Source(CONTROL, "pitch", "position", DEG_PER_RAD), M_OTHER,
            _PITCH_NOTE),
    Channel("BldPitch2", "(deg)", "Blade 2 pitch angle", Source(CONTROL, "pitch", "position", DEG_PER_RAD), M_OTHER,
            _PITCH_NOTE),
    Channel("BldPitch3", "(deg)", "Blade 3 pitch angle", Source(CONTROL, "pitch", "position", DEG_PER_RAD), M_OTHER,
            _PITCH_NOTE),
    Channel("GenPwr", "(kW)", "Electrical generator power", Source(CONTROL, "electrical_power", "effort", KILO),
            M_OTHER),
    Channel("GenTq", "(kN-m)", "Electrical generator torque", Source(CONTROL, "generator_torque", "effort", KILO),
            M_OTHER),
    Channel("RotThrust", "(kN)", "Rotor thrust", Source(AERO, "thrust", "effort", KILO), M_OTHER,
            "windtwin: the aerodynamic thrust; OpenFAST's is the low-speed shaft force (LSShftFxa), "
            "which also carries the rotor weight along the tilted shaft",
            modal=Source(ROTOR, "shaft", "position", KILO),
            modal_note="windtwin: the force along the shaft on the hub, rotor weight included (LSShftFxa)"),
    Channel("RotTorq", "(kN-m)", "Low-speed shaft torque", Source(DRIVETRAIN, "rotor", "effort", KILO), M_OTHER),
    Channel("HSShftTq", "(kN-m)", "High-speed shaft torque", Source(DRIVETRAIN, "generator", "effort", KILO),
            M_OTHER),
    Channel("RtAeroFxh", "(N)", "Rotor aerodynamic thrust (hub x)", Source(AERO, "thrust", "effort"), M_OTHER,
            "windtwin: quasi-steady BEM"),
    Channel("RtAeroMxh", "(N-m)", "Rotor aerodynamic torque (hub x)", Source(AERO, "rotor_torque", "effort"), M_OTHER,
            "windtwin: quasi-steady BEM"),
    Channel("TTDspFA", "(m)", "Tower-top fore-aft deflection", Source(TOWER, "tower_top_fa", "position"), M_TOWER,
            "windtwin: the tower's first fore-aft mode at the top",
            modal=Source(TOWER, "TTDspFA", "position"),
            modal_note="windtwin: the fore-aft Ritz modes 1 and 2 at the top"),
    Channel("YawBrFxp", "(kN)", "Tower-top fore-aft shear force", Source(TOWER, "tower_top_fa", "effort", KILO),
            M_TOWER, "windtwin: the force held on the tower top: the sum of the blade root forces of the step before"),
    *(Channel(f"OoPDefl{b}", "(m)", f"Blade {b} out-of-plane tip deflection",
              Source(ROTOR, f"blade{b}_elem" + OUTER, "position"), M_BLADE, _OOP_NOTE,
              modal=Source(ROTOR, f"blade{b}_tip", "position"), modal_note=_MODAL_TIP_NOTE) for b in (1, 2, 3)),
    *(Channel(f"IPDefl{b}", "(m)", f"Blade {b} in-plane tip deflection", None, M_BLADE, "",
              modal=Source(ROTOR, f"blade{b}_tip", "velocity"), modal_note=_MODAL_TIP_NOTE) for b in (1, 2, 3)),
    *(Channel(f"RootMyc{b}", "(kN-m)", f"Blade {b} out-of-plane root bending moment", None, M_BLADE, "",
              modal=Source(ROTOR, f"blade{b}_root_moment", "effort", KILO), modal_note=_MODAL_ROOT_NOTE)
      for b in (1, 2, 3)),
    *(Channel(f"RootMxc{b}", "(kN-m)", f"Blade {b} in-plane root bending moment", None, M_BLADE, "",
              modal=Source(ROTOR, f"blade{b}_root_moment", "position", KILO), modal_note=_MODAL_ROOT_NOTE)
      for b in (1, 2, 3)),
    Channel("TTDspSS", "(m)", "Tower-top side-to-side deflection", None, M_TOWER, "",
            modal=Source(TOWER, "TTDspSS", "position"), modal_note="windtwin: the side-to-side Ritz mode at the top"),
    Channel("TwrBsMyt", "(kN-m)", "Tower-base fore-aft (pitch) moment", None, M_TOWER, "",
            modal=Source(TOWER, "TwrBsMyt", "effort", KILO), modal_note=_MODAL_BASE_NOTE),
    Channel("TwrBsMxt", "(kN-m)", "Tower-base side-to-side (roll) moment", None, M_TOWER, "",
            modal=Source(TOWER, "TwrBsMxt", "effort", KILO), modal_note=_MODAL_BASE_NOTE),
    Channel("RootFxc1", "(kN)", "Blade 1 out-of-plane root shear force", Source(ROTOR, "blade1_root", "effort", KILO),
            M_BLADE, _ROOT_NOTE),
    Channel("RootFxc2", "(kN)", "Blade 2 out-of-plane root shear force", Source(ROTOR, "blade2_root", "effort", KILO),
            M_BLADE, _ROOT_NOTE),
    Channel("RootFxc3", "(kN)", "Blade 3 out-of-plane root shear force", Source(ROTOR, "blade3_root", "effort", KILO),
            M_BLADE, _ROOT_NOTE),
    Channel("Azimuth", "(deg)", "Rotor azimuth angle, 0 to 360",
            Source(DRIVETRAIN, "rotor", "position", DEG_PER_RAD, wrap=360.0), None,
            "windtwin: 0 at the start of the run; no damage-equivalent load (a wrapped angle)"),
)

CHANNELS_BY_NAME: dict[str, Channel] = {c.name: c for c in CHANNELS}
TIME = CHANNELS_BY_NAME["Time"]


def channel(name: str) -> Channel:
    """The table row of an OpenFAST channel name, or one InputError listing the names."""
    try:
        return CHANNELS_BY_NAME[name]
    except KeyError:
        raise InputError("channel", name, "one of " + ", ".join(CHANNELS_BY_NAME)) from None


@dataclass
class ChannelData:
    """Channels of one run: values[k, j] is channel names[j] at step k; names[0] is Time (s).

    `missing` names the table's channels the source did not provide, with the reason.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    values: np.ndarray
    description: str = ""
    missing: dict[str, str] = field(default_factory=dict)
    namespace: str = ""

    @property
    def time(self) -> np.ndarray:
        return self.values[:, 0]

    def column(self, name: str) -> np.ndarray:
        if name not in self.names:
            raise InputError("channel", name, "one of " + ", ".join(self.names))
        return self.values[:, self.names.index(name)]

    def select(self, names: Iterable[str]) -> "ChannelData":
        """Time and the named channels (in the order given)."""
        wanted = ["Time"] + [n for n in names if n != "Time"]
        for name in wanted:
            self.column(name)  # one clear error for a name the run does not have
        index = [self.names.index(n) for n in wanted]
        return replace(self, names=tuple(wanted), units=tuple(self.units[i] for i in index),
                       values=self.values[:, index])

    def window(self, start_s: float) -> "ChannelData":
        """The steps from start_s seconds on."""
        if not math.isfinite(start_s) or start_s < 0:
            raise InputError("--start", start_s, "a time in seconds >= 0")
        keep = self.time >= start_s - 1e-9
        if np.count_nonzero(keep) < 2:
            end = float(self.time[-1]) if len(self.time) else 0.0
            raise InputError("--start", start_s, f"a time at least two steps before the run's end ({end:g} s)")
        return replace(self, values=self.values[keep])


def _outer_element(names: tuple[str, ...], entry: str) -> str:
    prefix = entry[: -len(OUTER)]
    indices = [int(n[len(prefix):]) for n in names if n.startswith(prefix) and n[len(prefix):].isdigit()]
    return f"{prefix}{max(indices)}" if indices else entry


class ChannelCollector:
    """Collects the table's channels from decoded contract messages of one turbine.

    `add(topic, msg)` takes a message of a contract topic (relative name) in any order;
    `result()` gives one row per stamp that every used topic has, sorted by time.
    """

    def __init__(self, channels: Iterable[Channel] = CHANNELS):
        self.channels = tuple(c for c in channels if c.sources)
        # one column per (channel, source): a channel takes the first source a run gives (modal first)
        self.columns = tuple((c, s) for c in self.channels for s in c.sources)
        self.topics = {s.topic for _, s in self.columns}
        self._rows: dict[str, dict[int, list[float]]] = {t: {} for t in self.topics}
        self._index: dict[tuple[str, tuple], list[int | None]] = {}

    def _indices(self, topic: str, names: tuple) -> list[int | None]:
        key = (topic, names)
        if key not in self._index:
            found = []
            for _, source in self.columns:
                if source.topic != topic or source.entry is None:
                    found.append(None)
                    continue
                entry = source.entry
                if entry.endswith(OUTER):
                    entry = _outer_element(names, entry)
                found.append(names.index(entry) if entry in names else -1)
            self._index[key] = found
        return self._index[key]

    def add(self, topic: str, msg: dict) -> None:
        if topic not in self.topics:
            return
        stamp = join_stamp(msg["header"]["stamp"])
        names = tuple(msg.get("name", ()))
        index = self._indices(topic, names) if names else [None] * len(self.columns)
        row = []
        for (_, source), i in zip(self.columns, index):
            if source.topic != topic:
                continue
            if source.entry is None:
                row.append(float(msg["vector"][source.field]))
            elif i is None or i < 0 or i >= len(msg[source.field]):
                row.append(math.nan)
            else:
                row.append(float(msg[source.field][i]))
        self._rows[topic][stamp] = row

    def result(self, description: str = "", namespace: str = "") -> ChannelData:
        present = [t for t in sorted(self.topics) if self._rows[t]]
        if not present:
            raise InputError("bag", description or "messages", "contract topics of a windtwin run "
                             f"({', '.join(sorted(self.topics))})")
        stamps = sorted(set.intersection(*(set(self._rows[t]) for t in present)))
        columns: dict[str, np.ndarray] = {}
        position = {t: 0 for t in self.topics}
        missing: dict[str, str] = {}
        for c, source in self.columns:
            topic = source.topic
            k = position[topic]
            position[topic] += 1
            if c.name in columns:
                continue  # an earlier source gave it
            if topic not in present:
                missing.setdefault(c.name, f"no {topic} messages")
                continue
            values = np.array([self._rows[topic][s][k] for s in stamps], dtype=float)
            if np.isnan(values).all() and len(values):
                missing.setdefault(c.name, f"no entry {source.entry!r} with a {source.field} in {topic}")
                continue
            missing.pop(c.name, None)
            values = values * source.scale
            if source.wrap is not None:
                values = np.mod(values, source.wrap)
            columns[c.name] = values
        time = np.array(stamps, dtype=np.int64) / 1e9  # correctly rounded: 3 s is 3.0
        kept = [TIME] + [c for c in self.channels if c.name in columns]
        matrix = np.column_stack([time] + [columns[c.name] for c in kept[1:]]) if stamps else np.zeros((0, len(kept)))
        return ChannelData(tuple(c.name for c in kept), tuple(c.unit for c in kept), matrix, description, missing,
                           namespace)


# The entries of the live channels topic, in table order: every channel with a source (Time is
# the message's header stamp).
LIVE_CHANNELS: tuple[Channel, ...] = tuple(c for c in CHANNELS if c.sources)


def step_values(messages: dict[str, dict]) -> dict[str, float]:
    """Every channel of LIVE_CHANNELS in its unit from the decoded contract messages of one step
    (relative topic -> message, all with the same stamp); NaN for a channel whose topic or entry
    is missing. One InputError if the messages do not share a stamp."""
    collector = ChannelCollector(LIVE_CHANNELS)
    for topic, msg in messages.items():
        collector.add(topic, msg)
    data = collector.result("messages of one step")
    if len(data.values) != 1:
        stamps = sorted({join_stamp(m["header"]["stamp"]) for m in messages.values()})
        raise InputError("messages", f"stamps {stamps[:4]}", "the messages of one step (one stamp)")
    row = dict(zip(data.names, data.values[0].tolist()))
    return {c.name: row.get(c.name, math.nan) for c in LIVE_CHANNELS}


def bag_namespaces(topics: Iterable[str]) -> list[str]:
    """Namespaces (without slashes) under which a bag holds drivetrain/state, sorted."""
    suffix = "/" + DRIVETRAIN
    return sorted({t[: -len(suffix)].strip("/") for t in topics if t.endswith(suffix)})


def read_channels(bag: str | Path, namespace: str | None = None) -> ChannelData:
    """The channels of one turbine (default: the first namespace in sorted order) of a bag."""
    from windtwin.bag.cdr import decode
    from windtwin.bag.reader import open_bag

    collector = ChannelCollector()
    with open_bag(bag) as reader:
        found = bag_namespaces(reader.topics)
        if not found:
            raise InputError("bag", str(bag), "a windtwin bag with drivetrain/state messages")
        ns = found[0] if namespace is None else namespace.strip("/")
        if ns not in found:
            raise InputError("--namespace", namespace, "one of the bag's namespaces: " + ", ".join(found))
        prefix = f"/{ns}/" if ns else "/"
        wanted = {prefix + t: t for t in collector.topics if prefix + t in reader.topics}
        for topic, type_name, _, payload in reader.messages(sorted(wanted)):
            collector.add(wanted[topic], decode(type_name, payload))
    return collector.result(f"windtwin run {Path(bag).name}, namespace /{ns}", "/" + ns)
