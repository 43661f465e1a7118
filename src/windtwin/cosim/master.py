"""The offline master: the twin's units coupled at a fixed rate, exactly as the nodes are.

Jacobi lockstep (libcosim's fixed-step master; FMI 2.0 co-simulation with inputs held): at
step k every unit reads the messages all the others published for step k, advances to k + 1
with those inputs held and publishes its outputs stamped k + 1. Who reads whom, and which ports
form the power bonds it audits, come from the twin's wiring table (`windtwin.cosim.wiring`).
The master goes through the same topic codec as the ROS nodes, so its messages are the very
bytes the distributed twin publishes; `windtwin simulate` records them to MCAP. A unit's inputs
are the values of those messages, read from the codec's buffer of what it just encoded
(`TopicCodec.encoded_inputs`) rather than decoded from their bytes.

Each step checks every output finite once (the codec's check over all the values it encoded,
and the few ports no topic carries) before any unit reads them; the inputs it takes from
those values therefore reach the units as `CheckedInputs`, which their own `check_inputs`
passes without a second look (a ROS node decodes and checks what it receives in full).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Generator

import numpy as np

from windtwin.cosim.bonds import BondAudit
from windtwin.cosim.codec import clock_payload
from windtwin.cosim.subsystem import entries_finite
from windtwin.cosim.wiring import CLOCK, CLOCK_TOPIC, absolute
from windtwin.errors import RecordingError, SimulationError


@dataclass
class RunResult:
    """What a run produced: time (s), every output of every unit per step end, the audit."""

    t: np.ndarray
    outputs: dict[str, dict[str, np.ndarray]]
    audits: dict[str, BondAudit]
    steps: int
    wall_s: float
    share_s: dict[str, float] = field(default_factory=dict)
    stopped: SimulationError | None = None

    @property
    def energy_residual(self) -> float:
        return float(sum(a.energy_residual for a in self.audits.values()))

    def series(self, node: str, port: str, index: int = 0) -> np.ndarray:
        return self.outputs[node][port][:, index]


class Master:
    """Couples a Twin's units offline; optionally records every message to a bag.

    `run(n_steps, writer=None, on_step=None)`; writer is a windtwin.bag BagWriter (or any
    object with add_topic/write) that receives exactly what the ROS recorder would;
    on_step(k, audits) is called after the messages of step k are out.
    """

    def __init__(self, twin):
        self.twin = twin
        self.wiring = twin.wiring
        self.codec = twin.codec
        self.namespace = twin.namespace
        self.h = twin.step_ns * 1e-9

    def topic(self, rel: str) -> str:
        return absolute(self.namespace, rel)

    def run(self, n_steps: int, writer=None, on_step: Callable[[int, dict], None] | None = None,
            record_clock: bool = True, keep_history: bool = True) -> RunResult:
        """Run n_steps macro steps. keep_history=False keeps no per-step outputs (a long run that
        writes its bag streams: its memory does not grow with the duration)."""
        steps = self.steps(n_steps, writer, on_step, record_clock, keep_history)
        while True:
            try:
                next(steps)
            except StopIteration as done:
                return done.value

    def steps(self, n_steps: int, writer=None, on_step: Callable[[int, dict], None] | None = None,
              record_clock: bool = True, keep_history: bool = True) -> Generator[int, None, RunResult]:
        """The run as a generator: yields k after the messages of stamp k are out, returns the
        RunResult. Several generators stepped in turn run several turbines together (`run_farm`)."""
        order = self.wiring.node_names
        units = self.twin.units
        codec = self.codec
        topics = {n: self.wiring.topic_of(n).name for n in order}
        encode = [(n, topics[n]) for n in order]
        unencoded = [(n, p.name) for n in order for p in units[n].output_ports
                     if p.name not in codec.encoded_ports(n)]
        bonds = [_BondFeed(BondAudit(b, self.h)) for b in self.wiring.bonds]
        audits = {feed.audit.bond.name: feed.audit for feed in bonds}
        if writer is not None:
            for n in order:
                writer.add_topic(self.topic(topics[n]), self.wiring.topic_of(n).type)
            if record_clock:
                writer.add_topic(CLOCK_TOPIC, CLOCK)
        bag_topics = [(self.topic(topics[n]), topics[n]) for n in order]
        history: dict[str, dict[str, list]] = {n: {} for n in order}
        share = {n: 0.0 for n in order}
        times: list[float] = []
        steps_done = 0
        stopped = None
        wall0 = time.perf_counter()
        step_ns = self.twin.step_ns
        clock = time.perf_counter
        stepped = [(n, units[n].do_step) for n in order]
        encoded_inputs = codec.encoded_inputs
        for k in range(n_steps + 1):
            stamp = k * step_ns
            outputs = {n: units[n].outputs() for n in order}
            payloads = {topic: codec.encode(n, outputs[n], stamp) for n, topic in encode}
            # the values the codec encoded (`TopicCodec.all_finite`), then the ports no topic carries
            if not (codec.all_finite() and entries_finite([outputs[n][p] for n, p in unencoded])):
                bad = _first_nonfinite(outputs)
                stopped = SimulationError(bad[0], bad[1], stamp, "output is not finite")
                break
            if writer is not None:
                try:
                    for bag_topic, topic in bag_topics:
                        writer.write(bag_topic, payloads[topic], stamp)
                    if record_clock:
                        writer.write(CLOCK_TOPIC, clock_payload(stamp), stamp)
                except RecordingError as exc:
                    stopped = exc
                    break
            steps_done = k
            if keep_history:
                times.append(stamp * 1e-9)
                for n in order:
                    for port, value in outputs[n].items():
                        history[n].setdefault(port, []).append(np.asarray(value, dtype=float).ravel())
            for feed in bonds:
                feed.update(outputs)
            if on_step is not None:
                try:
                    on_step(k, audits)
                except RecordingError as exc:
                    stopped = exc
                    break
            yield k
            if k == n_steps:
                break
            try:
                for n, do_step in stepped:
                    t0 = clock()
                    # the values just encoded, read from the codec's buffer (the payloads' values),
                    # were all found finite above: the inputs need no second check
                    do_step(stamp, step_ns, encoded_inputs(n))
                    share[n] += clock() - t0
            except SimulationError as exc:
                stopped = exc
                break
        wall = time.perf_counter() - wall0
        arrays = {n: {p: np.array(v) for p, v in ports.items()} for n, ports in history.items()}
        return RunResult(np.array(times), arrays, audits, steps_done, wall, share, stopped)


def run_farm(masters: list[Master], n_steps: int, writer=None, on_step=None,
             keep_history: bool = True) -> list[RunResult]:
    """Several turbines' masters stepped together, stamp by stamp, into one bag (the first one
    records /clock). A turbine that stops (a fault) leaves the others running; its RunResult
    says why."""
    runs = [m.steps(n_steps, writer, (lambda k, a, i=i: on_step(i, k, a)) if on_step else None,
                    record_clock=(i == 0), keep_history=keep_history) for i, m in enumerate(masters)]
    results: list[RunResult | None] = [None] * len(runs)
    live = list(range(len(runs)))
    while live:
        for i in list(live):
            try:
                next(runs[i])
            except StopIteration as done:
                results[i] = done.value
                live.remove(i)
    return results


class _BondFeed:
    """One bond's audit fed from the master's outputs: the effort and the flow of each step end."""

    def __init__(self, audit: BondAudit):
        self.audit = audit
        (self.e_node, self.e_port), (self.f_node, self.f_port) = audit.bond.effort, audit.bond.flow

    def update(self, outputs) -> None:
        self.audit.update(outputs[self.e_node][self.e_port], outputs[self.f_node][self.f_port])


def _first_nonfinite(outputs: dict[str, dict[str, np.ndarray]]):
    flat = np.concatenate([np.asarray(v, dtype=float).ravel() for ports in outputs.values() for v in ports.values()])
    if np.isfinite(flat).all():
        return None
    for node, ports in outputs.items():
        for port, value in ports.items():
            if not np.all(np.isfinite(value)):
                return node, port
    return None
