"""The lockstep bookkeeping, params files and QoS conversions of windtwin_ros (no ROS graph)."""

from __future__ import annotations

import random

import pytest
import yaml

pytest.importorskip("rclpy")

from windtwin.bag.cdr import encode  # noqa: E402
from windtwin.errors import InputError  # noqa: E402
from windtwin_ros.lockstep import Lockstep, header_stamp_ns, parse_pace  # noqa: E402
from windtwin_ros.params import flatten, node_parameters, params_file_text, unflatten  # noqa: E402

STEP = 10_000_000


def stamped(t_ns: int, value: float = 0.0) -> bytes:
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    return encode("geometry_msgs/msg/Vector3Stamped", {
        "header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": "wt1/hub"},
        "vector": {"x": value, "y": 0.0, "z": 0.0}})


class SumStepper:
    """Output at t_{k+1} = the sum of the inputs' x at t_k: shows which inputs a step used."""

    def __init__(self):
        self.seen = []

    def initial(self):
        return {"out": stamped(0, 0.0)}

    def step(self, k, payloads):
        from windtwin.bag.cdr import decode

        total = sum(decode("geometry_msgs/msg/Vector3Stamped", p)["vector"]["x"] for p in payloads.values())
        self.seen.append((k, total))
        return {"out": stamped((k + 1) * STEP, total)}

    def final(self, k, payloads):
        self.seen.append((k, None))


def test_header_stamp_matches_the_encoded_stamp():
    assert header_stamp_ns(stamped(3_250_000_000)) == 3_250_000_000
    with pytest.raises(ValueError):
        header_stamp_ns(b"\x07\x07" + bytes(20))


def test_steps_use_only_their_own_stamp_whatever_the_arrival_order():
    stepper = SumStepper()
    ls = Lockstep(stepper, ["a", "b"], STEP, n_steps=5)
    ls.start()
    messages = [(t, k) for k in range(6) for t in ("a", "b")]
    random.Random(4).shuffle(messages)
    for topic, k in messages:
        # a's value at step k is k, b's is 100 k: step k must see exactly k + 100 k
        ls.offer(topic, stamped(k * STEP, k if topic == "a" else 100.0 * k))
        while ls.ready():
            ls.advance()
    assert ls.done
    assert stepper.seen[:5] == [(k, 101.0 * k) for k in range(5)]
    assert stepper.seen[5] == (5, None)


def test_bad_stale_and_duplicate_payloads_are_refused():
    ls = Lockstep(SumStepper(), ["a"], STEP, n_steps=3)
    ls.start()
    ls.offer("a", stamped(0))
    ls.advance()
    ls.offer("a", stamped(STEP))
    ls.advance()
    ls.offer("a", stamped(STEP))  # stale now
    ls.offer("a", stamped(2 * STEP + 1))  # not a multiple of the step
    ls.offer("a", stamped(2 * STEP))
    ls.offer("a", stamped(2 * STEP))  # duplicate
    assert len(ls.rejected) == 3
    assert ls.ready() and ls.missing() == []


def test_missing_names_the_topics_without_the_current_stamp():
    ls = Lockstep(SumStepper(), ["a", "b", "c"], STEP, n_steps=3)
    ls.start()
    ls.offer("b", stamped(0))
    assert ls.missing() == ["a", "c"]


def test_pacing_due_times_follow_simulated_time():
    now = [100.0]
    ls = Lockstep(SumStepper(), ["a"], STEP, n_steps=3, pace=2.0, clock=lambda: now[0])
    ls.start()
    ls.offer("a", stamped(0))
    _, due = ls.advance()
    assert due == pytest.approx(100.0 + 0.01 / 2.0)


def test_pacing_starts_again_once_the_loop_has_closed():
    """Step 1's inputs late (a neighbour still starting): the due times count from their
    arrival, not from stamp 0, so the steps after it are not all late."""
    now = [100.0]
    ls = Lockstep(SumStepper(), ["a"], STEP, n_steps=5, pace=1.0, clock=lambda: now[0])
    ls.start()
    ls.offer("a", stamped(0))
    _, due = ls.advance()
    assert due == pytest.approx(100.01)
    now[0] = 101.2                                        # stamp 1 of the input comes 1.19 s late
    ls.offer("a", stamped(STEP))
    _, due = ls.advance()
    assert due == pytest.approx(101.21)
    now[0] = 101.205                                      # on time from there on: due every step
    ls.offer("a", stamped(2 * STEP))
    _, due = ls.advance()
    assert due == pytest.approx(101.22)


