"""Launchless bring-up of the twin: `windtwin up` and `windtwin_ros.bringup.run(...)`.

Plans every turbine once (`windtwin.cosim.plan`, cached), then starts the nodes of each
turbine either as processes (`processes`, one per node: `--ros-args -r __node:=... -r __ns:=...
-p ...`, the plan on its standard input, so nothing is written to disk), one process per turbine
(`turbines`, `windtwin_ros.turbine_process`) or all in this process on one executor (`single`),
optionally records every twin topic, and supervises the run: it reports its phases
(planned, spawned, discovered, running) as they happen and a fault the moment it is seen (a
node that exits, a node's ERROR or STALE diagnostics, a recording that cannot go on), then
stops the nodes (SIGTERM, SIGKILL after 5 s) and prints the `Summary`.

Before its nodes may start, the supervisor looks at the domain: another publisher of its clock
topic or a node under one of its nodes' names (another twin) refuses the run (exit 2). Its
nodes' start barriers wait for its subscriptions, so none steps before that look.

Exit status: 0 done, 2 refused, 3 an input rejected (NaN, out of range), 4 a node missing or
stalled, 5 tampered with (a foreign publisher on a twin topic, `windtwin_ros.guard`), 6
recording failed (disk full, file-size limit), 130 stopped by SIGINT or SIGTERM.

In a farm a turbine's first fault is one line; its remaining nodes are stopped and the other
turbines run on to the end (`_Faults`); the exit status is that fault's.

Discovery stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless the
environment says otherwise; the LOCALHOST profile of `windtwin_ros.dds` is sized to the run's
processes) and `domain_id` isolates runs from each other.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from windtwin import collector
from windtwin.bag.cdr import header_stamp_ns
from windtwin.cosim.wiring import CLOCK, CLOCK_TOPIC, DIAGNOSTIC_ARRAY, DIAGNOSTICS_TOPIC, absolute
from windtwin.errors import InputError
from windtwin_ros import scheduling
from windtwin_ros.control import CONTROL_TOPIC, pacer_role
from windtwin_ros.dds import PROFILE_VARIABLE, RANGE_VARIABLE
from windtwin_ros.params import PLAN_ON_STDIN, TEARDOWN_SIGNAL

if TYPE_CHECKING:
    from windtwin.cosim.config import RunConfig

LAYOUTS = ("processes", "turbines", "single")
STOP_GRACE_S = 5.0


@dataclass
class Summary:
    """What a bring-up did. exit_code: 0 done, 3 input rejected, 4 node missing, 130 interrupted."""

    layout: str
    namespaces: list[str]
    step_ns: int
    n_steps: int
    steps: int = 0
    wall_s: float = 0.0
    timed_steps: int | None = None  # the steps wall_s spans (None: all of them)
    bag: str | None = None
    exit_code: int = 0
    problems: list[str] = field(default_factory=list)
    followups: dict[str, list[str]] = field(default_factory=dict)  # turbine -> reports after its first fault
    residuals: dict[str, float] = field(default_factory=dict)
    statuses: dict[str, dict] = field(default_factory=dict)
    recorded: dict[str, int] = field(default_factory=dict)
    phases: dict[str, float] = field(default_factory=dict)  # phase -> wall seconds after the start
    resets: int = 0  # runs begun again by a reset (windtwin_ros.control); steps count the last run

    @property
    def sim_time_s(self) -> float:
        return self.steps * self.step_ns / 1e9

    @property
    def real_time_factor(self) -> float:
        return self.steps_per_s * self.step_ns / 1e9

    @property
    def steps_per_s(self) -> float:
        timed = self.steps if self.timed_steps is None else self.timed_steps
        return timed / self.wall_s if self.wall_s > 0 else 0.0

    @property
    def energy_residual_j(self) -> float:
        return float(sum(self.residuals.values()))

    def lateness_ms(self, which: str) -> float:
        values = [float(s["values"].get(f"lateness_{which}_ms", 0.0)) for s in self.statuses.values()
                  if s["name"].endswith("/wind") or s["name"].endswith("/wind_drive")]
        return max(values) if values else 0.0

    def format(self) -> str:
        lines = [
            f"layout {self.layout}, turbines {' '.join(self.namespaces)}",
            f"simulated {self.sim_time_s:.3f} s in {self.steps} of {self.n_steps} steps "
            f"({self.step_ns / 1e6:g} ms), wall {self.wall_s:.3f} s, "
            f"real-time factor {self.real_time_factor:.2f} ({self.steps_per_s:.0f} steps/s)",
            f"energy residual {self.energy_residual_j:.6g} J over {len(self.residuals)} bonds",
            f"pacing lateness p50 {self.lateness_ms('p50'):.3f} ms, p99 {self.lateness_ms('p99'):.3f} ms "
            "(wind node; 0 when not paced)",
            f"bag {self.bag or '(not recorded)'}",
        ]
        if self.resets:
            lines.insert(2, f"reset {self.resets} time(s): the steps are those of the last run")
        later = {line for lines_of in self.followups.values() for line in lines_of}
        lines += [f"problem: {p}" for p in self.problems if p not in later]
        lines += [f"  then in {ns}: " + "; ".join(reports) for ns, reports in self.followups.items()]
        lines.append(f"exit status {self.exit_code}")
        return "\n".join(lines)


@dataclass
class BringUp:
    """What a bring-up runs: one configuration per turbine, and the bag to record (or None)."""

    turbines: list[RunConfig]  # one per turbine, each with its namespace
    record: str | None

    @property
    def namespaces(self) -> list[str]:
        return [turbine.namespace for turbine in self.turbines]


def plan_turbines(config=None, *, namespace: str | None = None, turbines: int | None = None,
                  duration: float | None = None, record: str | None = None, overwrite: bool = False,
                  twin_factory: str = "") -> BringUp:
    """The turbines and the recording of a bring-up (`windtwin.cosim.config.load_config`).

    config: a YAML path, a mapping, a RunConfig or None; its `turbines:` is a number (copies in
    /wt1, /wt2, ...) or a list of mappings, each laid over the rest of the configuration.
    record: the bag to write, else the configuration's `outputs.bag`, else none.
    """
    from windtwin.cosim.config import load_config

    extensions = ()
    if twin_factory:
        from windtwin.cosim.plan import import_object

        extensions = getattr(import_object(twin_factory, "--twin-factory"), "config_sections", ())
    cfg = load_config(config, duration_s=duration, namespace=namespace, turbines=turbines,
                      extensions=extensions)
    flag = "--record" if record else "outputs.bag"
    record = str(record) if record else cfg.outputs.bag
    if record and Path(record).exists() and not overwrite:
        raise InputError(flag, record, "a file that does not exist yet (or --overwrite)")
    return BringUp(cfg.farm(), record)


# Numeric libraries start a thread per core in every process; six node processes on two cores
# then fight each other (building the twin took 12-26 s per node that way, 1.7-1.9 s with one
# thread, ros2-on-pypi.md). One thread per node process unless the environment says otherwise.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _check_numbers(timeout_s: float, domain_id: int | None) -> None:
    """The bring-up's own numbers within their bounds (windtwin.bounds); the domain given, else
    the environment's, so that Fast DDS never sees one it cannot map to ports."""
    from windtwin import bounds

    bounds.check("timeout_s", timeout_s, "--timeout")
    if domain_id is not None:
        bounds.check("domain_id", domain_id, "--domain-id")
        return
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if text:
        value = int(text) if text.isdigit() else text
        bounds.check("domain_id", value, "ROS_DOMAIN_ID")


