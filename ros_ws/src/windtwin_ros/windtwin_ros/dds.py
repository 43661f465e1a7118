"""Network exposure and discovery that match the discovery range: loopback only for a LOCALHOST twin.

`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` keeps discovery on this machine, but Fast DDS still
opens its UDP sockets on every interface (0.0.0.0), so a host on the network can send to them,
and rmw_fastrtps then sends its announcements to 127.0.0.1 for 32 participant indices only (its
UDP transport's maxInitialPeersRange): a farm of more than 32 DDS processes on one host (five
turbines of six node processes and the bring-up) never discovers itself completely (measured
here with 8 turbines, /work/shared/reference/ros2-on-pypi.md).

So for a LOCALHOST twin the bring-up hands every process a Fast DDS profile of its own and sets
`ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`, under which rmw_fastrtps leaves discovery to the
profile (rmw discovery_options.h: "use discovery settings configured directly with the
middleware"). The profile (Fast DDS 2.14 XML profiles: "Transport descriptors",
"interfaceWhiteList", "maxInitialPeersRange", "Initial peers", "metatrafficUnicastLocatorList")
has shared memory and UDPv4 on 127.0.0.1 as its only transports, listens for discovery on
127.0.0.1 unicast only (no multicast locator) and sends its announcements to 127.0.0.1 for as
many participant indices as the run has DDS processes plus `TOOL_PARTICIPANTS` for monitors and
recorders started beside it (`peers_range`). A participant of a LOCALHOST tool (range 32) is
found too: the twin's participants announce themselves to it. The file is written once per
range into windtwin's cache folder and named by FASTRTPS_DEFAULT_PROFILES_FILE, the variable
rmw_fastrtps reads; a user's own profile (that variable already set) is left alone.

Measured on this 2-core machine (40 bare rclpy processes, each waiting to see all 40): LOCALHOST
8 never complete; this profile 40 of 40 after at most 5.1-8.5 s; Fast DDS's discovery server
(`fast-discovery-server` of the wheels) 40 of 40 after at most 14.7 s, and a client there sees
only the endpoints of its own topics, which the bring-up's look at the domain needs in full.
With shared memory among the transports, one of two such runs of 40 processes never completed
and its processes hung at exit (a Fast DDS writer lock, seen in a bring-up of 8 turbines too, and
"open_and_lock_file failed" errors of the SHM ports); UDP on loopback alone completed both in
54-65 s. So the profile keeps shared memory for up to `SHM_PARTICIPANTS` processes (a turbine
farm of five, as rmw_fastrtps's own LOCALHOST setup has it) and is UDP on loopback only above.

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
RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
# rmw_fastrtps's own LOCALHOST range, the least a profile of ours announces to
MIN_PEERS_RANGE = 32
# monitors, recorders, `ros2` tools and test clients beside the twin's own processes
TOOL_PARTICIPANTS = 16
# the RTPS port mapping gives participant i of domain d the unicast port 7400 + 250 d + 10 + 2 i
# (OMG DDSI-RTPS 2.5, 9.6.1.1): indices above 119 would fall into the next domain's ports
MAX_PEERS_RANGE = 120
SHM_PARTICIPANTS = 32
# Seconds between a participant's announcements (Fast DDS default 3): a participant already
# running answers a newcomer only at its next announcement (seen here: a /clock publisher found
# after 0.01-3.0 s, LOCALHOST alike), and the bring-up looks at the domain for 1.5 s before its
# nodes start (bringup.DISCOVERY_WAIT_S). 1 s keeps that look complete; it costs each
# participant one datagram per peer index a second.
ANNOUNCE_S = 1
# Period of a reliable writer's heartbeats (Fast DDS default 3 s, WriterTimes): a reader
# acknowledges what it holds only when a heartbeat asks, so a node's flush at the end of its run
# (publisher.wait_for_all_acked) waited up to the default's 3 s, bounded at 2 s per publisher:
# 0.8-2.4 s per node, about 3 s of every `windtwin up` after the last step. At 0.1 s the acks
# come within about 0.1 s; the cost is one heartbeat per writer and reader every 0.1 s.
HEARTBEAT_NS = 100_000_000


def peers_range(participants: int) -> int:
    """Participant indices a profile announces to for a run of `participants` DDS processes."""
    wanted = max(MIN_PEERS_RANGE, int(participants) + TOOL_PARTICIPANTS)
    if wanted > MAX_PEERS_RANGE:
        from windtwin.errors import InputError

        raise InputError("DDS participants", participants,
                         f"at most {MAX_PEERS_RANGE - TOOL_PARTICIPANTS} processes on one domain and host "
                         "(the RTPS port mapping has 120 participant indices per domain); use --layout single "
                         "or fewer turbines")
    return wanted


def loopback_profile_text(peers: int, shared_memory: bool = True) -> str:
    """The Fast DDS profile of a LOCALHOST twin announcing to `peers` participant indices."""
    shm = "        <transport_id>windtwin_shm</transport_id>\n" if shared_memory else ""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- windtwin: Fast DDS on loopback and shared memory only, unicast discovery of {peers} participants -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>windtwin_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>{peers}</maxInitialPeersRange>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>windtwin_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="windtwin_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
{shm}        <transport_id>windtwin_loopback_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>{ANNOUNCE_S}</sec></leaseAnnouncement>
        </discovery_config>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="windtwin_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>{HEARTBEAT_NS}</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""


def loopback_profile(participants: int = 1) -> Path:
    """The loopback-only profile file for a run of `participants` DDS processes (written into
    the cache folder if not there yet)."""
    from windtwin.cosim.plan import cache_dir

    peers = peers_range(participants)
    shared_memory = participants <= SHM_PARTICIPANTS
    text = loopback_profile_text(peers, shared_memory)
    path = cache_dir() / f"fastdds_loopback_{peers}{'' if shared_memory else '_udp'}.xml"
    if not path.is_file() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + f".{os.getpid()}")
        tmp.write_text(text)
        tmp.replace(path)
    return path


def restrict_to_loopback(env: dict, participants: int = 1) -> dict:
    """env with the loopback profile (sized for `participants` DDS processes) when discovery is
    LOCALHOST, no static peers on other hosts are listed (ROS_STATIC_PEERS) and no profile of the
    user's is chosen; the range becomes SYSTEM_DEFAULT so that rmw_fastrtps applies the profile."""
    local = env.get(RANGE_VARIABLE, "").upper() == "LOCALHOST"
    if local and not env.get("ROS_STATIC_PEERS") and PROFILE_VARIABLE not in env:
        env[PROFILE_VARIABLE] = str(loopback_profile(participants))
        env[RANGE_VARIABLE] = "SYSTEM_DEFAULT"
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
