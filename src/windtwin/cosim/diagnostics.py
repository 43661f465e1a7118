"""diagnostic_msgs/DiagnosticArray of the twin: the one builder, used offline and live.

Levels follow diagnostic_msgs/DiagnosticStatus: OK 0, WARN 1, ERROR 2, STALE 3. A twin node
(or the offline master) sends one status named by its fully qualified name, once per simulated
second, when it finishes and when it stops on a fault; every value is a string. The header
stamp is the simulated time of the step the status describes, like every other twin stamp.
"""

from __future__ import annotations

from typing import Mapping

from windtwin.bag import cdr
from windtwin.cosim.wiring import DIAGNOSTIC_ARRAY

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


def status(name: str, level: int, message: str, values: Mapping[str, object]) -> dict:
    """One DiagnosticStatus as a dict (values become strings)."""
    return {"level": int(level), "name": name, "message": message, "hardware_id": "windtwin",
            "values": [{"key": str(k), "value": str(v)} for k, v in values.items()]}


def diagnostics_payload(stamp_ns: int, statuses: list[dict]) -> bytes:
    """CDR bytes of a DiagnosticArray of these statuses, stamped stamp_ns (simulated time)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return cdr.encode(DIAGNOSTIC_ARRAY, {"header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": ""},
                                         "status": statuses})


def read_statuses(decoded: dict) -> list[dict]:
    """The statuses of a decoded DiagnosticArray, with values as a mapping and level as int."""
    out = []
    for st in decoded.get("status", []):
        level = st["level"]
        if isinstance(level, (bytes, bytearray)):
            level = level[0]
        out.append({
            "name": st["name"],
            "level": int(level),
            "message": st["message"],
            "values": {kv["key"]: kv["value"] for kv in st["values"]},
        })
    return out
