"""`windtwin replay` (play mode) on a live graph: the core Player's schedule, raw publishers.

The bag's own /clock carries stamps 7 s ahead of its log times, so a /clock that follows the
log time (`--clock`) can be told from the bag's. Runs on its own ROS_DOMAIN_ID.
"""

from __future__ import annotations

import os
import threading
import time

import pytest

pytest.importorskip("rclpy")

from windtwin.bag import BagWriter, cdr, open_bag, read_messages  # noqa: E402
from windtwin.bag import playback  # noqa: E402

pytestmark = pytest.mark.ros

INFLOW = "/wt1/wind/inflow"
T0 = 1_000_000_000
DT = 100_000_000
CLOCK_LEAD = 7_000_000_000


from ros_helpers import domain  # noqa: E402


@pytest.fixture()
def bag_path(tmp_path):
    path = tmp_path / "source.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        bag.add_topic(INFLOW, "geometry_msgs/msg/Vector3Stamped")
        for k in range(11):
            t = T0 + k * DT
            bag.write_message("/clock", {"clock": cdr.stamp(t + CLOCK_LEAD)}, t)
            bag.write_message(INFLOW, {"header": {"stamp": cdr.stamp(t)}, "vector": {"x": float(k)}}, t)
    return path


def test_play_publishes_the_player_schedule_with_a_clock_at_its_own_rate(bag_path, tmp_path, monkeypatch):
    from windtwin_ros.recorder import record
    from windtwin_ros.replay import play

    passes = []
    core_play = playback.Player.play

    def spy(self, *args, **kwargs):
        report = core_play(self, *args, **kwargs)
        passes.append((list(self.topics), report.published))
        return report

    monkeypatch.setattr(playback.Player, "play", spy)
    dom = domain()
    copy = tmp_path / "copy.mcap"
    done = threading.Event()
    counts = {}
    thread = threading.Thread(target=lambda: counts.update(
        record([INFLOW, "/clock"], str(copy), domain_id=dom, stop=done.is_set)))
    thread.start()
    try:
        time.sleep(1.0)
        n = play(str(bag_path), rate=5.0, start_offset=0.3, clock_hz=25.0, domain_id=dom,
                 wait_for_subscribers_s=5.0)
        time.sleep(0.5)
    finally:
        done.set()
        thread.join(10)
    played = range(3, 11)  # log time >= bag start + 0.3 s
    assert passes == [([INFLOW], len(played))] and n == len(played)  # the core Player did the playing
    source = [m.payload for m in read_messages(bag_path, [INFLOW])]
    assert [m.payload for m in read_messages(copy, [INFLOW])] == [source[k] for k in played]
    clocks = [cdr.decode("rosgraph_msgs/msg/Clock", m.payload)["clock"] for m in read_messages(copy, ["/clock"])]
    stamps = [c["sec"] * 1_000_000_000 + c["nanosec"] for c in clocks]
    # 0.7 s of bag at rate 5 take 0.14 s: ticks every 1/25 s, each 5 x 0.04 s = 0.2 s of bag time apart,
    # from the playback start; the bag's own /clock (7 s ahead) is not played
    assert len(stamps) in (4, 5) and stamps == [T0 + 300_000_000 + j * 200_000_000 for j in range(len(stamps))]


def test_replay_waits_for_subscribers_and_its_delay(bag_path, tmp_path):
    """`windtwin replay --wait-for-subscribers 1 --delay 2` started before its recorder: the
    recorder still gets every message, the first at least the delay after it matched."""
    import subprocess
    import sys

    from windtwin_ros.bringup import ros_env
    from windtwin_ros.recorder import record

    dom = domain()
    player = subprocess.Popen([sys.executable, "-m", "windtwin", "replay", str(bag_path), "--topics", INFLOW,
                               "--wait-for-subscribers", "1", "--delay", "2", "--domain-id", str(dom)],
                              env=ros_env(dom), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    copy = tmp_path / "copy.mcap"
    try:
        time.sleep(3.0)
        assert player.poll() is None  # waiting for its subscriber
        started = time.time_ns()
        counts = record([INFLOW], str(copy), domain_id=dom, stop=lambda: player.poll() is not None)
        out, _ = player.communicate(timeout=30)
    finally:
        if player.poll() is None:
            player.kill()
    assert player.returncode == 0, out
    assert counts == {INFLOW: 11}
    received = [m for m in read_messages(copy, [INFLOW])]
    assert [m.payload for m in received] == [m.payload for m in read_messages(bag_path, [INFLOW])]
    with open_bag(copy) as recorded:
        first_received = next(iter(recorded.messages([INFLOW], with_publish_time=True)))[1]
    assert first_received - started >= 2.0e9  # the delay counts from the match (the recorder starts in < 1 s)


def test_play_refuses_bad_rate_and_unknown_topics(bag_path):
    from windtwin.errors import InputError
    from windtwin_ros.replay import play

    with pytest.raises(InputError, match="rate"):
        play(str(bag_path), rate=0.0, domain_id=domain())
    with pytest.raises(InputError, match="/wt9/nothing"):
        play(str(bag_path), topics=["/wt9/nothing"], domain_id=domain())