def participants(layout: str, turbines: int, nodes_per_turbine: int) -> int:
    """DDS processes of a bring-up: a process per node (processes) or per turbine (turbines),
    and the bring-up's own."""
    per_turbine = {"processes": nodes_per_turbine, "turbines": 1}.get(layout, 0)
    return 1 + turbines * per_turbine


def ros_env(domain_id: int | None, participants: int = 1) -> dict[str, str]:
    """The environment of the bring-up's DDS participants: its domain, LOCALHOST discovery unless
    set otherwise, one numeric thread per process, and for LOCALHOST the loopback profile sized
    for `participants` DDS processes (`windtwin_ros.dds`)."""
    env = dict(os.environ)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    for name in THREAD_VARIABLES:
        env.setdefault(name, "1")
    from windtwin_ros.dds import restrict_to_loopback

    return restrict_to_loopback(env, participants)


class _Supervisor:
    """Follows each turbine's pacing topic and diagnostics (a plain node in this process).

    Steps and wall time come from the turbine's own pacing topic ({ns}/wind/inflow for the
    twin), never from /clock, which any other simulator on the domain may publish too.
    """

    def __init__(self, context, paced: dict[str, tuple[str, str]]):
        from rclpy.node import Node

        self.node = Node("windtwin_bringup", context=context)
        self.statuses: dict[str, dict] = {}
        self.first_step: dict[str, float] = {}
        self.first_computed_step: dict[str, tuple[float, int]] = {}   # ns -> (wall time, stamp) of its second stamp > 0
        self._computed_seen: dict[str, int] = {}                       # ns -> its first stamp > 0
        self.last_step: dict[str, float] = {}
        self.last_stamp: dict[str, int] = {ns: 0 for ns in paced}
        self.received = 0
        self.resets = 0
        self.paced = paced
        self.created = time.perf_counter()
        self.unnamed = False  # a clock publisher whose node name the graph does not know yet
        self.subs = []
        self.intra = None  # the process's IntraProcess: a pacing topic produced here is read from it

    def attach(self) -> None:
        """Subscribe to the turbines' pacing topics and diagnostics. The nodes' start barriers wait
        for these subscriptions, so no node steps before the supervisor has looked at the domain."""
        from windtwin_ros.qos import message_class, twin_qos

        qos = twin_qos()
        for ns, (topic, type_name) in self.paced.items():
            on_step = lambda payload, ns=ns: self._on_step(ns, payload)  # noqa: E731
            if self.intra is not None and self.intra.others.get(topic):
                self.intra.subscribe(topic, on_step)
            else:
                self.subs.append(self.node.create_subscription(message_class(type_name), topic, on_step, qos, raw=True))
            self.subs.append(self.node.create_subscription(
                message_class(DIAGNOSTIC_ARRAY), absolute(ns, DIAGNOSTICS_TOPIC), self._on_diag, qos, raw=True))

    @property
    def first_clock(self) -> float | None:
        """Wall time the first step was out in every turbine (None before)."""
        return max(self.first_step.values()) if len(self.first_step) == len(self.last_stamp) else None

    @property
    def first_computed(self) -> tuple[float, int] | None:
        """(wall time, stamp) of the second computed step out in every turbine, the start of the
        timed run: stamp 0 goes out before the graph is settled, and a pacer counts real time
        from the moment the loop has closed once (`Lockstep.advance` at step 1), so a wall time
        counted from stamp 0 would add those waits to the run (a 10 s paced run read
        0.94-0.98x real time)."""
        if len(self.first_computed_step) < len(self.last_stamp) or not self.first_computed_step:
            return None
        starts = self.first_computed_step.values()
        return max(wall for wall, _ in starts), max(stamp for _, stamp in starts)

    @property
    def last_clock(self) -> float | None:
        return max(self.last_step.values()) if self.last_step else None

    @property
    def steps_stamp(self) -> int:
        """The last stamp every turbine reached."""
        return min(self.last_stamp.values()) if self.last_stamp else 0

    def steps_stamp_of(self, namespaces: set[str]) -> int:
        """The last stamp these turbines reached (all of them when none is left)."""
        stamps = [stamp for ns, stamp in self.last_stamp.items() if ns in namespaces]
        return min(stamps) if stamps else self.steps_stamp

    def _on_step(self, ns: str, payload: bytes) -> None:
        now = time.perf_counter()
        self.received += 1
        stamp = header_stamp_ns(payload)
        if stamp > 0 and ns not in self.first_computed_step:
            if self._computed_seen.setdefault(ns, stamp) != stamp:    # the second computed stamp
                self.first_computed_step[ns] = (now, stamp)
        if ns not in self.first_step:
            self.first_step[ns] = now
        elif stamp == 0:  # a reset: the run begins again (windtwin_ros.control)
            self.resets += 1
            self.last_stamp[ns] = 0
        self.last_step[ns] = now
        self.last_stamp[ns] = max(self.last_stamp[ns], stamp)

    def _on_diag(self, payload: bytes) -> None:
        from windtwin.bag.cdr import decode
        from windtwin.cosim.diagnostics import read_statuses

        self.received += 1
        for status in read_statuses(decode(DIAGNOSTIC_ARRAY, payload)):
            self.statuses[status["name"]] = status

    def others(self, namespaces: list[str], roles: tuple[str, ...], clock_owner: str, clock_topic: str) -> list[str]:
        """What else on the domain would mix with this run: another publisher of its clock topic,
        or a second node under the name of one of its nodes (a twin already running there)."""
        found = []
        self.unnamed = False
        if clock_topic:
            owners = 0
            for info in self.node.get_publishers_info_by_topic(clock_topic):
                if info.node_name == "_NODE_NAME_UNKNOWN_":
                    self.unnamed = True  # an endpoint is discovered before its node's name: look again
                    continue
                full = absolute(info.node_namespace, info.node_name)
                owners += full == clock_owner
                if full != clock_owner or owners > 1:
                    found.append(f"{full} publishes {clock_topic}")
        seen: dict[str, int] = {}
        for name, ns in self.node.get_node_names_and_namespaces():
            if ns in namespaces and name.removesuffix("_drive") in roles:
                full = absolute(ns, name)
                seen[full] = seen.get(full, 0) + 1
        found += [f"two nodes named {full} (a twin already runs in {full.rsplit('/', 1)[0]})"
                  for full, count in seen.items() if count > 1]
        return found


