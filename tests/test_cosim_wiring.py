"""The wiring table: what it derives, what it refuses, and the README's topic table.

The table is the only place that says what feeds what; these tests pin what the rest of the
twin reads from it (who waits for which topic, who audits which bond, the evaluation order of
the monolithic reference) and that a table naming a port that does not exist is refused.
"""

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from windtwin.cosim.plan import Plan, cached_plan
from windtwin.cosim.wiring import TWIN_WIRING, Connection, Wiring, topic_table_markdown

README = Path(__file__).resolve().parents[1] / "README.md"


CHAIN = {"structure": {"model": "chain"}}


@pytest.fixture(scope="module")
def twin():
    """The paper's chain on the NREL 5-MW: TWIN_WIRING."""
    return cached_plan({"duration_s": 1.0, **CHAIN}).twin()


def test_readme_topic_table_is_the_wiring_table():
    from windtwin.cosim.wiring import MODAL_WIRING

    default = cached_plan({"duration_s": 1.0}).twin()  # the embedded default runs the modal structure
    assert default.wiring is MODAL_WIRING
    text = README.read_text()
    block = re.search(r"<!-- wiring-table[^\n]*-->\n(.*?)\n<!-- /wiring-table -->", text, re.S)
    assert block, "README.md lost its <!-- wiring-table --> markers"
    assert block.group(1) == topic_table_markdown(default.wiring, default.units), \
        "README topic table and windtwin.cosim.wiring disagree: regenerate it with topic_table_markdown"


@pytest.mark.parametrize("structure", ["chain", "modal"])
def test_every_joint_state_names_each_entry_once(structure):
    """A JointState's names are keys (rosbag2 and Foxglove index the arrays by them): none twice."""
    from windtwin.bag.cdr import decode

    twin = cached_plan({"duration_s": 1.0, "structure": {"model": structure}}).twin()
    for node in twin.wiring.node_names:
        topic = twin.wiring.topic_of(node)
        outputs = twin.units[node].outputs()
        message = decode(topic.type, twin.codec.encode(node, outputs, 0))
        if "name" in message:
            names = list(message["name"])
            assert len(names) == len(set(names)), (structure, topic.name, names)


def test_waits_and_readers_follow_from_the_connections():
    w = TWIN_WIRING
    assert w.waits("aero") == ("wind/inflow", "drivetrain/state", "control/command", "rotor/state")
    assert w.waits("rotor") == ("aero/loads", "tower/state")
    assert w.waits("tower") == ("rotor/state",)
    # the controller reads the hub wind and the azimuth too (a DISCON library's records 27, 60)
    assert w.waits("controller") == ("drivetrain/state", "wind/inflow")
    # the wind reads nothing; it keeps in step with the aero node, which waits for the controller
    assert w.inputs_of("wind") == () and w.waits("wind") == ("aero/loads",)
    assert w.readers("aero/loads") == ("wind", "rotor", "drivetrain")
    assert w.readers("control/command") == ("aero", "drivetrain")


def _steps_ahead(w, source: str, consumer: str) -> int | None:
    """How many steps `source` can be ahead of `consumer` at most, from the waits alone: the
    shortest chain of waited-for topics from the source back to the consumer (None: unbounded)."""
    producer = {t.name: t.producer for t in w.topics}
    best, frontier, d = {source: 0}, [source], 0
    while frontier:
        d += 1
        nxt = []
        for n in frontier:
            for topic in w.waits(n):
                p = producer[topic]
                if p not in best:
                    best[p] = d
                    nxt.append(p)
        frontier = nxt
    return best.get(consumer)


