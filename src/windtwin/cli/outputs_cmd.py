"""`windtwin export` and `windtwin stats`: a run's OpenFAST channels as files and as statistics."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from windtwin.argparsing import cli_number
from windtwin.errors import InputError


def register(sub) -> None:
    from windtwin.outputs.writers import FORMATS, OUTB_FILE_IDS

    p = sub.add_parser("export", help="a bag's OpenFAST channels as .outb, .out or .csv")
    p.add_argument("bag", metavar="RUN.mcap", help="a windtwin bag (offline or recorded live)")
    p.add_argument("--format", choices=FORMATS, help="file format (default: -o's suffix, else outb)")
    p.add_argument("-o", "--out", metavar="FILE", help="file to write (default: RUN with the format's suffix)")
    p.add_argument("--namespace", help="turbine namespace (default: the first in the bag)")
    p.add_argument("--channels", action="append", metavar="A,B", help="only these channels (comma separated)")
    p.add_argument("--outb-id", type=int, choices=OUTB_FILE_IDS, default=4,
                   help=".outb FileID: 4 names of any length (OpenFAST's), 2 16-bit packed, "
                        "3 uncompressed float64, 1 with a packed time column")
    p.set_defaults(func=run_export)

    p = sub.add_parser("stats", help="per channel mean, std, min, max and damage-equivalent load")
    p.add_argument("bags", nargs="+", metavar="RUN.mcap", help="windtwin bags: one block each")
    p.add_argument("--json", action="store_true", help="print JSON {channel: {mean, std, min, max, del, m, unit}}")
    p.add_argument("--start", type=cli_number("time_s"), default=0.0, metavar="S", help="statistics from S seconds on")
    p.add_argument("--channels", action="append", metavar="A,B", help="only these channels (comma separated)")
    p.add_argument("--namespace", help="turbine namespace (default: the first in each bag)")
    p.set_defaults(func=run_stats)


def channel_names(option: list[str] | None) -> list[str] | None:
    """Names from repeated, comma-separated --channels options, checked against the table."""
    if not option:
        return None
    from windtwin.outputs.channels import CHANNELS_BY_NAME

    names = [n.strip() for item in option for n in item.split(",") if n.strip()]
    unknown = [n for n in names if n not in CHANNELS_BY_NAME]
    if unknown or not names:
        raise InputError("--channels", ",".join(unknown or option), "OpenFAST channel names of the table: "
                         + ", ".join(CHANNELS_BY_NAME))
    return names


def load(bag: str, namespace: str | None, channels: list[str] | None):
    from windtwin.outputs.channels import read_channels

    print(f"reading {bag}", file=sys.stderr)
    data = read_channels(bag, namespace)
    for name, reason in data.missing.items():
        print(f"  {name}: not in this bag ({reason})", file=sys.stderr)
    return data.select(channels) if channels else data


def emit(text: str) -> None:
    """Print to stdout (a closed pipe, `| head`, ends quietly: windtwin.cli.main)."""
    print(text)


def run_export(args) -> int:
    from windtwin.outputs.writers import format_of, write_channels

    fmt = args.format or (format_of(args.out) if args.out else "outb")
    out = Path(args.out) if args.out else Path(args.bag).with_suffix("." + fmt)
    data = load(args.bag, args.namespace, channel_names(args.channels))
    path = write_channels(out, data, fmt, args.outb_id)
    detail = f", FileID {args.outb_id}" if fmt == "outb" else ""
    emit(f"wrote {path}: {len(data.names)} channels x {len(data.time)} steps ({fmt}{detail})")
    return 0


def run_stats(args) -> int:
    from windtwin.outputs.stats import channel_stats, format_stats, rounded

    names = channel_names(args.channels)
    blocks = []
    for bag in args.bags:
        data = load(bag, args.namespace, names)
        blocks.append((bag, data, channel_stats(data, args.start)))
    if args.json:
        result = {bag: rounded(stats) for bag, _, stats in blocks}
        emit(json.dumps(rounded(blocks[0][2]) if len(blocks) == 1 else result, indent=2))
        return 0
    texts = []
    for bag, data, stats in blocks:
        start = max(args.start, float(data.time[0]))
        title = f"{bag} ({data.namespace}): {start:g} to {float(data.time[-1]):g} s"
        texts.append(format_stats(stats, title))
    emit("\n\n".join(texts))
    return 0
