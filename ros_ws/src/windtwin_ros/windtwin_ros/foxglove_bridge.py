"""Foxglove WebSocket bridge: the live twin in the Foxglove app, payloads untouched.

A node subscribes raw to every twin topic (those under the turbine's namespace, plus
`/clock`) as they appear in the ROS graph, and forwards each CDR payload as it arrived on a
Foxglove channel with message encoding `cdr` and schema encoding `ros2msg` (the schema text
rosbag2 stores, from `windtwin.bag.msgdefs.schema_text`), through the `foxglove-sdk` server
(Foxglove WebSocket protocol, subprotocol `foxglove.sdk.v1`). The SDK server listens on an
internal loopback port; the public port is `windtwin_ros.origin_proxy`, which refuses a
WebSocket handshake from a browser Origin that is not allowed (HTTP 403) and otherwise passes
the bytes through. It binds to 127.0.0.1 unless told otherwise: the data are the twin's, not
the network's. With `view=True` (the default of `windtwin monitor --foxglove`) the bridge also
runs the view (`windtwin_ros.view`: `{ns}/channels` in OpenFAST units and `{ns}/markers`) in
its process, and bridges those topics like the others.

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
from windtwin.cosim.codec import frame_id
from windtwin.errors import InputError
from windtwin.outputs.channels import CHANNELS_BY_NAME

from .origin_proxy import OriginPolicy, OriginProxy
from .topics import DEFAULT_NAMESPACE, message_class, monitor_qos, option_namespace, resolve
from .view import CHANNEL_NAMES, CHANNELS_TOPIC, GROUND_FRAME, MARKERS_TOPIC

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
                 port: int = DEFAULT_PORT, node_name: str = "windtwin_foxglove",
                 allow_origins: tuple[str, ...] | list[str] = (), view: dict | None = None):
        """view: None for no view, else the keyword arguments of `windtwin_ros.view.View`
        (turbine, rate_hz, deflection_scale)."""
        import foxglove
        import rclpy
        from rclpy.node import Node

        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise InputError("--port", port, "a TCP port 0..65535 (0: any free port)")
        self.namespace = option_namespace(namespace)
        policy = OriginPolicy(allow_origins)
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
        self.server = self.proxy = self.view = None
        try:
            # the SDK server on a free internal loopback port, the Origin check on the public one
            try:
                self.server = foxglove.start_server(name="windtwin", host="127.0.0.1", port=0,
                                                    context=self.context)
            except Exception as exc:  # the SDK raises its own error type
                raise InputError("internal port", "127.0.0.1:0", f"a free loopback port ({exc})") from None
            self.proxy = OriginProxy(host, port, int(self.server.port), policy).start()
            if view is not None:
                from .view import View

                self.view = View(self.namespace, node_name=f"{node_name}_view", executor=self.executor, **view)
        except BaseException:
            self._release()
            raise
        self.host = host
        self.channels: dict[str, object] = {}
        self._subscriptions = []
        self.forwarded = 0

    @property
    def port(self) -> int:
        """The public port (the Origin-checking proxy's)."""
        return int(self.proxy.port)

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
        start = next_poll = next_view = time.monotonic()
        try:
            while not stop and (duration_s is None or time.monotonic() - start < duration_s):
                if time.monotonic() >= next_poll:
                    for name in self.poll_graph():
                        print(f"windtwin_foxglove: bridging {name}", flush=True)
                    next_poll = time.monotonic() + graph_period_s
                if self.view is not None and time.monotonic() >= next_view:
                    self.view.tick()
                    next_view = max(next_view + self.view.period_s, time.monotonic())
                self.executor.spin_once(timeout_sec=0.02 if self.view is not None else 0.05)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass  # SIGINT: rclpy's handler shut the context down
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _release(self) -> None:
        import rclpy

        if self.view is not None:
            self.view.close()
        if self.proxy is not None:
            self.proxy.stop()
        if self.server is not None:
            self.server.stop()
        self.executor.shutdown()
        self.node.destroy_node()
        if self._owns_context:
            rclpy.try_shutdown()

    def close(self) -> None:
        for channel in self.channels.values():
            channel.close()
        self._release()


def run_bridge(namespace: str | None, host: str, port: int, duration_s: float | None = None,
               allow_origins: tuple[str, ...] | list[str] = (), view: dict | None = None) -> int:
    bridge = FoxgloveBridge(namespace, host=host, port=port, allow_origins=allow_origins, view=view)
    try:
        print(f"windtwin_foxglove: Foxglove WebSocket server on ws://{bridge.host}:{bridge.port} "
              f"for {bridge.namespace or '/'} (open it in Foxglove: Open connection, "
              f"Foxglove WebSocket)", flush=True)
        if bridge.view is not None:
            print(f"windtwin_foxglove: view on {resolve(bridge.namespace, CHANNELS_TOPIC)} and "
                  f"{resolve(bridge.namespace, MARKERS_TOPIC)}", flush=True)
        bridge.run(duration_s)
    finally:
        print(f"windtwin_foxglove: forwarded {bridge.forwarded} messages, refused "
              f"{bridge.proxy.refused} handshakes by Origin", flush=True)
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


# (panel key, title, channels) of the Plot panels, in OpenFAST units from {ns}/channels
PLOTS = (
    ("Plot!wtrotspeed", "Rotor speed", ("RotSpeed",)),
    ("Plot!wtgenspeed", "Generator speed", ("GenSpeed",)),
    ("Plot!wtpower", "Electrical power", ("GenPwr",)),
    ("Plot!wtgentq", "Generator torque", ("GenTq",)),
    ("Plot!wtpitch", "Blade pitch", ("BldPitch1",)),
    ("Plot!wtwind", "Wind speed", ("Wind1VelX",)),
    ("Plot!wtthrust", "Rotor thrust", ("RotThrust",)),
    ("Plot!wttower", "Tower-top fore-aft deflection", ("TTDspFA",)),
    ("Plot!wtoop", "Blade out-of-plane deflection", ("OoPDefl1", "OoPDefl2", "OoPDefl3")),
)
NREL5MW_HUB_HEIGHT_M = 90.0  # the camera's aim (NREL/TP-500-38060, Table 1-1)


def channel_path(namespace: str, name: str) -> str:
    """The Foxglove message path of an OpenFAST channel on `{ns}/channels` (a JointState whose
    entries are `view.CHANNEL_NAMES`: message paths index the array, they cannot look a name up)."""
    return f"{resolve(namespace, CHANNELS_TOPIC)}.position[{CHANNEL_NAMES.index(name)}]"


def channel_label(name: str) -> str:
    return f"{name} {CHANNELS_BY_NAME[name].unit}"


def _three_d(ns: str, hub_height: float) -> dict:
    """The 3D panel on `{ns}/markers`, display frame `{ns}/ground`, looking at the rotor from
    upwind and to the side, with a ground grid."""
    ground = frame_id(ns, GROUND_FRAME)
    hub_height = round(float(hub_height), 1)
    return {
        "cameraState": {"perspective": True, "distance": 4.0 * hub_height, "phi": 75.0,
                        "thetaOffset": -135.0, "target": [0.0, 0.0, 0.0],
                        "targetOffset": [0.0, 0.0, 0.8 * hub_height],
                        "targetOrientation": [0.0, 0.0, 0.0, 1.0], "fovy": 45.0, "near": 0.5,
                        "far": 5000.0},
        "followMode": "follow-pose",
        "followTf": ground,
        "scene": {},
        "transforms": {},
        "topics": {resolve(ns, MARKERS_TOPIC): {"visible": True}},
        "layers": {"grid": {"layerId": "foxglove.Grid", "visible": True, "frameLocked": True,
                            "label": "Grid", "instanceId": "grid", "frameId": ground,
                            "size": 4.0 * hub_height, "divisions": 20, "lineWidth": 1,
                            "color": "#248eff", "position": [0.0, 0.0, 0.0],
                            "rotation": [0.0, 0.0, 0.0]}},
        "publish": {"type": "point", "poseTopic": "", "pointTopic": "", "poseEstimateTopic": ""},
        "imageMode": {},
    }


def build_layout(namespace: str = DEFAULT_NAMESPACE, hub_height: float = NREL5MW_HUB_HEIGHT_M) -> dict:
    """Foxglove layout for a twin: a 3D panel on the markers, Plot panels of OpenFAST channels
    in their units (rpm, kW, kN-m, deg, m/s, kN, m) from `{ns}/channels` against the header
    stamp (simulated time), and a Raw Messages panel on diagnostics."""
    ns = option_namespace(namespace)
    panels = {key: _plot(f"{title} ({CHANNELS_BY_NAME[names[0]].bare_unit})",
                         [(channel_path(ns, n), channel_label(n)) for n in names])
              for key, title, names in PLOTS}
    panels["3D!wtview"] = _three_d(ns, hub_height)
    panels["RawMessages!wtdiag"] = {"topicPath": resolve(ns, "diagnostics"), "diffEnabled": False,
                                    "diffMethod": "custom", "diffTopicPath": "",
                                    "showFullMessageForDiff": False, "expansion": "all"}
    plots = [key for key, _, _ in PLOTS]
    half = (len(plots) + 1) // 2
    return {
        "configById": panels,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {"first": {"first": "3D!wtview", "second": "RawMessages!wtdiag",
                             "direction": "column", "splitPercentage": 70.0},
                   "second": {"first": _split("column", plots[:half]),
                              "second": _split("column", plots[half:]),
                              "direction": "row", "splitPercentage": 50.0},
                   "direction": "row", "splitPercentage": 40.0},
    }


def layout_json(namespace: str = DEFAULT_NAMESPACE, **kwargs) -> str:
    return json.dumps(build_layout(namespace, **kwargs), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    """`windtwin_foxglove [--namespace NS] [--host H] [--port P] [--duration S] [--allow-origin O]
    [--no-view] [--turbine T] [--rate HZ] [--deflection-scale K] [--ros-args ...]`"""
    from rclpy.utilities import remove_ros_args

    from .commands import add_bridge_arguments, view_options

    argv = remove_ros_args(sys.argv if argv is None else ["windtwin_foxglove", *argv])[1:]
    parser = Parser(prog="windtwin_foxglove", description=__doc__.splitlines()[0])
    parser.add_argument("--namespace", default=DEFAULT_NAMESPACE)
    parser.add_argument("--host", default=DEFAULT_HOST,
                        help="address to bind (default 127.0.0.1; 0.0.0.0 exposes it to the network)")
    parser.add_argument("--port", type=cli_number("port"), default=DEFAULT_PORT, help="TCP port (0: any free one)")
    parser.add_argument("--duration", type=cli_number("wall_s"), default=None, help="stop after S seconds")
    add_bridge_arguments(parser)
    parser.add_argument("--write-layout", metavar="FILE", default=None,
                        help="write the Foxglove layout for the namespace (camera at the --turbine's "
                             "hub height) to FILE and exit")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error already printed on one line
        return exc.code if isinstance(exc.code, int) else 2
    try:
        if args.write_layout:
            from .view import load_turbine

            with open(args.write_layout, "w", encoding="utf-8") as out:
                out.write(layout_json(args.namespace, hub_height=float(load_turbine(args.turbine).hub_height)))
            return 0
        return run_bridge(args.namespace, args.host, args.port, args.duration, args.allow_origin,
                          view_options(args))
    except InputError as exc:
        print(f"windtwin_foxglove: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