def node_settings(pace, timeout_s, startup_timeout_s, recording, clock_topic, twin_factory, use_sim_time,
                   pacer: bool = False, waits: "Waits | None" = None):
    waits = waits or Waits()
    settings = {
        "pace": str(pace), "timeout_s": float(timeout_s), "startup_timeout_s": float(startup_timeout_s),
        "extra_subscribers": (1 if recording else 0) + waits.subscribers, "supervised": True, "pacer": bool(pacer),
        "clock_topic": clock_topic, "twin_factory": twin_factory, "wait_for_nodes": ",".join(waits.nodes),
        "start_paused": bool(pacer and waits.paused),
    }
    if use_sim_time:
        settings["use_sim_time"] = True
    return settings


@dataclass(frozen=True)
class Waits:
    """What the first step waits for besides the twin: `subscribers` more on every topic the twin
    publishes, the `nodes` named (each subscribed to every one of them), and `paused`: the run
    starts held at stamp 0 until resumed or stepped (`windtwin_ros.control`)."""

    subscribers: int = 0
    nodes: tuple[str, ...] = ()
    paused: bool = False

    def __post_init__(self):
        if isinstance(self.subscribers, bool) or not isinstance(self.subscribers, int) or self.subscribers < 0:
            raise InputError("--wait-for-subscribers", self.subscribers, "a whole number >= 0")
        for name in self.nodes:
            if not name or "," in name or " " in name:
                raise InputError("--wait-for-node", name, "a node name (/ns/name or name)")


def drive_sources(drive: dict[str, str]) -> tuple[dict[str, str], dict[str, str]]:
    """(roles played from bags, roles driven by live topics) of a `drive` mapping: a source is a
    bag (an existing file or a name ending in .mcap) or else a fully qualified topic name."""
    bags, topics = {}, {}
    for role, source in drive.items():
        source = str(source)
        if source.endswith(".mcap") or Path(source).is_file():
            bags[role] = source
        elif source.startswith("/") and " " not in source:
            topics[role] = source
        else:
            raise InputError(f"--drive {role}", source, "a bag (FILE.mcap) or a fully qualified topic (/mast/wind)")
    return bags, topics


EXIT_REFUSED, EXIT_RECORDING = 2, 6
# How long the supervisor looks at the domain (for another twin or clock) before its nodes may
# start: on loopback Fast DDS shows the participants already there after 0.3-1.4 s (measured
# here, the longer under load); node processes take that long to start anyway.
DISCOVERY_WAIT_S = 1.5
# How often the supervisor looks at its children, statuses and faults between callbacks. Looking
# after every callback cost a step of the toy twin in one process about a third of its time
# (cProfile, benchmarks/bench_ros_step.py); a fault is reported at most this much later.
SUPERVISE_PERIOD_S = 0.01


