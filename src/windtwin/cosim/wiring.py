"""The wiring table: the one place that says what feeds what in the twin.

Everything that couples the subsystems is read from a `Wiring`, as libcosim reads its
`OspSystemStructure.xml` and OpenFAST's glue code its `*_InputSolve` routines:

- `nodes`: the subsystems, in a fixed order, each with the class that implements it;
- `topics`: the message each node publishes (one per node), its ROS type, frame, and which
  output port fills which JointState entry and field (or Vector3 axis);
- `connections`: which output feeds which input (`reduce="sum"` where several entries feed one);
- `bonds`: which effort and flow ports form each power bond across a boundary (effort one way,
  flow back; the energy audit pairs them, ECCO, Sadjina et al. 2017).

From it follow the topic codec (`windtwin.cosim.codec`), each node's publishers and
subscriptions and the start barrier's expected graph (`windtwin_ros.node`), the energy audit,
the Jacobi master (`windtwin.cosim.master`), the monolithic reference
(`windtwin.cosim.monolithic`), the toy twin and the topic table of README.md
(`topic_table_markdown`; a test compares the two).

A node whose unit has no inputs (the wind) still waits at every step for the topic of a node
it feeds, so that it never runs more than a few steps ahead of its consumers: of the nodes it
feeds, the fewest whose own chains of inputs reach all the others (`waits`, `followed`).

Entry names may carry index sets: `{b}` runs over the blades, `{i}` over the blade elements,
`{j}` over the tower modes of the modal structure (all 1-based), expanded with the twin's
dimensions (`dims`).

Two tables: TWIN_WIRING (the paper's structure: flap chains and one fore-aft tower mode) and
MODAL_WIRING (`structure.model: modal`: the modal rotor and tower of
windtwin.cosim.modal_units, the rotor between aero and drivetrain; docs/structure.md).
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field, replace
from typing import Iterable, Mapping

VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
JOINT_STATE = "sensor_msgs/msg/JointState"
CLOCK = "rosgraph_msgs/msg/Clock"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
CLOCK_TOPIC = "/clock"
DIAGNOSTICS_TOPIC = "diagnostics"

JOINT_FIELDS = ("position", "velocity", "effort")
VECTOR_AXES = ("x", "y", "z")
DIM_KEYS = {"b": "blades", "i": "elements", "j": "tower_modes"}


@dataclass(frozen=True)
class Entries:
    """Some JointState entries and the output ports that fill their fields.

    names: an entry name or pattern such as "blade{b}_elem{i}" (expanded over the dims it
    names, blades outer, elements inner). position, velocity, effort: the producer's output
    port filling that field of these entries (a port of size 1 is repeated over all of them),
    or None (0.0 there; a field no group fills is sent empty). describe: the field's meaning
    where the port's own description does not say it, for the topic table.
    """

    names: str
    position: str | None = None
    velocity: str | None = None
    effort: str | None = None
    describe: Mapping[str, str] = field(default_factory=dict)

    def ports(self) -> dict[str, str]:
        """field -> port of the fields this group fills."""
        return {f: getattr(self, f) for f in JOINT_FIELDS if getattr(self, f) is not None}

    def expand(self, dims: Mapping[str, int]) -> list[str]:
        keys = [k for k in DIM_KEYS if "{" + k + "}" in self.names]
        ranges = [range(1, int(dims[DIM_KEYS[k]]) + 1) for k in keys]
        return [self.names.format(**dict(zip(keys, combo))) for combo in itertools.product(*ranges)]


@dataclass(frozen=True)
class Topic:
    """The message one node publishes once per step (name relative to the turbine namespace).

    A JointState topic lists its `entries`; a Vector3Stamped topic maps `axes` to ports (an
    axis without a port is 0). frame: the header's frame_id below the namespace.
    """

    name: str
    type: str
    producer: str
    frame: str = "hub"
    entries: tuple[Entries, ...] = ()
    axes: Mapping[str, str] = field(default_factory=dict)
    description: str = ""

    def names(self, dims: Mapping[str, int]) -> list[str]:
        """The JointState entry names, in message order."""
        return [name for group in self.entries for name in group.expand(dims)]

    def port_fields(self) -> dict[str, list[tuple[Entries | None, str]]]:
        """output port -> [(entries group or None for a vector axis, field or axis)]."""
        out: dict[str, list] = {}
        for group in self.entries:
            for fld, port in group.ports().items():
                out.setdefault(port, []).append((group, fld))
        for axis, port in self.axes.items():
            out.setdefault(port, []).append((None, axis))
        return out


@dataclass(frozen=True)
class Node:
    """A subsystem of the twin: its name (also the ROS node name) and its class."""

    name: str
    unit: str  # "module:Class" of the Subsystem
    description: str = ""


@dataclass(frozen=True)
class Connection:
    """Output `source` (node, port) feeds input `target` (node, port).

    reduce: "" entry by entry (sizes equal), "sum" (the target of size 1 gets the sum).
    """

    source: tuple[str, str]
    target: tuple[str, str]
    reduce: str = ""


@dataclass(frozen=True)
class Bond:
    """A power bond across a boundary: the effort port of one node, the flow port of another.

    Vector ports pair entry by entry (power is their dot product); a flow of size 1 is
    repeated over the effort's entries.
    """

    name: str
    effort: tuple[str, str]
    flow: tuple[str, str]


@dataclass(frozen=True)
class Wiring:
    """The twin's nodes, topics, connections and bonds (see the module docstring)."""

    nodes: tuple[Node, ...]
    topics: tuple[Topic, ...]
    connections: tuple[Connection, ...]
    bonds: tuple[Bond, ...] = ()

    def __post_init__(self):
        self.check()

    # -- reading ----------------------------------------------------------------------------
    @property
    def node_names(self) -> tuple[str, ...]:
        return tuple(n.name for n in self.nodes)

    def node(self, name: str) -> Node:
        for node in self.nodes:
            if node.name == name:
                return node
        raise KeyError(f"no node {name!r} in the wiring (nodes: {', '.join(self.node_names)})")

    def topic_of(self, node: str) -> Topic:
        """The topic `node` publishes."""
        for topic in self.topics:
            if topic.producer == node:
                return topic
        raise KeyError(f"node {node!r} publishes no topic")

    def topic(self, name: str) -> Topic:
        for topic in self.topics:
            if topic.name == name:
                return topic
        raise KeyError(f"no topic {name!r} in the wiring")

    def inputs_of(self, node: str) -> tuple[Connection, ...]:
        return tuple(c for c in self.connections if c.target[0] == node)

    def sources_of(self, node: str) -> tuple[str, ...]:
        """Nodes whose outputs `node` reads, in the order of its connections."""
        return tuple(dict.fromkeys(c.source[0] for c in self.inputs_of(node)))

    def consumers_of(self, node: str) -> tuple[str, ...]:
        """Nodes reading an output of `node`, in node order."""
        readers = {c.target[0] for c in self.connections if c.source[0] == node}
        return tuple(n for n in self.node_names if n in readers)

    def waits(self, node: str) -> tuple[str, ...]:
        """Topics `node` needs for stamp t_k before it computes step k.

        The topics of its sources; a node without inputs waits for the topics of the consumers
        it follows instead (`followed`: it reads nothing from them, it only keeps in step).
        """
        sources = self.sources_of(node) or self.followed(node)
        return tuple(self.topic_of(n).name for n in sources)

    def followed(self, node: str) -> tuple[str, ...]:
        """The consumers a node without inputs keeps in step with, in node order.

        It has to be held back by every consumer, but not through a topic of each: a consumer
        whose output at t_k needs another consumer's output at t_(k-d) (a chain of d inputs)
        holds that one within d steps as well. So it follows the fewest consumers whose chains
        of inputs reach all the others, and of those the ones with the shortest chains. The
        twin's wind follows the aero node alone, which waits for the controller's command: the
        wind is at most 2 steps ahead of the controller (it was 1), and the controller's command
        is one message a step fewer: six processes ran 907 against 836 steps/s (medians of 14
        alternated runs, docs/performance.md "The wind follows the aero node").
        """
        consumers = self.consumers_of(node)
        reach = {c: self._upstream(c, node) for c in consumers}
        left, kept = set(consumers), []
        while left:
            def gain(c):
                covered = [n for n in left if n == c or n in reach[c]]
                return len(covered), -max((reach[c].get(n, 0) for n in covered), default=0)
            best = max(consumers, key=lambda c: (gain(c), -consumers.index(c)))
            kept.append(best)
            left -= {n for n in left if n == best or n in reach[best]}
        return tuple(c for c in consumers if c in kept)

    def _upstream(self, node: str, leave_out: str) -> dict[str, int]:
        """Nodes whose outputs `node` needs, with the length of the shortest chain of inputs
        (1: a source of its own), not going through `leave_out`."""
        depth: dict[str, int] = {}
        frontier, d = [node], 0
        while frontier:
            d += 1
            nxt = []
            for n in frontier:
                for s in self.sources_of(n):
                    if s != leave_out and s != node and s not in depth:
                        depth[s] = d
                        nxt.append(s)
            frontier = nxt
        return depth

    def readers(self, topic: str) -> tuple[str, ...]:
        """Twin nodes that subscribe to `topic`, in node order."""
        return tuple(n for n in self.node_names if topic in self.waits(n))

    def input_source(self, node: str, port: str) -> Connection:
        for c in self.connections:
            if c.target == (node, port):
                return c
        raise KeyError(f"input {node}.{port} has no source in the wiring")

    def audited_by(self, node: str) -> list[tuple[Bond, str]]:
        """Bonds `node` audits: those whose effort it produces and whose flow reaches it as an
        input; each with that input port. Every bond is audited once, by its effort's producer."""
        out = []
        for bond in self.bonds:
            if bond.effort[0] != node:
                continue
            for c in self.inputs_of(node):
                if c.source == bond.flow and not c.reduce:
                    out.append((bond, c.target[1]))
                    break
        return out

    # -- extending --------------------------------------------------------------------------
    def extended(self, *, nodes: Iterable[Node] = (), topics: Iterable[Topic] = (),
                 connections: Iterable[Connection] = (), bonds: Iterable[Bond] = (),
                 replace_inputs: bool = True) -> "Wiring":
        """A new table with these rows added; a new connection to an input that already has a
        source replaces that source (replace_inputs)."""
        connections = tuple(connections)
        targets = {c.target for c in connections}
        kept = tuple(c for c in self.connections if not (replace_inputs and c.target in targets))
        return replace(self, nodes=self.nodes + tuple(nodes), topics=self.topics + tuple(topics),
                       connections=kept + connections, bonds=self.bonds + tuple(bonds))

    # -- consistency (what can be checked without the units) ---------------------------------
    def check(self) -> None:
        names = self.node_names
        if len(set(names)) != len(names):
            raise ValueError(f"wiring: node names repeat: {names}")
        producers = [t.producer for t in self.topics]
        for n in names:
            if producers.count(n) != 1:
                raise ValueError(f"wiring: node {n!r} must publish exactly one topic")
        for t in self.topics:
            if t.producer not in names:
                raise ValueError(f"wiring: topic {t.name} has an unknown producer {t.producer!r}")
            if t.type == JOINT_STATE and (t.axes or not t.entries):
                raise ValueError(f"wiring: JointState topic {t.name} needs entries and no axes")
            if t.type == VECTOR3_STAMPED and (t.entries or set(t.axes) - set(VECTOR_AXES)):
                raise ValueError(f"wiring: Vector3Stamped topic {t.name} needs axes x/y/z only")
        targets = [c.target for c in self.connections]
        if len(set(targets)) != len(targets):
            raise ValueError("wiring: an input has two sources")
        for c in self.connections:
            for end in (c.source, c.target):
                if end[0] not in names:
                    raise ValueError(f"wiring: connection {c} names an unknown node {end[0]!r}")
            if c.reduce not in ("", "sum"):
                raise ValueError(f"wiring: connection {c}: reduce must be '' or 'sum'")
            if c.source[1] not in self.topic_of(c.source[0]).port_fields():
                raise ValueError(f"wiring: {c.source[0]}.{c.source[1]} feeds {c.target[0]}.{c.target[1]} "
                                 f"but is not on the topic {self.topic_of(c.source[0]).name}")
        for b in self.bonds:
            for end in (b.effort, b.flow):
                if end[0] not in names:
                    raise ValueError(f"wiring: bond {b.name} names an unknown node {end[0]!r}")

    def check_units(self, units: Mapping[str, object], dims: Mapping[str, int]) -> None:
        """Every port the table names exists on its unit with a matching size and kind."""
        def port(node, name, output):
            unit = units[node]
            try:
                return unit.port(name, output=output)
            except KeyError as exc:
                raise ValueError(f"wiring: {exc.args[0]}") from None

        for c in self.connections:
            if c.source[0] not in units or c.target[0] not in units:
                continue
            src, dst = port(*c.source, True), port(*c.target, False)
            size = 1 if c.reduce == "sum" else src.size
            if size != dst.size:
                raise ValueError(f"wiring: {c.source[0]}.{src.name} ({src.size}) -> {c.target[0]}.{dst.name} "
                                 f"({dst.size}): sizes differ")
        for node, unit in units.items():
            for p in unit.input_ports:
                self.input_source(node, p.name)  # every input has a source
            topic = self.topic_of(node)
            names = topic.names(dims)
            twice = sorted({n for n in names if names.count(n) > 1})
            if twice:
                raise ValueError(f"wiring: {topic.name} names {', '.join(twice)} more than once "
                                 "(a JointState's names must be distinct)")
            for name, places in topic.port_fields().items():
                p = port(node, name, True)
                for group, _ in places:
                    if group is not None and p.size not in (1, len(group.expand(dims))):
                        raise ValueError(f"wiring: {node}.{name} has {p.size} entries for "
                                         f"{len(group.expand(dims))} names {group.names!r}")
        for b in self.bonds:
            if b.effort[0] in units and b.flow[0] in units:
                e, f = port(*b.effort, True), port(*b.flow, True)
                if e.kind != "effort" or f.kind != "flow":
                    raise ValueError(f"wiring: bond {b.name} pairs a {e.kind} with a {f.kind}")


