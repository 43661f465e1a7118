"""The closed loop offline: NREL 5-MW power curve, an IEC gust, determinism of the bag.

Published figures: Jonkman et al. 2009 (NREL/TP-500-38060) Table 1-1 and ch. 7: rated 5 MW
at 11.4 m/s, rated rotor speed 12.1 rpm, optimal tip-speed ratio 7.55 in region 2, pitch
rising from 0 deg above rated.
"""

import numpy as np
import pytest

from windtwin.bag.reader import payload_digest, read_messages
from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.runs import simulate
from windtwin.cosim.steady import power_curve
from windtwin.cosim.twin import build_plant, build_twin

RATED_GEN_RPM = 1173.7


@pytest.fixture(scope="module")
def curve():
    plant = build_plant(load_config({}))
    speeds = [5.0, 8.0, 10.0, 11.0, 11.4, 12.0, 14.0, 18.0, 25.0]
    return {row["wind_speed_m_s"]: row for row in power_curve(plant, speeds)}


def test_rated_power_is_reached_near_11_4_m_s(curve):
    assert curve[11.0]["electrical_power_kw"] < 4990.0
    assert curve[12.0]["electrical_power_kw"] == pytest.approx(5000.0, rel=1e-3)
    assert curve[11.4]["electrical_power_kw"] == pytest.approx(5000.0, rel=0.03)


def test_rated_rotor_speed_and_pitch_rising_above_rated(curve):
    for u in (12.0, 14.0, 18.0, 25.0):
        assert curve[u]["rotor_speed_rpm"] == pytest.approx(12.1, abs=0.05)
    pitches = [curve[u]["pitch_deg"] for u in (12.0, 14.0, 18.0, 25.0)]
    assert all(b > a for a, b in zip(pitches, pitches[1:]))
    assert curve[8.0]["pitch_deg"] == 0.0 and curve[25.0]["pitch_deg"] > 20.0


def test_region_2_tip_speed_ratio_near_optimum(curve):
    assert curve[8.0]["tsr"] == pytest.approx(7.55, abs=0.3)
    assert curve[8.0]["cp"] > 0.46


def test_thrust_and_deflections_are_largest_near_rated(curve):
    thrust = {u: r["thrust_kn"] for u, r in curve.items()}
    assert max(thrust, key=thrust.get) in (11.0, 11.4, 12.0)
    assert curve[11.4]["tower_top_fa_m"] > curve[25.0]["tower_top_fa_m"] > 0.0


def test_extreme_operating_gust_at_rated_stays_in_the_design_band():
    twin = build_twin(load_config({"duration_s": 30.0,
                                   "wind": {"type": "eog", "speed": 11.4, "t_start": 5.0}}))
    result = Master(twin).run(twin.n_steps)
    assert result.stopped is None and result.steps == twin.n_steps
    rpm = result.outputs["drivetrain"]["generator_speed"][:, 0] * 30.0 / np.pi
    # the baseline's pitch loop holds the generator within -15 %/+20 % of rated through the gust
    assert 0.85 * RATED_GEN_RPM < rpm.min() and rpm.max() < 1.20 * RATED_GEN_RPM
    pitch = np.degrees(result.outputs["controller"]["pitch"][:, 0])
    assert pitch.max() > 5.0
    power = result.outputs["controller"]["electrical_power"][:, 0]
    assert power.max() < 1.10 * 5e6


def test_the_same_configuration_gives_the_same_bag_payloads(tmp_path):
    cfg = load_config({"duration_s": 1.0, "wind": {"type": "ntm", "speed": 14.0, "seed": 5}})
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    simulate(cfg, a)
    simulate(cfg, b)
    assert payload_digest(str(a)) == payload_digest(str(b))
    counts = {}
    for topic, _type, _t, _payload in read_messages(str(a)):
        counts[topic] = counts.get(topic, 0) + 1
    for rel in ("wind/inflow", "aero/loads", "rotor/state", "drivetrain/state", "tower/state", "control/command"):
        assert counts[f"/wt1/{rel}"] == 101  # stamps 0, 10 ms, ..., 1 s
    assert counts["/clock"] == 101
