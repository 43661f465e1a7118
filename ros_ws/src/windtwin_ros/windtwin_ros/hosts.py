"""The twin over several hosts: `windtwin hosts` writes what each host needs, `windtwin summary` reads the run.

`write_hosts` plans every turbine of one run configuration once (`bringup.plan_turbines`, the
same plans `windtwin up` would run), spreads the nodes over the hosts given (round robin in the
wiring table's order, turbine after turbine, unless `assign` names a host for a role) and writes,
for each host, a folder DIR/<host>/ with

- `<ns>.plan`: the plan of each turbine one of its nodes belongs to (`windtwin.cosim.plan.Plan`),
- `nodes.sh`: the exact command line of each of its nodes (`python -m windtwin_ros.node
  --ros-args ... -p plan_file:=...`), started together; it exits with the worst status,
- `compose.yaml`: the same nodes as services of the windtwin image (docker/compose.yaml), the
  folder mounted at /plans, on the host's network,
- `ros.env`: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, ROS_STATIC_PEERS (the
  other hosts, where they are addresses or names that resolve) and WINDTWIN_KERNEL (the aero
  kernel of the machine that wrote the files, which the digests include: `aero.compiled`).

DIR/hosts.json lists hosts, nodes and each turbine's plan digest. Every node compares its
plan's digest with the other nodes' of its turbine at the start barrier
(`windtwin_ros.consensus`), so a host started from other files refuses to run (exit 2).

`summary` (the command `windtwin summary`) listens to the turbines' diagnostics from any host of
the domain until every node has finished (or failed), then prints the bring-up's summary (steps,
steps/s, real-time factor, energy residual, lateness) from the nodes' own figures.
"""

from __future__ import annotations

import json
import shlex
import socket
import time
from pathlib import Path

from windtwin.errors import InputError
from windtwin_ros.params import TEARDOWN_SIGNAL

NODE_MODULE = "windtwin_ros.node"
IMAGE = "windtwin:jazzy"


def _host_names(hosts: str | list[str]) -> list[str]:
    names = [h.strip() for h in (hosts.split(",") if isinstance(hosts, str) else hosts)]
    if not names or any(not h or "/" in h or " " in h for h in names) or len(set(names)) != len(names):
        raise InputError("--hosts", hosts, "distinct host names or addresses separated by commas (a,b,c)")
    return names


def _assignment(assign: dict[str, str] | None, roles: tuple[str, ...], hosts: list[str]) -> dict[str, str]:
    assign = dict(assign or {})
    for role, host in assign.items():
        if role not in roles:
            raise InputError("--assign", f"{role}={host}", f"ROLE=HOST with ROLE one of {', '.join(roles)}")
        if host not in hosts:
            raise InputError("--assign", f"{role}={host}", f"ROLE=HOST with HOST one of {', '.join(hosts)}")
    return assign


def _peers(host: str, hosts: list[str]) -> str:
    """ROS_STATIC_PEERS of a host: the other hosts that resolve (names of the example do not)."""
    peers = []
    for other in hosts:
        if other == host:
            continue
        try:
            socket.getaddrinfo(other, None)
        except OSError:
            continue
        peers.append(other)
    return ";".join(peers)


