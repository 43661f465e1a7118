"""In-process delivery of the coupling topics between twin nodes that share one executor.

rclcpp has intra-process communication (`use_intra_process_comms`): a message between two nodes
of one process is handed over in memory, and DDS carries it only to the subscribers outside.
rclpy has no such thing, so every payload between the six nodes of `up --layout single` went
through Fast DDS: a write, the reader's history, the EventsExecutor's event and a take, for each
of the 13 readers of a step. On this machine a raw payload published to one subscriber in the
same process cost 34 us of the one core, against 3.6 us with no subscriber (2026-12-25).

`IntraProcess` is the same idea for the twin. The bring-up of a process that holds several nodes
of a turbine (`--layout single`, `--layout turbines`) makes one and names the nodes it will hold.
A node whose input is produced by one of them reads that topic from here and opens no DDS
subscription for it. Every payload is still published to DDS, so a recorder, a monitor,
Foxglove or `ros2 topic echo` sees the same topics as before.

A payload goes out in a task of the executor, not from inside the publishing node's step:
the node finishes its step first, and the executor runs whatever else is due (a recorder's take,
a timer, a control command) between two rounds of delivery. The lockstep files payloads by stamp
(`windtwin_ros.lockstep`), so the order of delivery does not change the result.

What does change:
- A process holds the producer and the reader, so no other writer can feed a coupling topic
  that is read from here. A foreign writer on such a topic is not read by the twin at all.
  A recorder still guards every topic it records (`windtwin_ros.guard`).
- The start barrier waits for DDS matches only on the topics that cross the process boundary.
  A node waits instead until its in-process readers are all here: the twin nodes (they
  subscribe as they are built) and, for the pacing topic, the bring-up's supervisor once it has
  looked at the domain (`expect_reader`).
"""

from __future__ import annotations

from typing import Callable, Iterable


class IntraProcess:
    """The in-process exchange of one process's twin nodes (full node names, `/wt1/aero`).

    executor: the executor the nodes spin in (its `create_task` runs each round of delivery).
    """

    def __init__(self, executor, nodes: Iterable[str]):
        self.executor = executor
        self.nodes = frozenset(nodes)
        self.readers: dict[str, list[Callable[[bytes], None]]] = {}  # full topic -> callbacks
        self.others: dict[str, int] = {}  # full topic -> readers that are not twin nodes (the supervisor)
        self._queue: list[tuple[Callable[[bytes], None], bytes]] = []
        self._scheduled = False
        self.delivered = 0

    def expect_reader(self, topic: str) -> None:
        """A reader other than a twin node will subscribe to `topic` here: its producer's start
        barrier waits for it."""
        self.others[topic] = self.others.get(topic, 0) + 1

    def holds(self, namespace: str, names: Iterable[str]) -> bool:
        """One of these nodes (a producer and its replayer, `aero`, `aero_drive`) is in this process."""
        prefix = namespace.rstrip("/")
        return any(f"{prefix}/{name}" in self.nodes for name in names)

    def subscribe(self, topic: str, callback: Callable[[bytes], None]) -> None:
        self.readers.setdefault(topic, []).append(callback)

    def unsubscribe(self, callbacks: Iterable[Callable[[bytes], None]]) -> None:
        """Forget these callbacks (a node being destroyed); payloads already queued for them are dropped."""
        gone = set(map(id, callbacks))
        for topic, readers in self.readers.items():
            readers[:] = [cb for cb in readers if id(cb) not in gone]
        self._queue = [(cb, p) for cb, p in self._queue if id(cb) not in gone]

    def readers_of(self, topic: str) -> int:
        return len(self.readers.get(topic, ()))

    def publish(self, topic: str, payload: bytes) -> None:
        """Queue `payload` for this process's readers of `topic` (bytes: shared, never written)."""
        readers = self.readers.get(topic)
        if not readers:
            return
        self._queue.extend((cb, payload) for cb in readers)
        if not self._scheduled:
            self._scheduled = True
            self.executor.create_task(self._deliver)

    def _deliver(self) -> None:
        """One round: the payloads queued so far. What their readers publish goes in the next round."""
        self._scheduled = False
        batch, self._queue = self._queue, []
        self.delivered += len(batch)
        for callback, payload in batch:
            callback(payload)
