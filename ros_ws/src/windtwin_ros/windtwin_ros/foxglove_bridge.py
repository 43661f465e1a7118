"""Foxglove WebSocket bridge: the live twin in the Foxglove app, payloads untouched.

A node subscribes raw to every twin topic (those under the turbine's namespace, plus
`/clock`) as they appear in the ROS graph, and forwards each CDR payload as it arrived on a
Foxglove channel with message encoding `cdr` and schema encoding `ros2msg` (the schema text
rosbag2 stores, from `windtwin.bag.msgdefs.schema_text`), through the `foxglove-sdk` server
(Foxglove WebSocket protocol, subprotocol `foxglove.sdk.v1`). The server binds to 127.0.0.1
unless told otherwise: the data are the twin's, not the network's.

`build_layout` writes the Foxglove layout in the format the app exports and imports
(`configById`, `layout` mosaic tree, `globalVariables`, `userNodes`, `playbackConfig`); the
repository's foxglove/windtwin_layout.json is its output for the embedded default.
"""

from __future__ import annotations

import json
import signal
import sys
import time

from windtwin.argparsing import Parser, cli_number
from windtwin.cosim.wiring import TWIN_WIRING
from windtwin.errors import InputError

from .topics import DEFAULT_NAMESPACE, message_class, monitor_qos, option_namespace, resolve

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765


def ros2msg_schema(type_name: str):
    """foxglove.Schema for a ROS type: name `pkg/msg/Type`, encoding ros2msg, rosbag2 text."""
    import foxglove

    from windtwin.bag.msgdefs import schema_text

    return foxglove.Schema(name=type_name, encoding="ros2msg",
                           data=schema_text(type_name).encode("utf-8"))


def is_twin_topic(name: str, namespace: str) -> bool:
    """Topics the bridge forwards: everything under the namespace, and /clock."""
    if name == "/clock":
        return True
    prefix = (namespace.rstrip("/") + "/") if namespace else "/"
    return name.startswith(prefix) and not name.endswith(("/rosout", "/parameter_events"))


class FoxgloveBridge:
    """ROS node + Foxglove server; `poll_graph` adds a channel per newly seen twin topic."""

    def __init__(self, namespace: str | None = DEFAULT_NAMESPACE, host: str = DEFAULT_HOST,
                 port: int = DEFAULT_PORT, node_name: str = "windtwin_foxglove"):
        import foxglove
        import rclpy
        from rclpy.node import Node

        if not isinstance(port, int) or not 0 <= port <= 65535:
            raise InputError("--port", port, "a TCP port 0..65535 (0: any free port)")
        self.namespace = option_namespace(namespace)
        self._owns_context = not rclpy.ok()
        if self._owns_context:
            # SIGINT and SIGTERM are the bridge's own (`run` stops on either and closes
            # cleanly), not rclpy's, which would shut the context down mid-callback.
            from rclpy.signals import SignalHandlerOptions

            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(node_name)
        # Every message is forwarded, so the callback cost is the bridge's cost: rclpy's
        # EventsExecutor (windtwin_ros.node.make_executor) takes about half the CPU here.
        from .node import make_executor

        self.executor = make_executor()
        self.executor.add_node(self.node)
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name="windtwin", host=host, port=port,
                                                context=self.context)
        except Exception as exc:  # the SDK raises its own error for a busy or bad address
            self.node.destroy_node()
            if self._owns_context:
                rclpy.try_shutdown()
            raise InputError("--host/--port", f"{host}:{port}", f"a free local address ({exc})") from None
        self.host = host
        self.channels: dict[str, object] = {}
        self._subscriptions = []
        self.forwarded = 0

    @property
    def port(self) -> int:
        return int(self.server.port)

    def poll_graph(self) -> list[str]:
        """Subscribe to twin topics not yet bridged; returns the names added."""
        import foxglove

        added = []
        for name, types in self.node.get_topic_names_and_types():
            if name in self.channels or not is_twin_topic(name, self.namespace) or not types:
                continue
            type_name = types[0]
            try:
                cls = message_class(type_name)
                schema = ros2msg_schema(type_name)
            except InputError:
                continue  # a type this environment does not know cannot be described
            channel = foxglove.Channel(name, schema=schema, message_encoding="cdr",
                                       context=self.context)
            self.channels[name] = channel
            self._subscriptions.append(self.node.create_subscription(
                cls, name, lambda payload, ch=channel: self._forward(ch, payload),
                monitor_qos(), raw=True))
            added.append(name)
        return added

    def _forward(self, channel, payload: bytes) -> None:
        channel.log(bytes(payload), log_time=time.time_ns())
        self.forwarded += 1

    def run(self, duration_s: float | None = None, graph_period_s: float = 1.0) -> None:
        """Spin until `duration_s` or SIGINT/SIGTERM, re-reading the graph every period."""
        from rclpy.executors import ExternalShutdownException

        stop = []
        previous = {sig: signal.signal(sig, lambda *_: stop.append(True))
                    for sig in (signal.SIGINT, signal.SIGTERM)}
        start = next_poll = time.monotonic()
        try:
            while not stop and (duration_s is None or time.monotonic() - start < duration_s):
                if time.monotonic() >= next_poll:
                    for name in self.poll_graph():
                        print(f"windtwin_foxglove: bridging {name}", flush=True)
                    next_poll = time.monotonic() + graph_period_s
                self.executor.spin_once(timeout_sec=0.05)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass  # SIGINT: rclpy's handler shut the context down
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def close(self) -> None:
        import rclpy

        self.server.stop()
        for channel in self.channels.values():
            channel.close()
        self.executor.shutdown()
        self.node.destroy_node()
        if self._owns_context:
            rclpy.try_shutdown()


