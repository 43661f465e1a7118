"""The producer guard (`windtwin_ros.guard`) with `graph_count` (the control topic's) refuses a
second writer's message even before the subscription's matched event for it has been handled:
the graph already counts that writer. Without it (the coupling topics) that moment is open."""

from __future__ import annotations

from ros_helpers import script_lines

SCRIPT = """
import time, rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from windtwin_ros.guard import ProducerGuard
from windtwin_ros.node import make_executor, spin_for
from windtwin_ros.qos import message_class, twin_qos
rclpy.init()
kind = message_class('diagnostic_msgs/msg/DiagnosticArray')
reader = Node('aero', namespace='/wtg')
producer = Node('wind', namespace='/wtg')
guard = ProducerGuard('/wtg/wind/out', '/wtg', ('wind', 'wind_drive'), node=reader)
events = SubscriptionEventCallbacks(matched=guard.on_matched)
guard.subscription = reader.create_subscription(kind, 'wind/out', lambda m: None, twin_qos(), raw=True,
                                                event_callbacks=events)
producer.create_publisher(kind, 'wind/out', twin_qos())
executor = make_executor()
executor.add_node(reader)
end = time.monotonic() + 30
while guard.pin() is None and time.monotonic() < end:
    spin_for(executor, 0.05)
print('pinned', guard.pinned is not None, guard.matched_now, guard.admit())
forger = Node('forger', namespace='/wtg')
forger.create_publisher(kind, 'wind/out', twin_qos())
while reader.handle.get_count_publishers('/wtg/wind/out') < 2 and time.monotonic() < end:
    time.sleep(0.005)  # the reader's executor is not spun: its matched event waits in the queue
print('unhandled event', guard.matched_now, guard.matched_total < 2)
print('admitted by the events alone', guard.admit())
guard.graph_count = True
print('admitted', guard.admit())
print('intrusion', guard.intrusion.split(':')[0])
rclpy.try_shutdown()
"""


def test_the_control_topics_guard_refuses_a_second_writer_before_its_matched_event():
    lines = script_lines(SCRIPT)
    assert lines[0] == "pinned True 1 True", lines
    assert lines[1] == "unhandled event 1 True", lines  # the events alone would admit the message
    assert lines[2] == "admitted by the events alone True", lines
    assert lines[3] == "admitted False", lines
    assert lines[4] == "intrusion 2 publishers on /wtg/wind/out in the graph", lines


class _Info:
    def __init__(self, node_name, node_namespace="/wtg", gid=b"\x01"):
        self.node_name, self.node_namespace, self.endpoint_gid = node_name, node_namespace, gid


class _Graph:
    """A node's graph queries, as the test sets them."""

    def __init__(self):
        self.infos = []

    def get_publishers_info_by_topic(self, topic):
        return list(self.infos)


class _Subscription:
    def get_publisher_count(self):
        return 1


def test_a_writer_the_graph_does_not_show_yet_is_waited_for_not_called_an_intruder():
    """A message can come before the graph holds its writer's endpoint: the guard must wait for
    the graph (None), not refuse the topic as having no writer of the producer's name."""
    from windtwin_ros.guard import ProducerGuard

    graph = _Graph()
    guard = ProducerGuard("/wtg/wind/out", "/wtg", ("wind", "wind_drive"), subscription=_Subscription(), node=graph)
    assert guard.pin() is None and not guard.intrusion           # nothing in the graph yet
    graph.infos = [_Info("_NODE_NAME_UNKNOWN_")]
    assert guard.pin() is None and not guard.intrusion           # the endpoint, not its node's name
    graph.infos = [_Info("wind")]
    assert guard.pin() is True and guard.pinned == "01"
    other = ProducerGuard("/wtg/wind/out", "/wtg", ("wind", "wind_drive"), subscription=_Subscription(), node=graph)
    graph.infos = [_Info("wind"), _Info("forger", gid=b"\x02")]
    assert other.pin() is False and "forger" in other.intrusion  # a foreign writer is still refused
