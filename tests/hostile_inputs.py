"""Hostile and mistaken inputs, as a hostile user would try them, each a `windtwin` command line.

Shared by tests/test_hostile_inputs.py (every case exits 2 with one line) and
benchmarks/reliability.py (the table of docs/reliability.md). A case is a name, the argv after
`windtwin` and the files it needs (name -> bytes or a function making them, written into a
scratch folder; `{dir}` in the argv is that folder); `env` sets environment variables.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable


@dataclass(frozen=True)
class Case:
    name: str
    argv: tuple[str, ...]
    files: dict[str, bytes | Callable[[], bytes]] = field(default_factory=dict)
    env: dict[str, str] = field(default_factory=dict)


def alias_bomb(key: str) -> bytes:
    """A 'billion laughs' YAML: nine levels of nine aliases, 9^9 = 387 million items when expanded."""
    levels = ["&l0 [" + ", ".join(["lol"] * 9) + "]"]
    levels += [f"&l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]" for i in range(1, 9)]
    return f"{key}: [{', '.join(levels)}]\n".encode()


def _deep(key: str, depth: int = 100_000) -> bytes:
    return f"{key}: {'[' * depth}{']' * depth}\n".encode()


STEADY = b"wind: {type: steady, speed: 11.4}\nduration_s: 1.0\n"

CASES: list[Case] = [
    # -- files ----------------------------------------------------------------------------
    Case("config not UTF-8", ("simulate", "--config", "{dir}/c.yaml"), {"c.yaml": b"\xff\xfeduration_s: 1\n"}),
    Case("turbine file not UTF-8", ("turbine", "--file", "{dir}/t.yaml"), {"t.yaml": b"name: \xe9\xff\n"}),
    Case("config 100 000 levels deep", ("simulate", "--config", "{dir}/c.yaml"), {"c.yaml": _deep("elements")}),
    Case("config alias bomb", ("simulate", "--config", "{dir}/c.yaml"), {"c.yaml": alias_bomb("elements")}),
    Case("turbine file alias bomb", ("turbine", "--file", "{dir}/t.yaml"), {"t.yaml": alias_bomb("name")}),
    Case("config of 2 MB", ("simulate", "--config", "{dir}/c.yaml"), {"c.yaml": b"#" * 2_000_000 + b"\n"}),
    Case("config a list", ("simulate", "--config", "{dir}/c.yaml"), {"c.yaml": b"- 1\n- 2\n"}),
    Case("config random bytes", ("simulate", "--config", "{dir}/c.yaml"),
         {"c.yaml": bytes(range(1, 128)) * 4}),
    Case("config integer of 5000 digits", ("simulate", "--config", "{dir}/c.yaml"),
         {"c.yaml": b"elements: 1" + b"0" * 5000 + b"\n"}),
    Case("model params file alias bomb", ("model", "drivetrain", "--params", "{dir}/p.yaml"),
         {"p.yaml": alias_bomb("K_ls")}),
    Case("model params file 100 000 deep", ("model", "drivetrain", "--params", "{dir}/p.json"),
         {"p.json": b"{\"K_ls\": " + b"[" * 100_000 + b"]" * 100_000 + b"}"}),
    # -- run configuration values -----------------------------------------------------------
    Case("duration_s: 1.0e9", ("simulate", "--config", "{dir}/c.yaml"), {"c.yaml": b"duration_s: 1.0e9\n"}),
    Case("wind speed 1.0e308", ("simulate", "--config", "{dir}/c.yaml"),
         {"c.yaml": b"wind: {type: steady, speed: 1.0e308}\n"}),
    Case("rate_hz: 1.0e6", ("simulate", "--config", "{dir}/c.yaml"), {"c.yaml": b"rate_hz: 1000000\n"}),
    Case("elements: 1000", ("simulate", "--config", "{dir}/c.yaml"), {"c.yaml": b"elements: 1000\n"}),
    Case("turbines: 1000", ("up", "--config", "{dir}/c.yaml"), {"c.yaml": b"turbines: 1000\n"}),
    Case("turbulence record of 1e9 samples", ("simulate", "--config", "{dir}/c.yaml"),
         {"c.yaml": b"wind: {type: ntm, speed: 10.0, duration: 1.0e7, dt: 0.01}\n"}),
    Case("gust sign 0.5", ("simulate", "--config", "{dir}/c.yaml"),
         {"c.yaml": b"wind: {type: ecd, speed: 10.0, sign: 0.5}\n"}),
    Case("turbine tip radius 1e308", ("turbine", "--file", "{dir}/t.yaml"),
         {"t.yaml": lambda: turbine_file("1.0e308")}),
    Case("turbine with 40 blades", ("simulate", "--config", "{dir}/c.yaml"),
         {"c.yaml": b"turbine: t.yaml\n", "t.yaml": lambda: turbine_file("63.0", n_blades="40")}),
    # -- command-line numbers -----------------------------------------------------------------
    Case("simulate --duration 1e9", ("simulate", "--duration", "1e9")),
    Case("simulate --duration nan", ("simulate", "--duration", "nan")),
    Case("steady --wind 1e308", ("steady", "--wind", "1e308")),
    Case("bem --wind inf", ("bem", "--tsr", "7", "--wind", "inf")),
    Case("model --set K_ls=1e308", ("model", "drivetrain", "--set", "K_ls=1e308")),
    Case("model --elements -3", ("model", "blade", "--elements", "-3")),
    Case("study --rates 0", ("study", "--rates", "0")),
    Case("stats --start nan", ("stats", "x.mcap", "--start", "nan")),
    Case("replay --start-offset nan", ("replay", "x.mcap", "--start-offset", "nan")),
    Case("replay --rate -1", ("replay", "x.mcap", "--rate", "-1")),
    Case("replay --domain-id 999", ("replay", "x.mcap", "--domain-id", "999")),
    Case("record --domain-id -1", ("record", "-a", "-o", "{dir}/r.mcap", "--domain-id", "-1")),
    Case("record --duration nan", ("record", "-a", "-o", "{dir}/r.mcap", "--duration", "nan")),
    Case("monitor --duration -1", ("monitor", "--duration", "-1")),
    Case("monitor --port 70000", ("monitor", "--foxglove", "--port", "70000")),
    Case("topics --duration inf", ("topics", "--duration", "inf")),
    Case("up --domain-id -1", ("up", "--domain-id", "-1")),
    Case("up --domain-id 999", ("up", "--domain-id", "999")),
    Case("up with ROS_DOMAIN_ID=999", ("up", "--duration", "0.1"), env={"ROS_DOMAIN_ID": "999"}),
    Case("up --namespace /a//b", ("up", "--namespace", "/a//b")),
    Case("up --timeout -1", ("up", "--timeout", "-1")),
    Case("up --timeout nan", ("up", "--timeout", "nan")),
    Case("up --turbines 0", ("up", "--turbines", "0")),
    Case("up --pace -2", ("up", "--pace", "-2")),
    Case("up --pace nan", ("up", "--pace", "nan")),
    Case("up --duration 1e9", ("up", "--duration", "1e9")),
    Case("a 100 kB argument", ("up", "--namespace", "x" * 100_000)),  # Linux: 128 KiB per argument
]


def turbine_file(tip_radius: str, n_blades: str = "3") -> bytes:
    """The NREL 5-MW preset's file with `tip_radius` and `n_blades` replaced (a bad number in an
    otherwise valid file)."""
    from windtwin.turbine.turbinefile import PRESET_DIR

    new = {"tip_radius:": f"tip_radius: {tip_radius}", "n_blades:": f"n_blades: {n_blades}"}
    lines = (PRESET_DIR / "nrel5mw.yaml").read_text().splitlines()
    return "\n".join(new.get(line.split(" ")[0], line) for line in lines).encode() + b"\n"


def materialise(case: Case, folder) -> tuple[list[str], dict[str, str]]:
    """Write the case's files into `folder`; its argv (with `{dir}` filled in) and environment."""
    from pathlib import Path

    for name, data in case.files.items():
        (Path(folder) / name).write_bytes(data() if callable(data) else data)
    return [a.replace("{dir}", str(folder)) for a in case.argv], dict(case.env)
