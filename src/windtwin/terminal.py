"""What commands show on a terminal: progress of long work, and a quiet end on a closed pipe.

Progress of long commands (`simulate`, `study`, `up`, `record`, `replay`) goes to standard
error. On a terminal a line redrawn in place (at most 5 times a second) with a bar when the total is
known; elsewhere nothing, unless `--progress` asks for lines (one per tenth of the work, or
every 5 s when the total is not known), so logs stay readable. Always on stderr: `--json` on
stdout is never touched. `--no-progress` turns it off on a terminal too. No dependency: a
few lines do what tqdm would, with no pin to keep.
"""

from __future__ import annotations

import sys
import time

import os

REDRAW_S = 0.2
LINE_EVERY_S = 5.0
BAR = 24


def add_progress_arguments(parser) -> None:
    """`--progress` / `--no-progress` (default: on a terminal only)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--progress", dest="progress", action="store_true", default=None,
                       help="progress lines on stderr even when it is not a terminal")
    group.add_argument("--no-progress", dest="progress", action="store_false",
                       help="no progress line, not even on a terminal")


class Progress:
    """Progress of one piece of work: `update(done, detail)` as it goes, `close()` at the end.

    label: what runs ("simulate"); total: the work's size (None: open-ended, as a recording);
    unit: what is counted; enabled: True/False, or None for "stderr is a terminal".
    """

    def __init__(self, label: str, total: int | None = None, unit: str = "steps", enabled: bool | None = None,
                 stream=None, clock=time.monotonic):
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = self.tty if enabled is None else bool(enabled)
        self.label, self.total, self.unit, self.clock = label, total, unit, clock
        self.started: float | None = None  # the first update (not the setup before it)
        self._last_draw = -1e9
        self._last_tenth = -1
        self._drawn = False
        self.done = 0

    def update(self, done: int, detail: str = "") -> None:
        self.done = done
        if not self.enabled:
            return
        now = self.clock()
        if self.started is None:
            self.started = now
        if self.tty:
            if now - self._last_draw >= REDRAW_S or (self.total and done >= self.total):
                self._last_draw = now
                self._write("\r" + self.line(now, detail) + "\x1b[K")
                self._drawn = True
            return
        if self.total:
            tenth = min(10, int(10 * done / self.total)) if self.total > 0 else 10
            if tenth > self._last_tenth:
                self._last_tenth = tenth
                self._write(self.line(now, detail) + "\n")
        elif now - self._last_draw >= LINE_EVERY_S:
            self._last_draw = now
            self._write(self.line(now, detail) + "\n")

    def line(self, now: float | None = None, detail: str = "") -> str:
        now = self.clock() if now is None else now
        elapsed = now - (now if self.started is None else self.started)
        if self.total:
            share = min(1.0, self.done / self.total) if self.total > 0 else 1.0
            bar = ("[" + "#" * round(share * BAR) + "." * (BAR - round(share * BAR)) + "] ") if self.tty else ""
            text = f"{self.label}: {bar}{100 * share:3.0f} % ({self.done}/{self.total} {self.unit}, {elapsed:.1f} s)"
        else:
            text = f"{self.label}: {self.done} {self.unit} ({elapsed:.1f} s)"
        return f"{text} {detail}".rstrip()

    def close(self) -> None:
        """End the redrawn line (nothing is printed when disabled)."""
        if self.enabled and self.tty and self._drawn:
            self._write("\n")
            self._drawn = False

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (BrokenPipeError, ValueError):  # stderr closed: the work goes on without its progress
            self.enabled = False


EXIT_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a command whose reader went away


def closed_pipe() -> int:
    """stdout's reader went away (`windtwin bag-info --json | head`): end quietly, as a command
    killed by SIGPIPE does but without a traceback; returns the exit status. stdout is pointed
    at /dev/null so that Python's last flush at exit does not fail again. (SIGPIPE itself
    stays ignored: a bag being written is finished, never cut off by a signal.)"""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return EXIT_PIPE


# -- the names and figures of command output ---------------------------------------------------
# JSON keys of every command (steady, bem, turbine, monitor, simulate, study, up): snake_case,
# lowercase, the quantity spelled out, then its unit (docs/design.md, "Command output").
# Dimensionless figures (cp, tsr, real_time_factor) carry no suffix. Longest suffix first.
UNIT_SUFFIXES = (
    ("_kg_m3", "kg/m^3"), ("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_knm", "kN m"), ("_nm", "N m"), ("_kn", "kN"),
    ("_kw", "kW"), ("_rpm", "rpm"), ("_deg", "deg"), ("_rad", "rad"), ("_hz", "Hz"), ("_ms", "ms"), ("_n", "N"),
    ("_w", "W"), ("_j", "J"), ("_m", "m"), ("_s", "s"),
)


def split_key(key: str) -> tuple[str, str]:
    """(quantity in words, unit) of a JSON key: 'generator_torque_knm' -> ('generator torque', 'kN m')."""
    for suffix, unit in UNIT_SUFFIXES:
        if key.endswith(suffix) and len(key) > len(suffix):
            return key[: -len(suffix)].replace("_", " "), unit
    return key.replace("_", " "), ""


def figure(value, digits: int = 5) -> str:
    """A number for people: `digits` significant digits, no float noise (4999.9998399999995 ->
    5000); booleans as yes/no; anything else as text."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value or value in (float("inf"), float("-inf")):
            return str(value)
        if 10 ** digits <= abs(value) < 1e15:
            return f"{value:.0f}"  # a large whole figure, not 1.2346e+05
        return f"{value:.{digits}g}"
    if isinstance(value, (list, tuple)):
        return ", ".join(figure(v, digits) for v in value)
    return str(value)


def format_record(record: dict, digits: int = 5) -> list[str]:
    """A flat mapping of JSON keys as aligned lines 'quantity  figure unit'."""
    rows = [(split_key(key), value) for key, value in record.items()]
    width = max((len(label) for (label, _), _ in rows), default=0)
    return [f"{label:<{width}}  {figure(value, digits)}{' ' + unit if unit else ''}" for (label, unit), value in rows]
