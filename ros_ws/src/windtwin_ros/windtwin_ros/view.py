"""`windtwin_view`: the live OpenFAST channels and the 3-D view of a running twin.

A node outside the lockstep, like the monitor: raw subscriptions (BEST_EFFORT, VOLATILE,
KEEP_LAST `DEPTH`, so it never holds a twin publisher back) to the contract topics the channel
table reads. Every 1/rate wall seconds it takes the newest step that all of them have, and
publishes for it (stamped with that step's simulated time):

- `{ns}/channels`, sensor_msgs/msg/JointState: `name` the OpenFAST channel names of
  `windtwin.outputs.channels.LIVE_CHANNELS` (table order, always all of them), `position`
  their values in the channel's unit (rpm, kW, deg, kN, kN-m, m, m/s; NaN when the twin does
  not give one), `velocity` and `effort` empty, frame_id empty. The values come from
  `channels.step_values`, the table `windtwin export` uses.
- `{ns}/markers`, visualization_msgs/msg/MarkerArray: tower, nacelle, hub, blades and a
  readout in the fixed frame `{ns}/ground` (`windtwin.outputs.scene`).

Why JointState for the channels: it is the standard carrier of several named values with one
stamp (ROS's own convention, see /work/shared/reference/ros2-on-pypi.md), PlotJuggler names its
series by the `name` entries (`/wt1/channels/RotSpeed/position`), Foxglove plots
`/wt1/channels.position[i]`, and windtwin's bags, bridge and CDR codec already carry it;
std_msgs/Float64MultiArray is deprecated, and diagnostic_msgs/KeyValue holds strings a plot
cannot draw. Payloads are encoded by `windtwin.bag.cdr` like every twin payload.

The output is a decimated live view (default 10 per wall second), not the record: every step
is in the bag (`windtwin export`). Only the newest step's messages are decoded.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from collections import OrderedDict

from windtwin.bag import cdr
from windtwin.cosim.codec import frame_id
from windtwin.errors import InputError
from windtwin.outputs.channels import LIVE_CHANNELS, ROTOR, step_values
from windtwin.outputs.scene import MARKER_ARRAY, TurbineGeometry, checked_scale, n_elements_of, scene

from .commands import VIEW_RATE_HZ as DEFAULT_RATE_HZ
from .topics import DEFAULT_NAMESPACE, TWIN_TOPICS, drain, message_class, monitor_qos, option_namespace, resolve

CHANNELS_TOPIC = "channels"
MARKERS_TOPIC = "markers"
GROUND_FRAME = "ground"
JOINT_STATE = "sensor_msgs/msg/JointState"
# Steps kept per input topic, by the middleware between ticks and here: the lockstep's topics
# are at most a step apart, so the newest few of each always share a step.
DEPTH = 4
CHANNEL_NAMES = [c.name for c in LIVE_CHANNELS]
INPUT_TOPICS = tuple(sorted({s.topic for c in LIVE_CHANNELS for s in c.sources}))


def view_outputs(namespace: str) -> tuple[tuple[str, str], ...]:
    """(absolute topic, type) of what the view publishes."""
    return ((resolve(namespace, CHANNELS_TOPIC), JOINT_STATE), (resolve(namespace, MARKERS_TOPIC), MARKER_ARRAY))


class StepJoin:
    """The newest step every input topic has: payloads kept per topic by header stamp (the
    last DEPTH of each), decoded only for the step that is used."""

    def __init__(self, topics: dict[str, str], depth: int = DEPTH):
        self.types = dict(topics)  # relative topic -> type
        self.depth = depth
        self.payloads: dict[str, OrderedDict] = {t: OrderedDict() for t in self.types}
        self.last_stamp = -1

    def offer(self, topic: str, payload: bytes) -> None:
        stamp = cdr.header_stamp_ns(payload)
        kept = self.payloads[topic]
        kept[stamp] = bytes(payload)
        kept.move_to_end(stamp)
        while len(kept) > self.depth:
            kept.popitem(last=False)

    def newest(self) -> tuple[int, dict[str, dict]] | None:
        """(stamp, relative topic -> decoded message) of the newest complete step not given yet."""
        stamps = set.intersection(*(set(kept) for kept in self.payloads.values()))
        stamps = [s for s in stamps if s > self.last_stamp]
        if not stamps:
            return None
        stamp = max(stamps)
        self.last_stamp = stamp
        messages = {t: cdr.decode(self.types[t], kept[stamp]) for t, kept in self.payloads.items()}
        for kept in self.payloads.values():
            for old in [s for s in kept if s <= stamp]:
                del kept[old]
        return stamp, messages


class ViewBuilder:
    """Channels and markers of one step (pure: no ROS); geometry per element count, cached."""

    def __init__(self, turbine, namespace: str, deflection_scale: float = 1.0):
        self.turbine = turbine
        self.frame = frame_id(namespace, GROUND_FRAME)
        self.deflection_scale = checked_scale(deflection_scale)
        self._geometry: dict[int, TurbineGeometry] = {}

    def geometry(self, n_elements: int) -> TurbineGeometry:
        if n_elements not in self._geometry:
            self._geometry[n_elements] = TurbineGeometry.from_turbine(self.turbine, n_elements)
        return self._geometry[n_elements]

    def channels(self, stamp_ns: int, values: dict[str, float]) -> bytes:
        return cdr.joint_state(stamp_ns, "", CHANNEL_NAMES, [values[n] for n in CHANNEL_NAMES])

    def markers(self, stamp_ns: int, values: dict[str, float], rotor_state: dict) -> bytes | None:
        n_elements = n_elements_of(rotor_state)
        if n_elements == 0:
            return None
        geometry = self.geometry(n_elements)
        return cdr.encode(MARKER_ARRAY, scene(geometry, values, rotor_state, self.frame, stamp_ns,
                                              self.deflection_scale))

    def step(self, stamp_ns: int, messages: dict[str, dict]) -> tuple[bytes, bytes | None]:
        values = step_values(messages)
        return self.channels(stamp_ns, values), self.markers(stamp_ns, values, messages.get(ROTOR))


def load_turbine(name_or_path: str):
    from windtwin.turbine import load

    return load(name_or_path)


def _check_rate(rate_hz: float) -> float:
    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and 0 < rate_hz <= 200):
        raise InputError("--rate", rate_hz, "a rate in Hz, above 0 and at most 200")
    return float(rate_hz)


class View:
    """The ROS side: subscriptions, the two publishers, `tick()` publishes the newest step.

    `executor=None`: the view services its node with an executor of its own (`run`);
    otherwise its node is added to that executor (the Foxglove bridge's), whose owner calls
    `tick()` every `period_s`.
    """

    def __init__(self, namespace: str | None = DEFAULT_NAMESPACE, turbine="nrel5mw",
                 rate_hz: float = DEFAULT_RATE_HZ, deflection_scale: float = 1.0,
                 node_name: str | None = None, executor=None):
        import rclpy
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.namespace = option_namespace(namespace)
        self.period_s = 1.0 / _check_rate(rate_hz)
        checked_scale(deflection_scale)
        turbine = load_turbine(turbine) if isinstance(turbine, str) else turbine
        self.builder = ViewBuilder(turbine, self.namespace, deflection_scale)
        types = dict(TWIN_TOPICS)
        self.join = StepJoin({t: types[t] for t in INPUT_TOPICS})
        self._owns_context = not rclpy.ok()
        if self._owns_context:
            # SIGINT and SIGTERM are `run`'s (it stops on either and closes cleanly), not
            # rclpy's, which would shut the context down mid-callback.
            from rclpy.signals import SignalHandlerOptions

            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(node_name or f"windtwin_view_{os.getpid()}")
        self._callbacks = 0
        self.published = 0
        for topic in INPUT_TOPICS:
            self.node.create_subscription(
                message_class(types[topic]), resolve(self.namespace, topic),
                lambda payload, rel=topic: self._on(rel, payload), monitor_qos(DEPTH), raw=True)
        out_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
        (channels, channels_type), (markers, markers_type) = view_outputs(self.namespace)
        self.channels_pub = self.node.create_publisher(message_class(channels_type), channels, out_qos)
        self.markers_pub = self.node.create_publisher(message_class(markers_type), markers, out_qos)
        # standalone: an executor of its own, serviced in bursts by `run` (rclpy.spin_once(node)
        # would add and remove the node on every call)
        self._own_executor = executor is None
        if executor is None:
            from rclpy.executors import SingleThreadedExecutor

            executor = SingleThreadedExecutor()
        self.executor = executor
        executor.add_node(self.node)

    def _on(self, topic: str, payload: bytes) -> None:
        self._callbacks += 1
        try:
            self.join.offer(topic, payload)
        except InputError:
            pass  # not a stamped payload: nothing to join

    def tick(self) -> bool:
        """Publish the newest complete step if there is a new one; True if it did."""
        newest = self.join.newest()
        if newest is None:
            return False
        stamp, messages = newest
        channels, markers = self.builder.step(stamp, messages)
        self.channels_pub.publish(channels)
        if markers is not None:
            self.markers_pub.publish(markers)
        self.published += 1
        return True

    def run(self, duration_s: float | None = None) -> None:
        """Service the node in bursts, one tick per period, until `duration_s`, SIGINT or SIGTERM."""
        stop = []
        previous = {sig: signal.signal(sig, lambda *_: stop.append(True))
                    for sig in (signal.SIGINT, signal.SIGTERM)}
        start = next_tick = time.monotonic()
        try:
            while not stop and (duration_s is None or time.monotonic() - start < duration_s):
                time.sleep(max(0.0, next_tick - time.monotonic()))
                next_tick = max(next_tick + self.period_s, time.monotonic())
                drain(lambda: self.executor.spin_once(timeout_sec=0.0), lambda: self._callbacks)
                self.tick()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def close(self) -> None:
        import rclpy

        self.executor.remove_node(self.node)
        if self._own_executor:
            self.executor.shutdown()
        self.node.destroy_node()
        if self._owns_context:
            rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    """`windtwin_view [--namespace NS] [--turbine T] [--rate HZ] [--deflection-scale K] [--duration S]`"""
    from rclpy.utilities import remove_ros_args

    from .commands import add_view_arguments

    argv = remove_ros_args(sys.argv if argv is None else ["windtwin_view", *argv])[1:]
    parser = argparse.ArgumentParser(prog="windtwin_view", description=__doc__.splitlines()[0])
    add_view_arguments(parser)
    args = parser.parse_args(argv)
    try:
        view = View(args.namespace, args.turbine, args.rate, args.deflection_scale, node_name="windtwin_view")
    except InputError as exc:
        print(f"windtwin_view: error: {exc}", file=sys.stderr)
        return 2
    (channels, _), (markers, _) = view_outputs(view.namespace)
    print(f"windtwin_view: publishing {channels} and {markers} (frame "
          f"{view.builder.frame}) at up to {1 / view.period_s:g} Hz", flush=True)
    try:
        view.run(args.duration)
    finally:
        print(f"windtwin_view: published {view.published} steps", flush=True)
        view.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
