"""The argparse pieces shared by the `windtwin` command line and the ROS package's scripts.

`Parser` prints a usage error as one line (`prog: error: argument --x: 'nan': expected ...`)
and exits with status 2, like every other user mistake; `cli_number(bound)` is the `type=` of
every numeric option, reading the one table of plausible ranges (`windtwin.bounds`). Kept out
of `windtwin.cli` so that the ROS package's console scripts use them without the core's
sub-commands.
"""

from __future__ import annotations

import argparse
import functools
import math

from windtwin.bounds import BOUNDS
from windtwin.errors import shown

ERROR_CHARS = 400  # a usage error quotes the value it refuses: never more than this


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage error is one line, `prog: error: message`, exit status 2
    (`--help` shows the usage). Sub-parsers are of the same class."""

    def error(self, message: str):
        message = " ".join(message.split())
        if len(message) > ERROR_CHARS:
            message = message[: ERROR_CHARS - 3] + "..."
        self.exit(2, f"{self.prog}: error: {message}\n")


@functools.cache
def cli_number(name: str):
    """The argparse `type=` of bound `name` (one function per bound): the text as a number
    within it, else a usage error naming the value and the bound with its reason."""
    bound = BOUNDS[name]

    def parse(text: str):
        try:
            value = int(text) if bound.integer else float(text)
        except (TypeError, ValueError):
            value = None
        if value is None or not math.isfinite(value) or not bound.contains(value):
            raise argparse.ArgumentTypeError(f"{shown(text)}: expected {bound.expected()}")
        return value

    parse.__name__ = name
    return parse
