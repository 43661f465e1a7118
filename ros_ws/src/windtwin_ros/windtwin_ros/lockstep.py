"""The lockstep rule of a twin node, without ROS: buffer payloads by stamp, step when complete.

At step k a node waits until it holds, for the stamp t_k = k h, one payload on every topic it
waits for; it then computes step k (inputs of t_k only) and publishes its outputs stamped
t_{k+1}. Payloads of later stamps that arrive early are kept by stamp, so the result does not
depend on the arrival order (docs/design.md, co-simulation contract; coupling-notes.md,
"determinism comes from the data"). This module holds that bookkeeping and the stepper
protocol; `windtwin_ros.twin_io` binds a core unit to it and `windtwin_ros.node` wraps it in
an rclpy node.

Two things let a run be held and restarted without losing determinism
(`windtwin_ros.control` decides when):

- a hold: `hold = K` keeps the node from computing step K (it has published t_K and waits);
  the stall watchdog is off while the node stands at its hold, and pacing starts again from
  the moment the hold is lifted;
- epochs: `restart()` begins the run again at stamp 0 (epoch + 1). Each topic's epoch is
  counted from its own stream: a run has one stamp 0 per topic, so the n-th stamp 0 on a
  topic opens its run n, and the stamps after it (one writer's messages arrive in order)
  belong to that run. Payloads are filed by
  (epoch, stamp), so messages of the new run that arrive before this node has finished the
  old one wait for it, and late ones of the old run are never mixed into the new.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Mapping, Protocol

import numpy as np

from windtwin.bag.cdr import header_stamp_ns

NS_PER_S = 1_000_000_000


class Stepper(Protocol):
    """What a lockstep node drives: stamp-0 payloads, then one call per step."""

    def initial(self) -> dict[str, bytes]:
        """Payloads (topic -> bytes) of stamp 0."""

    def step(self, k: int, payloads: Mapping[str, bytes]) -> dict[str, bytes]:
        """Compute step k from the payloads of stamp t_k; return the payloads of t_{k+1}."""

    def final(self, k: int, payloads: Mapping[str, bytes]) -> None:
        """See the payloads of the last stamp t_k (k = n_steps); nothing is published."""

    # Optional: `available(stamp_ns) -> bool` (the stepper can produce the payloads of that
    # stamp now; a live source says no until its sample is in) and `restart()` (back to the
    # plan's initial state, before the stamp-0 payloads of a new epoch).


@dataclass
class StepStats:
    """Wall-clock figures of a node: step rate and pacing lateness (s)."""

    started: float = 0.0
    steps: int = 0
    lateness: list[float] = field(default_factory=list)
    window: list[float] = field(default_factory=list)  # wall times of the recent steps

    def record(self, now: float, lateness: float | None) -> None:
        self.steps += 1
        self.window.append(now)
        if len(self.window) > 200:
            del self.window[:100]
        if lateness is not None:
            self.lateness.append(lateness)

    def rate_hz(self) -> float:
        if len(self.window) < 2 or self.window[-1] <= self.window[0]:
            return 0.0
        return (len(self.window) - 1) / (self.window[-1] - self.window[0])

    def lateness_ms(self, q: float) -> float:
        if not self.lateness:
            return 0.0
        return float(np.percentile(self.lateness, q)) * 1e3


def parse_pace(value) -> float:
    """Pace as a factor of real time: 'max' -> 0 (no pacing), 'realtime' -> 1, or a factor
    within the `pace_factor` bound (windtwin.bounds)."""
    from windtwin.bounds import bound
    from windtwin.errors import InputError

    text = str(value).strip().lower()
    if text in ("max", "0", "0.0", ""):
        return 0.0
    if text in ("realtime", "real-time", "rt"):
        return 1.0
    try:
        factor = float(text)
    except ValueError:
        factor = float("nan")
    if not np.isfinite(factor) or not bound("pace_factor").contains(factor):
        raise InputError("pace", value, f"max, realtime or {bound('pace_factor').expected()}")
    return factor


class Lockstep:
    """The per-node state machine of the lockstep exchange.

    waits: topics (relative names) that must carry stamp t_k before step k; n_steps: steps
    of the run (stamps 0 .. n_steps are published); pace: factor of real time (0 = as fast as
    possible). `offer()` files a received payload, `ready()` says whether step k can run,
    `advance()` runs it and returns the payloads to publish with the wall time they are due.
    """

    def __init__(self, stepper: Stepper, waits: list[str], step_ns: int, n_steps: int, pace: float = 0.0,
                 clock: Callable[[], float] = time.perf_counter):
        self.stepper = stepper
        self.waits = list(waits)
        self._wait_set = frozenset(self.waits)
        self.step_ns = int(step_ns)
        self.n_steps = int(n_steps)
        self.pace = float(pace)
        self.clock = clock
        self.k = 0
        self.epoch = 0
        self.hold: int | None = None  # step not to compute (None: run to the end)
        self.buffer: dict[tuple[int, int], dict[str, bytes]] = {}  # (epoch, stamp) -> topic -> payload
        self._zeros: dict[str, int] = {}  # topic -> stamp-0 messages received (runs begun)
        self.started = False
        self.t0_wall = 0.0
        self.last_progress = 0.0
        self.last_slot: dict[str, bytes] = {}  # payloads of the step computed last
        self.rejected: list[str] = []  # payloads refused (bad stamp, duplicate, stale)
        self.stats = StepStats()

    @property
    def done(self) -> bool:
        """Every step computed and the neighbours' last stamp seen."""
        return self.started and self.k > self.n_steps

    @property
    def stamp_ns(self) -> int:
        """Stamp the node waits for (t_k)."""
        return self.k * self.step_ns

    @property
    def held(self) -> bool:
        """The node stands at its hold (it computes nothing until the hold moves or goes); a node
        held at 0 before its start begins held."""
        return self.hold is not None and self.k >= self.hold

    def set_hold(self, hold: int | None) -> None:
        """Hold before step `hold` (None: run on). Lifting a hold restarts the pacing clock and
        the stall watchdog from now, so neither counts the time spent held."""
        was_held = self.held
        self.hold = None if hold is None else int(hold)
        if was_held and not self.held:
            now = self.clock()
            self.last_progress = now
            if self.k > 0:
                self.t0_wall = now - self.k * self.step_ns / NS_PER_S / self.pace if self.pace > 0 else now

    def restart(self) -> dict[str, bytes]:
        """Begin the run again at stamp 0 in the next epoch; returns the stamp-0 payloads.

        Payloads of the old epoch still buffered are dropped; those of the new one are kept."""
        self.epoch += 1
        self.k = 0
        self.buffer = {key: slot for key, slot in self.buffer.items() if key[0] >= self.epoch}
        getattr(self.stepper, "restart", lambda: None)()
        self.t0_wall = self.last_progress = self.clock()
        return self.stepper.initial()

    def start(self) -> dict[str, bytes]:
        """Payloads of stamp 0; starts the wall clock of pacing and of the stall watchdog."""
        self.started = True
        self.t0_wall = self.last_progress = self.stats.started = self.clock()
        return self.stepper.initial()

    def offer(self, topic: str, payload: bytes) -> None:
        try:
            stamp = header_stamp_ns(payload)
        except ValueError as exc:
            self.rejected.append(f"{topic}: {exc}")
            return
        if stamp % self.step_ns:
            self.rejected.append(f"{topic}: stamp {stamp} ns is not a multiple of the step {self.step_ns} ns")
            return
        zeros = self._zeros.get(topic, 0)
        # the n-th stamp 0 on a topic opens its run n (a reset, control.RESET); other stamps
        # belong to the topic's latest run
        epoch = zeros if stamp == 0 else (zeros - 1 if zeros > 1 else 0)
        if epoch < self.epoch or (epoch == self.epoch and stamp < self.k * self.step_ns):
            self.rejected.append(f"{topic}: stale stamp {stamp} ns (waiting for {self.stamp_ns} ns)")
            return
        if epoch > self.epoch + 1:
            self.rejected.append(f"{topic}: second message for stamp {stamp} ns")
            return
        if stamp == 0:
            self._zeros[topic] = zeros + 1
        slot = self.buffer.setdefault((epoch, stamp), {})
        if topic in slot:
            self.rejected.append(f"{topic}: second message for stamp {stamp} ns")
            return
        slot[topic] = payload

    def ready(self) -> bool:
        """Step k can run (k < n_steps), or the last stamp is complete (k = n_steps)."""
        k = self.k
        if not self.started or k > self.n_steps or (self.hold is not None and k >= self.hold):
            return False
        slot = self.buffer.get((self.epoch, k * self.step_ns))
        if slot is None or len(slot) < len(self._wait_set) or not slot.keys() >= self._wait_set:
            return False
        return self.k == self.n_steps or self._available((self.k + 1) * self.step_ns)

    def _available(self, stamp_ns: int) -> bool:
        available = getattr(self.stepper, "available", None)
        return available is None or available(stamp_ns)

    def missing(self) -> list[str]:
        """Topics without a payload for the stamp the node waits for (and the stepper's own
        source when it has nothing for the next stamp yet)."""
        slot = self.buffer.get((self.epoch, self.stamp_ns), {})
        missing = [t for t in self.waits if t not in slot]
        if self.k < self.n_steps and not self._available((self.k + 1) * self.step_ns):
            missing.append(getattr(self.stepper, "source", "the stepper's source"))
        return missing

    def advance(self) -> tuple[dict[str, bytes], float]:
        """Run step k; returns (payloads of t_{k+1}, wall time they are due; 0 = now).

        At k = n_steps it only hands the last stamp to `stepper.final` and returns nothing.
        """
        slot = self.last_slot = self.buffer.pop((self.epoch, self.stamp_ns))
        if self.k == 0:
            # Pacing counts from the moment the whole graph runs (all stamp-0 inputs are here),
            # not from this node's own start, which may precede its neighbours' by seconds.
            self.t0_wall = self.clock()
        elif self.k == 1 and self.pace > 0:
            # ... and again once the loop has closed: this node's stamp-0 inputs say only that its
            # own producers have started. Stamp 1 of every input means that each of them has
            # stepped once, so the nodes that feed them are running too. A node still in its
            # start barrier held step 1 back by up to 1.2 s (6-process runs, 4 of 10), and every
            # step after it counted late until the run caught up (p99 0.5-1.7 s over 8 s).
            self.t0_wall = max(self.t0_wall, self.clock() - self.step_ns / NS_PER_S / self.pace)
        if self.k == self.n_steps:
            self.stepper.final(self.k, slot)
            self.k += 1
            return {}, 0.0
        out = self.stepper.step(self.k, slot)
        self.k += 1
        due = self.t0_wall + self.k * self.step_ns / NS_PER_S / self.pace if self.pace > 0 else 0.0
        return out, due

    def mark_published(self, due: float) -> None:
        now = self.clock()
        self.last_progress = now
        self.stats.record(now, (now - due) if due > 0 else None)

    def stalled_for(self) -> float:
        """Wall seconds since the last step (0 before the start, at the end and while held)."""
        if not self.started or self.done or self.held:
            return 0.0
        return self.clock() - self.last_progress


def sleep_until(due: float, clock: Callable[[], float] = time.perf_counter) -> None:
    """Sleep until wall time `due` (coarse sleep, then a short spin for the last 0.3 ms)."""
    while True:
        left = due - clock()
        if left <= 0:
            return
        if left > 3e-4:
            time.sleep(left - 2e-4)
