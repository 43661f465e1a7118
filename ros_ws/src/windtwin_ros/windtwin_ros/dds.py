"""Network exposure that matches the discovery range: loopback only for a LOCALHOST twin.

`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` keeps discovery on this machine, but Fast DDS still
opens its UDP sockets on every interface (0.0.0.0), so a host on the network can send to them.
With a LOCALHOST range the bring-up hands every process a Fast DDS profile whose only
transports are shared memory and UDPv4 on 127.0.0.1 (the participant's default profile,
`useBuiltinTransports` false, interface allow-list 127.0.0.1; Fast DDS 2.14 XML profiles,
"Transport descriptors" and "interfaceWhiteList"). The file is written once into windtwin's
cache folder (its content never changes) and named by FASTRTPS_DEFAULT_PROFILES_FILE, the
variable rmw_fastrtps reads; a user's own profile (that variable already set) is left alone.

A DDS client that is not ROS (Eclipse Cyclone DDS, PyPI `cyclonedds`) sees such a twin only
over loopback unicast: `cyclonedds_loopback_config()` is its CYCLONEDDS_URI (the loopback
interface, no multicast, the peer 127.0.0.1, participant indices up to 32 like rmw_fastrtps's
LOCALHOST range; measured with cyclonedds 11.0.1, /work/shared/reference/ros2-on-pypi.md).
docs/monitoring.md says how to use it.
"""

from __future__ import annotations

import os
from pathlib import Path

PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"

LOOPBACK_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<!-- windtwin: Fast DDS transports on loopback and shared memory only (LOCALHOST discovery) -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>windtwin_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>windtwin_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="windtwin_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>windtwin_shm</transport_id>
        <transport_id>windtwin_loopback_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""


def loopback_profile() -> Path:
    """The loopback-only profile file (written into the cache folder if not there yet)."""
    from windtwin.cosim.plan import cache_dir

    path = cache_dir() / "fastdds_loopback.xml"
    if not path.is_file() or path.read_text() != LOOPBACK_PROFILE:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + f".{os.getpid()}")
        tmp.write_text(LOOPBACK_PROFILE)
        tmp.replace(path)
    return path


def restrict_to_loopback(env: dict) -> dict:
    """env with the loopback profile when discovery is LOCALHOST, no static peers on other hosts
    are listed (ROS_STATIC_PEERS) and no profile of the user's is chosen."""
    local = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").upper() == "LOCALHOST"
    if local and not env.get("ROS_STATIC_PEERS") and PROFILE_VARIABLE not in env:
        env[PROFILE_VARIABLE] = str(loopback_profile())
    return env


def cyclonedds_loopback_config(max_participant_index: int = 32) -> str:
    """CYCLONEDDS_URI text for a Cyclone DDS client of a LOCALHOST twin: interface `lo`, no
    multicast, unicast discovery of 127.0.0.1 for participant indices 0..max_participant_index
    (above the number of DDS processes on the machine: the twin's nodes, bring-up, recorder,
    monitors, the client itself). At most 120: the RTPS port mapping gives participant i of
    domain d the unicast port 7400 + 250 d + 10 + 2 i (OMG DDSI-RTPS 2.5, 9.6.1.1), inside its
    domain's 250 ports."""
    if isinstance(max_participant_index, bool) or not isinstance(max_participant_index, int) \
            or not 1 <= max_participant_index <= 120:
        from windtwin.errors import InputError

        raise InputError("max_participant_index", max_participant_index, "an integer from 1 to 120")
    return ('<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface name="lo"/></Interfaces>'
            "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
            f"<MaxAutoParticipantIndex>{max_participant_index}</MaxAutoParticipantIndex>"
            '<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>')
