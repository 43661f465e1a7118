"""The one exception type for a user's mistake.

Every bad input (a file, a parameter, a command-line value) raises `InputError`, which names
the field, the value and what was expected. The command line prints its message and exits
with status 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import reprlib

SHOWN_CHARS = 120  # the longest value a message shows (a file's text or a large structure is cut)


class InputError(ValueError):
    """A user's input is wrong: names the field, the value given and what was expected."""

    def __init__(self, field: str, value: object = None, expected: str = "", where: str = ""):
        self.field = field
        self.value = value
        self.expected = expected
        self.where = where
        msg = f"{field}"
        if value is not None:
            msg += f" = {shown(value)}"
        if expected:
            msg += f": expected {expected}"
        if where:
            msg = f"{where}: {msg}"
        super().__init__(msg)


def shown(value: object, limit: int = SHOWN_CHARS) -> str:
    """The repr of a value cut to `limit` characters, built without expanding a large or
    shared structure (a YAML alias bomb is small in memory but huge when printed in full)."""
    if isinstance(value, int) and value.bit_length() > 4 * limit:  # its digits would not print
        return f"<an integer of {value.bit_length()} bits>"
    if isinstance(value, (str, bytes, int, float)) and not isinstance(value, bool):
        text = repr(value[: limit + 1] if isinstance(value, (str, bytes)) else value)
    else:
        brief = reprlib.Repr()
        brief.maxstring = brief.maxother = limit
        brief.maxlist = brief.maxtuple = brief.maxdict = brief.maxset = 8
        brief.maxlevel = 3
        text = brief.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class SimulationError(RuntimeError):
    """A run cannot go on (for example a non-finite value): names subsystem, port and time."""

    def __init__(self, subsystem: str, port: str, t_ns: int, detail: str):
        self.subsystem = subsystem
        self.port = port
        self.t_ns = t_ns
        super().__init__(f"{subsystem}.{port} at t = {t_ns / 1e9:.9f} s: {detail}")


class RecordingError(SimulationError):
    """A recording could not go on (disk full, file-size limit): names the file and what was kept.

    finished: whether the bag could still be finished (footer written) after the failure;
    messages: how many messages the bag holds.
    """

    def __init__(self, path: str, t_ns: int, detail: str, finished: bool, messages: int):
        self.path, self.finished, self.messages = str(path), bool(finished), int(messages)
        what = ("the bag is finished" if finished else
                f"the bag is unfinished: windtwin bag-repair {path} -o FIXED.mcap recovers it")
        super().__init__("recorder", str(path), t_ns, f"{detail}; {messages} messages kept, {what}")
        self.args = (f"recording to {path} stopped at t = {t_ns / 1e9:.3f} s: {detail}; "
                     f"{messages} messages kept up to there, {what}",)

    def __str__(self) -> str:
        return self.args[0]
