"""Bring-up time of the six-process twin, phase by phase, beside six bare rclpy node processes.

    .venv/bin/python benchmarks/bench_bringup.py [--repeat 3] [--domain-id N]

Each round, in one run so that the machine's load is shared alike:
1. six bare rclpy node processes (import rclpy, create a node and one publisher, spin) are
   started together; the time until a listener in this process sees all six publishers is
   the floor any six-process ROS 2 graph pays here;
2. `windtwin_ros.bringup.run` of the embedded default for 0.5 s (processes layout, the plan
   cache warm, as a user's second run is); its phases planned, spawned, discovered, running
   are printed, measured from the call.
The aim (issue 8) is "running" within 1.5 x the bare nodes' time and within 3 s on a quiet
machine. Medians over the rounds, and the ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

BARE_NODE = """
import sys, rclpy
from std_msgs.msg import Empty
rclpy.init()
node = rclpy.create_node(sys.argv[1], namespace="/bench")
node.create_publisher(Empty, "/bench/diagnostics", 10)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


def bare_nodes(n: int, env: dict) -> float:
    """Seconds from starting n bare node processes until all n publishers are seen.

    The listener's participant takes the discovery settings of `env`, as the bring-up's supervisor
    does (bringup.participant_environment): under rmw_fastrtps's own LOCALHOST settings it announced itself
    every 3 s and saw the nodes 3.6 s after their start, against 1.1-2.0 s with the bring-up's
    profile (the nodes ready after 1.1-1.8 s)."""
    import rclpy

    from windtwin_ros.bringup import participant_environment

    context = rclpy.Context()
    with participant_environment(env):
        rclpy.init(context=context)
        listener = rclpy.create_node("bench_listener", context=context)
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-c", BARE_NODE, f"bare{i}"], env=env) for i in range(n)]
    try:
        while listener.count_publishers("/bench/diagnostics") < n:
            time.sleep(0.01)
            if time.perf_counter() - t0 > 60:
                raise RuntimeError("bare nodes not discovered in 60 s")
        return time.perf_counter() - t0
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:   # a bare rclpy process can hang in its teardown (bringup's TEARDOWN notes)
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        listener.destroy_node()
        rclpy.try_shutdown(context=context)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--domain-id", type=int, default=170 + os.getpid() % 30)
    args = parser.parse_args()
    os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from windtwin.cosim.plan import cached_plan
    from windtwin_ros.bringup import ros_env, run

    cached_plan({"duration_s": 0.5})  # warm the plan cache
    env = ros_env(args.domain_id)
    rows = []
    for k in range(args.repeat):
        bare = bare_nodes(6, env)
        t0 = time.perf_counter()
        summary = run({"duration_s": 0.5}, layout="processes", domain_id=args.domain_id, echo=None)
        total = time.perf_counter() - t0
        assert summary.exit_code == 0, summary.format()
        phases = summary.phases
        rows.append({"bare": bare, **phases, "exit": total})
        print(f"round {k + 1}: six bare rclpy nodes seen after {bare:.2f} s; twin "
              + ", ".join(f"{name} {t:.2f} s" for name, t in phases.items()) + f", exit {total:.2f} s")
    med = {key: statistics.median(r[key] for r in rows) for key in rows[0]}
    print(f"median: bare nodes {med['bare']:.2f} s, twin running {med['running']:.2f} s "
          f"({med['running'] / med['bare']:.2f} x the bare nodes; aim <= 1.5 x and <= 3 s)")


if __name__ == "__main__":
    main()
