"""The aero unit with states (issue 10): its spec carries them, so every process builds the same unit;
`do_step` advances them with the inputs held; the monolithic reference integrates them."""

from __future__ import annotations

import numpy as np
import pytest

from windtwin.cosim.plan import Plan, make_plan

# the paper's chain: the monolithic reference has no form for the modal structure's cut
STEADY_8 = {"duration_s": 1.0, "wind": {"type": "steady", "speed": 8.0}, "controller": {"type": "static"},
            "structure": {"model": "chain"}}


@pytest.fixture(scope="module")
def plan():
    return make_plan({**STEADY_8, "aero": {"dynamic_inflow": "oye", "unsteady_airfoil": "hgm"}})


def test_the_plan_carries_the_states_and_a_node_builds_the_same_unit(plan):
    spec = plan.specs["aero"]
    assert (spec["dynamic_inflow"], spec["unsteady_airfoil"]) == ("oye", "hgm")
    here = plan.build("aero")
    there = Plan.from_bytes(plan.to_bytes()).build("aero")      # what a node process builds
    assert len(here.state_names) == len(spec["states"]) == 8 * 3 * here.bem.n_stations
    assert np.array_equal(here.state(), spec["states"]) and np.array_equal(there.state(), here.state())
    u = {"wind_speed": np.array([9.0]), "rotor_speed": np.array([1.0]), "pitch": np.array([0.0]),
         "element_velocity": np.linspace(0.0, 0.2, 9), "rotor_angle": np.array([0.3])}
    for k in range(20):
        for unit in (here, there):
            unit.do_step(k * 10_000_000, 10_000_000, u)
        assert all(np.array_equal(here.outputs()[p], there.outputs()[p]) for p in here.outputs())
    assert np.array_equal(here.state(), there.state())


def test_quasi_steady_aero_has_no_states():
    plan = make_plan({**STEADY_8, "aero": {"dynamic_inflow": "off"}})
    unit = plan.build("aero")
    assert plan.specs["aero"]["states"] is None and unit.state_names == () and unit.state().size == 0


def test_the_trimmed_start_is_at_rest(plan):
    """The states start at rest at the trim: the loads are the quasi-steady ones and the
    monolithic reference's derivatives of the aero states vanish there."""
    from windtwin.cosim.monolithic import MonolithicTwin

    twin = plan.twin()
    mono = MonolithicTwin(twin)
    assert "aero" in mono.continuous
    dx = mono.rhs(0.0, mono.x0)[mono.slices["aero"]]
    assert np.max(np.abs(dx)) < 1e-6
    aero = twin.units["aero"]
    force = aero.outputs()["element_force"]
    # the quasi-steady loads at the unit's own first inflow (per blade: tilt and tower at azimuth 0)
    start = aero.bem.cold.solve_point(aero._operating_point(aero.initial_inputs, 0.0))
    assert np.allclose(force, np.asarray(start.element_force).ravel(), rtol=1e-7)
    # which is the trim's rotor-effective flow but for the tower's potential flow
    trimmed = np.asarray(twin.trim.bem.element_force).ravel()
    assert np.allclose(force, trimmed, rtol=0.05) and not np.allclose(force, trimmed, rtol=1e-4)