def write_hosts(config, hosts, out, *, turbines: int | None = None, duration: float | None = None,
                pace: str = "max", timeout_s: float = 2.0, startup_timeout_s: float = 120.0,
                domain_id: int = 0, assign: dict[str, str] | None = None, python: str = "python3",
                twin_factory: str = "") -> dict:
    """Write DIR/<host>/ for each host (see the module docstring); returns the manifest.
    twin_factory: the planner (as for `windtwin up`; the nodes then only load its plans)."""
    from windtwin import bounds
    from windtwin.aero.compiled import kernel_choice
    from windtwin_ros.bringup import node_arguments, node_settings, plan_turbines, turbine_plan
    from windtwin_ros.control import pacer_role
    from windtwin_ros.lockstep import parse_pace

    names = _host_names(hosts)
    parse_pace(pace)
    bounds.check("timeout_s", timeout_s, "--timeout")
    bounds.check("domain_id", domain_id, "--domain-id")
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise InputError("--out", str(out), "a folder that is empty or does not exist yet")
    bring = plan_turbines(config, turbines=turbines, duration=duration, twin_factory=twin_factory)
    plans = [(cfg.namespace, turbine_plan(cfg, twin_factory)) for cfg in bring.turbines]
    kernel = kernel_choice()
    roles = plans[0][1].wiring_table().node_names
    fixed = _assignment(assign, roles, names)
    placed: dict[str, list[dict]] = {h: [] for h in names}
    free = [h for h in names if h not in fixed.values()] or names
    k = 0
    for index, (ns, plan) in enumerate(plans):
        pacer = pacer_role(plan.wiring_table())
        for role in plan.wiring_table().node_names:
            host = fixed.get(role) or free[k % len(free)]
            k += role not in fixed
            settings = node_settings(pace if role == pacer else "max", timeout_s, startup_timeout_s, False,
                                     "/clock" if index == 0 and role == pacer else "", "", False,
                                     pacer=role == pacer)
            settings["supervised"] = False  # no bring-up here: `windtwin summary` reads the diagnostics
            placed[host].append({"namespace": ns, "role": role, "settings": settings})
    manifest = {"domain_id": domain_id, "turbines": {ns: plan.digest() for ns, plan in plans},
                "hosts": {h: [f"{n['namespace']}/{n['role']}" for n in nodes] for h, nodes in placed.items()}}
    by_ns = dict(plans)
    for host, nodes in placed.items():
        folder = out / host
        folder.mkdir(parents=True)
        for ns in sorted({n["namespace"] for n in nodes}):
            by_ns[ns].save(folder / _plan_name(ns))
        (folder / "ros.env").write_text(f"ROS_DOMAIN_ID={domain_id}\nROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET\n"
                                        f"ROS_STATIC_PEERS={_peers(host, names)}\n"
                                        f"WINDTWIN_KERNEL={kernel}\n")
        commands = [node_arguments(n["namespace"], n["role"], dict(n["settings"], plan_file="@PLANS@/"
                                                                   + _plan_name(n["namespace"])))
                    for n in nodes]
        (folder / "nodes.sh").write_text(_script(host, commands, python))
        (folder / "nodes.sh").chmod(0o755)
        (folder / "compose.yaml").write_text(_compose(host, nodes, commands))
    (out / "hosts.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return manifest


def _plan_name(ns: str) -> str:
    return ns.strip("/").replace("/", "_") + ".plan"


def _script(host: str, commands: list[list[str]], python: str) -> str:
    lines = [
        "#!/bin/sh",
        f"# The twin's nodes on host {host} (written by `windtwin hosts`). Run it on that host:",
        "#   ./nodes.sh            (its nodes wait at their start barrier for the other hosts' nodes)",
        "# Exit status: the worst of its nodes' (0 done, 2 refused: another configuration,",
        "# 3 input rejected, 4 a node missing or stalled, 5 tampered with, 130 interrupted).",
        'HERE="$(cd "$(dirname "$0")" && pwd)"',
        "# ros.env is also a compose env_file (no quotes), and ROS_STATIC_PEERS holds ';': export each line",
        'while IFS= read -r line || [ -n "$line" ]; do [ -n "$line" ] && export "$line"; done < "$HERE/ros.env"',
        f'PYTHON="${{PYTHON:-{python}}}"',
        "pids=",
    ]
    for args in commands:
        quoted = " ".join(shlex.quote(a) for a in args).replace("@PLANS@", '"$HERE"')
        lines.append(f'"$PYTHON" -m {NODE_MODULE} {quoted} & pids="$pids $!"')
    teardown = 128 + int(TEARDOWN_SIGNAL)
    lines += [f"# {teardown} = 128 + {TEARDOWN_SIGNAL.name}: the node's run was over and its teardown hung "
              "(windtwin_ros.node.exit_after)",
              "worst=0", f"for pid in $pids; do wait $pid; code=$?; [ $code -eq {teardown} ] && code=0; "
              "[ $code -gt $worst ] && worst=$code; done",
              "exit $worst", ""]
    return "\n".join(lines)


def _compose(host: str, nodes: list[dict], commands: list[list[str]]) -> str:
    lines = [f"# The twin's nodes on host {host} (written by `windtwin hosts`), with the windtwin image",
             "# (docker/compose.yaml builds it): docker compose -f compose.yaml up",
             "name: windtwin", "services:"]
    for node, args in zip(nodes, commands):
        service = f"{node['namespace'].strip('/').replace('/', '_')}_{node['role']}"
        command = ["ros2", "run", "windtwin_ros", "windtwin_node", *[a.replace("@PLANS@", "/plans") for a in args]]
        lines += [f"  {service}:", f"    image: {IMAGE}", "    network_mode: host", "    init: true",
                  "    stop_signal: SIGINT", "    env_file: [ros.env]", "    volumes: [\"./:/plans:ro\"]",
                  "    command: " + json.dumps(command)]
    return "\n".join(lines) + "\n"


# -- summary ---------------------------------------------------------------------------------
def summary(namespaces: list[str], *, domain_id: int | None = None, wait_s: float = 600.0, echo=print):
    """Listen to the turbines' diagnostics until every node has finished or failed (or `wait_s`
    passed), then print the run's summary; returns the `bringup.Summary`."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from windtwin.bag.cdr import decode
    from windtwin.cosim.diagnostics import read_statuses
    from windtwin.cosim.wiring import DIAGNOSTIC_ARRAY, DIAGNOSTICS_TOPIC, TWIN_WIRING, absolute
    from windtwin_ros.bringup import Summary, participant_environment, ros_env
    from windtwin_ros.node import make_executor
    from windtwin_ros.qos import message_class, twin_qos

    expected = {absolute(ns, role) for ns in namespaces for role in TWIN_WIRING.node_names}
    statuses: dict[str, dict] = {}

    def on_diag(payload: bytes) -> None:
        for entry in read_statuses(decode(DIAGNOSTIC_ARRAY, payload)):
            statuses[entry["name"].removesuffix("_drive")] = entry

    context = rclpy.Context()
    with participant_environment(ros_env(domain_id)):
        rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("windtwin_summary", context=context)
    for ns in namespaces:
        node.create_subscription(message_class(DIAGNOSTIC_ARRAY), absolute(ns, DIAGNOSTICS_TOPIC), on_diag,
                                 twin_qos(), raw=True)
    executor = make_executor(context)
    executor.add_node(node)
    deadline = time.monotonic() + wait_s
    try:
        while time.monotonic() < deadline and not all(_ended(statuses.get(name)) for name in expected):
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    result = _summary_of(namespaces, statuses, expected, Summary)
    if echo:
        echo(result.format())
    return result


def _ended(entry: dict | None) -> bool:
    return entry is not None and (entry["message"] == "finished" or entry["level"] >= 2)


def _summary_of(namespaces, statuses, expected, Summary):
    """A bring-up Summary from the nodes' last diagnostics (the pacers' steps and step rate)."""
    from windtwin.cosim.diagnostics import ERROR, STALE

    seen = [statuses[n] for n in sorted(expected) if n in statuses]
    pacers = [s for s in seen if "n_steps" in s["values"] and s["name"].endswith("/wind")]
    first = pacers[0]["values"] if pacers else (seen[0]["values"] if seen else {})
    n_steps = int(first.get("n_steps", 0))
    steps = min((int(s["values"].get("step", 0)) for s in pacers), default=0)
    rate = min((float(s["values"].get("step_rate_hz", 0.0)) for s in pacers), default=0.0)
    step_ns = 0
    if steps and "last_stamp_ns" in first:
        step_ns = int(first["last_stamp_ns"]) // max(int(first.get("step", 1)), 1)
    result = Summary("hosts", list(namespaces), step_ns or 10_000_000, n_steps, steps=steps,
                     wall_s=steps / rate if rate > 0 else 0.0)
    for s in seen:
        result.statuses[s["name"]] = s
        for key, value in s["values"].items():
            if key.startswith("energy_residual_j/"):
                result.residuals[f"{s['name'].rsplit('/', 1)[0]}/{key.split('/', 1)[1]}"] = float(value)
        if s["level"] >= 2:
            result.problems.append(f"{s['name']}: {s['message']}")
    result.problems += [f"{name}: no diagnostics received" for name in sorted(expected - set(statuses))]
    codes = [2 if s["message"].startswith("refused") else 5 if s["message"].startswith("tampered")
             else 4 if s["level"] == STALE else 3 if s["level"] == ERROR else 0 for s in seen]
    if len(seen) < len(expected):
        codes.append(4)
    result.exit_code = next((c for c in (5, 2, 3, 4) if c in codes), 0)
    return result