def run(config=None, *, layout: str = "processes", namespace: str | None = None, duration: float | None = None,
        pace="max", record: str | None = None, turbines: int | None = None, domain_id: int | None = None,
        timeout_s: float = 2.0, startup_timeout_s: float = 60.0, twin_factory: str = "",
        drive: dict[str, str] | None = None, overwrite: bool = False, use_sim_time: bool = False,
        clock_topic: str = CLOCK_TOPIC, waits: Waits | None = None, start_epoch: int | None = None,
        intra_process: bool = True, progress=None, echo=print) -> Summary:
    """Bring the twin up, run it to the end (or a fault, or SIGINT), stop it; returns the Summary.

    config: a YAML path, a mapping, a RunConfig or None (the embedded default); see `plan_turbines`.
    record: the bag to record (default: the configuration's `outputs.bag`; none if that is null).
    drive: {role: source} roles not simulated: played from a bag (`windtwin replay --drive`) or fed
    by a live topic (`windtwin up --drive wind:=/mast/wind`, `windtwin_ros.live`); see `drive_sources`.
    clock_topic: where the first turbine's pacing node publishes simulated time ("" for none).
    waits: what the first step waits for besides the twin (`Waits`: subscribers, named nodes, paused).
    start_epoch: log time of stamp 0 in the recording, ns since 1970 (default: the configuration's
    `outputs.start_epoch`, else 0). intra_process: nodes of a turbine that share a process hand
    their payloads over in memory and to DDS for the rest (`windtwin_ros.intra`); False sends
    every payload through DDS only. progress: a `windtwin.progress.Progress` told the steps done.
    Exit status (Summary.exit_code): 0 done, 2 refused (the domain already has another clock or
    this twin), 3 an input rejected, 4 a node missing or stalled, 5 tampered with (a foreign
    publisher on a twin topic), 6 recording failed (disk full, file too large), 130 interrupted.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from windtwin_ros.lockstep import parse_pace
    from windtwin_ros.node import make_executor, spin_for

    if layout not in LAYOUTS:
        raise InputError("--layout", layout, " or ".join(LAYOUTS))
    parse_pace(pace)
    _check_numbers(timeout_s, domain_id)
    scheduling.wanted()     # WINDTWIN_SCHED checked before anything starts
    drive = dict(drive or {})
    drive_bags, drive_topics = drive_sources(drive)
    waits = waits or Waits()
    bring = plan_turbines(config, namespace=namespace, turbines=turbines, duration=duration, record=record,
                          overwrite=overwrite, twin_factory=twin_factory)
    record, namespaces = bring.record, bring.namespaces
    if start_epoch is None:
        start_epoch = bring.turbines[0].outputs.start_epoch or 0

    t_start = time.perf_counter()
    phases = _Phases(t_start, echo)
    turbine_plans = [(cfg.namespace, turbine_plan(cfg, twin_factory)) for cfg in bring.turbines]
    wiring = turbine_plans[0][1].wiring_table()
    env = ros_env(domain_id, participants(layout, len(turbine_plans), len(wiring.node_names)))
    for role in drive:
        if role not in wiring.node_names:
            raise InputError("--drive", role, f"a node to replace, one of {', '.join(wiring.node_names)}")
    phases.mark("planned", f"{len(turbine_plans)} turbine(s)")
    step_ns, total = turbine_plans[0][1].step_ns, turbine_plans[0][1].n_steps  # one clock (the config checks)
    if progress is not None:
        progress.total = total
    summary = Summary(layout, namespaces, step_ns, total, bag=record)
    pacers = {ns: pacer_role(plan.wiring_table()) for ns, plan in turbine_plans}
    clock_owner = absolute(namespaces[0], pacers[namespaces[0]] + ("_drive" if pacers[namespaces[0]] in drive else ""))

    paced = {ns: (absolute(ns, plan.wiring_table().topic_of(pacers[ns]).name),
                  plan.wiring_table().topic_of(pacers[ns]).type) for ns, plan in turbine_plans}
    context = rclpy.Context()
    # SCHED_BATCH from here to the end of the run: the supervisor's DDS threads and the node
    # processes spawned below inherit it (`windtwin_ros.scheduling`)
    restore_policy = scheduling.batch()
    try:
        with participant_environment(env):   # the supervisor is the context's first node
            rclpy.init(context=context, domain_id=None if domain_id is None else int(domain_id),
                       signal_handler_options=SignalHandlerOptions.NO)
            supervisor = _Supervisor(context, paced)
    except BaseException:
        restore_policy()
        raise
    stopping: list[str] = []
    old_handlers = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            old_handlers[sig] = signal.signal(sig, lambda s, _f: stopping.append(signal.Signals(s).name))
    executor = make_executor(context)
    executor.add_node(supervisor.node)
    intra = None
    if intra_process:
        from windtwin_ros.intra import IntraProcess

        intra = IntraProcess(executor, [absolute(ns, f"{role}_drive" if role in drive else role)
                                        for ns, plan in turbine_plans for role in plan.wiring_table().node_names
                                        if layout == "single" or role in drive])
        for ns, (topic, _) in paced.items():   # a pacer in this process: the supervisor reads it here
            if intra.holds(ns, (pacers[ns], f"{pacers[ns]}_drive")):
                intra.expect_reader(topic)
        supervisor.intra = intra
    recorder = None
    coupling: list[str] = []        # the recorded coupling topics, for the final drain
    children: dict[str, subprocess.Popen] = {}
    local_nodes = []
    faults = _Faults(summary, echo, namespaces, grace_s=max(timeout_s + 1.0, 3.5))
    try:
        if record:
            from windtwin_ros.recorder import Recorder

            topics = {clock_topic: CLOCK} if clock_topic else {}
            producers = {}
            for ns, plan in turbine_plans:
                for topic in plan.wiring_table().topics:
                    coupling.append(absolute(ns, topic.name))
                    topics[absolute(ns, topic.name)] = topic.type
                    producers[absolute(ns, topic.name)] = (ns, (topic.producer, f"{topic.producer}_drive"))
                topics[absolute(ns, DIAGNOSTICS_TOPIC)] = DIAGNOSTIC_ARRAY
                topics[absolute(ns, CONTROL_TOPIC)] = DIAGNOSTIC_ARRAY
                producers[absolute(ns, CONTROL_TOPIC)] = (ns, (pacers[ns], f"{pacers[ns]}_drive"))
            recorder = Recorder(record, topics, overwrite=overwrite, context=context, producers=producers,
                                log_problems=False, start_epoch_ns=start_epoch)
            executor.add_node(recorder)

        expected_nodes = []
        for index, (ns, plan) in enumerate(turbine_plans):
            table = plan.wiring_table()
            twin = None
            plan_bytes = None
            grouped: dict[str, dict] = {}  # layout turbines: role -> settings of this turbine's process
            for role in table.node_names:
                # One pacer per turbine (its source node): the lockstep makes the others follow it,
                # and pacing every node against its own start time would add up their start offsets.
                pacer = role == pacers[ns]
                settings = node_settings(pace if pacer else "max", timeout_s, startup_timeout_s,
                                          bool(record), clock_topic if index == 0 and pacer else "", twin_factory,
                                          use_sim_time, pacer=pacer, waits=waits)
                expected_nodes.append(absolute(ns, f"{role}_drive" if role in drive else role))
                if layout == "processes" and role not in drive:
                    plan_bytes = plan_bytes or plan.to_bytes()
                    children[absolute(ns, role)] = _spawn(ns, role, settings, plan_bytes, env)
                    continue
                if layout == "turbines" and role not in drive:
                    grouped[role] = settings
                    continue
                if twin is None:
                    twin, digest = plan.twin(), plan.digest()
                local_nodes.append(_local_node(role, ns, twin, dict(settings, plan_digest=digest), drive_bags.get(role),
                                               context, drive_topics.get(role), intra))
            if grouped:
                children[absolute(ns, TURBINE_PROCESS)] = _spawn_turbine(ns, grouped, plan.to_bytes(), env,
                                                                         intra_process)
        phases.mark("spawned", f"{len(children)} node processes, {len(local_nodes)} nodes in this process")
        collector.release()  # the plans and this process's nodes are built (windtwin.collector)
        for node in local_nodes:
            executor.add_node(node)
        local_names = [(node.get_fully_qualified_name(), node) for node in local_nodes]
        roles = tuple(wiring.node_names)

        codes: dict[str, int] = {}
        last_look = 0.0
        while True:
            phases.watch(supervisor, expected_nodes)
            if "running" not in phases.times:
                now = time.perf_counter()
                if now - last_look > 0.1:
                    last_look = now
                    others = supervisor.others(namespaces, roles, clock_owner, clock_topic)
                    if others:
                        faults.report("refused: " + "; ".join(others)
                                      + " (use another --domain-id, namespace or --clock-topic)", code=EXIT_REFUSED)
                        break
                    waited = now - supervisor.created
                    if not supervisor.subs and waited > DISCOVERY_WAIT_S and (not supervisor.unnamed or waited > 3.0):
                        supervisor.attach()
                if supervisor.first_clock is not None:
                    phases.mark("discovered", f"{len(expected_nodes)} twin nodes in the graph")
                    phases.mark("running", f"graph of {len(expected_nodes)} nodes complete, first step done",
                                at=supervisor.first_clock)
            if stopping:
                faults.report(f"stopped by {stopping[0]}", code=130)
                break
            spin_for(executor, SUPERVISE_PERIOD_S)
            t_sim = supervisor.steps_stamp / 1e9
            if progress is not None and "running" in phases.times:
                progress.update(supervisor.steps_stamp // step_ns)
            for name, proc in children.items():
                if name not in codes and proc.poll() is not None:
                    codes[name] = proc.returncode
                    if proc.returncode == -TEARDOWN_SIGNAL:
                        print(f"windtwin up: note: node {name} finished its run but hung in rclpy's teardown; "
                              f"its teardown alarm ended it", file=sys.stderr)
                    elif proc.returncode != 0:
                        faults.report(f"node {name} {_how(proc.returncode)} at t = {t_sim:.3f} s", _namespace(name))
            for name, node in local_names:
                if name not in codes and node.future.done():
                    codes[name] = node.exit_code
                    if node.exit_code != 0:
                        faults.report(f"node {name} stopped with status {node.exit_code} "
                                      f"at t = {t_sim:.3f} s: {node.problem}", _namespace(name))
            for status in supervisor.statuses.values():
                # a node stopped by a signal from outside says so at once (WARN), before its process
                # ends and before its neighbours miss its input: the first report names the cause
                if status["level"] >= 2 or status["message"].startswith("stopped by"):
                    faults.report(f"{status['name']}: {status['message']}", _namespace(status["name"]))
            if recorder is not None and recorder.failure:
                faults.report(f"recording stopped: {recorder.failure}", code=EXIT_RECORDING)
            for ns in faults.due():
                faults.stopped |= _isolate(ns, children, local_nodes)
            for ns in faults.overdue(STOP_GRACE_S):  # a node process that does not end on SIGTERM
                _isolate(ns, children, local_nodes, signal.SIGKILL)
            if len(codes) == len(children) + len(local_nodes) or faults.over():
                break
    finally:
        summary.phases = dict(phases.times)
        # every node finished its run (status 0): each flushed what it sent (acknowledged by this
        # process's readers) before it exited, so what is left is in this process already; a node
        # that crashed or was killed flushed nothing
        ended = all(p.poll() == 0 for p in children.values()) and \
            all(n.future.done() and n.exit_code == 0 for n in local_nodes)
        _stop_children(children)
        for node in local_nodes:    # the nodes of this process would step on through the drain
            if not node.future.done():
                node.stop(f"stopped by {stopping[0]}" if stopping else "stopped by the bring-up")
        complete = None
        if recorder is not None and supervisor.steps_stamp >= total * step_ns:
            def short() -> list[str]:       # coupling topics without every stamp of the run yet
                return [f"{topic} {recorder.counts.get(topic, 0)} of {total + 1}" for topic in coupling
                        if recorder.counts.get(topic, 0) < total + 1]

            complete = lambda: not short()  # noqa: E731
        _drain(executor, supervisor, recorder, complete, idle_s=DRAIN_IDLE_ENDED_S if ended else DRAIN_IDLE_S)
        if summary.exit_code == 0:
            summary.exit_code = _exit_code(children, local_nodes, supervisor.statuses, faults.stopped)
        if complete is not None and not complete():   # the run reached its end, the bag did not
            summary.problems.append("recorder: messages of the run missing from the bag: " + ", ".join(short()))
            if summary.exit_code == 0:
                summary.exit_code = EXIT_RECORDING
        for status in supervisor.statuses.values():
            summary.statuses[status["name"]] = status
            if status["level"] >= 2 and not any(status["message"] in p for p in summary.problems):
                faults.report(f"{status['name']}: {status['message']}", _namespace(status["name"]), quiet=True)
            for key, value in status["values"].items():
                if key.startswith("energy_residual_j/"):
                    summary.residuals[f"{status['name'].rsplit('/', 1)[0]}/{key.split('/', 1)[1]}"] = float(value)
        summary.steps = supervisor.steps_stamp_of(set(namespaces) - faults.isolated) // step_ns
        timed_from = supervisor.first_computed
        if timed_from is not None and supervisor.last_clock is not None and supervisor.last_clock > timed_from[0]:
            summary.wall_s = supervisor.last_clock - timed_from[0]
            summary.timed_steps = max(summary.steps - timed_from[1] // step_ns, 0)
        else:   # too short to have a second computed step: from the first stamp out
            summary.wall_s = (supervisor.last_clock or t_start) - (supervisor.first_clock or t_start)
        summary.resets = supervisor.resets
        if progress is not None:
            progress.close()
        if recorder is not None:
            summary.recorded = dict(recorder.counts)
            summary.problems += [f"recorder: not recorded: {t}" for t in recorder.tampered]
            note = recorder.close()
            if note:
                summary.problems.append(note)
                if summary.exit_code == 0:
                    summary.exit_code = EXIT_RECORDING
        # every node of this process goes, the recorder's and the supervisor's too: a node left
        # alive keeps the context's DDS participant and its readers matched, and the next bring-up
        # in this process (tests, benchmarks) took them for its own recorder at its start barrier
        # and recorded none of a topic's messages (seen in 7 of 10 back-to-back runs)
        for node in [*local_nodes, recorder, supervisor.node]:
            if node is not None:
                executor.remove_node(node)
                node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)
        restore_policy()
    if echo:
        echo(summary.format())
    return summary


def _exit_code(children: dict, local_nodes: list, statuses: dict, stopped: set[str] = frozenset()) -> int:
    """The run's status from its nodes' (the bring-up's own stop is decided before): tampered 5
    before refused 2 (configurations differ) before rejected input 3 before stalled 4 before a
    node stopped by a signal 130. The nodes
    the bring-up stopped itself to isolate a faulty turbine do not count (its fault does), nor does
    a node process ended by its teardown alarm (TEARDOWN_SIGNAL: its run was over; a fault in it
    was reported by its diagnostics)."""
    def own_stop(name, code):
        return name in stopped and code in (130, -signal.SIGTERM)

    codes = [p.returncode for name, p in children.items()
             if not own_stop(name, p.returncode) and p.returncode != -TEARDOWN_SIGNAL]
    codes += [n.exit_code for n in local_nodes
              if n.future.done() and not own_stop(n.get_fully_qualified_name(), n.exit_code)]
    if any(s["message"].startswith("tampered") for s in statuses.values()):
        codes.append(5)
    bad = [c for c in codes if c not in (0, None)]
    for code in (5, 2, 3, 4, 130):
        if code in bad:
            return code
    return 4 if bad else 0


@contextlib.contextmanager
def participant_environment(env: dict):
    """os.environ with env's discovery settings (the range and the Fast DDS profile, `ros_env`)
    while this process's DDS participant is made. rmw_fastrtps makes a context's participant with
    the context's first node, not in rclpy.init, so both go inside. Made with the first node
    outside, the bring-up's participant took rmw's own LOCALHOST settings (announcing every 3 s,
    not dds.ANNOUNCE_S) and found nodes already up as much as 3 s late
    (benchmarks/bench_bringup.py: bare nodes seen after 3.6 s, not 1.6-2.3 s)."""
    names = (RANGE_VARIABLE, PROFILE_VARIABLE)
    saved = {name: os.environ.get(name) for name in names}
    try:
        for name in names:
            if name in env:
                os.environ[name] = env[name]
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _namespace(name: str) -> str:
    """The turbine (namespace) of a node's full name: /wt3/aero -> /wt3."""
    return name.rsplit("/", 1)[0] or "/"


class _Faults:
    """The faults of a run, one line per turbine as they are seen.

    A turbine's first fault is printed at once (`fault: ...`); what its other nodes report after
    it (the input they miss since) is kept for the summary, not printed. `grace_s` after its
    first fault (the time its neighbours need to report their side, an intruder's name included)
    the turbine's nodes still running are stopped (`due`), and the other turbines of a farm go on
    to the end. A fault of the run itself (refused, interrupted, recording failed) stops it all.
    """

    def __init__(self, summary: Summary, echo, namespaces: list[str], grace_s: float):
        self.summary, self.echo, self.namespaces, self.grace_s = summary, echo, namespaces, grace_s
        self.first: dict[str, float] = {}  # turbine -> when its first fault was seen
        self.isolated: set[str] = set()  # turbines whose remaining nodes were stopped
        self.isolated_at: dict[str, float] = {}
        self.killed: set[str] = set()
        self.stopped: set[str] = set()  # nodes the bring-up itself stopped to isolate their turbine
        self.run_fault_at: float | None = None

    def report(self, line: str, ns: str | None = None, code: int | None = None, quiet: bool = False) -> None:
        if line in self.summary.problems:
            return
        now = time.perf_counter()
        if ns is None or ns not in self.namespaces:
            self.run_fault_at = self.run_fault_at or now
            _fault(self.summary, None if quiet else self.echo, set(), line, code)
        elif ns in self.first:
            self.summary.problems.append(line)
            self.summary.followups.setdefault(ns, []).append(line)
        else:
            self.first[ns] = now
            more = len(self.namespaces) > 1 and not quiet
            _fault(self.summary, None if quiet else self.echo, set(),
                   line + (f"; turbine {ns} is stopped, the others go on" if more else ""), code)

    def due(self) -> list[str]:
        """The faulty turbines whose grace has passed and whose nodes are still to be stopped."""
        now = time.perf_counter()
        due = [ns for ns, at in self.first.items() if ns not in self.isolated and now - at > self.grace_s]
        self.isolated.update(due)
        self.isolated_at.update({ns: now for ns in due})
        return due

    def overdue(self, limit_s: float) -> list[str]:
        """The isolated turbines stopped more than limit_s ago, once each (their nodes get SIGKILL)."""
        now = time.perf_counter()
        late = [ns for ns, at in self.isolated_at.items() if ns not in self.killed and now - at > limit_s]
        self.killed.update(late)
        return late

    def over(self) -> bool:
        """Nothing left to run: a fault of the run itself, or every turbine faulty, and the grace passed."""
        now = time.perf_counter()
        if self.run_fault_at is not None:
            return now - self.run_fault_at > self.grace_s
        return len(self.isolated) == len(self.namespaces)


def _isolate(ns: str, children: dict, local_nodes: list, sig: int = signal.SIGTERM) -> set[str]:
    """Stop the nodes of turbine `ns` still running (`sig` to its node processes); their names."""
    stopped = set()
    for name, proc in children.items():
        if _namespace(name) == ns and proc.poll() is None:
            stopped.add(name)
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(sig)
                proc.send_signal(signal.SIGCONT)
    if sig == signal.SIGKILL:
        return stopped
    for node in local_nodes:
        if node.get_namespace() == ns and not node.future.done():
            stopped.add(node.get_fully_qualified_name())
            node.stop(f"turbine {ns} stopped after a fault")
    return stopped


def _how(returncode: int) -> str:
    if returncode < 0:
        try:
            return f"was killed by signal {-returncode} ({signal.Signals(-returncode).name})"
        except ValueError:
            return f"was killed by signal {-returncode}"
    return f"exited with status {returncode}"


def _fault(summary: Summary, echo, reported: set, line: str, code: int | None = None) -> None:
    """Report a fault at once (one line) and keep it for the summary."""
    if line in summary.problems:
        return
    summary.problems.append(line)
    if code is not None and summary.exit_code == 0:
        summary.exit_code = code
    if echo:
        echo(f"fault: {line}" if code != 130 else line)
        sys.stdout.flush()


# Silence that ends the final drain: after nodes that were stopped or failed (a fault, a signal),
# whose last messages may still be on their way; and after nodes that all finished, flushed
# (0.3 s there was 0.2 s of every `windtwin up` spent waiting for nothing)
DRAIN_IDLE_S, DRAIN_IDLE_ENDED_S = 0.3, 0.1


def _drain(executor, supervisor, recorder, complete=None, idle_s: float = DRAIN_IDLE_S, limit_s: float = 5.0) -> None:
    """Take the messages still queued (last diagnostics, last stamps) until idle_s of silence, and
    for a run that reached its end, not before complete() (every coupling topic recorded at
    every step: on a loaded machine the last message can lag the others by more than idle_s),
    limit_s at most."""
    def received():
        return supervisor.received + (sum(recorder.counts.values()) if recorder is not None else 0)

    t0 = last_change = time.monotonic()
    last = -1
    while time.monotonic() - t0 < limit_s:
        executor.spin_once(timeout_sec=0.02)
        now = received()
        if now != last:
            last, last_change = now, time.monotonic()
        elif time.monotonic() - last_change > idle_s and (complete is None or complete()):
            return


def turbine_plan(cfg: dict, twin_factory: str):
    """The plan of one turbine: the factory's, else the (cached) plan of the real twin."""
    if twin_factory:
        from windtwin.cosim.plan import import_object

        made = import_object(twin_factory, "--twin-factory")(cfg)
        return getattr(made, "plan", made)
    from windtwin.cosim.plan import cached_plan

    return cached_plan(cfg)


class _Phases:
    """Prints the bring-up's phases as they happen: planned, spawned, discovered, running."""

    def __init__(self, t_start: float, echo):
        self.t_start, self.echo = t_start, echo
        self.times: dict[str, float] = {}
        self._last_look = 0.0

    def mark(self, phase: str, detail: str = "", at: float | None = None) -> None:
        if phase in self.times:
            return
        self.times[phase] = (at if at is not None else time.perf_counter()) - self.t_start
        if self.echo:
            self.echo(f"{phase}: {detail} after {self.times[phase]:.2f} s" if detail else
                      f"{phase} after {self.times[phase]:.2f} s")
            sys.stdout.flush()

    def watch(self, supervisor, expected: list[str]) -> None:
        """'discovered' once every expected node's diagnostics publisher is in the graph (every
        twin node has one; endpoints are discovered before node names are)."""
        if "discovered" in self.times or "spawned" not in self.times:
            return
        now = time.perf_counter()
        if now - self._last_look < 0.05:
            return
        self._last_look = now
        per_namespace: dict[str, int] = {}
        for name in expected:
            ns = name.rsplit("/", 1)[0]
            per_namespace[ns] = per_namespace.get(ns, 0) + 1
        if all(supervisor.node.count_publishers(absolute(ns, DIAGNOSTICS_TOPIC)) >= n
               for ns, n in per_namespace.items()):
            self.mark("discovered", f"{len(expected)} twin nodes in the graph")


def _local_node(role, ns, twin, settings, drive_bag, context, drive_topic=None, intra=None):
    from windtwin_ros.node import LockstepNode

    stepper = None
    name = role
    if drive_bag:
        from windtwin_ros.replay import BagStepper

        stepper = BagStepper(twin, role, drive_bag, ns)
        name = f"{role}_drive"
    elif drive_topic:
        from windtwin_ros.live import LiveStepper

        stepper = LiveStepper(twin, role, drive_topic)
        name = f"{role}_drive"
    settings = dict(settings, role=role)
    return LockstepNode(name, namespace=ns, parameters=settings, twin=twin, stepper=stepper, context=context,
                        intra=intra)


def node_arguments(ns: str, role: str, settings: dict) -> list[str]:
    """`--ros-args` of a node process: its name, namespace and settings as `-p name:=value`."""
    args = ["--ros-args", "-r", f"__node:={role}", "-r", f"__ns:={ns}"]
    for name, value in dict(settings, role=role).items():
        if value == "" or value is None:
            continue
        text = ("true" if value else "false") if isinstance(value, bool) else str(value)
        args += ["-p", f"{name}:={text}"]
    return args


def _spawn(ns: str, role: str, settings: dict, plan_bytes: bytes, env: dict) -> subprocess.Popen:
    """A node process: its settings as ROS parameters on the command line, the plan on its stdin
    (`plan_file:=<stdin>`), so nothing is written to disk and nothing is left behind, whatever happens."""
    cmd = [sys.executable, "-m", "windtwin_ros.node", *node_arguments(ns, role, dict(settings, plan_file=PLAN_ON_STDIN))]
    return _start(cmd, plan_bytes, env, role)


def _start(cmd: list[str], stdin_bytes: bytes, env: dict, what: str) -> subprocess.Popen:
    """A child process of the bring-up, fed `stdin_bytes` on its standard input."""
    env = dict(env, WINDTWIN_PARENT_PID=str(os.getpid()))
    # no preexec_fn: subprocess can then start the child with vfork, several times faster than a
    # fork of this process; the child ties its life to ours itself (node.die_with_parent)
    # its own process group: a Ctrl-C at the terminal reaches the bring-up only, which stops the
    # nodes itself (a node still importing would print a traceback for a SIGINT)
    proc = subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE, process_group=0)

    def feed():
        try:
            proc.stdin.write(stdin_bytes)
            proc.stdin.close()
        except (BrokenPipeError, OSError):
            pass  # the child died first; the supervisor reports it

    threading.Thread(target=feed, name=f"plan to {what}", daemon=True).start()
    return proc