# -- the twin's table ---------------------------------------------------------------------------
ELEMENTS = "blade{b}_elem{i}"
ELEMENTS_IP = "blade{b}_elem{i}_ip"    # in-plane entries of the elements (aero/loads)
ROOTS = "blade{b}_root"
UNITS = "windtwin.cosim.subsystems"

# The entries that carry the tower top's fore-aft displacement in tower/state: the modal tower's
# OpenFAST channel, else the chain's first-mode top (the first present counts)
TOWER_TOP_ENTRIES = ("TTDspFA", "tower_top_fa")
_TIP_ENTRY = re.compile(r"blade(\d+)_(?:tip|elem(\d+))")


def tower_top_entry(names: Iterable[str]) -> str | None:
    """The entry of a tower/state message's names that carries the tower top (TOWER_TOP_ENTRIES)."""
    present = set(names)
    return next((name for name in TOWER_TOP_ENTRIES if name in present), None)


def tip_entries(names: Iterable[str]) -> dict[int, str]:
    """Blade number -> the entry of a rotor/state message's names that carries the blade tip's
    out-of-plane deflection: the modal structure's `blade{b}_tip` (OpenFAST OoPDefl), else the
    chain's outermost element `blade{b}_elem{i}` (largest i). Read by the monitor, the bag plots
    and the scene, so that all three find the same tip."""
    best: dict[int, tuple[float, str]] = {}
    for name in names:
        match = _TIP_ENTRY.fullmatch(name)
        if match:
            blade, rank = int(match.group(1)), float("inf") if match.group(2) is None else int(match.group(2))
            if blade not in best or rank > best[blade][0]:
                best[blade] = (rank, name)
    return {blade: best[blade][1] for blade in sorted(best)}

