"""docker/: what can be checked without a Docker engine.

The compose file parses, every service runs a command that exists (a console script of
windtwin_ros's setup.py through `ros2 run`, or a `windtwin` sub-command whose arguments the
real CLI parser accepts), discovery is SUBNET inside the compose network and LOCALHOST in the
image by default; the Dockerfile builds on the official ROS Jazzy image and copies only files
that exist and that .dockerignore does not exclude; the entry point is a valid shell script.
"""

from __future__ import annotations

import ast
import fnmatch
import os
import shlex
import subprocess
from pathlib import Path

import pytest
import yaml

from windtwin.cli import build_parser

REPO = Path(__file__).resolve().parents[1]
DOCKER = REPO / "docker"
NODES = ("wind", "aero", "rotor", "drivetrain", "tower", "controller")


def _compose() -> dict:
    return yaml.safe_load((DOCKER / "compose.yaml").read_text())


def _console_scripts() -> set[str]:
    """Console script names of windtwin_ros, read from setup.py's entry_points literal."""
    tree = ast.parse((REPO / "ros_ws/src/windtwin_ros/setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "entry_points":
            entry_points = ast.literal_eval(node.value)
            return {spec.split("=")[0].strip() for spec in entry_points.get("console_scripts", [])}
    return set()


def _dockerfile_instructions() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) with continuation lines joined and comments dropped."""
    lines, current = [], ""
    for raw in (DOCKER / "Dockerfile").read_text().splitlines():
        if raw.strip().startswith("#") or not raw.strip():
            continue
        current += raw.rstrip()
        if current.endswith("\\"):
            current = current[:-1] + " "
            continue
        lines.append(current.strip())
        current = ""
    return [(line.split(None, 1)[0].upper(), line.split(None, 1)[1]) for line in lines]


def test_compose_has_one_service_per_node_and_a_recorder_on_one_network():
    services = _compose()["services"]
    for name in (*NODES, "recorder"):
        assert name in services, name
        assert services[name]["networks"] == ["twin"]
    hostnames = [services[n]["hostname"] for n in (*NODES, "recorder")]
    assert len(set(hostnames)) == len(hostnames)  # each a host of its own
    assert _compose()["networks"]["twin"]["driver"] == "bridge"


def test_discovery_is_subnet_in_compose_with_a_domain_id():
    for name, service in _compose()["services"].items():
        env = service["environment"]
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET", name
        assert str(env["ROS_DOMAIN_ID"]).startswith("${ROS_DOMAIN_ID:-"), name


def test_node_services_run_the_ros_packages_console_scripts():
    scripts = _console_scripts()
    from windtwin_ros.params import NODE_DEFAULTS

    for name in NODES:
        command = _compose()["services"][name]["command"]
        assert command[:3] == ["ros2", "run", "windtwin_ros"], name
        assert command[3] in scripts, f"{command[3]} is not a console script of setup.py"
        assert command[3] == f"windtwin_{name}"
        ros_args = command[command.index("--ros-args") + 1:]
        assert ["-r", f"__node:={name}"] == ros_args[0:2]
        assert ["-r", "__ns:=/wt1"] == ros_args[2:4]
        for flag, value in zip(ros_args[::2], ros_args[1::2]):
            assert flag in ("-r", "-p"), (name, flag)
            if flag == "-p":
                assert value.split(":=")[0] in NODE_DEFAULTS, (name, value)
    clock_publishers = [n for n in NODES if "clock_topic:=/clock" in _compose()["services"][n]["command"]]
    assert clock_publishers == ["wind"]  # exactly one node publishes /clock


@pytest.mark.parametrize("service", ["recorder", "foxglove", "tools"])
def test_windtwin_commands_parse_with_the_real_cli(service):
    command = _compose()["services"][service]["command"]
    assert command[0] == "windtwin"
    args = build_parser().parse_args(command[1:])  # SystemExit (test error) if not accepted
    assert callable(args.func)


def test_recorder_records_every_contract_topic_into_the_mounted_bags_folder():
    from windtwin_ros.topics import TWIN_TOPICS, resolve

    recorder = _compose()["services"]["recorder"]
    command = recorder["command"]
    assert {resolve("/wt1", rel) for rel, _ in TWIN_TOPICS} <= set(command)
    output = command[command.index("--output") + 1]
    assert any(v.endswith(":" + str(Path(output).parent)) for v in recorder["volumes"])


def test_foxglove_port_is_published_on_loopback_only():
    ports = _compose()["services"]["foxglove"]["ports"]
    assert ports and all(p.startswith("127.0.0.1:") for p in ports)


def test_dockerfile_builds_on_the_official_ros_jazzy_image():
    instructions = _dockerfile_instructions()
    froms = [args for op, args in instructions if op == "FROM"]
    # Docker Hub library/ros: jazzy-ros-base (= jazzy-ros-base-noble), docker-library/official-images.
    assert froms == ["ros:jazzy-ros-base"]
    env = " ".join(args for op, args in instructions if op == "ENV")
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" in env
    run = " ".join(args for op, args in instructions if op == "RUN")
    assert "colcon build" in run and "--system-site-packages" in run


def _ignored(path: str, patterns: list[str]) -> bool:
    return any(fnmatch.fnmatch(path, p) or fnmatch.fnmatch(path, p.removeprefix("**/"))
               or path.startswith(p.rstrip("/") + "/") for p in patterns)


def test_dockerfile_copies_only_existing_files_not_excluded_by_dockerignore():
    context = (DOCKER / _compose()["services"]["wind"]["build"]["context"]).resolve()
    assert context == REPO
    patterns = [line.strip() for line in (REPO / ".dockerignore").read_text().splitlines()
                if line.strip() and not line.startswith("#")]
    assert ".venv" in patterns and ".git" in patterns
    copies = [shlex.split(args) for op, args in _dockerfile_instructions() if op == "COPY"]
    assert copies
    for words in copies:
        sources = [w for w in words[:-1] if not w.startswith("--")]
        for source in sources:
            assert (context / source).exists(), source
            assert not _ignored(source, patterns), source
    dockerfile = (DOCKER / "Dockerfile").read_text()
    assert "docker/entrypoint.sh" in dockerfile


def test_entrypoint_is_an_executable_valid_shell_script():
    entry = DOCKER / "entrypoint.sh"
    assert os.access(entry, os.X_OK)
    assert entry.read_text().startswith("#!/bin/bash")
    subprocess.run(["bash", "-n", str(entry)], check=True)
    assert 'exec "$@"' in entry.read_text()


def test_image_default_command_is_a_valid_windtwin_command():
    cmd = [args for op, args in _dockerfile_instructions() if op == "CMD"][-1]
    words = yaml.safe_load(cmd)  # exec form: a JSON list
    assert words[0] == "windtwin"
    build_parser().parse_args(words[1:])


def test_the_image_runs_modules_that_exist_and_warms_the_kernels():
    """Every windtwin module the Dockerfile runs (`python -m windtwin...`) exists in this tree
    (venv and colcon come from the image), and the image fills numba's cache and the plan
    cache at build time, as the Makefile's install step does."""
    import importlib.util

    modules = []
    for instruction, arguments in _dockerfile_instructions():
        words = arguments.split()
        if instruction == "RUN":
            modules += [words[i + 1].strip('"') for i, w in enumerate(words[:-1]) if w == "-m"]
    assert "windtwin.cosim.warm_kernel" in modules
    ours = [m for m in modules if m.split(".")[0] in ("windtwin", "windtwin_ros")]
    assert ours
    for module in ours:
        assert importlib.util.find_spec(module) is not None, module