TURBINE_PROCESS = "turbine"  # name of a turbine's process in messages: node /wt3/turbine exited ...


def _spawn_turbine(ns: str, nodes: dict[str, dict], plan_bytes: bytes, env: dict,
                   intra_process: bool = True) -> subprocess.Popen:
    """The process of one turbine (`windtwin_ros.turbine_process`): its nodes' settings as a line of
    JSON, then the plan, on its stdin."""
    header = json.dumps({"namespace": ns, "nodes": nodes, "intra_process": intra_process}).encode() + b"\n"
    return _start([sys.executable, "-m", "windtwin_ros.turbine_process"], header + plan_bytes, env, ns)


def _stop_children(children: dict[str, subprocess.Popen]) -> None:
    """SIGTERM, then SIGKILL after 5 s. (ros2 launch starts with SIGINT; a Python process still
    starting up turns a SIGINT into a KeyboardInterrupt traceback, while SIGTERM ends it quietly
    then, and a running node handles both alike.)"""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        alive = [p for p in children.values() if p.poll() is None]
        if not alive:
            return
        for proc in alive:
            try:
                proc.send_signal(sig)
                proc.send_signal(signal.SIGCONT)  # a stopped (SIGSTOP) child acts on it only once continued
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + STOP_GRACE_S
        while time.monotonic() < deadline and any(p.poll() is None for p in alive):
            time.sleep(0.02)
    for proc in children.values():
        proc.wait()
