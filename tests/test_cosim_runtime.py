"""Runtime settings (windtwin.cosim.runtime) on the real NREL 5-MW twin, offline: the controller
mode switch and the wind speed override, applied at a step boundary through the same wrapper
the ROS nodes use."""

from __future__ import annotations

import numpy as np
import pytest

from windtwin.cosim.config import load_config
from windtwin.cosim.master import Master
from windtwin.cosim.plan import cached_plan
from windtwin.cosim.runtime import ControlledUnit
from windtwin.errors import InputError

SWITCH, BACK = 100, 200  # steps (1 s and 2 s at 100 Hz)
DURATION = 3.0  # one configuration for all, so that its plan is made once (cached_plan)


def run(changes=None, duration=DURATION):
    twin = cached_plan(load_config({"duration_s": duration})).twin()
    for node in twin.wiring.node_names:
        twin.units[node] = ControlledUnit(twin.units[node], node)

    def on_step(k, _audits):
        for node, name, value in (changes or {}).get(k, []):
            twin.units[node].request(name, value)

    return twin, Master(twin).run(twin.n_steps, on_step=on_step)


@pytest.fixture(scope="module")
def runs():
    plain = run()
    switched = run({SWITCH: [("controller", "controller_mode", "fixed")],
                    BACK: [("controller", "controller_mode", "baseline")]})
    return plain, switched


def test_fixed_mode_holds_pitch_and_torque_from_the_next_step(runs):
    (_, plain), (twin, switched) = runs
    pitch, torque = switched.series("controller", "pitch"), switched.series("controller", "generator_torque")
    # up to the switch the run is the planned one, exactly
    for port in ("pitch", "generator_torque", "electrical_power"):
        assert np.array_equal(switched.series("controller", port)[:SWITCH + 1], plain.series("controller", port)[:SWITCH + 1])
    # from stamp SWITCH + 1 to BACK the commands are those of stamp SWITCH, held
    assert np.all(pitch[SWITCH + 1:BACK + 1] == pitch[SWITCH]) and np.all(torque[SWITCH + 1:BACK + 1] == torque[SWITCH])
    assert np.all(switched.series("controller", "pitch_rate")[SWITCH + 1:BACK + 1] == 0.0)
    # while the planned controller moves them (the turbulent default wind, above rated at 11.4 m/s mean)
    assert np.ptp(plain.series("controller", "pitch")[SWITCH:BACK]) > 1e-3
    # electrical power is still eta T omega of the measured speed (eta 0.944, Jonkman et al. 2009)
    speed = switched.series("controller", "measured_generator_speed")
    power = switched.series("controller", "electrical_power")
    assert power[SWITCH + 1:BACK + 1] == pytest.approx(0.944 * torque[SWITCH] * speed[SWITCH + 1:BACK + 1], rel=1e-12)
    assert twin.units["controller"].applied == [("controller_mode", "fixed", (SWITCH + 1) * twin.step_ns),
                                                ("controller_mode", "baseline", (BACK + 1) * twin.step_ns)]


def test_switching_back_starts_the_baseline_where_the_freeze_left_it(runs):
    (_, _), (_, switched) = runs
    pitch, torque = switched.series("controller", "pitch"), switched.series("controller", "generator_torque")
    # bumpless: the baseline's rate limits (8 deg/s pitch, 15 kN m/s torque) bound the first step back
    h = 0.01
    assert abs(pitch[BACK + 1] - pitch[BACK]) <= np.radians(8.0) * h + 1e-12
    assert abs(torque[BACK + 1] - torque[BACK]) <= 15e3 * h + 1e-9
    assert np.ptp(pitch[BACK + 1:]) > 0  # and it controls again


def test_the_wind_speed_override_replaces_the_planned_wind_and_goes_back():
    twin, result = run({50: [("wind", "wind_speed_override", 14.0)], 80: [("wind", "wind_speed_override", -1.0)]})
    _, plain = run()
    wind, planned = result.series("wind", "wind_speed"), plain.series("wind", "wind_speed")
    assert np.array_equal(wind[:51], planned[:51]) and np.all(wind[51:81] == 14.0)
    assert np.array_equal(wind[81:], planned[81:])  # the planned wind at the present time again


def test_bad_settings_are_refused_with_one_line():
    twin = cached_plan(load_config({"duration_s": 3.0})).twin()
    wind, controller = ControlledUnit(twin.units["wind"], "wind"), ControlledUnit(twin.units["controller"], "controller")
    with pytest.raises(InputError, match="wind_speed_override = nan: expected a finite wind speed"):
        wind.request("wind_speed_override", float("nan"))
    with pytest.raises(InputError, match="controller_mode = 'discon': expected baseline or fixed"):
        controller.request("controller_mode", "discon")
    with pytest.raises(InputError, match="a runtime setting of the wind node"):
        wind.request("controller_mode", "fixed")
