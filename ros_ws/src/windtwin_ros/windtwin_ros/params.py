"""A run configuration as ROS parameters, and the `--params-file` YAML of each node.

ROS parameters are flat and typed (bool, int, float, str and lists of one of those), so the
nested run configuration (`windtwin.cosim.config`) becomes dotted names under `config.`
(`config.wind.speed`, `config.rate_hz`): `RunConfig.to_dict()` flattened, read back by
`unflatten` and `windtwin.cosim.config.load_config`. A value ROS cannot type (null, an empty
list, a list of mappings) is stored as its YAML text in a string parameter whose name ends in
`__yaml`.
The node's own settings (timeouts, pace, ...) sit next to it; `NODE_DEFAULTS` lists them.
"""

from __future__ import annotations

import signal
from pathlib import Path

import yaml

from windtwin.cosim.config import RunConfig
from windtwin.yamlio import loads_yaml

YAML_SUFFIX = "__yaml"
# A node process that ends by this signal had finished its run and hung in rclpy's teardown
# (`windtwin_ros.node.exit_after`); a shell reports it as 128 + the signal's number.
TEARDOWN_SIGNAL = signal.SIGALRM
PLAN_ON_STDIN = "<stdin>"  # plan_file value: the plan comes on the node's standard input
CONFIG_PREFIX = "config"

# The lockstep settings every twin node declares (name -> default).
NODE_DEFAULTS: dict[str, object] = {
    "role": "",  # which subsystem the node runs (wind, controller, aero, rotor, drivetrain, tower); default: its name
    "pace": "max",  # max, realtime or a factor of real time
    "timeout_s": 2.0,  # wall seconds without a step before the node reports a missing input and stops
    "startup_timeout_s": 60.0,  # wall seconds to wait for the graph (0: forever)
    "extra_subscribers": 0,  # subscribers besides the twin's own to wait for on each topic (a recorder)
    "wait_for_nodes": "",  # comma-separated node names (full or base) that must subscribe to every topic of this node first
    "start_paused": False,  # the pacer holds at stamp 0 until resumed or stepped (windtwin_ros.control)
    "supervised": False,  # a bring-up supervisor listens to the diagnostics (and the pacer's topic): wait for it
    "pacer": False,  # this node paces its turbine (the bring-up's supervisor follows its topic)
    "clock_topic": "",  # publish simulated time there at each step (one node of a bring-up: /clock); "" none
    "diagnostics_period_s": 1.0,  # simulated seconds between diagnostics messages
    "qos_depth": 1000,  # keep_last depth of every twin topic
    "twin_factory": "",  # module:function planning the run from the config (default windtwin.cosim.plan:make_plan)
    "plan_file": "",  # the plan the bring-up wrote (windtwin.cosim.plan); empty: plan from the config here
    "plan_digest": "",  # the plan's digest when the twin is handed over built (windtwin_ros.consensus)
}


def _ros_typed(value) -> bool:
    if isinstance(value, (bool, int, float, str)):
        return True
    if isinstance(value, list) and value:
        kinds = {bool if isinstance(v, bool) else type(v) for v in value}
        return len(kinds) == 1 and kinds <= {bool, int, float, str}
    return False


def flatten(config: dict, prefix: str = CONFIG_PREFIX) -> dict[str, object]:
    """Nested mapping -> {dotted name: ROS-typed value}."""
    flat: dict[str, object] = {}
    for key, value in config.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and value:
            flat.update(flatten(value, name))
        elif _ros_typed(value):
            flat[name] = list(value) if isinstance(value, list) else value
        else:
            flat[name + YAML_SUFFIX] = yaml.safe_dump(value, default_flow_style=True).removesuffix("...\n").strip()
    return flat


def unflatten(flat: dict[str, object], prefix: str = CONFIG_PREFIX) -> dict:
    """{dotted name: value} (only those under `prefix.`) -> nested mapping."""
    out: dict = {}
    lead = prefix + "." if prefix else ""
    for name, value in flat.items():
        if not name.startswith(lead):
            continue
        path = name[len(lead):].split(".")
        if path[-1].endswith(YAML_SUFFIX):
            path[-1] = path[-1][: -len(YAML_SUFFIX)]
            value = loads_yaml(value, name)  # a params file may come from anyone: bounded
        elif isinstance(value, tuple):
            value = list(value)
        node = out
        for part in path[:-1]:
            node = node.setdefault(part, {})
        node[path[-1]] = value
    return out


def node_parameters(config, role: str, **settings) -> dict[str, object]:
    """All parameters of one twin node: its settings (over NODE_DEFAULTS) and the config
    (a RunConfig, or a mapping the node lays over the defaults)."""
    unknown = set(settings) - set(NODE_DEFAULTS) - {"use_sim_time"}
    if unknown:
        raise KeyError(f"unknown node settings {sorted(unknown)}")
    params = dict(NODE_DEFAULTS)
    params.update(settings)
    params["role"] = role
    params.update(flatten(config.to_dict() if isinstance(config, RunConfig) else config))
    return params


def params_file_text(fully_qualified_name: str, params: dict[str, object]) -> str:
    """The `--params-file` YAML of one node: {'/ns/node': {'ros__parameters': {...}}}."""
    return yaml.safe_dump({fully_qualified_name: {"ros__parameters": params}}, sort_keys=False)


def write_params_file(path: str | Path, namespace: str, node: str, config, role: str | None = None,
                      **settings) -> Path:
    """Write the params file of node `node` in `namespace` for a run `config`; returns the path."""
    path = Path(path)
    fqn = f"{namespace.rstrip('/')}/{node}"
    if not fqn.startswith("/"):
        fqn = "/" + fqn
    path.write_text(params_file_text(fqn, node_parameters(config, role or node, **settings)))
    return path
