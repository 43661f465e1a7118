"""The command lines of the ROS package's tools, defined once, importable without rclpy.

`monitor`, `topics`, `record` and `replay` each exist twice: as a `windtwin` sub-command
(windtwin.cli.ros_cmd creates the sub-parser and calls `add_*_arguments` from here) and, but
for `topics`, as a console script of this package (`windtwin_monitor`, `windtwin_record`,
`windtwin_replay`, whose `main` is `script_main` with the same `add_*_arguments`). The
`run_*` functions are what both run. This module imports neither rclpy nor the rest of the
package (but `scheduling`, which imports only the standard library), so that `windtwin --help`
works where ROS is not installed; each `run_*` imports what it runs, after `require_rclpy` has
said clearly what is missing. Each runs under SCHED_BATCH (`scheduling.batched`): a reader or
writer beside the twin must not preempt its nodes' publishes.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Callable

from windtwin.argparsing import Parser, cli_number
from windtwin.errors import InputError
from windtwin_ros.scheduling import batched

MONITOR_DESCRIPTION = ("Live dashboard: rotor and generator speed, power, pitch, tower-top and "
                       "blade tip deflection, step rate, real-time factor, energy residual, node "
                       "health. --once --json prints one JSON object for scripts.")
TOPICS_DESCRIPTION = ("Like `ros2 topic list -t` and `ros2 topic hz` together: every topic of "
                      "the graph (or those under --namespace, plus /clock) with its rate "
                      "measured over --duration seconds.")
RECORD_DESCRIPTION = "Record ROS topics to MCAP (like ros2 bag record)."
PLAY_DESCRIPTION = "Play an MCAP bag (like ros2 bag play)."
VIEW_RATE_HZ = 10.0  # the view's channels and markers per wall second


def require_rclpy() -> None:
    """Raise one clear InputError when rclpy cannot be imported."""
    try:
        import rclpy  # noqa: F401
    except ImportError as exc:
        raise InputError("ROS 2", str(exc), "rclpy installed (pip install '.[ros]' or source "
                         "/opt/ros/jazzy/setup.bash)") from None


# -- monitor and topics ----------------------------------------------------------------------

def add_monitor_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `windtwin monitor` and `windtwin_monitor`."""
    p.add_argument("--namespace", default="/wt1", help="turbine namespace (default /wt1)")
    p.add_argument("--once", action="store_true",
                   help="wait until every twin topic was seen once, print, exit (1 on timeout)")
    p.add_argument("--json", action="store_true", help="JSON instead of text")
    p.add_argument("--timeout", type=cli_number("wall_s"), default=10.0,
                   help="--once: give up after S seconds (default 10)")
    p.add_argument("--refresh", type=cli_number("refresh_s"), default=0.5, help="redraw period, s (default 0.5)")
    p.add_argument("--duration", type=cli_number("wall_s"), default=None, help="stop after S seconds")
    p.add_argument("--foxglove", action="store_true",
                   help="run the Foxglove WebSocket bridge instead of the dashboard")
    p.add_argument("--host", default="127.0.0.1",
                   help="--foxglove: address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=cli_number("port"), default=8765, help="--foxglove: TCP port (default 8765)")
    add_bridge_arguments(p)


def add_geometry_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the view (`windtwin_view`, and the view `windtwin monitor --foxglove` runs)."""
    p.add_argument("--turbine", default="nrel5mw",
                   help="turbine drawn in the 3-D view: a preset or a turbine file (default nrel5mw)")
    p.add_argument("--rate", type=cli_number("refresh_hz"), default=VIEW_RATE_HZ, metavar="HZ",
                   help=f"view: channels and markers per wall second (default {VIEW_RATE_HZ:g})")
    p.add_argument("--deflection-scale", type=cli_number("deflection_scale"), default=1.0, metavar="K",
                   help="view: factor on the drawn deflections (default 1: true scale)")


def add_view_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `windtwin_view`."""
    p.add_argument("--namespace", default="/wt1", help="turbine namespace (default /wt1)")
    add_geometry_arguments(p)
    p.add_argument("--duration", type=cli_number("wall_s"), default=None, help="stop after S wall seconds")


def add_bridge_arguments(p: argparse.ArgumentParser) -> None:
    """The bridge's own options (`windtwin_foxglove`, `windtwin monitor --foxglove`): the Origin
    allow-list and the view it runs."""
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="--foxglove: also accept WebSocket handshakes from this browser origin "
                        "(scheme://host[:port]; repeatable). Accepted anyway: no Origin (native clients), "
                        "http(s)://localhost and 127.0.0.1 on any port, https://app.foxglove.dev")
    p.add_argument("--no-view", action="store_true",
                   help="--foxglove: do not run the view ({ns}/channels in OpenFAST units, {ns}/markers)")
    add_geometry_arguments(p)


