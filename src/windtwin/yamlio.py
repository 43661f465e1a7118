"""The one YAML reader for every file a user hands windtwin (configurations, turbines, windIO).

A YAML file is data from outside, so it is read defensively, with limits that no real input
comes near: its size, its nesting depth and its number of aliases (a "billion laughs" alias
bomb stays small in memory but expands when printed), UTF-8 text only. The events are checked
first, then the document is built by PyYAML's safe constructor; libyaml's C parser does both
when it is installed (about ten times faster than the pure-Python one on turbine files).
Every refusal is an InputError naming the file, what was found (shortened, never expanded)
and what was expected.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from windtwin.errors import InputError

MAX_BYTES = 64 * 1024 * 1024  # a windIO turbine with its polars is a few MB
MAX_DEPTH = 64  # the deepest windIO path is about 12 levels
MAX_ALIASES = 1000



class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """PyYAML's safe loader, with YAML 1.2's exponent floats: PyYAML follows YAML 1.1, where
    `1e9` and `1.0e9` (no sign after the e) are strings, so `duration_s: 1.0e9` would be
    refused as "not a number" while it reads as one."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))
_LOADER = _Loader


def read_text(path: str | Path, field: str, max_bytes: int = MAX_BYTES) -> str:
    """The UTF-8 text of a file, refused when missing, too large or not UTF-8."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise InputError(field, str(path), f"a readable file ({exc.strerror})") from None
    if not path.is_file():
        raise InputError(field, str(path), "a file (not a folder or device)")
    if size > max_bytes:
        raise InputError(field, f"{path} ({size} bytes)", f"a file of at most {max_bytes} bytes")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(field, str(path), f"a readable file ({exc.strerror})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(field, str(path), f"UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x})") from None


def check_events(text: str, where: str, max_depth: int = MAX_DEPTH, max_aliases: int = MAX_ALIASES) -> None:
    """Refuse a document nested deeper than max_depth or with more than max_aliases aliases."""
    depth = aliases = 0
    try:
        for event in yaml.parse(text, Loader=_LOADER):
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > max_depth:
                    line = event.start_mark.line + 1 if event.start_mark else "?"
                    raise InputError("YAML nesting", f"deeper than {max_depth} levels at line {line}",
                                     f"at most {max_depth} levels", where)
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
            elif isinstance(event, yaml.AliasEvent):
                aliases += 1
                if aliases > max_aliases:
                    raise InputError("YAML aliases", f"more than {max_aliases}", f"at most {max_aliases} aliases",
                                     where)
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, where) from None


def load_yaml(path: str | Path, field: str = "file", max_bytes: int = MAX_BYTES):
    """The document of a YAML file, read within the limits above."""
    text = read_text(path, field, max_bytes)
    return loads_yaml(text, str(path))


def loads_yaml(text: str, where: str = "YAML"):
    """The document of YAML text, within the limits above."""
    check_events(text, where)
    try:
        return yaml.load(text, Loader=_LOADER)
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, where) from None
    except RecursionError:
        raise InputError("YAML nesting", "too deep to build", f"at most {MAX_DEPTH} levels", where) from None
    except ValueError as exc:  # a scalar PyYAML cannot build (an integer of over 4300 digits)
        raise InputError("YAML", str(exc)[:80], "values of a sensible size", where) from None


def _yaml_error(exc: yaml.YAMLError, where: str) -> InputError:
    mark = getattr(exc, "problem_mark", None)
    line = f" at line {mark.line + 1}" if mark is not None else ""
    problem = str(getattr(exc, "problem", None) or exc.__class__.__name__)
    return InputError("YAML", problem[:80] + line, "valid YAML", where)