@pytest.mark.parametrize("name", ["TWIN_WIRING", "MODAL_WIRING"])
def test_a_node_without_inputs_stays_a_few_steps_ahead_of_every_consumer(name):
    """Following fewer consumers must still hold the source back by each: every consumer is on
    a chain of waits from the source (the lockstep then bounds the lead by its length)."""
    from windtwin.cosim import wiring

    w = getattr(wiring, name)
    source = next(n for n in w.node_names if not w.inputs_of(n))
    leads = {c: _steps_ahead(w, source, c) for c in w.consumers_of(source)}
    assert all(lead is not None and lead <= 2 for lead in leads.values()), leads
    assert len(w.waits(source)) < len(w.consumers_of(source))  # and one subscription fewer


def test_followed_picks_the_fewest_consumers_with_the_shortest_chains():
    from windtwin.cosim.wiring import Connection, Node, Topic, Wiring, VECTOR3_STAMPED

    def wiring(connections):
        names = ("src", "a", "b", "c")
        return Wiring(nodes=tuple(Node(n, n) for n in names),
                      topics=tuple(Topic(f"{n}/out", VECTOR3_STAMPED, n, axes={"x": "y"}) for n in names),
                      connections=tuple(Connection((s, "y"), (t, f"u_{s}")) for s, t in connections))

    # a and b both read src; b also reads a: following b alone holds a back within 1 step
    w = wiring([("src", "a"), ("src", "b"), ("a", "b")])
    assert w.followed("src") == ("b",)
    # no chain between a and b: both are followed
    w = wiring([("src", "a"), ("src", "b")])
    assert w.followed("src") == ("a", "b")


def test_each_bond_is_audited_once_by_its_effort_producer():
    audited = {bond.name: (node, port) for node in TWIN_WIRING.node_names
               for bond, port in TWIN_WIRING.audited_by(node)}
    assert audited == {"aero-rotor": ("aero", "element_velocity"), "aero-drivetrain": ("aero", "rotor_speed"),
                       "rotor-tower": ("rotor", "hub_velocity"),
                       "controller-drivetrain": ("controller", "generator_speed")}


def test_units_declare_every_port_the_table_names(twin):
    for node, unit in twin.units.items():
        topic = TWIN_WIRING.topic_of(node)
        assert set(topic.port_fields()) <= {p.name for p in unit.output_ports}
        assert len(unit.state()) == len(unit.state_names)
    # the bonds pair an effort port with a flow port
    for bond in TWIN_WIRING.bonds:
        assert twin.units[bond.effort[0]].port(bond.effort[1]).kind == "effort"
        assert twin.units[bond.flow[0]].port(bond.flow[1]).kind == "flow"


def test_a_table_with_a_wrong_port_is_refused(twin):
    bad = TWIN_WIRING.extended(connections=[Connection(("drivetrain", "rotor_speed"), ("aero", "rotor_speedd"))],
                               replace_inputs=False)
    with pytest.raises(ValueError, match="aero has no input port 'rotor_speedd'"):
        bad.check_units(twin.units, twin.plan.dims)
    with pytest.raises(ValueError, match="two sources"):
        TWIN_WIRING.extended(connections=[Connection(("wind", "wind_speed"), ("aero", "wind_speed"))],
                             replace_inputs=False)
    aero = TWIN_WIRING.topic_of("aero")
    twice = replace(TWIN_WIRING, topics=tuple(replace(t, entries=t.entries + t.entries[:1]) if t is aero else t
                                              for t in TWIN_WIRING.topics))
    with pytest.raises(ValueError, match=r"aero/loads names blade1_elem1, .* more than once"):
        twice.check_units(twin.units, twin.plan.dims)
    with pytest.raises(ValueError, match="not on the topic"):
        Wiring(TWIN_WIRING.nodes, TWIN_WIRING.topics,
               TWIN_WIRING.connections + (Connection(("rotor", "hub_force"), ("tower", "extra")),))