def view_options(args: argparse.Namespace) -> dict | None:
    """The `view` argument of FoxgloveBridge from parsed options (None with --no-view)."""
    if args.no_view:
        return None
    return {"turbine": args.turbine, "rate_hz": args.rate, "deflection_scale": args.deflection_scale}


@batched()
def run_monitor(args: argparse.Namespace) -> int:
    """The dashboard, the `--once` probe or the `--foxglove` bridge (with the view)."""
    require_rclpy()
    if args.foxglove:
        from windtwin_ros.foxglove_bridge import run_bridge

        return run_bridge(args.namespace, args.host, args.port, args.duration, args.allow_origin,
                          view_options(args))
    from windtwin_ros import monitor

    if args.once:
        return monitor.run_once(args.namespace, args.timeout, as_json=args.json)
    return monitor.run_live(args.namespace, refresh_s=args.refresh, duration_s=args.duration,
                            as_json=args.json)


def add_topics_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `windtwin topics`."""
    p.add_argument("--namespace", default=None, help="only topics under this namespace")
    p.add_argument("--duration", type=cli_number("wall_s"), default=2.0,
                   help="measuring window, s (default 2)")
    p.add_argument("--json", action="store_true", help="JSON instead of a table")


@batched()
def run_topics(args: argparse.Namespace) -> int:
    """The topic table, measured over `args.duration` seconds."""
    require_rclpy()
    import rclpy
    from rclpy.node import Node

    from windtwin_ros import topics

    namespace = topics.option_namespace(args.namespace) if args.namespace is not None else None
    rclpy.init()
    node = Node("windtwin_topics")
    try:
        rows = topics.topic_table(node, args.duration, namespace)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if args.json:
        print(json.dumps({"duration_s": args.duration, "namespace": namespace,
                          "topics": [row.as_dict() for row in rows]}))
    else:
        print("\n".join(topics.format_table(rows, args.duration)))
    return 0


# -- record and play -------------------------------------------------------------------------

def add_record_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `windtwin record` and `windtwin_record` (those of `ros2 bag record`)."""
    from windtwin.terminal import add_progress_arguments

    p.add_argument("topics", nargs="*", help="fully qualified topic names")
    p.add_argument("-a", "--all", action="store_true", help="every topic, including those that appear later")
    p.add_argument("-o", "--output", required=True, help="MCAP file to write")
    p.add_argument("--wall-time", action="store_true", help="log time = receive time (default: simulated time)")
    p.add_argument("--duration", type=cli_number("wall_or_zero_s"), default=0.0,
                   help="stop after this many wall seconds (0: until SIGINT)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    p.add_argument("--domain-id", type=cli_number("domain_id"), help="ROS_DOMAIN_ID (default: the environment's)")
    add_progress_arguments(p)


@batched()
def run_record(args: argparse.Namespace) -> int:
    require_rclpy()
    from windtwin.terminal import Progress
    from windtwin_ros.recorder import record

    bar = Progress("record", unit="messages", enabled=args.progress)
    try:
        counts = record(args.topics, args.output, all_topics=args.all, sim_time=not args.wall_time,
                        duration_s=args.duration, overwrite=args.overwrite, domain_id=args.domain_id, progress=bar)
    finally:
        bar.close()
    print(f"recorded {sum(counts.values())} messages on {len(counts)} topics to {args.output}")
    return 0


CLOCK_DEFAULT_HZ = 40.0  # `ros2 bag play --clock` without a rate


def add_play_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `windtwin replay` (play mode) and `windtwin_replay` (`ros2 bag play`'s)."""
    from windtwin.terminal import add_progress_arguments

    p.add_argument("bag", nargs="?", help="the MCAP bag to play (rosbag2 profile, as windtwin records)")
    p.add_argument("--rate", type=cli_number("play_rate"), default=1.0,
                   help="factor on the recorded pace: 2 plays twice as fast (default 1)")
    p.add_argument("--loop", action="store_true", help="start over at the end, until SIGINT")
    p.add_argument("--topics", nargs="+", metavar="TOPIC",
                   help="play only these topics (fully qualified; a bag path may follow them)")
    p.add_argument("--start-offset", type=cli_number("time_s"), default=0.0, metavar="S",
                   help="start S seconds after the bag's start (default 0)")
    p.add_argument("--clock", type=cli_number("clock_hz"), nargs="?", const=CLOCK_DEFAULT_HZ, default=None, metavar="HZ",
                   help="publish /clock at HZ (wall clock; default %g Hz as ros2 bag play) with the playback "
                        "time, in place of the bag's own /clock" % CLOCK_DEFAULT_HZ)
    p.add_argument("--delay", type=cli_number("time_s"), default=0.0, metavar="S",
                   help="wait S seconds before playing (before each pass with --loop), as ros2 bag play --delay")
    p.add_argument("--wait-for-subscribers", type=cli_number("subscribers"), default=0, metavar="N",
                   help="before the first message, wait until every played topic has N subscribers "
                        "(messages sent before a subscriber matches are lost to it)")
    p.add_argument("--domain-id", type=cli_number("domain_id"), help="ROS_DOMAIN_ID (default: the environment's)")
    add_progress_arguments(p)


def bag_argument(args: argparse.Namespace) -> str:
    """The bag of play mode, also when it was written after `--topics A B` (which takes it)."""
    from windtwin.bag.commands import bag_after_topics

    return bag_after_topics(args)


@batched()
def run_play(args: argparse.Namespace) -> int:
    require_rclpy()
    from windtwin.terminal import Progress
    from windtwin_ros.replay import play

    bag = bag_argument(args)
    bar = Progress("replay", unit="messages", enabled=args.progress)
    try:
        n = play(bag, rate=args.rate, loop=args.loop, topics=args.topics, start_offset=args.start_offset,
                 clock_hz=args.clock or 0.0, domain_id=args.domain_id, delay_s=args.delay,
                 wait_for_subscribers=args.wait_for_subscribers, progress=bar)
    finally:
        bar.close()
    print(f"published {n} messages from {bag}")
    return 0


# -- console scripts -------------------------------------------------------------------------

def script_main(prog: str, description: str, add_arguments: Callable[[argparse.ArgumentParser], None],
                run: Callable[[argparse.Namespace], int], argv: list[str] | None = None) -> int:
    """A console script: `prog [options] [--ros-args ...]`; a user's mistake is one line, exit 2."""
    parser = Parser(prog=prog, description=description)
    add_arguments(parser)
    try:
        require_rclpy()
        from rclpy.utilities import remove_ros_args

        try:
            args = parser.parse_args(remove_ros_args(sys.argv if argv is None else [prog, *argv])[1:])
        except SystemExit as exc:  # --help, or a usage error already printed on one line
            return exc.code if isinstance(exc.code, int) else 2
        code = int(run(args) or 0)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        from windtwin.terminal import closed_pipe

        return closed_pipe()
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
