"""The `windtwin` command line.

Each sub-command lives in its own module of this package and exposes
`register(subparsers)`, which adds its parser and sets `func(args) -> int`. A user's
mistake is printed as one line and exits with status 2, never a traceback: an `InputError`
raised while running, and a usage error of the parser (`Parser`), whose numbers are read by
`windtwin.argparsing.cli_number` against the one table of bounds.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from windtwin.argparsing import Parser
from windtwin.errors import InputError, RecordingError, SimulationError
from windtwin.terminal import closed_pipe

# Module name in windtwin.cli -> the sub-commands it registers, in the order `windtwin --help`
# lists them (tests/test_cli_conventions.py holds this to what the modules register). A command's own
# module is all a run of it imports: the other modules' imports took 0.13-0.2 s of every start.
COMMAND_MODULES = {
    "main_job": ("main",),
    "model": ("model", "paper-figures"),
    "turbine_cmd": ("turbine", "import"),
    "bem_cmd": ("bem",),
    "sim_cmd": ("steady", "simulate", "plot", "study"),
    "outputs_cmd": ("export", "stats"),
    "bag_cmd": ("bag-info", "bag-repair", "bag-digest"),
    "ros_cmd": ("up", "hosts", "summary", "record", "replay", "monitor", "topics"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every sub-command, or, for a `command` of COMMAND_MODULES, of that command's
    module only (the same parser for it; anything else, --help included, gets all of them)."""
    parser = Parser(prog="windtwin", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = [name for name, commands in COMMAND_MODULES.items() if command in commands] or COMMAND_MODULES
    for name in modules:
        try:
            module = importlib.import_module(f"windtwin.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"windtwin.cli.{name}":
                continue  # that area is not built yet
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    import signal

    from windtwin import collector

    # As the process's entry (argv None) the collector is off while a command builds its run; a
    # command that sets `releases_collector` turns it on as its run begins, any other before it
    # starts. Called with arguments (tests, scripts) it leaves the caller's collector alone.
    if argv is None:
        collector.hold()
    # Over a file-size limit (ulimit -f) the kernel's SIGXFSZ would end the process at once;
    # ignored, the write fails with EFBIG and the recording is finished as far as it fits.
    if hasattr(signal, "SIGXFSZ"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(words[0] if words else None)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2, one line printed)
        return exc.code if isinstance(exc.code, int) else 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if not getattr(args, "releases_collector", False):
        collector.release()
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not in Python's flush at exit
        return code
    except BrokenPipeError:
        return closed_pipe()
    except InputError as exc:
        print(f"windtwin {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except RecordingError as exc:
        print(f"windtwin {args.command}: {exc}", file=sys.stderr)
        return 6
    except SimulationError as exc:
        print(f"windtwin {args.command}: run stopped: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"windtwin {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
