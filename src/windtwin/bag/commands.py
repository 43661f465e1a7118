"""The offline bag sub-commands (no ROS needed): `bag-info`, `bag-repair`, `bag-digest`.

The ROS command group (`windtwin.cli.ros_cmd`) registers them by calling
`register(subparsers)`; each sets `func(args) -> int` like every windtwin command. User
mistakes surface as InputError (one line, exit 2) through `windtwin.cli.main`.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict

from windtwin.bag.reader import bag_info, payload_digest
from windtwin.bag.recovery import repair

COMMANDS = ("bag-info", "bag-repair", "bag-digest")


def _info(args: argparse.Namespace) -> int:
    info = bag_info(args.bag)
    if args.json:
        data = asdict(info)
        data["path"] = str(info.path)
        print(json.dumps(data, indent=2))
    else:
        print(info.format())
    return 0


def _repair(args: argparse.Namespace) -> int:
    from windtwin.errors import InputError

    destination = args.output or args.destination
    if not destination or (args.output and args.destination and args.output != args.destination):
        raise InputError("DESTINATION", destination, "one output path (positional or -o)")
    report = repair(args.source, destination, compression=args.compression,
                    overwrite=args.overwrite)
    print(report.format())
    return 0


def bag_after_topics(args: argparse.Namespace, lists: tuple[str, ...] = ("topics", "drive")) -> str:
    """`args.bag`, also when it was written after `--topics A B` (or `--drive ...`), which takes
    every word after it: a last item that is a bag (ends in .mcap or is a file) is the bag."""
    from pathlib import Path

    from windtwin.errors import InputError

    for name in lists:
        items = list(getattr(args, name, None) or [])
        last = items[-1] if items else ""
        if last and ":=" not in last and (last.endswith(".mcap") or Path(last).is_file()):
            if args.bag is not None:
                raise InputError("bag", last, f"one bag (also given: {args.bag})")
            args.bag = items.pop()
            setattr(args, name, items)
    if args.bag is None:
        raise InputError("bag", None, "the path of an .mcap file")
    return args.bag


def _digest(args: argparse.Namespace) -> int:
    bag = bag_after_topics(args)
    print(payload_digest(bag, topics=args.topics or None, time=args.time))
    return 0


def register(subparsers, names: tuple[str, ...] = COMMANDS) -> None:
    """Add the offline bag commands (all of `COMMANDS`, or those named) to a sub-parser set."""
    if "bag-info" in names:
        parser = subparsers.add_parser("bag-info", help="summary of a rosbag2 MCAP file")
        parser.add_argument("bag", help="path of the .mcap file")
        parser.add_argument("--json", action="store_true", help="machine-readable output")
        parser.set_defaults(func=_info)
    if "bag-repair" in names:
        parser = subparsers.add_parser(
            "bag-repair", help="rewrite an unfinished (killed) recording as a finished file")
        parser.add_argument("source", help="the unfinished .mcap file (left unchanged)")
        parser.add_argument("destination", nargs="?", help="the finished .mcap file to write")
        parser.add_argument("-o", "--output", dest="output", help="the same as DESTINATION")
        parser.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"))
        parser.add_argument("--overwrite", action="store_true",
                            help="replace the destination if it exists")
        parser.set_defaults(func=_repair)
    if "bag-digest" in names:
        parser = subparsers.add_parser(
            "bag-digest", help="sha256 of the ordered (topic, time, payload) stream of a bag")
        parser.add_argument("bag", nargs="?", help="path of the .mcap file (it may follow --topics)")
        parser.add_argument("--topics", nargs="*", help="only these topics")
        parser.add_argument("--time", default="log", choices=("log", "publish"),
                            help="the time that orders the stream")
        parser.set_defaults(func=_digest)