def run_bridge(namespace: str | None, host: str, port: int,
               duration_s: float | None = None) -> int:
    bridge = FoxgloveBridge(namespace, host=host, port=port)
    try:
        print(f"windtwin_foxglove: Foxglove WebSocket server on ws://{bridge.host}:{bridge.port} "
              f"for {bridge.namespace or '/'} (open it in Foxglove: Open connection, "
              f"Foxglove WebSocket)", flush=True)
        bridge.run(duration_s)
    finally:
        print(f"windtwin_foxglove: forwarded {bridge.forwarded} messages", flush=True)
        bridge.close()
    return 0


# --- the layout --------------------------------------------------------------------------------

def _plot(title: str, series: list[tuple[str, str]]) -> dict:
    return {
        "title": title,
        "paths": [{"value": path, "enabled": True, "timestampMethod": "headerStamp",
                   "label": label} for path, label in series],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": True,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    }


def _split(direction: str, items: list) -> object:
    """A balanced mosaic tree (react-mosaic: first/second/direction/splitPercentage)."""
    if len(items) == 1:
        return items[0]
    half = len(items) // 2
    return {"first": _split(direction, items[:half]), "second": _split(direction, items[half:]),
            "direction": direction, "splitPercentage": 100.0 * half / len(items)}


def build_layout(namespace: str = DEFAULT_NAMESPACE, n_blades: int = 3,
                 n_elements: int = 3) -> dict:
    """Foxglove layout for a twin: Plot panels (rotor and generator speed, power, pitch,
    tower-top and blade tip deflection, against the header stamp = simulated time) and a Raw
    Messages panel on diagnostics. Message paths index the JointState arrays by the entry
    order the wiring table gives each topic (`windtwin.cosim.wiring`)."""
    ns = option_namespace(namespace)
    dims = {"blades": n_blades, "elements": n_elements}
    drive = TWIN_WIRING.topic("drivetrain/state").names(dims)
    command = TWIN_WIRING.topic("control/command").names(dims)
    rotor = TWIN_WIRING.topic("rotor/state").names(dims)

    def at(topic: str, field: str, names: list[str], entry: str) -> str:
        return f"{resolve(ns, topic)}.{field}[{names.index(entry)}]"

    tips = [(at("rotor/state", "position", rotor, f"blade{b}_elem{n_elements}"),
             f"blade {b} tip flap deflection (m)") for b in range(1, n_blades + 1)]
    panels = {
        "Plot!wtspeed": _plot("Rotor and generator speed (rad/s)", [
            (at("drivetrain/state", "velocity", drive, "rotor"), "rotor speed (rad/s)"),
            (at("drivetrain/state", "velocity", drive, "generator"), "generator speed (rad/s)")]),
        "Plot!wtpower": _plot("Electrical power (W)", [
            (at("control/command", "effort", command, "electrical_power"), "electrical power (W)")]),
        "Plot!wtpitch": _plot("Blade pitch (rad)", [
            (at("control/command", "position", command, "pitch"), "pitch (rad)")]),
        "Plot!wttower": _plot("Tower-top fore-aft displacement (m)", [
            (f"{resolve(ns, 'tower/state')}.position[0]", "tower top displacement (m)")]),
        "Plot!wttip": _plot("Blade tip flap deflection (m)", tips),
        "RawMessages!wtdiag": {"topicPath": resolve(ns, "diagnostics"), "diffEnabled": False,
                               "diffMethod": "custom", "diffTopicPath": "",
                               "showFullMessageForDiff": False, "expansion": "all"},
    }
    plots = [key for key in panels if key.startswith("Plot!")]
    return {
        "configById": panels,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {"first": _split("column", plots[:3]),
                   "second": {"first": _split("column", plots[3:]),
                              "second": "RawMessages!wtdiag",
                              "direction": "column", "splitPercentage": 66.7},
                   "direction": "row", "splitPercentage": 50.0},
    }


def layout_json(namespace: str = DEFAULT_NAMESPACE, **kwargs) -> str:
    return json.dumps(build_layout(namespace, **kwargs), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    """`windtwin_foxglove [--namespace NS] [--host H] [--port P] [--duration S] [--ros-args ...]`"""
    from rclpy.utilities import remove_ros_args

    argv = remove_ros_args(sys.argv if argv is None else ["windtwin_foxglove", *argv])[1:]
    parser = Parser(prog="windtwin_foxglove", description=__doc__.splitlines()[0])
    parser.add_argument("--namespace", default=DEFAULT_NAMESPACE)
    parser.add_argument("--host", default=DEFAULT_HOST,
                        help="address to bind (default 127.0.0.1; 0.0.0.0 exposes it to the network)")
    parser.add_argument("--port", type=cli_number("port"), default=DEFAULT_PORT, help="TCP port (0: any free one)")
    parser.add_argument("--duration", type=cli_number("wall_s"), default=None, help="stop after S seconds")
    parser.add_argument("--write-layout", metavar="FILE", default=None,
                        help="write the Foxglove layout for the namespace to FILE and exit")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error already printed on one line
        return exc.code if isinstance(exc.code, int) else 2
    try:
        if args.write_layout:
            with open(args.write_layout, "w", encoding="utf-8") as out:
                out.write(layout_json(args.namespace))
            return 0
        return run_bridge(args.namespace, args.host, args.port, args.duration)
    except InputError as exc:
        print(f"windtwin_foxglove: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