TWIN_WIRING = Wiring(
    nodes=(
        Node("wind", f"{UNITS}:WindUnit", "wind input: rotor-effective wind speed"),
        Node("controller", f"{UNITS}:ControllerUnit", "generator torque and collective pitch controller"),
        Node("aero", f"{UNITS}:AeroUnit", "BEM aerodynamics"),
        Node("rotor", f"{UNITS}:RotorUnit", "flexible blades (the paper's lumped I-C-R chains)"),
        Node("drivetrain", f"{UNITS}:DrivetrainUnit", "three-mass drivetrain with gearbox"),
        Node("tower", f"{UNITS}:TowerUnit", "tower first fore-aft mode"),
    ),
    topics=(
        Topic("wind/inflow", VECTOR3_STAMPED, "wind", axes={"x": "wind_speed"},
              description="x: rotor-effective wind speed along the shaft, downwind (m/s)"),
        Topic("control/command", JOINT_STATE, "controller", entries=(
            Entries("pitch", position="pitch", velocity="pitch_rate"),
            Entries("generator_torque", effort="generator_torque", velocity="measured_generator_speed",
                    describe={"velocity": "measured generator speed"}),
            Entries("electrical_power", effort="electrical_power"),
        )),
        Topic("aero/loads", JOINT_STATE, "aero", entries=(
            Entries(ELEMENTS, effort="element_force"),
            Entries(ELEMENTS_IP, effort="element_force_ip"),
            Entries("rotor_torque", effort="rotor_torque"),
            Entries("thrust", effort="thrust"),
        )),
        Topic("rotor/state", JOINT_STATE, "rotor", entries=(
            Entries(ELEMENTS, position="element_position", velocity="element_velocity", effort="element_load",
                    describe={"effort": "aero force held"}),
            Entries(ROOTS, velocity="hub_velocity", effort="root_force",
                    describe={"position": "0", "velocity": "hub"}),
        )),
        Topic("drivetrain/state", JOINT_STATE, "drivetrain", entries=(
            Entries("rotor", position="rotor_angle", velocity="rotor_speed", effort="lss_torque"),
            Entries("generator", position="generator_angle", velocity="generator_speed", effort="hss_torque"),
        )),
        Topic("tower/state", JOINT_STATE, "tower", frame="tower_top", entries=(
            Entries("tower_top_fa", position="top_displacement", velocity="top_velocity", effort="top_force"),
        )),
    ),
    connections=(
        Connection(("drivetrain", "generator_speed"), ("controller", "generator_speed")),
        Connection(("wind", "wind_speed"), ("controller", "wind_speed")),
        Connection(("drivetrain", "rotor_angle"), ("controller", "rotor_angle")),
        Connection(("wind", "wind_speed"), ("aero", "wind_speed")),
        Connection(("drivetrain", "rotor_speed"), ("aero", "rotor_speed")),
        Connection(("controller", "pitch"), ("aero", "pitch")),
        Connection(("rotor", "element_velocity"), ("aero", "element_velocity")),
        Connection(("drivetrain", "rotor_angle"), ("aero", "rotor_angle")),
        Connection(("aero", "element_force"), ("rotor", "element_force")),
        Connection(("tower", "top_velocity"), ("rotor", "hub_velocity")),
        Connection(("aero", "rotor_torque"), ("drivetrain", "aero_torque")),
        Connection(("controller", "generator_torque"), ("drivetrain", "generator_torque")),
        Connection(("rotor", "root_force"), ("tower", "top_force"), reduce="sum"),
    ),
    bonds=(
        Bond("aero-rotor", ("aero", "element_force"), ("rotor", "element_velocity")),
        Bond("aero-drivetrain", ("aero", "rotor_torque"), ("drivetrain", "rotor_speed")),
        Bond("rotor-tower", ("rotor", "hub_force"), ("tower", "top_velocity")),
        Bond("controller-drivetrain", ("controller", "generator_torque"), ("drivetrain", "generator_speed")),
    ),
)


