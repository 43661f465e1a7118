"""The pieces every section of the run configuration is made of.

A section is a frozen dataclass whose fields each carry their check (`setting(default,
check)`); `Section.from_dict` refuses keys it does not know and runs each field's check, so a
section's validation is its field list. A check takes the value, its dotted key and the
`Source` (which file, for the messages and for relative paths) and returns the value to
store, or raises `InputError(key, value, expected, file)`.

Also here, because the ROS tools use them without loading a configuration: the one
namespace rule (`ros_namespace`) and the step of a coupling rate (`step_ns_from_rate`).
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Mapping

from windtwin import bounds
from windtwin.errors import InputError

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class Source:
    """Where values come from: `where` names it in messages, `base` anchors relative paths."""

    where: str = ""
    base: Path | None = None

    def error(self, key: str, value: object, expected: str) -> InputError:
        return InputError(key, value, expected, self.where)

    def path(self, text: str) -> str:
        """`text` resolved against the folder of the file that names it (as is without a file)."""
        if self.base is None or Path(text).is_absolute():
            return text
        return str((self.base / text).resolve())


Check = Callable[[Any, str, Source], Any]


def setting(default: Any, check: Check):
    """A section field: its default and the check of a given value."""
    if isinstance(default, (dict, list, set)):
        return field(default_factory=lambda: copy.deepcopy(default), metadata={"check": check})
    return field(default=default, metadata={"check": check})  # immutable: shared safely


class Section:
    """Base of the configuration's sections (frozen dataclasses built by `from_dict`)."""

    @classmethod
    def keys(cls, data: Mapping) -> tuple[str, ...]:
        """The keys a mapping may hold (a section whose keys depend on its type overrides it)."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_dict(cls, data: Any, key: str = "", source: Source = Source()):
        """The section of a mapping; every key known, every value checked."""
        if not isinstance(data, Mapping):
            raise source.error(key, data, "a mapping")
        allowed = cls.keys(data)
        for name, value in data.items():
            if name not in allowed:
                raise source.error(_join(key, name), value, cls.unknown_key_expected(data, allowed))
        values = {}
        for f in fields(cls):
            if f.name in data:
                values[f.name] = f.metadata["check"](data[f.name], _join(key, f.name), source)
        section = cls(**values)
        section.check(key, source)
        return section

    @classmethod
    def unknown_key_expected(cls, data: Mapping, allowed: tuple[str, ...]) -> str:
        return f"one of the known keys ({', '.join(sorted(allowed))})"

    def check(self, key: str, source: Source) -> None:
        """Checks across fields (none by default)."""

    def to_dict(self) -> dict:
        """Plain nested mapping (only the keys `keys` allows), `from_dict`'s inverse."""
        allowed = self.keys({f.name: getattr(self, f.name) for f in fields(self)})
        return {f.name: plain(getattr(self, f.name)) for f in fields(self) if f.name in allowed}


def _join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


def plain(value: Any) -> Any:
    """A value as plain data: sections and read-only mappings become dicts, tuples lists."""
    if isinstance(value, Section):
        return value.to_dict()
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def frozen(value: Any) -> Any:
    """A read-only copy of plain data (mappings -> MappingProxyType, lists -> tuples)."""
    if isinstance(value, Mapping):
        return MappingProxyType({k: frozen(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(frozen(v) for v in value)
    return value


# -- checks ---------------------------------------------------------------------------------
def bounded(name: str) -> Check:
    """A number within the named bound of `windtwin.bounds` (int for an integer bound)."""
    def check(value, key, source):
        return bounds.check(name, value, key, source.where)
    return check


def flag(value, key, source):
    if not isinstance(value, bool):
        raise source.error(key, value, "true or false")
    return value


def text(expected: str) -> Check:
    def check(value, key, source):
        if not isinstance(value, str):
            raise source.error(key, value, expected)
        return value
    return check


def path_or_none(value, key, source):
    """A file path (relative: to the configuration file that names it) or null."""
    if value is None:
        return None
    if not isinstance(value, str):
        raise source.error(key, value, "a path or null")
    return source.path(value)


def section(cls: type) -> Check:
    return lambda value, key, source: cls.from_dict(value, key, source)


# -- the namespace rule ---------------------------------------------------------------------
_NAME_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def ros_namespace(value: object, key: str = "namespace", where: str = "") -> str:
    """A ROS namespace in its canonical form: `wt1`, `/wt1/`, ` /wt1` -> `/wt1`; `/` or `` -> `/`.

    Each part is a ROS name token: ASCII letters, digits and `_`, not starting with a digit,
    which is what rmw accepts (`rmw_validate_namespace`, rmw/validate_namespace.h; the test
    compares with rclpy's `validate_namespace`). Raises InputError naming `key` otherwise. The only namespace rule of the project: the run
    configuration, the bring-up and the monitoring tools all call it.
    """
    if not isinstance(value, str):
        raise InputError(key, value, "a ROS namespace such as /wt1", where)
    longest = bounds.bound("namespace_chars")
    if not longest.contains(len(value.strip())):
        raise InputError(key, value, f"a ROS namespace of at most {longest.hi:.0f} characters "
                         f"({longest.reason})", where)
    parts = value.strip().split("/")
    tokens = [token for token in parts if token]
    if "" in parts[1:-1] and tokens:
        raise InputError(key, value, "a ROS namespace such as /wt1, without an empty name "
                         "between two '/' (rmw refuses '//')", where)
    for token in tokens:
        if not _NAME_TOKEN.match(token):
            raise InputError(key, value, "a ROS namespace such as /wt1: names of letters, digits "
                             "and '_', each not starting with a digit, separated by '/'", where)
    return "/" + "/".join(tokens)


def namespace(value, key, source):
    return ros_namespace(value, key, source.where)


def step_ns_from_rate(rate_hz: float, key: str = "rate_hz") -> int:
    """The macro step in whole nanoseconds; refuses a rate out of its bound (`windtwin.bounds`)
    or whose period is not whole ns."""
    bounds.check("rate_hz", rate_hz, key)
    step = NS_PER_S / rate_hz
    step_ns = round(step)
    if step_ns < 1 or abs(step - step_ns) > 1e-6:
        raise InputError(key, rate_hz, "a rate whose period 1/rate is a whole number of nanoseconds")
    return int(step_ns)


def rate(value, key, source):
    """A coupling rate in Hz whose period is a whole number of nanoseconds, stored as float."""
    try:
        step_ns_from_rate(value, key)
    except InputError as exc:
        raise source.error(key, value, exc.expected) from None
    return float(value)
