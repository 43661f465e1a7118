"""`windtwin up`, `hosts`, `summary`, `record`, `replay`, `monitor` and `topics`: the ROS 2 twin from the command line.

The work is done by the ROS package windtwin_ros, imported only when a command runs (the core
never imports rclpy). `record`, `monitor`, `topics` and the play mode of `replay` take the
options that windtwin_ros.commands defines for them and for the package's console scripts
(`windtwin_record`, `windtwin_monitor`, `windtwin_replay`); `up` and `replay --drive` are
bring-ups, defined here. Where windtwin_ros is not installed, those four commands are still
listed and say what is missing when run.
"""

from __future__ import annotations

import argparse
from types import ModuleType

from windtwin.argparsing import cli_number
from windtwin.errors import InputError
from windtwin.terminal import add_progress_arguments


def register(sub) -> None:
    _register_up(sub)
    _register_hosts(sub)
    commands = _ros_commands()
    helps = {"record": "record ROS topics to MCAP, like ros2 bag record",
             "replay": "play an MCAP bag like ros2 bag play, or drive a live twin from it",
             "monitor": "live dashboard of a running twin (or --foxglove: the Foxglove bridge)",
             "topics": "live topic table: types, publishers, subscribers, measured rates"}
    if commands is None:
        for name, text in helps.items():
            # no option prefix, no -h: every word after the command is taken, and running says why not
            parser = sub.add_parser(name, help=text, prefix_chars="\x00", add_help=False)
            parser.add_argument("args", nargs=argparse.REMAINDER)
            parser.set_defaults(func=_ros_package_missing)
        return
    record = sub.add_parser("record", help=helps["record"])
    replay = sub.add_parser("replay", help=helps["replay"])
    monitor = sub.add_parser("monitor", help=helps["monitor"], description=commands.MONITOR_DESCRIPTION)
    topics = sub.add_parser("topics", help=helps["topics"], description=commands.TOPICS_DESCRIPTION)
    commands.add_record_arguments(record)
    record.set_defaults(func=commands.run_record)
    commands.add_play_arguments(replay)
    _add_drive_arguments(replay)
    replay.set_defaults(func=run_replay)
    commands.add_monitor_arguments(monitor)
    monitor.set_defaults(func=commands.run_monitor)
    commands.add_topics_arguments(topics)
    topics.set_defaults(func=commands.run_topics)


def _ros_commands() -> ModuleType | None:
    """windtwin_ros.commands (it imports no rclpy), or None when the ROS package is not installed."""
    try:
        from windtwin_ros import commands
    except ModuleNotFoundError as exc:
        if exc.name != "windtwin_ros":
            raise
        return None
    return commands


def _ros_package_missing(args=None) -> int:
    raise InputError("ROS package", "windtwin_ros",
                     "it installed (pip install -e ros_ws/src/windtwin_ros, or colcon build; docs/ros.md)")


