"""The plan digests' repeats (`windtwin_ros.consensus`): they go on while a node waits at its
barrier, and stop once its run has begun and every node has said it has every digest."""

from __future__ import annotations

from ros_helpers import script_lines

SCRIPT = """
import time, rclpy
from rclpy.node import Node
from windtwin_ros.consensus import PlanConsensus, REPEAT_S
from windtwin_ros.node import make_executor, spin_for
rclpy.init()
nodes = [Node(name, namespace='/wtq') for name in ('a', 'b')]
peers = [PlanConsensus(node, 'd1', ('a', 'b')) for node in nodes]
executor = make_executor()
for node in nodes:
    executor.add_node(node)
end = time.monotonic() + 30
while not all(p.settled() for p in peers) and time.monotonic() < end:
    spin_for(executor, 0.05)
spin_for(executor, 3 * REPEAT_S)
print('settled', *[p.settled() for p in peers])
print('waiting', *[p.quiet or p.timer.is_canceled() for p in peers])
peers[0].running = True
spin_for(executor, 3 * REPEAT_S)
print('one running', *[p.quiet and p.timer.is_canceled() for p in peers])
sent = peers[0].seen.copy()
peers[1].digest = 'd2'
peers[1]._announce()
spin_for(executor, 3 * REPEAT_S)
print('ignored', peers[0].seen == sent)
for node in nodes:
    executor.remove_node(node)
    node.destroy_node()
rclpy.try_shutdown()
"""


def test_digests_repeat_until_the_run_has_begun_and_all_have_them():
    lines = script_lines(SCRIPT)
    assert lines[0] == "settled True True", lines
    assert lines[1] == "waiting False False", lines      # settled but not running: still repeating
    assert lines[2] == "one running True False", lines   # only the running one goes quiet
    assert lines[3] == "ignored True", lines             # and reads no digest after that
