"""`windtwin monitor`: the live dashboard of a running twin, for people and for scripts.

It subscribes to the twin's contract topics (docs/design.md) the way any third-party tool
would, with raw subscriptions that only keep the latest payload and the arrival times; at
each refresh the latest payloads are deserialized by rclpy into the standard message types
and turned into the dashboard by `summarize`, a pure function of plain dicts (the field
names of the ROS messages) that the tests drive without ROS.

Shown: rotor and generator speed (rpm), aerodynamic torque and thrust, generator torque,
electrical power (kW), pitch (deg), tower-top fore-aft displacement, blade tip deflection
(the last element of each blade in `rotor/state`), step rate (messages per second of wall
time on the coupling topic `drivetrain/state`), real-time factor (simulated time advanced
per wall second over the same window), the energy residual of each bond and node health,
both from `diagnostics` (DiagnosticStatus levels OK=0, WARN=1, ERROR=2, STALE=3).
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from windtwin.cosim.wiring import tip_entries, tower_top_entry
from windtwin.errors import InputError

from .topics import COUPLING_TOPIC, TWIN_TOPICS, drain, option_namespace, stamp_ns_from_cdr

RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
LEVEL_NAMES = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
_RESIDUAL_KEY = re.compile("energy_residual_j", re.IGNORECASE)


def _joint(msg: Mapping | None, name: str, field_name: str) -> float | None:
    """`msg.<field>[i]` for the JointState entry `name`, or None if absent."""
    if not msg:
        return None
    names = list(msg.get("name", ()))
    values = list(msg.get(field_name, ()))
    if name not in names:
        return None
    i = names.index(name)
    return float(values[i]) if i < len(values) else None


def stamp_ns(stamp: Mapping | None) -> int | None:
    """builtin_interfaces/Time dict -> integer nanoseconds."""
    if not stamp:
        return None
    return int(stamp.get("sec", 0)) * 1_000_000_000 + int(stamp.get("nanosec", 0))


def tip_deflections(rotor_state: Mapping | None) -> dict[str, float]:
    """Out-of-plane tip deflection of each blade, from the entry `windtwin.cosim.wiring.tip_entries`
    names (the modal `blade{b}_tip`, else the chain's outermost element); a blade whose entry has
    no position in the message is left out."""
    if not rotor_state:
        return {}
    names, positions = list(rotor_state.get("name", ())), list(rotor_state.get("position", ()))
    index = {name: k for k, name in enumerate(names)}
    return {f"blade{b}": float(positions[index[name]]) for b, name in tip_entries(names).items()
            if index[name] < len(positions)}


def tower_top_fa(tower_state: Mapping | None) -> float | None:
    """Tower-top fore-aft displacement (`windtwin.cosim.wiring.tower_top_entry`: TTDspFA, else the
    chain's tower_top_fa)."""
    entry = tower_top_entry((tower_state or {}).get("name", ()))
    return None if entry is None else _joint(tower_state, entry, "position")


def _level(value: Any) -> int:
    """DiagnosticStatus.level is a ROS `byte`: rclpy gives bytes of length 1, a decoder an int."""
    if isinstance(value, (bytes, bytearray)):
        return value[0] if value else 0
    return int(value)


def _bond_of(key: str, status_name: str) -> str | None:
    """Bond named by a diagnostics key carrying an energy residual, or None if it carries none.

    Accepted (any case of `energy_residual_J`): `energy_residual_J` (bond = status name),
    `energy_residual_J/<bond>` (what windtwin_ros.node sends), `energy_residual_J[<bond>]`,
    `energy_residual_J.<bond>`, `<bond>/energy_residual_J`.
    """
    match = _RESIDUAL_KEY.search(key)
    if not match:
        return None
    rest = (key[:match.start()] + key[match.end():]).strip(" /.[]:_")
    return rest or status_name


def parse_diagnostics(statuses: Sequence[Mapping]) -> tuple[dict, dict]:
    """DiagnosticStatus dicts -> (nodes, bond residuals).

    nodes: name -> {level, message, hardware_id, values}; residuals: bond -> J. A bond
    reported by both its ends carries the same number; the larger is kept.
    """
    nodes: dict[str, dict] = {}
    residuals: dict[str, float] = {}
    for status in statuses:
        name = str(status.get("name", ""))
        values = {str(kv.get("key", "")): str(kv.get("value", ""))
                  for kv in status.get("values", ())}
        level = _level(status.get("level", 0))
        nodes[name] = {"level": LEVEL_NAMES.get(level, str(level)),
                       "message": str(status.get("message", "")),
                       "hardware_id": str(status.get("hardware_id", "")),
                       "values": values}
        for key, text in values.items():
            bond = _bond_of(key, name)
            if bond is None:
                continue
            try:
                value = float(text)
            except ValueError:
                continue
            residuals[bond] = max(value, residuals.get(bond, -math.inf))
    return nodes, residuals


def _window_rates(arrivals: Sequence[tuple[float, int]]) -> tuple[float | None, float | None]:
    """(step rate Hz, real-time factor) from (wall s, sim ns) arrivals on the coupling topic."""
    if len(arrivals) < 2:
        return None, None
    wall = arrivals[-1][0] - arrivals[0][0]
    if wall <= 0:
        return None, None
    sim = (arrivals[-1][1] - arrivals[0][1]) / 1e9
    return (len(arrivals) - 1) / wall, sim / wall


def summarize(latest: Mapping[str, Mapping], arrivals: Sequence[tuple[float, int]],
              diagnostics: Mapping[str, tuple[float, Mapping]] | None = None,
              now: float | None = None, stale_after_s: float = 3.0,
              namespace: str = "/wt1", counts: Mapping[str, int] | None = None) -> dict:
    """The dashboard as one JSON-ready dict, from plain message dicts.

    latest: contract topic name (`drivetrain/state`, `/clock`, ...) -> the last message as a
    dict of its ROS fields; arrivals: (wall time s, header stamp ns) of the recent messages on
    the coupling topic; diagnostics: status name -> (wall time s it was received, status dict),
    marked STALE when older than `stale_after_s` at `now`. Units: rpm, kW, kN, kN m, deg, m, s, J.
    """
    drive = latest.get("drivetrain/state")
    command = latest.get("control/command")
    aero = latest.get("aero/loads")
    tower = latest.get("tower/state")
    wind = latest.get("wind/inflow")
    clock = latest.get("/clock")

    def scaled(value, factor):
        return None if value is None else value * factor

    sim_ns = stamp_ns(clock.get("clock")) if clock else None
    if sim_ns is None:
        stamps = [stamp_ns(m.get("header", {}).get("stamp")) for m in latest.values() if m]
        stamps = [s for s in stamps if s is not None]
        sim_ns = max(stamps) if stamps else None

    statuses = []
    received = {}
    for name, (wall, status) in (diagnostics or {}).items():
        statuses.append(status)
        received[name] = wall
    nodes, residuals = parse_diagnostics(statuses)
    if now is not None:
        for name, info in nodes.items():
            if now - received.get(name, now) > stale_after_s:
                info["level"] = "STALE"
    step_rate, rtf = _window_rates(arrivals)
    wind_speed = None
    if wind:
        wind_speed = float(wind.get("vector", {}).get("x", math.nan))

    return {
        "namespace": namespace,
        "sim_time_s": None if sim_ns is None else sim_ns / 1e9,
        "wind_speed_m_s": wind_speed,
        "rotor_speed_rpm": scaled(_joint(drive, "rotor", "velocity"), RAD_S_TO_RPM),
        "generator_speed_rpm": scaled(_joint(drive, "generator", "velocity"), RAD_S_TO_RPM),
        "aero_torque_knm": scaled(_joint(aero, "rotor_torque", "effort"), 1e-3),
        "thrust_kn": scaled(_joint(aero, "thrust", "effort"), 1e-3),
        "generator_torque_knm": scaled(_joint(command, "generator_torque", "effort"), 1e-3),
        "electrical_power_kw": scaled(_joint(command, "electrical_power", "effort"), 1e-3),
        "pitch_deg": scaled(_joint(command, "pitch", "position"), 180.0 / math.pi),
        "tower_top_fa_m": tower_top_fa(tower),
        "blade_tip_flap_m": tip_deflections(latest.get("rotor/state")),
        "step_rate_hz": step_rate,
        "real_time_factor": rtf,
        "energy_residual_j": {"total": sum(residuals.values()) if residuals else None,
                              "bonds": dict(sorted(residuals.items()))},
        "nodes": dict(sorted(nodes.items())),
        "missing": [rel for rel, _ in TWIN_TOPICS if rel not in latest],
        "messages": dict(counts or {}),
    }


def _fmt(value, spec: str, unit: str = "") -> str:
    if value is None:
        return "-"
    return f"{value:{spec}}{(' ' + unit) if unit else ''}"


def render_lines(dash: Mapping) -> list[str]:
    """The dashboard as text lines (the same for the redrawn screen and the line fallback)."""
    lines = [
        f"windtwin monitor  {dash['namespace'] or '/'}   sim t = {_fmt(dash['sim_time_s'], '.3f', 's')}"
        f"   step rate {_fmt(dash['step_rate_hz'], '.1f', 'Hz')}   RTF {_fmt(dash['real_time_factor'], '.2f')}",
        f"  wind       {_fmt(dash['wind_speed_m_s'], '8.3f', 'm/s')}",
        f"  rotor      {_fmt(dash['rotor_speed_rpm'], '8.3f', 'rpm')}   aero torque "
        f"{_fmt(dash['aero_torque_knm'], '.1f', 'kN m')}   thrust {_fmt(dash['thrust_kn'], '.1f', 'kN')}",
        f"  generator  {_fmt(dash['generator_speed_rpm'], '8.2f', 'rpm')}   torque "
        f"{_fmt(dash['generator_torque_knm'], '.3f', 'kN m')}   power {_fmt(dash['electrical_power_kw'], '.1f', 'kW')}",
        f"  pitch      {_fmt(dash['pitch_deg'], '8.3f', 'deg')}",
        f"  tower top  {_fmt(dash['tower_top_fa_m'], '8.4f', 'm')}",
        "  tip defl.  " + ("   ".join(f"{b} {v:.4f} m" for b, v in dash["blade_tip_flap_m"].items())
                          or "-"),
    ]
    residual = dash["energy_residual_j"]
    lines.append(f"  energy residual {_fmt(residual['total'], '.3e', 'J')}  "
                 + "  ".join(f"{b} {v:.3e}" for b, v in residual["bonds"].items()))
    for name, info in dash["nodes"].items():
        rate = info["values"].get("step_rate", info["values"].get("step_rate_hz", ""))
        lines.append(f"  [{info['level']:5s}] {name}  {info['message']}"
                     + (f"  step_rate {rate}" if rate else ""))
    if dash["missing"]:
        lines.append("  waiting for: " + ", ".join(dash["missing"]))
    return lines


def message_to_dict(msg: Any) -> Any:
    """An rclpy message -> a dict of its fields (nested messages too, arrays as lists)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_to_dict(getattr(msg, name))
                for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (bytes, bytearray)):
        return bytes(msg)
    if isinstance(msg, (list, tuple)) or type(msg).__name__ in ("array", "ndarray"):
        return [message_to_dict(v) for v in msg]
    return msg


@dataclass
class MonitorState:
    """What the subscriptions accumulate: latest payload per topic, counts, coupling arrivals."""

    namespace: str
    window_s: float = 2.0
    latest_raw: dict[str, bytes] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    arrivals: deque = field(default_factory=deque)
    diagnostics: dict[str, tuple[float, dict]] = field(default_factory=dict)

    def on_payload(self, relative: str, payload: bytes, wall: float) -> None:
        self.latest_raw[relative] = payload
        self.counts[relative] = self.counts.get(relative, 0) + 1
        if relative == COUPLING_TOPIC:
            stamp = stamp_ns_from_cdr(payload)
            if stamp is not None:
                self.arrivals.append((wall, stamp))
            while self.arrivals and wall - self.arrivals[0][0] > self.window_s:
                self.arrivals.popleft()


class Monitor:
    """The ROS side of the monitor: a node with one raw subscription per contract topic.

    Cheap by construction: the node is serviced in bursts every `poll_s`. Between bursts the
    middleware keeps only the newest message of each display topic (KEEP_LAST depth 1), so
    those cost one callback per burst whatever the twin's rate; only the coupling topic
    (depth 1000) and diagnostics (depth 64) deliver every message, and arrival times are the
    middleware's reception timestamps (`received_timestamp` of the message info), so bursts
    do not blur the step rate.
    """

    def __init__(self, namespace: str | None = None, node_name: str | None = None,
                 window_s: float = 2.0, poll_s: float = 0.05):
        import rclpy
        from rclpy.node import Node

        from .topics import message_class, monitor_qos, resolve

        self.namespace = option_namespace(namespace)
        self.state = MonitorState(self.namespace, window_s=window_s)
        self.poll_s = poll_s
        # A monitor started inside a process that already runs rclpy (a bring-up, a notebook)
        # shares its context and leaves it running on close.
        self._owns_context = not rclpy.ok()
        if self._owns_context:
            rclpy.init()
        self.node = Node(node_name or f"windtwin_monitor_{os.getpid()}")
        self._classes = {}
        self._callbacks = 0
        # Newest diagnostics payloads not yet decoded (bounded: older ones are superseded).
        self._pending_diagnostics: deque = deque(maxlen=64)
        depth = {COUPLING_TOPIC: 1000, "diagnostics": 64}
        for relative, type_name in TWIN_TOPICS:
            cls = message_class(type_name)
            self._classes[relative] = cls
            self.node.create_subscription(
                cls, resolve(self.namespace, relative),
                lambda payload, info, rel=relative: self._on(rel, payload, info),
                monitor_qos(depth.get(relative, 1)), raw=True)

    def _on(self, relative: str, payload: bytes, info) -> None:
        self._callbacks += 1
        received_ns = info.get("received_timestamp") if isinstance(info, dict) else None
        wall = received_ns / 1e9 if received_ns else time.time()
        self.state.on_payload(relative, payload, wall)
        if relative == "diagnostics":
            # Every node publishes its own array; they are decoded at refresh, not here, so
            # that a twin publishing diagnostics every step costs the monitor little.
            self._pending_diagnostics.append((wall, payload))

    def _absorb_diagnostics(self) -> None:
        while self._pending_diagnostics:
            wall, payload = self._pending_diagnostics.popleft()
            for status in self._decode("diagnostics", payload).get("status", ()):
                self.state.diagnostics[str(status.get("name", ""))] = (wall, status)

    def _decode(self, relative: str, payload: bytes) -> dict:
        from rclpy.serialization import deserialize_message

        return message_to_dict(deserialize_message(payload, self._classes[relative]))

    def spin_for(self, seconds: float) -> None:
        """Service the node for `seconds`: sleep `poll_s`, then run every ready callback."""
        import rclpy

        end = time.monotonic() + seconds
        while True:
            remaining = end - time.monotonic()
            if remaining <= 0:
                break
            time.sleep(min(remaining, self.poll_s))
            drain(lambda: rclpy.spin_once(self.node, timeout_sec=0.0), lambda: self._callbacks)

    def dashboard(self) -> dict:
        self._absorb_diagnostics()
        latest = {rel: self._decode(rel, raw) for rel, raw in self.state.latest_raw.items()}
        return summarize(latest, list(self.state.arrivals), self.state.diagnostics,
                         now=time.time(), namespace=self.namespace,
                         counts=self.state.counts)

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        if self._owns_context:
            rclpy.try_shutdown()


RATE_SETTLE_S = 1.0  # wall seconds of coupling arrivals `--once` measures the rates over


def _arrival_span(arrivals) -> float:
    return arrivals[-1][0] - arrivals[0][0] if len(arrivals) >= 2 else 0.0


def run_once(namespace: str | None, timeout_s: float, as_json: bool = True,
             out=sys.stdout) -> int:
    """`--once [--json]`: wait for every contract topic, then for RATE_SETTLE_S of coupling
    arrivals (at most 1.5 s more: a finished twin sends none), print one JSON object (or
    the text dashboard) and return 0; on timeout return 1 listing what is missing."""
    if not timeout_s > 0:
        raise InputError("--timeout", timeout_s, "a positive number of seconds")
    monitor = Monitor(namespace)
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and len(monitor.state.latest_raw) < len(TWIN_TOPICS):
            monitor.spin_for(0.05)
        complete = len(monitor.state.latest_raw) == len(TWIN_TOPICS)
        if complete:
            # Rates from a pair of arrivals are noise (a publisher catching up sends bursts):
            # collect up to RATE_SETTLE_S more of coupling arrivals, less if the twin stops.
            settle = time.monotonic() + RATE_SETTLE_S + 0.5
            while time.monotonic() < settle and _arrival_span(monitor.state.arrivals) < RATE_SETTLE_S:
                monitor.spin_for(0.05)
        dash = monitor.dashboard()
    finally:
        monitor.close()
    if not complete:
        print(json.dumps({"error": "timeout", "timeout_s": timeout_s,
                          "missing": dash["missing"], "namespace": dash["namespace"]}), file=out)
        print(f"windtwin monitor: no message within {timeout_s:g} s on: "
              + ", ".join(dash["missing"]), file=sys.stderr)
        return 1
    if as_json:
        print(json.dumps(dash, default=str), file=out)
    else:
        print("\n".join(render_lines(dash)), file=out)
    return 0


def _can_redraw(stream) -> bool:
    return stream.isatty() and os.environ.get("TERM", "dumb") not in ("", "dumb")


def run_live(namespace: str | None, refresh_s: float = 0.5, duration_s: float | None = None,
             as_json: bool = False, out=sys.stdout) -> int:
    """The live dashboard until Ctrl-C (or `duration_s`): redrawn in place with ANSI escapes
    on a capable terminal, one summary line per refresh otherwise (dumb terminal, pipe), or
    one JSON object per line with `as_json`."""
    if not refresh_s > 0:
        raise InputError("--refresh", refresh_s, "a positive number of seconds")
    monitor = Monitor(namespace)
    redraw = _can_redraw(out)
    start = time.monotonic()
    try:
        while duration_s is None or time.monotonic() - start < duration_s:
            monitor.spin_for(refresh_s)
            dash = monitor.dashboard()
            if as_json:
                out.write(json.dumps(dash, default=str) + "\n")
                out.flush()
                continue
            lines = render_lines(dash)
            if redraw:
                out.write("\x1b[H\x1b[2J" + "\n".join(lines) + "\n")
            else:
                out.write(" | ".join(line.strip() for line in lines[:6]) + "\n")
            out.flush()
    except KeyboardInterrupt:
        pass
    finally:
        monitor.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    """`windtwin_monitor [options of windtwin monitor] [--ros-args ...]` (console script)."""
    from windtwin_ros.commands import MONITOR_DESCRIPTION, add_monitor_arguments, run_monitor, script_main

    return script_main("windtwin_monitor", MONITOR_DESCRIPTION, add_monitor_arguments, run_monitor, argv)


if __name__ == "__main__":
    sys.exit(main())