# -- the modal structure's table (structure.model: modal) -----------------------------------------
MODAL_UNITS = "windtwin.cosim.modal_units"
_KEPT_NODES = ("wind", "controller", "aero", "drivetrain")

def _replaced_by_modal(a: tuple[str, str], b: tuple[str, str]) -> bool:
    """A row of TWIN_WIRING that MODAL_WIRING writes anew: one touching the rotor or the tower,
    or the aero torque's path to the drivetrain (the modal rotor carries the shaft torque)."""
    return bool({a[0], b[0]} & {"rotor", "tower"}) or ("aero", "rotor_torque") in (a, b)


MODAL_WIRING = replace(
    TWIN_WIRING,
    nodes=tuple(n for n in TWIN_WIRING.nodes if n.name in _KEPT_NODES[:3]) + (
        Node("rotor", f"{MODAL_UNITS}:ModalRotorUnit",
             "modal blades (flap 1, flap 2, edge 1) at their azimuths, with gravity and stiffening"),
        TWIN_WIRING.node("drivetrain"),
        Node("tower", f"{MODAL_UNITS}:ModalTowerUnit", "tower modes fore-aft 1, 2 and side-to-side 1"),
    ),
    topics=(
        TWIN_WIRING.topic_of("wind"),
        TWIN_WIRING.topic_of("controller"),
        TWIN_WIRING.topic_of("aero"),  # it carries the in-plane element forces for either structure
        Topic("rotor/state", JOINT_STATE, "rotor", entries=(
            Entries(ELEMENTS, velocity="element_velocity"),
            Entries(ELEMENTS_IP, velocity="element_velocity_ip"),
            Entries("blade{b}_tip", position="OoPDefl", velocity="IPDefl",
                    describe={"velocity": "blade tip deflection in plane (OpenFAST IPDefl)"}),
            Entries("blade{b}_root_moment", position="RootMxc", effort="RootMyc",
                    describe={"position": "blade root in-plane bending moment (OpenFAST RootMxc)"}),
            Entries("tower_mode{j}", effort="tower_force"),
            Entries("shaft", effort="hub_torque", position="RotThrust",
                    describe={"position": "force along the shaft on the hub (OpenFAST RotThrust)"}),
            Entries("tower_base_rotor", position="base_moment_x", effort="base_moment_y",
                    describe={"position": "the rotor's part of the tower-base side-side moment"}),
        )),
        TWIN_WIRING.topic_of("drivetrain"),
        Topic("tower/state", JOINT_STATE, "tower", frame="tower_top", entries=(
            Entries("tower_mode{j}", position="tower_displacement", velocity="tower_velocity", effort="tower_force"),
            Entries("TTDspFA", position="TTDspFA"),
            Entries("TTDspSS", position="TTDspSS"),
            Entries("TwrBsMyt", effort="TwrBsMyt"),
            Entries("TwrBsMxt", effort="TwrBsMxt"),
        )),
    ),
    # the chain's rows that touch neither the structure nor the aero torque's old path, then the
    # modal structure's own: a new input of wind, controller or aero in TWIN_WIRING reaches
    # MODAL_WIRING unchanged
    connections=tuple(c for c in TWIN_WIRING.connections if not _replaced_by_modal(c.source, c.target)) + (
        Connection(("rotor", "element_velocity"), ("aero", "element_velocity")),
        Connection(("aero", "element_force"), ("rotor", "element_force")),
        Connection(("aero", "element_force_ip"), ("rotor", "element_force_ip")),
        Connection(("tower", "tower_velocity"), ("rotor", "tower_velocity")),
        Connection(("drivetrain", "rotor_speed"), ("rotor", "rotor_speed")),
        Connection(("drivetrain", "rotor_angle"), ("rotor", "rotor_angle")),
        Connection(("controller", "pitch"), ("rotor", "pitch")),
        Connection(("rotor", "hub_torque"), ("drivetrain", "aero_torque")),
        Connection(("rotor", "tower_force"), ("tower", "tower_force")),
        Connection(("rotor", "base_moment_y"), ("tower", "base_moment_y")),
        Connection(("rotor", "base_moment_x"), ("tower", "base_moment_x")),
    ),
    bonds=tuple(b for b in TWIN_WIRING.bonds if not _replaced_by_modal(b.effort, b.flow)) + (
        Bond("aero-rotor", ("aero", "element_force"), ("rotor", "element_velocity")),
        Bond("aero-rotor-ip", ("aero", "element_force_ip"), ("rotor", "element_velocity_ip")),
        Bond("rotor-drivetrain", ("rotor", "hub_torque"), ("drivetrain", "rotor_speed")),
        Bond("rotor-tower", ("rotor", "tower_force"), ("tower", "tower_velocity")),
    ),
)


