"""`simulate` runs a farm: several turbines stepped together into one bag, each turbine's
messages the very bytes it would publish alone in its namespace."""

from windtwin.bag.reader import payload_digest
from windtwin.cosim.runs import simulate, simulate_farm
from windtwin.cosim.wiring import TWIN_WIRING

BASE = {"duration_s": 0.5, "wind": {"type": "steady", "speed": 8.0}}


def _topics(ns):
    return [f"{ns}/{t.name}" for t in TWIN_WIRING.topics] + [f"{ns}/diagnostics"]


def test_each_turbine_of_a_farm_equals_its_run_alone(tmp_path):
    farm = tmp_path / "farm.mcap"
    runs = simulate_farm({**BASE, "turbines": 2}, farm, keep_history=False)
    assert [twin.namespace for _, twin in runs] == ["/wt1", "/wt2"]
    assert all(r.stopped is None and r.steps == 50 for r, _ in runs)
    assert runs[0][0].t.size == 0  # no history kept: a long farm run streams
    for ns in ("/wt1", "/wt2"):
        alone = tmp_path / f"alone{ns.strip('/')}.mcap"
        simulate({**BASE, "namespace": ns}, alone)
        assert payload_digest(farm, _topics(ns)) == payload_digest(alone, _topics(ns))
    # one clock for the farm
    assert payload_digest(farm, ["/clock"]) == payload_digest(tmp_path / "alonewt1.mcap", ["/clock"])


def test_a_turbine_that_fails_does_not_stop_the_others():
    from windtwin.cosim.master import Master, run_farm
    from windtwin_ros.toy import build_toy_twin

    healthy = build_toy_twin({"duration_s": 0.5, "namespace": "/wt1"})
    failing = build_toy_twin({"duration_s": 0.5, "namespace": "/wt2", "toy": {"nan_at_s": 0.2}})
    first, second = run_farm([Master(healthy), Master(failing)], 50)
    assert first.stopped is None and first.steps == 50
    assert second.stopped is not None and second.stopped.subsystem == "aero" and second.steps < 50
