"""The twin's control surface: pause, resume, step N and reset, served while the twin runs.

Services (std_srvs only; the shape of simulation_interfaces' SetSimulationState,
StepSimulation, ResetSimulation and GetSimulationState on standard types), under the
turbine's namespace, served by the turbine's pacer node (the wind node, or the replayer
standing in for it):

| service | type | does |
| --- | --- | --- |
| `{ns}/twin/pause` | std_srvs/srv/Trigger | hold before the next step |
| `{ns}/twin/resume` | std_srvs/srv/Trigger | run on from a pause |
| `{ns}/twin/set_paused` | std_srvs/srv/SetBool | pause (true) or resume (false) |
| `{ns}/twin/step` | std_srvs/srv/Trigger | from a pause, run `step_count` steps (a parameter of the pacer node, default 1) and hold again |
| `{ns}/twin/reset` | std_srvs/srv/Trigger | every node rebuilds its unit from its spec and the lockstep restarts at stamp 0 (paused stays paused) |
| `{ns}/twin/state` | std_srvs/srv/Trigger | "running", "paused" or "finished", with the time, the step and the run (epoch) |

Std types carry no arguments, so the step count is the pacer's ROS parameter `step_count`
(`ros2 param set /wt1/wind step_count 50`), set before calling `step`; a Trigger returns at
once (the twin holds again after the steps: `state`, or the pacer's diagnostics message
"paused at t = ...", says when).

How the nodes agree. Only the pacer decides; it publishes each decision as a command on
`{ns}/twin/control` (a DiagnosticArray, one status, stamped with the simulated time of its
hold), which every other node of the turbine follows (subscribed and matched before the
first step, guarded like a twin topic: only the pacer may write it). A command names the
pacer step H at which the pacer holds. The lockstep makes the rest of the graph stop on its
own a fixed number of steps behind: a node at graph distance d from the pacer (the shortest
chain of "waits for" edges, `hold_offsets`) can compute up to step H + d and no further, so
that is where it holds. So a hold is a pure function of H and the wiring table, whatever the
timing:

- pause at H: every node holds at H + d; resume: the holds go;
- step N from a pause at H: holds at H + N + d;
- reset at H: every node first runs its old epoch to H + d (all it can compute), then
  restarts (`Lockstep.restart`: unit rebuilt, stamp 0, epoch + 1) and publishes its new
  stamp 0. Each node tells the epochs of its inputs from their own streams (a stamp 0 after
  earlier messages), so no message of one run is mixed into the other whatever arrives
  first.

The pacer refuses a reset within max(d) steps of the end (a node would have finished).
A reset command also carries the log-time offset of the new epoch in a recording (the old
epoch's last stamp plus one step, added to the earlier offsets), so a recorder
(`windtwin_ros.recorder`) keeps log times growing while the header stamps restart at 0.

Which setting changed when: the runtime settings (`windtwin.cosim.runtime`) are ROS
parameters of their nodes, applied at the node's next step and announced there in a
diagnostics status stamped with the first stamp they affect; commands are on the control
topic. Both are recorded.
"""

from __future__ import annotations

from dataclasses import dataclass

from windtwin.cosim.diagnostics import OK, diagnostics_payload, status

CONTROL_TOPIC = "twin/control"
SERVICE_PREFIX = "twin"
PAUSE, RESUME, SET_PAUSED, STEP, RESET, STATE = "pause", "resume", "set_paused", "step", "reset", "state"
HOLD, RUN = "hold", "run"  # command kinds besides RESET
STEP_COUNT = "step_count"


def pacer_role(wiring) -> str:
    """The node that paces a turbine and serves its controls: the first without inputs (the
    wind), else the first."""
    for name in wiring.node_names:
        if not wiring.inputs_of(name):
            return name
    return wiring.node_names[0]


def hold_offsets(wiring, pacer: str) -> dict[str, int]:
    """Graph distance of each node from the pacer along "waits for" edges: with the pacer held
    at step H a node can compute up to step H + d and no further."""
    producer = {t.name: t.producer for t in wiring.topics}
    d = {name: (0 if name == pacer else None) for name in wiring.node_names}
    for _ in wiring.node_names:
        for name in wiring.node_names:
            if name == pacer:
                continue
            ahead = [d[producer[t]] for t in wiring.waits(name) if d[producer[t]] is not None]
            if ahead and (d[name] is None or min(ahead) + 1 < d[name]):
                d[name] = min(ahead) + 1
    unreachable = [name for name, v in d.items() if v is None]
    if unreachable:
        raise ValueError(f"wiring: {', '.join(unreachable)} never wait(s) on the pacer {pacer}")
    return d


