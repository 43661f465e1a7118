"""A non-ROS DDS client sees a LOCALHOST twin: an Eclipse Cyclone DDS participant (PyPI
`cyclonedds`) with `windtwin_ros.dds.cyclonedds_loopback_config()` as CYCLONEDDS_URI receives
`rt/wt1/drivetrain/state` (type `sensor_msgs::msg::dds_::JointState_`) from the fake twin of
test_monitor_live, which publishes through Fast DDS restricted to loopback as the real twin's
nodes are (windtwin_ros.dds). Without the configuration the same client receives nothing.
Skipped where the cyclonedds wheel is not installed. (No `from __future__ import annotations`
here: cyclonedds reads the IDL field types from the class annotations.)"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
pytest.importorskip("cyclonedds")
pytest.importorskip("rclpy")

from dataclasses import dataclass  # noqa: E402

import cyclonedds.idl.types as types  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


# ROS 2's .msg -> DDS mapping: module pkg::msg::dds_, type name with a trailing underscore
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32
    nanosec: types.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: types.sequence[str]
    position: types.sequence[types.float64]
    velocity: types.sequence[types.float64]
    effort: types.sequence[types.float64]


def cyclone_reader(domain: int, seconds: float) -> None:
    """Take one sample of rt/wt1/drivetrain/state with Cyclone DDS and print it as JSON (or
    null after `seconds`); run in a subprocess with CYCLONEDDS_URI set (or not)."""
    import time

    from cyclonedds.domain import DomainParticipant
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    participant = DomainParticipant(domain)
    reader = DataReader(participant, Topic(participant, "rt/wt1/drivetrain/state", JointState))
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for sample in reader.take(N=1):
            print(json.dumps({"name": list(sample.name), "velocity": list(sample.velocity),
                              "frame_id": sample.header.frame_id}), flush=True)
            return
        time.sleep(0.05)
    print("null", flush=True)


def _env(domain: int, cyclone_config) -> dict:
    from windtwin_ros.dds import restrict_to_loopback

    env = dict(os.environ)
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    env.pop("CYCLONEDDS_URI", None)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "tests"), env.get("PYTHONPATH", "")])
    restrict_to_loopback(env)  # the profile the bring-up gives every node
    if cyclone_config is not None:
        env["CYCLONEDDS_URI"] = cyclone_config
    return env


def _read(domain: int, config, seconds: float):
    result = subprocess.run([sys.executable, "-c", f"import test_cyclonedds_client as t; t.cyclone_reader({domain}, {seconds})"],
                            env=_env(domain, config), capture_output=True, text=True, timeout=seconds + 30)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_cyclone_client_receives_a_localhost_twin_topic_with_the_loopback_config():
    from ros_helpers import domain as free_domain
    from windtwin_ros.dds import PROFILE_VARIABLE, cyclonedds_loopback_config

    domain = free_domain()
    env = _env(domain, None)
    assert PROFILE_VARIABLE in env  # the twin side is loopback-only, as in `windtwin up`
    twin = subprocess.Popen([sys.executable, "-c", "import test_monitor_live as t; t.fake_twin('/wt1', 60.0)"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert twin.stdout.readline().strip() == "publishing", twin.stderr.read()
        sample = _read(domain, cyclonedds_loopback_config(), 20.0)
        assert sample == {"name": ["rotor", "generator"], "velocity": [1.2, 116.0], "frame_id": "wt1/hub"}
        # the default configuration (multicast discovery) does not find it
        assert _read(domain, None, 6.0) is None
    finally:
        twin.terminate()
        try:
            twin.wait(timeout=5)
        except subprocess.TimeoutExpired:
            twin.kill()
            twin.wait()


def test_cyclone_config_bounds():
    from windtwin.errors import InputError
    from windtwin_ros.dds import cyclonedds_loopback_config

    text = cyclonedds_loopback_config(12)
    assert '<NetworkInterface name="lo"/>' in text and "<AllowMulticast>false</AllowMulticast>" in text
    assert '<Peer address="127.0.0.1"/>' in text and "<MaxAutoParticipantIndex>12<" in text
    with pytest.raises(InputError, match="max_participant_index"):
        cyclonedds_loopback_config(121)