def test_monolithic_order_comes_from_the_declared_feedthrough(twin):
    from windtwin.cosim.monolithic import MonolithicTwin

    # the rotor-effective inflow: with per-blade inflow the loads vary over the revolution (the
    # tower's potential flow), so the trimmed start is not a rest point of the drivetrain
    static = cached_plan({"duration_s": 1.0, "controller": {"type": "static"},
                          "aero": {"inflow": "rotor_effective"}, **CHAIN}).twin()
    mono = MonolithicTwin(static)
    # state-only outputs first; then wind and the controller, the BEM, and the units it feeds
    assert mono.sequence.index("aero") < mono.sequence.index("rotor")
    assert mono.sequence.index("controller") < mono.sequence.index("aero")
    # the aero unit has states with dynamic inflow on (the default since issue 10): the
    # induced velocities of every station
    assert mono.continuous == ["aero", "rotor", "drivetrain", "tower"]
    assert len(mono.x0) == sum(len(static.units[n].state_names) for n in mono.continuous)
    # at the trimmed start every derivative but the two angle integrators is zero to round-off of
    # the terms it balances (aerodynamic torque ~1e6 N m, momenta ~1e7 kg m^2/s)
    dx = mono.rhs(0.0, mono.x0)
    angles = [i for i, name in enumerate(static.units["drivetrain"].state_names) if "angle" in name]
    offset = mono.slices["drivetrain"].start
    keep = np.ones(len(dx), bool)
    keep[[offset + i for i in angles]] = False
    assert np.max(np.abs(dx[keep])) < 1e-2
    assert np.all(np.abs(dx[~keep]) > 0.1)  # the angles turn at the trimmed speeds
    with pytest.raises(ValueError, match="discrete"):
        MonolithicTwin(twin)  # the baseline controller has no continuous-time form


def test_plan_round_trips_through_its_file(tmp_path):
    plan = cached_plan({"duration_s": 1.0, **CHAIN})
    again = Plan.load(plan.save(tmp_path / "p.npz"))
    assert again.digest() == plan.digest()
    a, b = plan.twin(nodes=["rotor"]).units["rotor"], again.twin(nodes=["rotor"]).units["rotor"]
    assert np.array_equal(a.unit.Phi, b.unit.Phi) and np.array_equal(a.state(), b.state())
    modal = cached_plan({"duration_s": 1.0})  # the default: the modal rotor's sparse blocks
    again = Plan.load(modal.save(tmp_path / "m.npz"))
    a, b = modal.build("rotor"), again.build("rotor")
    assert again.digest() == modal.digest() and again.summary["structure"] == "modal"
    assert np.array_equal(a.model.blocks, b.model.blocks) and np.array_equal(a.state(), b.state())


def test_a_cached_plan_serves_runs_of_another_length(tmp_path, monkeypatch):
    """The run's duration is not part of the plan cache key (a 60 s run after a 20 s one plans
    nothing again); the plan served carries the new run's steps, and it is the plan that
    make_plan gives for that run. A turbulence record without its own length does depend on
    it (max(600 s, the run)), so a run longer than 600 s plans again."""
    from windtwin.cosim.plan import make_plan

    monkeypatch.setenv("WINDTWIN_CACHE", str(tmp_path))
    first = cached_plan({"duration_s": 1.0})
    files = sorted((tmp_path / "plans").glob("*.npz"))
    second = cached_plan({"duration_s": 2.5})
    assert sorted((tmp_path / "plans").glob("*.npz")) == files and len(files) == 1
    assert (first.n_steps, second.n_steps) == (100, 250)
    assert second.to_bytes() == make_plan({"duration_s": 2.5}).to_bytes()
    cached_plan({"duration_s": 700.0, "wind": {"type": "ntm", "speed": 10.0}})
    cached_plan({"duration_s": 30.0, "wind": {"type": "ntm", "speed": 10.0}})
    cached_plan({"duration_s": 60.0, "wind": {"type": "ntm", "speed": 10.0}})
    assert len(list((tmp_path / "plans").glob("*.npz"))) == 3  # 600 s record for 30 and 60 s, 700 s


