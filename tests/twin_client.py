"""A ROS client in a process of its own, as a user's would be: calls the twin's services and sets
its nodes' parameters (tests/test_ros_control.py).

argv[1]: a JSON list of steps, each a list: ["state"|"pause"|"resume"|"step"|"reset", NS],
["set_paused", NS, true|false], ["param", NODE, NAME, VALUE], ["wait", NS, TEXT] (call state
until its message holds TEXT, at most 60 s). Prints one JSON line per step:
{"step": ..., "success": ..., "message": ...}.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import SetBool, Trigger


def call(node: Node, kind, name: str, request, timeout_s: float = 30.0):
    client = node.create_client(kind, name)
    if not client.wait_for_service(timeout_sec=timeout_s):
        raise SystemExit(f"no service {name}")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout_s)
    node.destroy_client(client)
    if future.result() is None:
        raise SystemExit(f"no answer from {name}")
    return future.result()


def run_step(node: Node, step: list):
    kind = step[0]
    if kind == "param":
        _, target, name, value = step
        msg: ParameterMsg = Parameter(name, value=value).to_parameter_msg()
        result = call(node, SetParameters, f"{target}/set_parameters", SetParameters.Request(parameters=[msg])).results[0]
        return result.successful, result.reason
    if kind == "set_paused":
        response = call(node, SetBool, f"{step[1]}/twin/set_paused", SetBool.Request(data=bool(step[2])))
        return response.success, response.message
    if kind == "wait":
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            response = call(node, Trigger, f"{step[1]}/twin/state", Trigger.Request())
            if step[2] in response.message:
                return True, response.message
            time.sleep(0.05)
        return False, response.message
    response = call(node, Trigger, f"{step[1]}/twin/{kind}", Trigger.Request())
    return response.success, response.message


def main() -> int:
    rclpy.init()
    node = Node("twin_client")
    try:
        for step in json.loads(sys.argv[1]):
            success, message = run_step(node, step)
            print(json.dumps({"step": step, "success": success, "message": message}), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