@dataclass(frozen=True)
class Command:
    """One decision of the pacer.

    kind: HOLD (pause, step), RUN (resume) or RESET; epoch: the run it applies in; hold: the
    pacer step to hold at (None for RUN); paused_after: a RESET leaves the new run held at 0;
    log_offset_ns: a RESET's log-time offset of the new epoch; clock_topic: where the pacer
    publishes simulated time ("" none), so a recorder offsets it with the same epochs.
    """

    kind: str
    epoch: int
    hold: int | None
    paused_after: bool = False
    log_offset_ns: int = 0
    clock_topic: str = ""

    def payload(self, node_name: str, step_ns: int) -> bytes:
        values = {"command": self.kind, "epoch": self.epoch,
                  "hold_step": -1 if self.hold is None else self.hold,
                  "paused_after": str(self.paused_after).lower(), "log_offset_ns": self.log_offset_ns,
                  "clock_topic": self.clock_topic}
        stamp = 0 if self.hold is None else self.hold * step_ns
        return diagnostics_payload(stamp, [status(node_name, OK, self.describe(step_ns), values)])

    def describe(self, step_ns: int) -> str:
        at = "" if self.hold is None else f" at t = {self.hold * step_ns / 1e9:.3f} s (step {self.hold})"
        if self.kind == RESET:
            return f"reset{at}: run {self.epoch + 1} starts at 0" + (" paused" if self.paused_after else "")
        return ("hold" + at) if self.kind == HOLD else "run"

    @classmethod
    def from_payload(cls, payload: bytes) -> "Command":
        from windtwin.bag.cdr import decode
        from windtwin.cosim.diagnostics import read_statuses
        from windtwin.cosim.wiring import DIAGNOSTIC_ARRAY

        values = read_statuses(decode(DIAGNOSTIC_ARRAY, payload))[0]["values"]
        hold = int(values["hold_step"])
        return cls(values["command"], int(values["epoch"]), None if hold < 0 else hold,
                   values.get("paused_after") == "true", int(values.get("log_offset_ns", 0)),
                   values.get("clock_topic", ""))


class CommandFollower:
    """Applies the pacer's commands, in order, to one node's lockstep (no ROS here).

    offset: the node's hold offset d; restart: called when the node must begin its next run
    (it restarts the lockstep and publishes the stamp-0 payloads). A command of a later epoch
    waits until this node has restarted into it.
    """

    def __init__(self, lockstep, offset: int, restart):
        self.lockstep = lockstep
        self.offset = int(offset)
        self.restart = restart
        self.queue: list[Command] = []

    def offer(self, command: Command) -> None:
        self.queue.append(command)
        self.apply()

    def apply(self) -> None:
        """Apply what can be applied now (call again after each step while a reset waits)."""
        ls = self.lockstep
        while self.queue:
            command = self.queue[0]
            if command.epoch > ls.epoch:
                return  # a later run's command: after this node's restart
            if command.epoch < ls.epoch:
                self.queue.pop(0)  # cannot happen with one ordered writer; ignore rather than misapply
                continue
            ls.set_hold(None if command.hold is None else command.hold + self.offset)
            if command.kind == RESET:
                if not ls.held:
                    return  # the old run still has steps this node can compute
                self.restart()
                ls.set_hold(self.offset if command.paused_after else None)
            self.queue.pop(0)


