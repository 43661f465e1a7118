"""Python cost of a lockstep step in the ROS nodes, and the choices that change it.

    .venv/bin/python benchmarks/bench_ros_step.py [--duration 20] [--twin toy|full] [--profile]

Runs the twin in one process (`windtwin up --layout single`, as fast as possible), so that the
whole step of all six nodes is in one Python process, and prints steps/s and microseconds of
wall time per step for:

- the guard as it is (writer count kept from matched events; the graph's writer count on the
  control topic only), asking the graph at every message of every topic too
  (`admit_counting_the_graph`, not taken: see `windtwin_ros.guard`), and as it was before
  (asking rcl for the matched count at every message: `admit_asking_rcl`),
- the bring-up's supervisor looking at its children and statuses every 10 ms (now) and after
  every callback (before: `SUPERVISE_PERIOD_S` 0),
- rclpy's EventsExecutor and its SingleThreadedExecutor,
- the twin topics' QoS depth 1000 (the default) and 10 (`qos_depth`).

With --profile it also prints where a step's Python time goes (cProfile of one run, the
functions with the most own time, in microseconds per step). The toy twin (`windtwin_ros.toy`)
shows the ROS side alone; --twin full adds the physics of the embedded NREL 5-MW configuration.
Figures of one run compare; a shared 2-core machine is noisy.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import os
import pstats

TOY = "windtwin_ros.toy:build_toy_twin"


def admit_asking_rcl(self) -> bool:
    """The guard's check before this change: the writer count from rcl at every message."""
    if self.intrusion:
        return False
    if self.pinned is None:
        return True
    if self.subscription.get_publisher_count() != 1:
        self._intrude(f"{self.subscription.get_publisher_count()} publishers matched on {self.topic}")
        return False
    return True


@contextlib.contextmanager
def patched(obj, name, value):
    old = getattr(obj, name)
    setattr(obj, name, value)
    try:
        yield
    finally:
        setattr(obj, name, old)


def single_executor(context=None):
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


def one_run(duration: float, factory: str, domain_id: int, profile: cProfile.Profile | None = None):
    from windtwin_ros.bringup import run

    config = {"duration_s": duration}
    if profile is not None:
        profile.enable()
    try:
        summary = run(config, layout="single", domain_id=domain_id, twin_factory=factory, echo=None)
    finally:
        if profile is not None:
            profile.disable()
    assert summary.exit_code == 0, summary.format()
    return summary


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--twin", choices=("toy", "full"), default="toy")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--domain-id", type=int, default=200 + os.getpid() % 30)
    args = parser.parse_args()
    factory = TOY if args.twin == "toy" else ""

    from windtwin_ros import bringup
    from windtwin_ros import node as node_module
    from windtwin_ros.guard import ProducerGuard

    admit = ProducerGuard.admit

    def admit_counting_the_graph(guard) -> bool:
        """The guard with the graph's writer count at every message of every topic (not taken)."""
        guard.graph_count = True
        return admit(guard)

    def row(label, summary):
        print(f"{label:55s}: {summary.steps_per_s:7.0f} steps/s, {1e6 / max(summary.steps_per_s, 1e-9):7.0f} us/step",
              flush=True)

    one_run(1.0, factory, args.domain_id)  # warm: imports, plan cache
    for _ in range(2):  # twice, interleaved: the machine's load drifts
        row("guard count from matched events (now), EventsExecutor", one_run(args.duration, factory, args.domain_id))
        with patched(ProducerGuard, "admit", admit_counting_the_graph):
            row("guard counting the graph at every message (not taken)", one_run(args.duration, factory, args.domain_id))
        with patched(ProducerGuard, "admit", admit_asking_rcl):
            row("guard asking rcl at every message (before)", one_run(args.duration, factory, args.domain_id))
        with patched(bringup, "SUPERVISE_PERIOD_S", 0.0):
            row("supervisor looks after every callback (before)", one_run(args.duration, factory, args.domain_id))
        with patched(node_module, "make_executor", single_executor):
            row("SingleThreadedExecutor", one_run(args.duration, factory, args.domain_id))
        with patched(node_module, "NODE_DEFAULTS", dict(node_module.NODE_DEFAULTS, qos_depth=10)):
            row("QoS depth 10 instead of 1000", one_run(args.duration, factory, args.domain_id))
    if args.profile:
        profile = cProfile.Profile()
        summary = one_run(args.duration, factory, args.domain_id, profile)
        stats = pstats.Stats(profile)
        print(f"where a step's time goes ({summary.steps} steps, own time, us per step):")
        rows = sorted(stats.stats.items(), key=lambda item: item[1][2], reverse=True)[:25]
        for (file, line, name), (_cc, calls, own, _cum, _callers) in rows:
            print(f"  {1e6 * own / summary.steps:8.1f}  {calls / summary.steps:6.1f} calls  "
                  f"{name} ({os.path.basename(file)}:{line})")


if __name__ == "__main__":
    main()
