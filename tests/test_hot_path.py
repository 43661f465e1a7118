"""The allocation-free hot path of the master (issue 12): the codec's reused payload buffers
(one buffer of every template), its remembered template match, the fast path of
`Subsystem.check_inputs`, the master's `CheckedInputs` and the scalar bond audit behave
exactly as the plain code did."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from windtwin.bag import cdr
from windtwin.cosim.bonds import BondAudit, energy_residual
from windtwin.cosim.codec import TopicCodec, clock_payload
from windtwin.cosim.config import load_config
from windtwin.cosim.subsystem import CheckedInputs
from windtwin.cosim.twin import build_twin
from windtwin.cosim.wiring import MODAL_WIRING, TWIN_WIRING, Bond
from windtwin.errors import InputError, SimulationError


@pytest.fixture(scope="module")
def twin():
    return build_twin(load_config({"duration_s": 0.1, "wind": {"type": "steady", "speed": 8.0}}))


def test_a_payload_is_not_changed_by_the_next_encode(twin):
    codec = twin.codec
    y = twin.units["drivetrain"].outputs()
    first = codec.encode("drivetrain", y, 10_000_000)
    kept = bytes(first)
    other = {k: v + 1.0 for k, v in y.items()}
    second = codec.encode("drivetrain", other, 20_000_000)
    assert first == kept and second != first
    topic = twin.wiring.topic_of("drivetrain")
    msg = cdr.decode(topic.type, second)
    assert msg["header"]["stamp"] == {"sec": 0, "nanosec": 20_000_000}


def test_the_encoded_values_are_the_outputs_in_the_message(twin):
    codec = twin.codec
    y = twin.units["rotor"].outputs()
    payload = codec.encode("rotor", y, 0)
    assert np.isin(np.asarray(y["element_velocity"]), codec.last_values("rotor")).all()
    topic = twin.wiring.topic_of("rotor")
    assert codec.encode("rotor", y, 0) == cdr.encode(topic.type, cdr.decode(topic.type, payload))


def test_a_payload_with_another_layout_is_decoded_by_name_after_a_matching_one(twin):
    codec = twin.codec
    payloads = {twin.wiring.topic_of(n).name: codec.encode(n, twin.units[n].outputs(), 0)
                for n in twin.wiring.node_names}
    wind_topic = twin.wiring.topic_of("wind").name
    layout = codec.layouts[wind_topic]
    before = codec.inputs("aero", payloads)
    assert layout.matches(payloads[wind_topic])
    msg = cdr.decode(layout.type, payloads[wind_topic])
    msg["header"]["frame_id"] += "_moved"              # other static bytes: not the template
    msg["vector"]["x"] += 1.0
    moved = cdr.encode(layout.type, msg)
    assert not layout.matches(moved)
    after = codec.inputs("aero", dict(payloads, **{wind_topic: moved}))
    assert after["wind_speed"][0] == before["wind_speed"][0] + 1.0      # read by name, not by offset
    assert layout.matches(payloads[wind_topic])


def _valid_inputs(unit) -> dict:
    """A value of the right size for every input of the unit (the controller also reads the
    hub wind and the azimuth since issue 10)."""
    return {p.name: np.ones(p.size) for p in unit.input_ports}


@pytest.mark.parametrize("bad, message", [
    ({"generator_speed": np.array([np.nan])}, "not finite"),
    ({"generator_speed": np.array([1.0, 2.0])}, "expected 1 entries"),
    ({"generator_speed": None}, "input missing"),
    ({"generator_speed": [float("inf")]}, "not finite"),
])
def test_check_inputs_names_the_port(twin, bad, message):
    unit = twin.units["controller"]
    inputs = _valid_inputs(unit)
    for name, value in bad.items():
        if value is None:
            del inputs[name]
        else:
            inputs[name] = value
    with pytest.raises(SimulationError, match=message) as info:
        unit.check_inputs(5, inputs)
    assert info.value.subsystem == "controller" and "generator_speed" in str(info.value)


def test_check_inputs_accepts_lists_and_arrays_of_the_right_size(twin):
    unit = twin.units["controller"]
    unit.check_inputs(0, dict(_valid_inputs(unit), generator_speed=np.array([100.0])))
    unit.check_inputs(0, dict(_valid_inputs(unit), generator_speed=[100.0]))


# -- the codec's one buffer of templates (every topic of both tables) ----------------------------
DIMS = {"blades": 3, "elements": 4, "tower_modes": 3}


def _outputs_for(topic, rng) -> dict:
    """Random outputs for every port the topic carries: a group's size, or 1 (repeated over the
    group's entries) for about a third of them."""
    out = {}
    for group in topic.entries:
        for port in group.ports().values():
            size = 1 if rng.random() < 0.3 else len(group.expand(DIMS))
            out.setdefault(port, rng.normal(scale=1e3, size=size))
    for port in topic.axes.values():
        out[port] = rng.normal(size=1)
    return out


