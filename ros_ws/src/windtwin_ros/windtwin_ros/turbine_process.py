"""One process per turbine (`windtwin up --layout turbines`): every node of one turbine on one executor.

Between `--layout processes` (six processes and six DDS participants per turbine) and
`--layout single` (everything in the bring-up's process): a farm of N turbines is N processes
and N + 1 participants, so discovery stays small and the turbines run in parallel on the cores,
and a turbine that fails takes only its own process with it.

The bring-up starts it as `python -m windtwin_ros.turbine_process` and writes on its standard
input one line of JSON ({"namespace": ns, "nodes": {role: settings}}, the settings a node
process would get as parameters) followed by the turbine's plan (`Plan.to_bytes`). The nodes
are the same `LockstepNode`s, built from one twin of the plan, with the plan's digest for the
start barrier's check (`windtwin_ros.consensus`). Exit status: the worst of its nodes' in the
bring-up's order (5 tampered, 2 refused, 3 rejected input, 4 stalled, 130 interrupted).
"""

from __future__ import annotations

import signal
import sys

from windtwin import collector

STOP_SIGNALS: list[int] = []
if __name__ == "__main__":
    for _sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_sig, lambda s, _f: STOP_SIGNALS.append(s))
    collector.hold()  # until the first node's start barrier (windtwin.collector), imports included

import json  # noqa: E402
from typing import NoReturn  # noqa: E402


def worst(codes: list[int]) -> int:
    bad = [c for c in codes if c not in (0, None)]
    return next((c for c in (5, 2, 3, 4, 130) if c in bad), 4 if bad else 0)


def main() -> NoReturn:
    """Entry point of `python -m windtwin_ros.turbine_process`: runs the turbine's nodes and ends
    the process with their worst exit status (`windtwin_ros.node.end_process`)."""
    from windtwin_ros.node import end_process

    end_process(run_turbine())


def run_turbine() -> int:
    """The turbine's nodes in this process (settings and plan read from stdin); the worst exit status."""
    from windtwin_ros.node import DESTROY_LIMIT_S, EXIT_INTERRUPTED, die_with_parent, exit_after

    die_with_parent()
    stop = STOP_SIGNALS
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: stop.append(s))
    header = json.loads(sys.stdin.buffer.readline())
    plan_bytes = sys.stdin.buffer.read()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from windtwin.cosim.plan import Plan
    from windtwin.errors import InputError
    from windtwin_ros import scheduling
    from windtwin_ros.intra import IntraProcess
    from windtwin_ros.node import LockstepNode, make_executor, spin_for

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[LockstepNode] = []
    added: list[LockstepNode] = []  # the nodes the executor holds (a node that failed to build is not)
    executor = None
    code = EXIT_INTERRUPTED
    try:
        plan = Plan.from_bytes(plan_bytes, "plan on stdin")
        twin, digest = plan.twin(), plan.digest()
        scheduling.batch()  # before the nodes: the DDS threads their participant starts inherit it
        executor = make_executor()
        intra = None
        if header.get("intra_process", True):
            intra = IntraProcess(executor, [f"{header['namespace'].rstrip('/')}/{role}" for role in header["nodes"]])
        for role, settings in header["nodes"].items():
            nodes.append(LockstepNode(role, namespace=header["namespace"], twin=twin,
                                      parameters=dict(settings, role=role, plan_digest=digest), intra=intra))
        for node in nodes:
            executor.add_node(node)
            added.append(node)
        while not stop and not all(node.future.done() for node in nodes):
            spin_for(executor, 0.02)
        for node in nodes:
            if not node.future.done():
                node.stop(f"stopped by {signal.Signals(stop[0]).name}" if stop else "stopped")
        for node in nodes:
            node.flush(timeout_s=0.5 if stop else 2.0)
        code = worst([node.exit_code for node in nodes])
    except InputError as exc:
        print(f"{header.get('namespace')}: error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        code = EXIT_INTERRUPTED
    finally:
        exit_after(DESTROY_LIMIT_S, code)
        for node in nodes:
            if node in added:
                executor.remove_node(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    main()
