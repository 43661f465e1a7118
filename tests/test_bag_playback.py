"""Replay timing (the one playback engine, also that of `windtwin replay`), QoS read-back and
the offline bag commands."""

from __future__ import annotations

import json

import pytest

from windtwin.bag import BagWriter, QosProfile, cdr, commands
from windtwin.bag.playback import POLL_S, Player, recorded_qos
from windtwin.errors import InputError


@pytest.fixture()
def bag_path(tmp_path):
    path = tmp_path / "run.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock",
                      qos=[QosProfile(reliability="best_effort", depth=1)] * 2)
        bag.add_topic("/wt1/wind/inflow", "geometry_msgs/msg/Vector3Stamped",
                      qos=[QosProfile(), QosProfile(durability="transient_local")])
        for k in range(11):
            t_ns = 1_000_000_000 + k * 100_000_000
            bag.write_message("/clock", {"clock": cdr.stamp(t_ns)}, t_ns)
            bag.write_message("/wt1/wind/inflow", {"vector": {"x": float(k)}}, t_ns)
    return path


class FakeClock:
    def __init__(self):
        self.now = 50.0
        self.sleeps = []

    def clock(self):
        return self.now

    def sleep(self, seconds):
        self.sleeps.append(seconds)
        self.now += seconds


def test_player_follows_log_time_scaled_by_rate(bag_path):
    fake = FakeClock()
    sent = []
    player = Player(bag_path, topics=["/clock"], rate=2.0, start_offset_s=0.25)
    report = player.play(lambda topic, type_name, payload, t: sent.append((fake.now, t)),
                         clock=fake.clock, sleep=fake.sleep)
    # messages from 1.3 s (first at or after start + 0.25 s) to 2.0 s, at half the log spacing
    assert [t for _, t in sent] == [1_000_000_000 + k * 100_000_000 for k in range(3, 11)]
    assert [round(now - 50.0, 9) for now, _ in sent] == [
        round((k - 3) * 0.05 + 0.025, 9) for k in range(3, 11)]
    assert report.published == 8 and report.worst_lateness_s == 0.0
    with pytest.raises(InputError, match="rate"):
        Player(bag_path, rate=0)
    with pytest.raises(InputError, match="/nope"):
        Player(bag_path, topics=["/nope"])


def test_player_loops_until_stopped(bag_path):
    fake = FakeClock()
    sent = []
    player = Player(bag_path, topics=["/wt1/wind/inflow"], loop=True)
    report = player.play(lambda topic, type_name, payload, t: sent.append((fake.now, t)),
                         clock=fake.clock, sleep=fake.sleep, should_stop=lambda: len(sent) >= 15)
    log = [1_000_000_000 + k * 100_000_000 for k in range(11)]
    assert [t for _, t in sent] == log + log[:4]  # the second pass starts over at the bag start
    assert round(sent[11][0] - sent[10][0], 9) == 0.0 and round(sent[12][0] - sent[11][0], 9) == 0.1
    assert report.published == 15 and report.stopped


def test_player_waits_its_delay_before_each_pass(bag_path):
    fake = FakeClock()
    sent = []
    player = Player(bag_path, topics=["/clock"], loop=True)
    player.play(lambda *m: sent.append(fake.now), clock=fake.clock, sleep=fake.sleep, delay_s=0.5,
                should_stop=lambda: len(sent) >= 12)
    assert round(sent[0] - 50.0, 9) == 0.5  # the first message after the delay
    assert round(sent[11] - sent[10], 9) == 0.5  # and the next pass after another one (ros2 bag play --delay)
    with pytest.raises(InputError, match="delay"):
        player.play(lambda *m: None, delay_s=-1.0)


@pytest.mark.parametrize("rate,hz", [(1.0, 40.0), (2.0, 25.0), (0.5, 100.0)])
def test_player_clock_ticks_at_its_own_rate_with_the_playback_time(bag_path, rate, hz):
    fake = FakeClock()
    ticks, sent = [], []
    player = Player(bag_path, topics=["/wt1/wind/inflow"], rate=rate)
    player.play(lambda *m: sent.append(fake.now), clock=fake.clock, sleep=fake.sleep, clock_hz=hz,
                on_clock=lambda t: ticks.append((fake.now, t)))
    # one tick per 1/hz wall seconds from the start to the last message (1 s of bag time / rate)
    wall = 1.0 / rate
    assert len(ticks) == int(round(wall * hz)) + 1
    for j, (now, t) in enumerate(ticks):
        assert now - 50.0 == pytest.approx(j / hz, abs=1e-9)
        assert t == 1_000_000_000 + round(j / hz * rate * 1e9)  # the bag time of that moment
    assert len(sent) == 11


def test_player_stops_while_waiting_for_a_distant_message(bag_path):
    fake = FakeClock()
    sent = []
    player = Player(bag_path, topics=["/clock"], rate=0.001)  # 100 s between two messages
    report = player.play(lambda *m: sent.append(m), clock=fake.clock, sleep=fake.sleep,
                         should_stop=lambda: fake.now > 50.2)
    assert len(sent) == 1 and report.stopped and report.published == 1
    assert max(fake.sleeps) <= POLL_S and fake.now < 50.2 + POLL_S + 1e-9


def test_start_offset_counts_from_the_bag_start_not_the_topic_start(tmp_path):
    """As `ros2 bag play --start-offset`: a topic that starts later waits for its time."""
    path = tmp_path / "late.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        bag.add_topic("/late", "geometry_msgs/msg/Vector3Stamped")
        bag.write_message("/clock", {"clock": cdr.stamp(1_000_000_000)}, 1_000_000_000)
        bag.write_message("/late", {"vector": {"x": 1.0}}, 1_500_000_000)
    fake = FakeClock()
    sent = []
    player = Player(path, topics=["/late"], start_offset_s=0.25)
    player.play(lambda topic, type_name, payload, t: sent.append((topic, round(fake.now - 50.0, 9))),
                clock=fake.clock, sleep=fake.sleep)
    assert sent == [("/late", 0.25)]
    assert Player(path, exclude=["/clock"]).topics == ["/late"]
    with pytest.raises(InputError, match="start_offset"):
        Player(path, start_offset_s=-1.0)


def test_recorded_qos_follows_rosbag2_rule(bag_path):
    qos = recorded_qos(bag_path)
    assert qos["/clock"].reliability == "best_effort" and qos["/clock"].depth == 10
    # publishers with different durability: rosbag2 falls back to its default offer
    assert qos["/wt1/wind/inflow"] == QosProfile()


def test_offline_commands(bag_path, tmp_path, capsys):
    import argparse
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    commands.register(sub)
    args = parser.parse_args(["bag-info", str(bag_path), "--json"])
    capsys.readouterr()
    assert args.func(args) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["message_count"] == 22 and info["profile"] == "ros2"
    args = parser.parse_args(["bag-digest", str(bag_path), "--topics", "/clock"])
    assert args.func(args) == 0
    assert len(capsys.readouterr().out.strip()) == 64
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bag_path.read_bytes()[:-100])
    args = parser.parse_args(["bag-repair", str(cut), str(tmp_path / "fixed.mcap")])
    assert args.func(args) == 0
    assert "recovered 22 messages" in capsys.readouterr().out
    args = parser.parse_args(["bag-info", str(cut)])
    with pytest.raises(InputError, match="bag-repair"):
        args.func(args)