# -- the topic table of the docs ---------------------------------------------------------------
def _port_text(unit_obj, port_name: str, describe: str | None) -> str:
    port = unit_obj.port(port_name)
    text = describe or port.description
    return f"{text} ({port.unit})"


def topic_rows(wiring: Wiring, units: Mapping[str, object]) -> list[tuple[str, str, str, str, str]]:
    """(topic, type, entries with units, producer, consumers) of every wiring topic."""
    rows = []
    for topic in wiring.topics:
        unit = units[topic.producer]
        if topic.axes:
            parts = [f"{axis}: {_port_text(unit, port, None)}" for axis, port in topic.axes.items()]
        else:
            parts = []
            for group in topic.entries:
                fields = []
                for fld in JOINT_FIELDS:
                    port = getattr(group, fld)
                    if port is not None:
                        fields.append(f"{fld} = {_port_text(unit, port, group.describe.get(fld))}")
                    elif fld in group.describe:
                        fields.append(f"{fld} = {group.describe[fld]}")
                parts.append(f"`{group.names}` " + ", ".join(fields))
        readers = ", ".join(wiring.readers(topic.name))
        rows.append((f"`{topic.name}`", topic.type, "; ".join(parts), topic.producer, readers))
    return rows


SERVICE_ROWS = (
    (f"`{CLOCK_TOPIC}`", CLOCK, "simulated time, one per step", "the pacing node of the first turbine",
     "use_sim_time nodes, recorder"),
    (f"`{DIAGNOSTICS_TOPIC}`", DIAGNOSTIC_ARRAY,
     "one status per node, named by its full name: level OK/WARN/ERROR/STALE, `step`, `n_steps`, "
     "`last_stamp_ns`, `step_rate_hz`, `real_time_factor`, `lateness_p50_ms`, `lateness_p99_ms`, "
     "`energy_residual_j/<bond>` (J, cumulative), `missing_topics`, `missing_nodes`, `rejected`",
     "every node, each simulated second, at the end and on a fault", "bring-up supervisor, monitor, recorder"),
)


def topic_table_markdown(wiring: Wiring, units: Mapping[str, object]) -> str:
    """The README's topic table (between its `<!-- wiring-table -->` markers): the wiring's topics,
    then /clock and diagnostics."""
    lines = ["| topic | type | entries (units) | producer | subscribers |", "| --- | --- | --- | --- | --- |"]
    lines += ["| " + " | ".join(row) + " |" for row in (*topic_rows(wiring, units), *SERVICE_ROWS)]
    return "\n".join(lines)


def absolute(namespace: str, topic: str) -> str:
    """The full name of a topic given relative to a turbine namespace ('/x' stays '/x')."""
    if topic.startswith("/"):
        return topic
    return f"{namespace.rstrip('/')}/{topic}"