class Pacer:
    """The pacer's side of the control surface: turns service calls into commands (no ROS here).

    publish(command): sends a command on the control topic (and applies it to the pacer's
    own lockstep through its follower). max_offset: the largest hold offset of the turbine.
    """

    def __init__(self, lockstep, follower: CommandFollower, publish, max_offset: int, clock_topic: str = ""):
        self.lockstep = lockstep
        self.follower = follower
        self.publish = publish
        self.max_offset = int(max_offset)
        self.clock_topic = clock_topic
        self.log_offset_ns = 0

    def _where(self) -> str:
        ls = self.lockstep
        return f"t = {ls.stamp_ns / 1e9:.3f} s (step {ls.k} of {ls.n_steps}, run {ls.epoch + 1})"

    def _send(self, command: Command) -> None:
        self.publish(command)
        self.follower.offer(command)

    @property
    def finished(self) -> bool:
        return self.lockstep.k >= self.lockstep.n_steps

    def state(self) -> tuple[bool, str]:
        ls = self.lockstep
        if ls.done or self.finished:
            return True, f"finished at {self._where()}"
        if not ls.started:
            return True, "starting (waiting for the graph)" + (", paused at t = 0" if ls.held else "")
        return True, f"{'paused' if ls.held else 'running'} at {self._where()}"

    def pause(self) -> tuple[bool, str]:
        ls = self.lockstep
        if ls.held:
            return False, f"already paused at {self._where()}"
        if self.finished:
            return False, f"the run has finished ({self._where()})"
        self._send(Command(HOLD, ls.epoch, ls.k))
        return True, f"paused at {self._where()}"

    def resume(self) -> tuple[bool, str]:
        if not self.lockstep.held:
            return False, f"not paused ({self._where()})"
        self._send(Command(RUN, self.lockstep.epoch, None))
        return True, f"running from {self._where()}"

    def step(self, count: int) -> tuple[bool, str]:
        ls = self.lockstep
        if count < 1:
            return False, f"{STEP_COUNT} must be at least 1 (it is {count})"
        if not ls.held:
            return False, f"not paused ({self._where()}): pause first"
        if self.finished:
            return False, f"the run has finished ({self._where()})"
        target = min(ls.k + count, ls.n_steps)
        self._send(Command(HOLD, ls.epoch, target))
        return True, f"stepping {target - ls.k} steps to t = {target * ls.step_ns / 1e9:.3f} s"

    def reset(self) -> tuple[bool, str]:
        ls = self.lockstep
        if not ls.started:
            return False, "the twin has not started yet"
        hold = ls.k
        if hold + self.max_offset > ls.n_steps:
            return False, (f"too close to the end to reset ({self._where()}; the graph needs "
                           f"{self.max_offset} steps to stop)")
        self.log_offset_ns += (hold + self.max_offset + 1) * ls.step_ns
        paused = ls.held
        message = f"reset at {self._where()}: run {ls.epoch + 2} from t = 0" + (" (paused)" if paused else "")
        self._send(Command(RESET, ls.epoch, hold, paused, self.log_offset_ns, self.clock_topic))
        return True, message


class RunOffsets:
    """Log-time offsets of the runs of a recording, so that log times keep growing over resets.

    Each topic's runs are counted from its own stream as the lockstep counts them (the n-th
    stamp 0 opens run n); run n of a turbine starts at the `log_offset_ns` its pacer put in
    the n-th reset command on `{ns}/twin/control` (the clock topic follows the turbine whose
    commands name it). A message of a run whose offset is not known yet waits for it.
    """

    def __init__(self):
        self.offsets: dict[str, list[int]] = {}  # namespace -> offset of run 0, 1, ...
        self.clock_owner: dict[str, str] = {}  # clock topic -> namespace
        self._zeros: dict[str, int] = {}

    @staticmethod
    def control_namespace(topic: str) -> str | None:
        """The namespace of a control topic ('/wt1' for '/wt1/twin/control'), else None."""
        suffix = "/" + CONTROL_TOPIC
        return (topic[: -len(suffix)] or "/") if topic.endswith(suffix) else None

    def note(self, topic: str, command: Command) -> None:
        """A command seen on control topic `topic`."""
        ns = self.control_namespace(topic)
        table = self.offsets.setdefault(ns, [0])
        if command.clock_topic:
            self.clock_owner[command.clock_topic] = ns
        if command.kind == RESET and len(table) == command.epoch + 1:
            table.append(command.log_offset_ns)

    def run_of(self, topic: str, stamp_ns: int) -> int:
        """The run of a stamped message (call once per message, in arrival order)."""
        zeros = self._zeros.get(topic, 0)
        if stamp_ns == 0:
            self._zeros[topic] = zeros + 1
            return zeros
        return max(zeros - 1, 0)

    def offset(self, topic: str, run: int) -> int | None:
        """Log-time offset of run `run` of `topic` (None: its reset command has not come yet)."""
        if run == 0:
            return 0
        ns = self.clock_owner.get(topic)
        if ns is None:
            owners = [n for n in self.offsets if topic.startswith(n.rstrip("/") + "/")]
            ns = max(owners, key=len) if owners else None
        table = self.offsets.get(ns, [0])
        return table[run] if run < len(table) else None