def test_a_plan_made_with_other_kernels_is_not_served_from_the_cache(monkeypatch):
    """OpenBLAS's kernels (OPENBLAS_CORETYPE) and numpy's SIMD loops round differently in the
    last place, and a plan's linear algebra carries that into every payload; the trim runs
    windtwin's own kernel (WINDTWIN_KERNEL), whose numpy and numba versions agree to round-off
    only. A plan cached by a process that ran other kernels has another key."""
    from windtwin.cosim.config import load_config
    from windtwin.cosim.plan import _cache_key

    config = load_config({"duration_s": 1.0})
    monkeypatch.setenv("WINDTWIN_KERNEL", "numba")
    numba_key = _cache_key(config)
    monkeypatch.setenv("WINDTWIN_KERNEL", "numpy")
    assert _cache_key(config) != numba_key
    keys = set()
    for name, value in (("OPENBLAS_CORETYPE", None), ("OPENBLAS_CORETYPE", "Haswell"),
                        ("OPENBLAS_CORETYPE", "SkylakeX")):
        if value is None:
            monkeypatch.delenv(name, raising=False)
        else:
            monkeypatch.setenv(name, value)
        keys.add(_cache_key(config))
    monkeypatch.setenv("NPY_DISABLE_CPU_FEATURES", "X86_V4")
    keys.add(_cache_key(config))
    assert len(keys) == 4


def test_the_tip_and_tower_top_entries_are_found_alike_for_both_structures():
    """One reading of rotor/state and tower/state names serves the monitor, the bag plots and the
    scene: the modal structure's OpenFAST channels, else the chain's outermost element and top."""
    from windtwin.cosim.wiring import tip_entries, tower_top_entry

    chain = [f"blade{b}_elem{i}" for b in (1, 2, 3) for i in (1, 2, 3)] + ["blade1_root"]
    assert tip_entries(chain) == {1: "blade1_elem3", 2: "blade2_elem3", 3: "blade3_elem3"}
    assert tip_entries(["blade1_elem10", "blade1_elem9"]) == {1: "blade1_elem10"}  # by number, not text
    modal = [f"blade{b}_tip" for b in (1, 2, 3)] + [f"blade{b}_elem1" for b in (1, 2, 3)]
    assert tip_entries(modal) == {1: "blade1_tip", 2: "blade2_tip", 3: "blade3_tip"}
    assert tip_entries(["blade1_elem1_ip", "rotor", "blade_tip"]) == {}
    assert tower_top_entry(["tower_top_fa", "TTDspFA"]) == "TTDspFA"
    assert tower_top_entry(["tower_top_fa"]) == "tower_top_fa" and tower_top_entry(["rotor"]) is None


def test_the_monitor_and_the_scene_read_the_same_tips():
    from windtwin.outputs.scene import modal_tips
    from windtwin_ros.monitor import tip_deflections, tower_top_fa

    modal = {"name": ["blade1_elem1", "blade1_tip", "blade2_tip", "blade3_tip"], "position": [0.1, 1.0, 2.0, 3.0]}
    assert tip_deflections(modal) == {"blade1": 1.0, "blade2": 2.0, "blade3": 3.0}
    assert modal_tips(modal, 3) == [1.0, 2.0, 3.0]
    chain = {"name": ["blade1_elem1", "blade1_elem2", "blade2_elem2"], "position": [0.1, 0.2, 0.4]}
    assert tip_deflections(chain) == {"blade1": 0.2, "blade2": 0.4}
    assert modal_tips(chain, 2) is None  # the scene draws the chain's blades its own way
    short = {"name": ["blade1_tip", "blade2_tip"], "position": [1.0]}
    assert tip_deflections(short) == {"blade1": 1.0} and modal_tips(short, 2) is None
    assert tower_top_fa({"name": ["tower_top_fa", "TTDspFA"], "position": [0.1, 0.2]}) == 0.2
    assert tower_top_fa({"name": ["rotor"], "position": [0.1]}) is None and tower_top_fa(None) is None
