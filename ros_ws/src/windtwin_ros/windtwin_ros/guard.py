"""Only the producer the wiring names may feed a twin topic: the guard of one subscription.

A twin topic has exactly one legitimate writer: the node the wiring table names as its
producer (or the replayer standing in for it, `<role>_drive`), in the turbine's namespace.
Anything else publishing on it — a stray script, a second copy of a node, a hostile process on
the domain — is an intruder, and what it sends must never reach a unit or the bag.

rclpy 7.1.6 (Jazzy, these wheels) does not say which writer sent a message: its message info
holds timestamps and sequence numbers only, and the EventsExecutor the twin uses delivers no
message info at all. What DDS does say is which writers the participant has
discovered (the graph) and when a writer is matched with a reader (the subscription's
`matched` event, with how many writers are matched now). So the guard

- at the start barrier pins the one writer it expects (its endpoint GID, from the graph) and
  refuses to start when any other writer is on the topic or has ever been matched;
- after that, treats a second match (the event's total count above one) or a message that
  arrives while more than one writer is matched as an intrusion: the message is dropped, the
  intruder is named (node, namespace, GID) from the graph, and the owner stops the run, since
  from then on no message on that topic can be told apart from a forged one.

How many writers are matched is read from the subscription once, when the barrier pins the
producer, and then kept from the matched events' current count. Once pinned the node is in its
executor, so no matched event is missed; a count other than one is checked against the
subscription before it is called an intrusion.

The matched event can come a moment late. Fast DDS 2.14 adds a writer to the reader
(`RTPSReader::matched_writer_add`, in `EDP::pairing_writer_proxy_with_any_local_reader`) and
only then calls the reader's listener that queues the event, so the writer's first message can
reach the executor just before it (a clean CI run saw a forged reset applied that way once).
The graph learns of the writer earlier: `PDP::addWriterProxyData` tells the participant
listener (rmw's graph cache) before `EDPBasePUBListener::add_writer_from_change` pairs it with
the reader. So a guard made with `graph_count=True` also asks the graph how many writers the
topic has, at every message, and more than one is an intrusion (fewer than one is the
producer gone with its last messages still queued). That call counts through every writer of
the domain (`get_count_publishers`: 2.4 us a call in a quiet graph, 7 us in a running twin's),
so it is for the topics whose messages are rare and change the run: the control topic. On the
coupling topics (13 messages a step) it would cost about 90 us a step in one process, and more
in a farm, so there the window stays: a forged message sent the moment its writer matches can
be used in one step before the run stops as tampered.
"""

from __future__ import annotations

from dataclasses import dataclass, field


def gid_text(gid) -> str:
    return "".join(f"{b:02x}" for b in gid)


@dataclass
class ProducerGuard:
    """Guard of one subscription: topic (full name), the legitimate producer's node names."""

    topic: str
    namespace: str
    producers: tuple[str, ...]
    subscription: object = None  # the rclpy Subscription (get_publisher_count)
    node: object = None  # the rclpy Node (graph queries)
    pinned: str | None = None
    matched_total: int = 0
    matched_now: int = 0  # writers matched now: read at pin(), then from the matched events
    graph_count: bool = False  # also count the topic's writers in the graph at every message
    intrusion: str = ""
    intruders: list[str] = field(default_factory=list)

    # -- events -----------------------------------------------------------------------------
    def on_matched(self, info) -> None:
        """The subscription's matched event (rclpy QoSSubscriptionMatchedInfo)."""
        self.matched_total = max(self.matched_total, int(info.total_count))
        self.matched_now = int(info.current_count)
        if self.pinned is not None and self.matched_total > 1 and not self.intrusion:
            self._intrude(f"a second publisher matched {self.topic}")

    def admit(self) -> bool:
        """Whether a message that has just arrived may be used (called before it is filed)."""
        if self.intrusion:
            return False
        if self.pinned is None:
            return True  # before the barrier: checked when the barrier pins the producer
        if self.matched_now != 1:
            self.matched_now = self.subscription.get_publisher_count()
            if self.matched_now != 1:
                self._intrude(f"{self.matched_now} publishers matched on {self.topic}")
                return False
        if self.graph_count:
            writers = self.node.handle.get_count_publishers(self.topic)
            if writers > 1:
                self._intrude(f"{writers} publishers on {self.topic} in the graph")
                return False
        return True

    # -- the barrier --------------------------------------------------------------------------
    def pin(self) -> bool | None:
        """Pin the producer's writer; False (and `intrusion` set) when the topic is not clean,
        None while the graph cannot name the writers yet (`unnamed`: ask again later)."""
        if self.unnamed():
            return None
        legit, foreign = self._publishers()
        if foreign:
            self._intrude(f"foreign publisher on {self.topic}", foreign)
            return False
        if len(legit) != 1:
            self._intrude(f"{len(legit)} publishers named {self.producers[0]} on {self.topic}",
                          [f"{name} (gid {gid})" for name, gid in legit])
            return False
        if self.matched_total > 1:
            self._intrude(f"{self.matched_total} publishers have matched {self.topic} before the start")
            return False
        self.pinned = legit[0][1]
        self.matched_now = self.subscription.get_publisher_count()
        return True

    def unnamed(self) -> bool:
        """The graph cannot name the topic's writers yet: it shows none (a message can come before
        the graph has the writer's endpoint: a recorder refused a twin topic as "0 publishers
        named wind" once in a test run, 2026-12-25), or one whose node it does not know yet (it
        learns endpoints before node names)."""
        infos = self.node.get_publishers_info_by_topic(self.topic)
        return not infos or any(info.node_name == "_NODE_NAME_UNKNOWN_" for info in infos)

    def _publishers(self) -> tuple[list[tuple[str, str]], list[str]]:
        legit, foreign = [], []
        for info in self.node.get_publishers_info_by_topic(self.topic):
            full = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
            gid = gid_text(info.endpoint_gid)
            if info.node_namespace == self.namespace and info.node_name in self.producers:
                legit.append((full, gid))
            else:
                foreign.append(f"{full} (gid {gid})")
        return legit, foreign

    def rename(self) -> None:
        """Look the intruders' names up again (the graph learns a node's name after its writer)."""
        before = list(self.intruders)
        self._intrude(self.intrusion.split(":", 1)[0])
        if not self.intruders and before:  # it has gone meanwhile: keep what was known of it
            self.intruders = before
            self.intrusion = f"{self.intrusion.split(':', 1)[0]}: {'; '.join(before)}"

    def _intrude(self, what: str, named: list[str] | None = None) -> None:
        if named is None:
            legit, named = self._publishers()
            named += [f"{n} (gid {g})" for n, g in legit if g != self.pinned]
        self.intruders = named
        who = "; ".join(named) if named else "not yet in the graph"
        self.intrusion = f"{what}: {who}"
