"""A new subsystem joins the twin through the wiring table and its own class alone.

The module below is everything a developer writes to add a pitch actuator between the
controller and the aero unit: the unit's class and three rows of wiring (its node, its topic,
its connections; the connection into `aero.pitch` replaces the controller's). Nothing else in
windtwin changes, yet the offline master, the single-process and the six-plus-one-process
bring-ups run it, and their bags are byte-identical. The actuator is a first-order lag
(time constant tau) started away from its command, so its published pitch has a known form,
p(t) = p0 exp(-t / tau) for a zero command (the toy controller's pitch), which the test
checks against the bag.
"""

import math
import os
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from windtwin.bag.cdr import decode
from windtwin.bag.reader import payload_digest, read_messages
from windtwin.bag.writer import BagWriter
from windtwin.cosim.master import Master

EXTENSION = '''
"""A pitch actuator: first-order lag between the pitch command and the blades."""
import math

import numpy as np

from windtwin.cosim.subsystem import Port, Subsystem
from windtwin.cosim.wiring import JOINT_STATE, Connection, Entries, Node, Topic
from windtwin_ros.toy import TOY_WIRING, plan_toy_twin


class PitchActuator(Subsystem):
    name = "actuator"
    input_ports = (Port("pitch_command", "signal", "rad", 1, "pitch demand"),)
    output_ports = (Port("pitch", "signal", "rad", 1, "actuated pitch"),
                    Port("pitch_rate", "signal", "rad/s", 1, "pitch rate"))

    def __init__(self, tau: float, pitch: float = 0.0):
        self.tau, self.pitch, self.rate = float(tau), float(pitch), 0.0

    def outputs(self):
        return {"pitch": np.array([self.pitch]), "pitch_rate": np.array([self.rate])}

    def do_step(self, t_ns, h_ns, u):
        h = h_ns * 1e-9
        command = float(u["pitch_command"][0])
        new = command + (self.pitch - command) * math.exp(-h / self.tau)  # exact for a held command
        self.rate, self.pitch = (new - self.pitch) / h, new


WIRING = TOY_WIRING.extended(
    nodes=[Node("actuator", __name__ + ":PitchActuator", "pitch actuator")],
    topics=[Topic("actuator/state", JOINT_STATE, "actuator",
                  entries=(Entries("pitch", position="pitch", velocity="pitch_rate"),))],
    connections=[Connection(("controller", "pitch"), ("actuator", "pitch_command")),
                 Connection(("actuator", "pitch"), ("aero", "pitch"))],
)


def plan(config):
    p = plan_toy_twin(config)
    p.wiring = __name__ + ":WIRING"
    p.specs["actuator"] = {"tau": 0.25, "pitch": 0.1}
    return p
'''

TAU, P0 = 0.25, 0.1


@pytest.fixture()
def extension(tmp_path, monkeypatch):
    module = tmp_path / "pitch_actuator_ext.py"
    module.write_text(textwrap.dedent(EXTENSION))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    sys.modules.pop("pitch_actuator_ext", None)
    import pitch_actuator_ext

    return pitch_actuator_ext


def _actuator_pitch(bag: Path):
    t, p = [], []
    for msg in read_messages(str(bag), ["/wt1/actuator/state"]):
        m = decode("sensor_msgs/msg/JointState", msg.payload)
        t.append(msg.log_time_ns * 1e-9)
        p.append(m["position"][0])
    return np.array(t), np.array(p)


def test_new_subsystem_runs_offline_through_the_table(extension, tmp_path):
    twin = extension.plan({"duration_s": 1.0}).twin()
    assert set(twin.wiring.waits("aero")) == {"wind/inflow", "drivetrain/state", "actuator/state", "rotor/state"}
    assert twin.wiring.readers("actuator/state") == ("aero",)
    bag = tmp_path / "offline.mcap"
    writer = BagWriter(str(bag))
    result = Master(twin).run(twin.n_steps, writer=writer)
    writer.close()
    assert result.stopped is None and result.steps == 100
    t, p = _actuator_pitch(bag)
    assert len(t) == 101
    np.testing.assert_allclose(p, P0 * np.exp(-t / TAU), rtol=1e-12, atol=1e-15)
    # the aero unit's held pitch is the actuator's output of the step before
    assert twin.units["aero"].u["pitch"][0] == pytest.approx(P0 * math.exp(-0.99 / TAU), rel=1e-12)


@pytest.mark.ros
@pytest.mark.slow
def test_new_subsystem_live_byte_identical_between_layouts(extension, tmp_path):
    pytest.importorskip("rclpy")
    from windtwin_ros import bringup

    twin = extension.plan({"duration_s": 1.0}).twin()
    offline = tmp_path / "offline.mcap"
    writer = BagWriter(str(offline))
    Master(twin).run(twin.n_steps, writer=writer)
    writer.close()
    topics = [f"/wt1/{t.name}" for t in twin.wiring.topics] + ["/clock"]
    digests = {"offline": payload_digest(str(offline), topics=topics)}
    domain = 120 + os.getpid() % 60
    for layout in ("single", "processes"):
        bag = tmp_path / f"{layout}.mcap"
        summary = bringup.run(None, layout=layout, duration=1.0, record=str(bag), domain_id=domain,
                              twin_factory="pitch_actuator_ext:plan", echo=None)
        assert summary.exit_code == 0, summary.format()
        assert summary.steps == 100
        assert summary.recorded["/wt1/actuator/state"] == 101
        digests[layout] = payload_digest(str(bag), topics=topics)
    for topic in topics:  # per topic first, so a failure names the topic
        per = {k: payload_digest(str(tmp_path / f"{k}.mcap"), topics=[topic]) for k in digests}
        assert len(set(per.values())) == 1, (topic, per)
    assert digests["single"] == digests["offline"] == digests["processes"]
