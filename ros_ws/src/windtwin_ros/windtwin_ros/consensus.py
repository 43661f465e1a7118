"""Every node of a turbine runs the same configuration: plan digests compared at the start barrier.

Nodes started on several hosts each read their own plan or parameters file; one started with
another wind speed would otherwise step in lockstep with the others and give another result. So
each node publishes the digest of its plan (`windtwin.cosim.plan.Plan.digest`, sha256 of the
plan's bytes) on the latched topic `{ns}/twin/plan` (RELIABLE, TRANSIENT_LOCAL, `plan_qos`), and
again every `REPEAT_S` wall seconds, so that a node that joins late gets every digest within
REPEAT_S, until its run has begun and every node has said it has all of them. The barrier also
takes what the subscription holds itself (`poll`): DDS signals "data available" only when a
reader goes from nothing unread to something, and rclpy's EventsExecutor misses that signal
for what arrives before the node is added to it, so a latched digest taken in that moment
would stay unread, and nothing after it signalled (seen here: a farm in one process never
completed its barrier). Its start barrier waits for the
digests of all nodes of its turbine. Each node also says how many digests it has seen. When
they differ, a node waits until every node's digest has come and every node says it has seen
all of them (or its start-up timeout has passed), so that the verdict does not depend on the
order they came in and no node is left waiting for the digest of one that has gone; then it
waits `LINGER_S` more (still repeating its own), then refuses with the line every node gives
alike: the odd node(s) (those outside the most common digest; a tie goes to the smaller
digest) and both digests; it exits with status 2.

The topic is not a twin coupling topic: it is not recorded and the bags stay as they were.
"""

from __future__ import annotations

from collections import Counter

from windtwin.cosim.wiring import DIAGNOSTIC_ARRAY

PLAN_TOPIC = "twin/plan"
DIGEST_KEY = "plan_digest"
SEEN_KEY = "digests_seen"
REPEAT_S = 0.5
READER_DEPTH = 100
LINGER_S = 4 * REPEAT_S
SHOWN = 16  # hex digits of a digest in messages (64 bits: enough to tell two plans apart)


def _count(text) -> int:
    """A node's digests-seen count as it announced it; 0 for anything but a plain integer."""
    return int(text) if isinstance(text, str) and text.isdigit() else 0


def plan_qos(depth: int = 1):
    """Latched: a writer keeps its last digest for readers that join later. A reader's history
    is shared by all writers of the (keyless) topic, so readers keep `READER_DEPTH`: with depth 1
    the digests of a turbine's six nodes overwrite each other before they are taken (seen with a
    farm in one process)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class PlanConsensus:
    """One node's part: publish its digest, collect the others' (by node name, `_drive` stripped)."""

    def __init__(self, node, digest: str, roles: tuple[str, ...]):
        from windtwin_ros.qos import message_class

        from rclpy.clock import Clock, ClockType

        self.digest = digest
        self.ns = node.get_namespace().rstrip("/")
        self.expected = {f"{self.ns}/{role}" for role in roles}
        self.own = node.get_fully_qualified_name()
        self.seen: dict[str, str] = {self.own.removesuffix("_drive"): digest}
        self.counts: dict[str, int] = {}  # node -> how many digests it says it has seen
        self.pub = node.create_publisher(message_class(DIAGNOSTIC_ARRAY), PLAN_TOPIC, plan_qos())
        self.sub = node.create_subscription(message_class(DIAGNOSTIC_ARRAY), PLAN_TOPIC, self._on_digests,
                                            plan_qos(READER_DEPTH), raw=True)
        self.running = False   # the node's run has begun (its barrier passed); set by the node
        self.quiet = False     # running and settled: nothing more to send or to read
        self._announce()
        self.timer = node.create_timer(REPEAT_S, self._repeat, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _repeat(self) -> None:
        """Send the digest again, until the run has begun and every node has said it has every
        digest: then no node waits for this one's, and the repeats stop. They cost a farm of 8
        in one process 96 publishes a second, each decoded by five nodes."""
        if self.running and self.settled():
            self.quiet = True
            self.timer.cancel()
            return
        self.pub.publish(self.payload)

    def _announce(self) -> None:
        """Publish this node's digest with the number of digests it has seen so far."""
        from windtwin.cosim.diagnostics import OK, diagnostics_payload, status

        values = {DIGEST_KEY: self.digest, SEEN_KEY: str(len(self.seen))}
        self.payload = diagnostics_payload(0, [status(self.own, OK, "configuration", values)])
        self.pub.publish(self.payload)

    def _on_digests(self, payload: bytes) -> None:
        from windtwin.bag.cdr import decode
        from windtwin.cosim.diagnostics import read_statuses

        if self.quiet:
            return
        before = len(self.seen)
        for entry in read_statuses(decode(DIAGNOSTIC_ARRAY, payload)):
            digest = entry["values"].get(DIGEST_KEY)
            if digest:
                name = entry["name"].removesuffix("_drive")
                self.seen[name] = str(digest)
                self.counts[name] = max(self.counts.get(name, 0), _count(entry["values"].get(SEEN_KEY)))
        if len(self.seen) != before:
            self._announce()

    def settled(self) -> bool:
        """Every node's digest is here and every node says it has seen all of them: a node
        that refuses now leaves no other node waiting for its digest."""
        if self.missing():
            return False
        others = self.expected - {self.own.removesuffix("_drive")}
        return all(self.counts.get(name, 0) >= len(self.expected) for name in others)

    def poll(self) -> None:
        """Take the digests the subscription holds unread (rclpy's executors take them the same way)."""
        while True:
            with self.sub.handle:
                taken = self.sub.handle.take_message(self.sub.msg_type, self.sub.raw)
            if taken is None:
                return
            self._on_digests(taken[0])

    def missing(self) -> list[str]:
        """Nodes of the turbine whose digest has not come yet."""
        if self.expected - set(self.seen):
            self.poll()
        return sorted(self.expected - set(self.seen))

    def disagreement(self) -> str:
        """'' while every digest seen is the same; else the refusal line."""
        self.poll()
        digests = {name: self.seen[name] for name in sorted(self.seen)}
        counts = Counter(digests.values())
        if len(counts) == 1:
            return ""
        common = max(sorted(counts), key=lambda d: counts[d])  # ties: the smallest digest
        odd = [name for name, d in digests.items() if d != common]
        theirs = sorted({digests[name][:SHOWN] for name in odd})
        return (f"refused: {', '.join(odd)} run(s) configuration {'/'.join(theirs)}, the other nodes of "
                f"{self.ns} run {common[:SHOWN]} (plan digests differ: start every node from the same "
                "configuration, `windtwin hosts`)")