def _register_up(sub) -> None:
    p = sub.add_parser("up", help="bring the ROS 2 twin up (no ros2 launch needed), run it, stop it")
    p.add_argument("--config", help="run configuration YAML (default: the embedded default)")
    p.add_argument("--layout", default="processes", choices=("processes", "turbines", "single"),
                   help="one process per node, one process per turbine, or every node in this process")
    p.add_argument("--no-intra-process", dest="intra_process", action="store_false",
                   help="nodes that share a process exchange their payloads through DDS only (by default "
                        "they hand them over in memory and publish them to DDS for other readers, as "
                        "rclcpp's intra-process communication does)")
    p.add_argument("--namespace", help="namespace of the turbine (default: the config's, /wt1)")
    p.add_argument("--turbines", type=cli_number("turbines"), help="N turbines in /wt1 .. /wtN")
    p.add_argument("--duration", type=cli_number("duration_s"), help="simulated seconds (overrides the config)")
    p.add_argument("--pace", default="max", help="max, realtime or a factor of real time")
    p.add_argument("--record", metavar="FILE.mcap",
                   help="record every twin topic to this MCAP file (default: the config's outputs.bag)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --record file")
    p.add_argument("--domain-id", type=cli_number("domain_id"),
                   help="ROS_DOMAIN_ID of the run (default: the environment's)")
    p.add_argument("--timeout", type=cli_number("timeout_s"), default=2.0,
                   help="wall seconds a node waits for an input before it reports it missing (default 2)")
    p.add_argument("--clock-topic", default="/clock",
                   help="where the first turbine publishes simulated time ('' for none); a second twin on "
                        "one domain needs its own")
    p.add_argument("--use-sim-time", action="store_true", help="nodes' clocks follow /clock")
    p.add_argument("--twin-factory", default="", metavar="MODULE:FUNCTION",
                   help="planner of the twin (default windtwin.cosim.plan:make_plan; "
                        "windtwin_ros.toy:build_toy_twin is a toy for plumbing tests)")
    p.add_argument("--drive", nargs="+", metavar="ROLE:=SOURCE", default=[],
                   help="run these nodes from a bag (wind:=run.mcap) or a live topic (wind:=/mast/wind, "
                        "Vector3Stamped x = wind speed, m/s) instead of simulating them (docs/ros.md)")
    p.add_argument("--paused", action="store_true",
                   help="start held at t = 0: resume or step with the services {ns}/twin/resume, {ns}/twin/step")
    p.add_argument("--wait-for-subscribers", type=cli_number("subscribers"), default=0, metavar="N",
                   help="before the first step, wait until every topic of the twin has N subscribers besides "
                        "the twin's own (an outside recorder started before up then gets every step)")
    p.add_argument("--wait-for-node", action="append", default=[], metavar="NAME",
                   help="before the first step, wait until node NAME (/ns/name or name) subscribes to every "
                        "topic of the twin (repeatable)")
    p.add_argument("--start-epoch", metavar="TIME",
                   help="log time of stamp 0 in the recording: seconds since 1970, ISO 8601 "
                        "(2024-06-01T12:00:00Z) or now (default: outputs.start_epoch, else 0)")
    add_progress_arguments(p)
    p.set_defaults(func=run_up, releases_collector=True)  # windtwin.collector


def _register_hosts(sub) -> None:
    p = sub.add_parser("hosts", help="write what each host of a twin over several hosts needs (plans, node "
                                     "commands, compose files) from one run configuration")
    p.add_argument("--config", help="run configuration YAML (default: the embedded default)")
    p.add_argument("--hosts", required=True, help="host names or addresses, comma separated (a,b,c)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write (DIR/<host>/, DIR/hosts.json)")
    p.add_argument("--turbines", type=cli_number("turbines"), help="N turbines in /wt1 .. /wtN")
    p.add_argument("--duration", type=cli_number("duration_s"), help="simulated seconds (overrides the config)")
    p.add_argument("--pace", default="max", help="max, realtime or a factor of real time")
    p.add_argument("--timeout", type=cli_number("timeout_s"), default=2.0,
                   help="wall seconds a node waits for an input before it reports it missing (default 2)")
    p.add_argument("--domain-id", type=cli_number("domain_id"), default=0, help="ROS_DOMAIN_ID of the run")
    p.add_argument("--assign", nargs="+", default=[], metavar="ROLE=HOST",
                   help="put every turbine's ROLE node on HOST (the others go round robin)")
    p.add_argument("--twin-factory", default="", metavar="MODULE:FUNCTION", help="planner of the twin (as for up)")
    p.set_defaults(func=run_hosts)
    s = sub.add_parser("summary", help="wait for a running twin's nodes to finish (from any host of the "
                                       "domain) and print the run's summary")
    s.add_argument("--namespace", nargs="+", default=["/wt1"], help="turbine namespaces (default /wt1)")
    s.add_argument("--domain-id", type=cli_number("domain_id"), help="ROS_DOMAIN_ID (default: the environment's)")
    s.add_argument("--wait", type=cli_number("timeout_s"), default=600.0,
                   help="wall seconds to wait for the nodes to finish (default 600)")
    s.set_defaults(func=run_summary)


def run_hosts(args) -> int:
    _bringup()
    from windtwin_ros.hosts import write_hosts

    assign = {}
    for item in args.assign:
        role, sep, host = item.partition("=")
        if not sep:
            raise InputError("--assign", item, "ROLE=HOST")
        assign[role] = host
    manifest = write_hosts(args.config, args.hosts, args.out, turbines=args.turbines, duration=args.duration,
                           pace=args.pace, timeout_s=args.timeout, domain_id=args.domain_id, assign=assign,
                           twin_factory=args.twin_factory)
    for host, nodes in manifest["hosts"].items():
        print(f"{host}: {' '.join(nodes) or '(no nodes)'}  ->  {args.out}/{host}/nodes.sh")
    for ns, digest in manifest["turbines"].items():
        print(f"{ns}: plan digest {digest[:16]}")
    return 0