def test_parse_pace():
    assert parse_pace("max") == 0.0 and parse_pace("realtime") == 1.0 and parse_pace("2.5") == 2.5
    for bad in ("fast", "-1", "nan"):
        with pytest.raises(InputError):
            parse_pace(bad)


def test_config_round_trips_through_ros_parameters():
    config = {"turbine": "nrel5mw", "rate_hz": 100.0, "elements": 3, "wind": {"type": "ntm", "mean": 11.4},
              "outputs": {"bag": None, "plots": None}, "turbines": [{"namespace": "/wt2"}], "empty": []}
    flat = flatten(config)
    assert flat["config.wind.mean"] == 11.4
    assert flat["config.outputs.bag__yaml"] == "null"
    assert unflatten(flat) == config


def test_params_file_is_the_ros_params_file_layout():
    text = params_file_text("/wt1/aero", node_parameters({"rate_hz": 100.0}, "aero", pace="realtime"))
    data = yaml.safe_load(text)
    params = data["/wt1/aero"]["ros__parameters"]
    assert params["role"] == "aero" and params["pace"] == "realtime" and params["config.rate_hz"] == 100.0
    with pytest.raises(KeyError):
        node_parameters({}, "aero", speed=3)


def test_qos_round_trip_through_rosbag2_metadata():
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from windtwin.bag.playback import replay_profile
    from windtwin.bag.writer import QosProfile, qos_profiles_yaml
    from windtwin_ros.qos import qos_from_dict, qos_from_profile, qos_to_dict, twin_qos

    text = qos_profiles_yaml([qos_to_dict(twin_qos(250))])
    assert "reliability: reliable" in text and "depth: 250" in text
    offered = replay_profile(text)  # what a replay offers: rosbag2 resets the depth to 10
    assert qos_from_profile(offered).depth == 10
    back = qos_from_profile(offered, depth=250)
    assert back.depth == 250 and back.reliability == ReliabilityPolicy.RELIABLE
    assert back.durability == DurabilityPolicy.VOLATILE
    # a finite duration is carried over, RMW's infinite one stays unset
    timed = qos_from_profile(QosProfile(deadline=(1, 500)))
    assert timed.deadline == Duration(seconds=1, nanoseconds=500)
    assert timed.lifespan == QoSProfile(depth=10).lifespan
    with pytest.raises(InputError):
        qos_from_dict({"reliability": "sometimes"})


def test_a_hold_stops_the_steps_and_its_time_counts_neither_for_pacing_nor_for_the_watchdog():
    now = [100.0]
    ls = Lockstep(SumStepper(), ["a"], STEP, n_steps=10, pace=1.0, clock=lambda: now[0])
    ls.start()
    ls.offer("a", stamped(0))
    ls.advance()  # step 0 at t0 = 100 s
    ls.set_hold(1)
    ls.offer("a", stamped(STEP))
    assert ls.held and not ls.ready() and ls.missing() == []  # its input is there: it holds by choice
    now[0] += 10.0  # ten wall seconds held
    assert ls.stalled_for() == 0.0
    ls.set_hold(None)
    assert ls.ready() and ls.stalled_for() == 0.0
    _, due = ls.advance()
    assert due == pytest.approx(110.0 + 0.01)  # due one step after the release, not 10 s late


def test_a_restart_begins_a_new_run_and_keeps_its_early_messages():
    stepper = SumStepper()
    ls = Lockstep(stepper, ["a"], STEP, n_steps=3)
    ls.start()
    ls.offer("a", stamped(0, 1.0))
    ls.advance()
    ls.offer("a", stamped(STEP, 2.0))
    ls.offer("a", stamped(0, 5.0))  # the producer's new run arrives before this node restarts
    ls.offer("a", stamped(STEP, 6.0))  # and goes on: after its stamp 0, the topic's messages are the new run's
    assert ls.ready()  # the old run goes on with the old run's stamp 1
    ls.advance()
    ls.restart()
    assert ls.epoch == 1 and ls.k == 0 and ls.ready()
    ls.advance()
    ls.advance()
    assert stepper.seen == [(0, 1.0), (1, 2.0), (0, 5.0), (1, 6.0)]
    ls.offer("a", stamped(STEP, 2.0))
    assert ls.rejected[-1].startswith("a: stale stamp")  # nothing of a finished run is taken