def _message_by_hand(topic, outputs, stamp_ns, frame) -> dict:
    """The message the wiring table describes (its docstring), built without the codec."""
    header = {"stamp": {"sec": stamp_ns // 10**9, "nanosec": stamp_ns % 10**9}, "frame_id": frame}
    if topic.axes:
        return {"header": header, "vector": {a: float(outputs[topic.axes[a]][0]) if a in topic.axes else 0.0
                                             for a in ("x", "y", "z")}}
    msg = {"header": header, "name": topic.names(DIMS)}
    for fld in ("position", "velocity", "effort"):
        values = []
        for group in topic.entries:
            n = len(group.expand(DIMS))
            port = getattr(group, fld)
            values += [0.0] * n if port is None else np.broadcast_to(outputs[port], (n,)).tolist()
        msg[fld] = values if any(getattr(g, fld) is not None for g in topic.entries) else []
    return msg


@pytest.mark.parametrize("wiring", [TWIN_WIRING, MODAL_WIRING], ids=["twin", "modal"])
def test_every_topic_encodes_as_the_cdr_encoder_of_its_message(wiring):
    codec = TopicCodec(wiring, DIMS, "/wt7")
    rng = np.random.default_rng(12)
    kept = []
    for stamp in (0, 1_999_999_999, 61_230_000_000):
        for node in wiring.node_names:
            topic = wiring.topic_of(node)
            y = _outputs_for(topic, rng)
            if node == "controller":
                y["pitch"][0] = -0.0          # the sign of a zero is a byte too
            payload = codec.encode(node, y, stamp)
            frame = "wt7/" + topic.frame
            assert payload == cdr.encode(topic.type, _message_by_hand(topic, y, stamp, frame)), (node, stamp)
            kept.append((payload, bytes(payload)))
    assert all(a == b for a, b in kept)      # later encodes leave earlier payloads alone


def test_all_finite_sees_a_non_finite_value_of_any_topic(twin):
    codec = twin.codec
    outputs = {n: twin.units[n].outputs() for n in twin.wiring.node_names}
    for n in twin.wiring.node_names:
        codec.encode(n, outputs[n], 0)
    assert codec.all_finite()
    bad = dict(outputs["rotor"], element_velocity=outputs["rotor"]["element_velocity"].copy())
    bad["element_velocity"][-1] = np.inf
    codec.encode("rotor", bad, 0)
    assert not codec.all_finite()
    codec.encode("rotor", outputs["rotor"], 0)
    assert codec.all_finite()


# -- CheckedInputs: the master's decoded inputs, checked once ------------------------------------
def _payloads(twin, outputs=None) -> dict:
    outputs = outputs or {n: twin.units[n].outputs() for n in twin.wiring.node_names}
    return {twin.wiring.topic_of(n).name: twin.codec.encode(n, outputs[n], 0) for n in twin.wiring.node_names}


def test_checked_inputs_pass_their_own_units_check_only(twin):
    payloads = _payloads(twin)
    checked = twin.codec.inputs("controller", payloads, checked=True)
    assert isinstance(checked, CheckedInputs) and checked.checked_for is twin.units["controller"]
    plain = twin.codec.inputs("controller", payloads)
    assert type(plain) is dict and {k: v.tolist() for k, v in plain.items()} == \
        {k: v.tolist() for k, v in checked.items()}
    checked["generator_speed"] = np.array([np.nan])    # tampered after the check: its own unit trusts it,
    twin.units["controller"].check_inputs(0, checked)
    other = CheckedInputs(twin.units["tower"])          # but the mark is for one unit only
    other.update(checked)
    with pytest.raises(SimulationError, match="not finite"):
        twin.units["controller"].check_inputs(0, other)


def test_a_node_checks_what_it_received_once_and_in_full(twin):
    """A ROS node's stepper checks the decoded inputs in full (a message from outside), then
    hands them to the unit marked checked, so that do_step does not check them again."""
    twin_io = pytest.importorskip("windtwin_ros.twin_io")
    stepper = twin_io.TwinStepper(twin, "controller")
    payloads = _payloads(twin)
    u = stepper.inputs(1, payloads)
    assert isinstance(u, CheckedInputs) and u.checked_for is twin.units["controller"]
    outputs = {n: twin.units[n].outputs() for n in twin.wiring.node_names}
    outputs["drivetrain"]["generator_speed"] = np.array([np.inf])
    with pytest.raises(SimulationError, match="generator_speed"):
        stepper.inputs(1, _payloads(twin, outputs))


def test_the_codec_verifies_what_it_decoded_for_a_node(twin):
    """inputs(..., verify_for=unit): one isfinite over the decoded values. All finite: marked
    checked for that unit. A non-finite entry of an input: a plain dict, which the unit's own check
    rejects naming the port and the entry. A non-finite value the node does not read (the
    drivetrain's hss_torque, which the controller does not take) leaves its inputs checked."""
    unit = twin.units["aero"]
    u = twin.codec.inputs("aero", _payloads(twin), verify_for=unit)
    assert type(u) is CheckedInputs and u.checked_for is unit
    assert set(u) == {p.name for p in unit.input_ports}
    outputs = {n: twin.units[n].outputs() for n in twin.wiring.node_names}
    velocity = outputs["rotor"]["element_velocity"].copy()
    velocity[4] = np.nan
    outputs["rotor"] = dict(outputs["rotor"], element_velocity=velocity)
    bad = twin.codec.inputs("aero", _payloads(twin, outputs), verify_for=unit)
    assert type(bad) is dict and np.isnan(bad["element_velocity"][4])
    with pytest.raises(SimulationError, match="element_velocity.*entry 4 is nan"):
        unit.check_inputs(0, bad)
    outputs = {n: twin.units[n].outputs() for n in twin.wiring.node_names}
    outputs["drivetrain"] = dict(outputs["drivetrain"], hss_torque=np.array([np.inf]))
    controller = twin.units["controller"]
    assert type(twin.codec.inputs("controller", _payloads(twin, outputs), verify_for=controller)) is CheckedInputs


def test_a_nodes_inputs_are_the_payloads_values_in_arrays_of_their_own(twin):
    """inputs() joins the bytes of a node's inputs into one new array and hands each input a view
    of it: the values are those the full CDR decoder reads by name, each input is writable, and
    writing into one changes neither another input nor the payload."""
    payloads = _payloads(twin)
    for node in twin.wiring.node_names:
        unit = twin.units[node]
        u = twin.codec.inputs(node, payloads, verify_for=unit)
        assert type(u) is CheckedInputs and set(u) == {p.name for p in unit.input_ports}
        for port in unit.input_ports:
            source = twin.wiring.input_source(node, port.name).source
            topic = twin.wiring.topic_of(source[0])
            msg = cdr.decode(topic.type, payloads[topic.name])
            group, field = topic.port_fields()[source[1]][0]
            if group is None:
                expected = [msg["vector"][field]]
            else:
                names = group.expand(twin.codec.dims)
                expected = [msg[field][msg["name"].index(name)] for name in names]
            assert u[port.name].tolist() == expected, (node, port.name)
        if len(u) > 1:
            kept = {k: v.copy() for k, v in u.items()}
            copies = {t: bytes(b) for t, b in payloads.items()}
            first = next(iter(u))
            u[first][...] = -1.0
            assert all(np.array_equal(u[k], kept[k]) for k in u if k != first)
            assert payloads == copies


def test_finite_inputs_whose_sum_overflows_are_still_checked_finite(twin):
    """The codec's check adds the decoded values up: a finite sum means all are finite; a sum that
    is not finite is looked at entry by entry, so that finite values that overflow together
    (1e308 twice) still come back checked, and one infinity does not."""
    unit = twin.units["controller"]
    outputs = {n: twin.units[n].outputs() for n in twin.wiring.node_names}
    outputs["drivetrain"] = dict(outputs["drivetrain"], generator_speed=np.array([1e308]),
                                 rotor_angle=np.array([1e308]))
    payloads = _payloads(twin, outputs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")      # the check's own sum overflows without a warning
        u = twin.codec.inputs("controller", payloads, verify_for=unit)
    assert type(u) is CheckedInputs and u["generator_speed"][0] == 1e308
    outputs["drivetrain"] = dict(outputs["drivetrain"], rotor_angle=np.array([np.inf]))
    with np.errstate(over="ignore"):
        u = twin.codec.inputs("controller", _payloads(twin, outputs), verify_for=unit)
    assert type(u) is dict and u["rotor_angle"][0] == np.inf


@pytest.fixture(scope="module")
def chain_twin():
    """The paper's chain: its tower takes the sum of the three blade root forces."""
    return build_twin(load_config({"duration_s": 0.1, "wind": {"type": "steady", "speed": 8.0},
                                   "structure": {"model": "chain"}}))


def test_a_sum_that_overflows_is_left_to_the_units_check(chain_twin):
    twin = chain_twin
    outputs = {n: twin.units[n].outputs() for n in twin.wiring.node_names}
    outputs["rotor"] = dict(outputs["rotor"], root_force=np.full(3, 1e308))   # finite, sum is not
    with np.errstate(over="ignore"):
        u = twin.codec.inputs("tower", _payloads(twin, outputs), checked=True)
    assert type(u) is dict and u["top_force"][0] == np.inf
    with pytest.raises(SimulationError, match="top_force.*not finite"):
        twin.units["tower"].do_step(0, twin.step_ns, u)


def test_a_summed_input_from_a_payload_of_another_layout_is_read_by_name(chain_twin):
    """The chain's tower sums the three blade root forces: from a payload whose layout is not the
    template's (another frame id) the sum is read by entry name and comes out the same."""
    twin = chain_twin
    payloads = _payloads(twin)
    before = twin.codec.inputs("tower", payloads, verify_for=twin.units["tower"])
    rotor_topic = twin.wiring.topic_of("rotor")
    msg = cdr.decode(rotor_topic.type, payloads[rotor_topic.name])
    msg["header"]["frame_id"] += "_moved"
    moved = cdr.encode(rotor_topic.type, msg)
    assert not twin.codec.layouts[rotor_topic.name].matches(moved)
    after = twin.codec.inputs("tower", dict(payloads, **{rotor_topic.name: moved}), verify_for=twin.units["tower"])
    assert type(after) is CheckedInputs and set(after) == set(before)
    assert all(np.array_equal(after[k], before[k]) for k in before)


# -- the bond audit of a scalar bond ------------------------------------------------------------
def test_a_scalar_bond_audit_gives_the_bits_of_the_vector_formula():
    rng = np.random.default_rng(3)
    h = 0.01
    scalar = BondAudit(Bond("s", ("a", "e"), ("b", "f")), h)
    e_f = rng.normal(scale=[3e6, 1.3], size=(200, 2))
    residual = flow = effort = 0.0
    for k, (e, f) in enumerate(e_f):
        scalar.update(np.array([e]), np.array([f]))
        if k:   # the formula of the module docstring with numpy's one-entry dot products
            e0, f0 = np.array([e_f[k - 1, 0]]), np.array([e_f[k - 1, 1]])
            e1, f1 = np.array([e]), np.array([f])
            residual += energy_residual(e0, e1, f0, f1, h)
            flow += float(np.dot(e0, f0 + f1)) * h / 2.0
            effort += float(np.dot(f0, e0 + e1)) * h / 2.0
    assert (scalar.energy_residual, scalar.energy_flow_side, scalar.energy_effort_side) == (residual, flow, effort)


# -- the bond audit of a vector bond: compiled under numba, np.dot under numpy ---------------------
def _vector_audits(monkeypatch, kernel: str, e_f, repeat: bool = False):
    monkeypatch.setenv("WINDTWIN_KERNEL", kernel)
    audit = BondAudit(Bond("v", ("a", "e"), ("b", "f")), 0.01)
    residuals = []
    for e, f in e_f:
        flow = f[:1] if repeat else f
        residuals.append(audit.update(e, flow))
        e[:] = f[:] = np.nan      # the caller's arrays change after the update: the audit kept its own
    return audit, residuals


def test_a_vector_bond_audit_compiled_agrees_with_numpys_dot_to_round_off(monkeypatch):
    pytest.importorskip("numba")
    rng = np.random.default_rng(7)
    samples = rng.normal(scale=[[2e4], [0.3]], size=(300, 2, 51))
    for repeat in (False, True):
        numpy_audit, numpy_res = _vector_audits(monkeypatch, "numpy", samples.copy(), repeat)
        numba_audit, numba_res = _vector_audits(monkeypatch, "numba", samples.copy(), repeat)
        assert numba_audit._compiled is not None and numpy_audit._compiled is None
        assert numba_res[0] == numpy_res[0] == 0.0 and numba_audit.steps == numpy_audit.steps == 299
        np.testing.assert_allclose(numba_res, numpy_res, rtol=1e-9, atol=1e-9 * max(numpy_res))
        for name in ("energy_residual", "energy_flow_side", "energy_effort_side"):
            want = getattr(numpy_audit, name)
            assert getattr(numba_audit, name) == pytest.approx(want, rel=1e-11, abs=1e-9 * abs(want) + 1e-12)
    # the formula of the module docstring, written out for one step of the repeated flow
    e0, e1, f0, f1 = samples[0, 0], samples[1, 0], samples[0, 1, 0], samples[1, 1, 0]
    first_step = energy_residual(e0, e1, np.full(51, f0), np.full(51, f1), 0.01)
    assert numba_res[1] == pytest.approx(first_step, rel=1e-12)


def test_a_vector_bond_audit_takes_readonly_and_strided_samples(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setenv("WINDTWIN_KERNEL", "numba")
    audit = BondAudit(Bond("v", ("a", "e"), ("b", "f")), 0.5)
    e = np.arange(6.0)
    e.flags.writeable = False
    audit.update(e, np.ones(12)[::2])
    audit.update(e + 1.0, 2.0 * np.ones(6))
    # residual |e0.(f1 - f0) - f0.(e1 - e0)| h / 2 = |15 - 6| / 4
    assert audit.energy_residual == pytest.approx(9.0 / 4.0) and audit.steps == 1


# -- the offline master's inputs from the codec's buffer ---------------------------------------
def test_the_inputs_read_from_the_codecs_buffer_are_those_decoded_from_its_payloads(twin):
    codec = twin.codec
    rng = np.random.default_rng(11)
    outputs = {n: {k: v + rng.normal(size=np.shape(v)) for k, v in twin.units[n].outputs().items()}
               for n in twin.wiring.node_names}
    payloads = {twin.wiring.topic_of(n).name: codec.encode(n, outputs[n], 30_000_000) for n in outputs}
    assert codec.all_finite()
    for node in twin.wiring.node_names:
        decoded = codec.inputs(node, payloads, checked=True)
        direct = codec.encoded_inputs(node)
        assert type(direct) is type(decoded) is CheckedInputs and list(direct) == list(decoded)
        for port in decoded:
            assert direct[port].dtype == np.float64 and direct[port].flags.writeable
            assert direct[port].tobytes() == decoded[port].tobytes(), (node, port)
    # a later encode of one topic is what the next read sees; the arrays read before are copies
    reader = next(c.target[0] for c in twin.wiring.connections if c.source[0] == "aero")
    held = codec.encoded_inputs(reader)
    before = {k: v.copy() for k, v in held.items()}
    moved = {k: v + 1.0 for k, v in outputs["aero"].items()}
    codec.encode("aero", moved, 40_000_000)
    after = codec.encoded_inputs(reader)
    assert all(np.array_equal(held[k], before[k]) for k in held)
    changed = [p for p in after if not np.array_equal(after[p], before[p])]
    assert changed and all(twin.wiring.input_source(reader, p).source[0] == "aero" for p in changed)
    assert all(np.array_equal(after[p], before[p]) for p in after if p not in changed)


@pytest.mark.parametrize("stamp_ns", [0, 10_000_000, 999_999_999, 1_000_000_000, 1_234_567_891_011,
                                      (2**31 - 1) * 1_000_000_000 + 999_999_999])
def test_a_clock_payload_is_the_cdr_encoding_of_the_clock_message(stamp_ns):
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    assert clock_payload(stamp_ns) == cdr.encode("rosgraph_msgs/msg/Clock",
                                                 {"clock": {"sec": sec, "nanosec": nanosec}})


def test_a_clock_stamp_beyond_int32_seconds_is_refused_by_name():
    with pytest.raises(InputError, match="2147483648"):
        clock_payload(2**31 * 1_000_000_000)