def run_summary(args) -> int:
    _bringup()
    from windtwin_ros.hosts import summary

    return summary(args.namespace, domain_id=args.domain_id, wait_s=args.wait).exit_code


def _add_drive_arguments(p) -> None:
    """The options of `windtwin replay --drive`, after those of play mode."""
    p.add_argument("--drive", nargs="+", metavar="ROLE[:=TOPIC]",
                   help="run the twin with these nodes (wind, controller) played from the bag in lockstep, "
                        "or fed by a live topic (ROLE:=TOPIC)")
    p.add_argument("--config", help="configuration of the driven twin (default: the embedded default)")
    p.add_argument("--layout", default="processes", choices=("processes", "single"),
                   help="one process per simulated node, or every node in this process")
    p.add_argument("--duration", type=cli_number("duration_s"),
                   help="simulated seconds (default: as long as the bag has the driven topics)")
    p.add_argument("--record", metavar="FILE.mcap", help="record the driven twin (default: outputs.bag)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --record file")
    p.add_argument("--twin-factory", default="", metavar="MODULE:FUNCTION",
                   help="planner of the twin (as for windtwin up)")


def _bringup():
    """windtwin_ros.bringup, with one clear error where ROS or the ROS package is missing."""
    commands = _ros_commands()
    if commands is None:
        _ros_package_missing()
    commands.require_rclpy()
    from windtwin_ros import bringup

    return bringup


def parse_drive(items: list[str], bag: str | None = None) -> dict[str, str]:
    """{role: source} of `--drive ROLE:=SOURCE ...` (a bare ROLE plays from `bag`)."""
    from windtwin.cosim.wiring import TWIN_WIRING

    drive = {}
    for item in items:
        role, sep, source = item.partition(":=")
        if not sep:
            if bag is None:
                raise InputError("--drive", item, "ROLE:=SOURCE (a bag FILE.mcap or a live topic /ns/name)")
            source = bag
        if role not in TWIN_WIRING.node_names or not source:
            raise InputError("--drive", item, f"ROLE:=SOURCE with ROLE one of {', '.join(TWIN_WIRING.node_names)}")
        drive[role] = source
    return drive


def _start_epoch(text: str | None) -> int | None:
    if text is None:
        return None
    from windtwin.cosim.config.sections import start_epoch_ns

    return start_epoch_ns(text, "--start-epoch")


def run_up(args) -> int:
    from windtwin.terminal import Progress

    bringup = _bringup()
    waits = bringup.Waits(args.wait_for_subscribers, tuple(args.wait_for_node), args.paused)
    summary = bringup.run(
        args.config, layout=args.layout, namespace=args.namespace, duration=args.duration, pace=args.pace,
        record=args.record, turbines=args.turbines, domain_id=args.domain_id, timeout_s=args.timeout,
        overwrite=args.overwrite, use_sim_time=args.use_sim_time, twin_factory=args.twin_factory,
        clock_topic=args.clock_topic, drive=parse_drive(args.drive), waits=waits,
        start_epoch=_start_epoch(args.start_epoch), intra_process=args.intra_process,
        progress=Progress("up", enabled=args.progress))
    return summary.exit_code


def run_replay(args) -> int:
    from windtwin_ros.commands import bag_argument, run_play

    if not args.drive:
        return run_play(args)
    from windtwin.terminal import Progress
    from windtwin_ros.replay import drive_duration

    bag = bag_argument(args)
    drive = parse_drive(args.drive, bag)
    duration = drive_duration(drive, args.duration)
    summary = _bringup().run(args.config, layout=args.layout, duration=duration, record=args.record,
                             domain_id=args.domain_id, drive=drive, twin_factory=args.twin_factory,
                             overwrite=args.overwrite, waits=_bringup().Waits(args.wait_for_subscribers),
                             progress=Progress("replay --drive", enabled=args.progress))
    return summary.exit_code
