"""Drive a twin role from a live topic: a met mast or a lidar in place of the wind node.

`windtwin up --drive wind:=/mast/wind` brings the twin up with a `LiveStepper` in place of
the wind node (as `windtwin replay --drive wind` puts a bag's recording there). The source
publishes the role's message type (geometry_msgs/Vector3Stamped for the wind: x = wind speed
along the shaft, m/s; sensor_msgs/JointState with the twin's entry names for the controller)
with its own stamps, at its own rate.

How the lockstep stamps work for a live source. The twin's stamps stay its own (0, h, 2h,
...); the source's first sample defines the twin's time zero, t0 = its header stamp. The
payload of twin stamp t is the last sample whose source stamp is <= t0 + t (zero-order
hold, like every coupling of the twin), and it is sent only once a sample with a source
stamp >= t0 + t has arrived: one writer's samples arrive in order, so from then on no
sample for that instant can come any more. So

- the run is a function of the source's stamped samples alone, not of when they arrive or
  of the machine's load, and its recording, replayed with `windtwin replay --drive wind`,
  reproduces it byte for byte;
- the twin advances no faster than the source's clock (a 1 Hz mast lets 100 steps of 10 ms
  go every second, in a burst), and waits when the source stops: after `--timeout` seconds
  without a sample it reports the source missing, like a missing twin topic;
- a sample whose stamp does not grow is refused (counted in diagnostics `rejected`), as are
  a non-finite value and a JointState without the twin's entries;
- after a pause the twin goes on from its own time with the samples kept meanwhile; a reset
  takes the latest sample as the new time zero.

The source topic is outside the twin: it is subscribed best-effort (it matches a sensor's
best-effort and a reliable publisher alike) and whoever publishes on it drives the role.
"""

from __future__ import annotations

import bisect
from typing import Mapping

import numpy as np

from windtwin.bag import cdr
from windtwin.errors import InputError


def outputs_from_message(topic, dims: Mapping[str, int], msg: dict) -> dict[str, np.ndarray]:
    """The producer's output ports from one decoded message of its topic (the codec's inverse,
    entries looked up by name)."""
    out = {}
    for port, places in topic.port_fields().items():
        group, fld = places[0]
        if group is None:
            out[port] = np.array([float(msg["vector"][fld])])
            continue
        names = list(msg["name"])
        values = list(msg[fld])
        wanted = group.expand(dims)
        try:
            picked = [float(values[names.index(name)]) for name in wanted]
        except (ValueError, IndexError):
            raise InputError(f"{topic.name} entry", wanted[0], f"the twin's entries with a {fld} "
                             f"(the message has {names[:8]})") from None
        out[port] = np.array(picked)
    return out


class LiveStepper:
    """Lockstep stepper of node `role` fed by the live topic `source` (see the module docstring)."""

    def __init__(self, twin, role: str, source: str):
        self.role, self.source = role, source
        self.step_ns = int(twin.step_ns)
        self.topic = twin.wiring.topic_of(role)
        self.type = self.topic.type
        self.codec, self.dims = twin.codec, twin.plan.dims
        self.stamps: list[int] = []  # source stamps, growing
        self.samples: list[dict[str, np.ndarray]] = []
        self.t0: int | None = None
        self.rejected: list[str] = []

    def offer(self, payload: bytes) -> None:
        """A sample from the source."""
        try:
            msg = cdr.decode(self.type, payload)
            stamp = cdr.stamp_ns(msg["header"]["stamp"])
            values = outputs_from_message(self.topic, self.dims, msg)
        except (InputError, ValueError, KeyError) as exc:
            self.rejected.append(f"{self.source}: {exc}")
            return
        if self.stamps and stamp <= self.stamps[-1]:
            self.rejected.append(f"{self.source}: stamp {stamp} ns does not follow {self.stamps[-1]} ns")
            return
        if not all(np.isfinite(v).all() for v in values.values()):
            self.rejected.append(f"{self.source}: a value that is not finite at {stamp} ns")
            return
        if self.t0 is None:
            self.t0 = stamp
        self.stamps.append(stamp)
        self.samples.append(values)

    def available(self, stamp_ns: int) -> bool:
        return self.t0 is not None and self.stamps[-1] >= self.t0 + stamp_ns

    def _at(self, stamp_ns: int) -> dict[str, bytes]:
        index = bisect.bisect_right(self.stamps, self.t0 + stamp_ns) - 1
        outputs = self.samples[index]
        if index > 0:  # the older samples are no longer needed
            del self.stamps[:index], self.samples[:index]
        return {self.topic.name: self.codec.encode(self.role, outputs, stamp_ns)}

    def initial(self) -> dict[str, bytes]:
        return self._at(0)

    def step(self, k: int, payloads: Mapping[str, bytes]) -> dict[str, bytes]:
        return self._at((k + 1) * self.step_ns)

    def final(self, k: int, payloads: Mapping[str, bytes]) -> None:
        return None

    def restart(self) -> None:
        """A reset: the latest sample is the new time zero."""
        self.t0 = self.stamps[-1] if self.stamps else None
        del self.stamps[:-1], self.samples[:-1]
