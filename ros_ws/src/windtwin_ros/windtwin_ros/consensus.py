"""Every node of a turbine runs the same configuration: plan digests compared at the start barrier.

Nodes started on several hosts each read their own plan or parameters file; one started with
another wind speed would otherwise step in lockstep with the others and give another result. So
each node publishes the digest of its plan (`windtwin.cosim.plan.Plan.digest`, sha256 of the
plan's bytes) on the latched topic `{ns}/twin/plan` (RELIABLE, TRANSIENT_LOCAL, depth 1), and
again every `REPEAT_S` wall seconds while it runs: rclpy's EventsExecutor does not signal what a
subscription received before its node was added to it (a latched sample can be lost that way,
seen here), so a node that joins late gets every digest within REPEAT_S. Its start barrier waits
for the digests of all nodes of its turbine. Once a node sees two digests it waits `LINGER_S`
more (still repeating its own, so that every other node sees the difference too, even where the
odd node would refuse first), then refuses with the line every node gives alike: the odd node(s)
(those outside the most common digest; a tie goes to the smaller digest) and both digests; it
exits with status 2.

The topic is not a twin coupling topic: it is not recorded and the bags stay as they were.
"""

from __future__ import annotations

from collections import Counter

from windtwin.cosim.wiring import DIAGNOSTIC_ARRAY

PLAN_TOPIC = "twin/plan"
DIGEST_KEY = "plan_digest"
REPEAT_S = 0.5
LINGER_S = 4 * REPEAT_S
SHOWN = 16  # hex digits of a digest in messages (64 bits: enough to tell two plans apart)


def plan_qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class PlanConsensus:
    """One node's part: publish its digest, collect the others' (by node name, `_drive` stripped)."""

    def __init__(self, node, digest: str, roles: tuple[str, ...]):
        from windtwin.cosim.diagnostics import OK, diagnostics_payload, status
        from windtwin_ros.qos import message_class

        from rclpy.clock import Clock, ClockType

        self.digest = digest
        self.ns = node.get_namespace().rstrip("/")
        self.expected = {f"{self.ns}/{role}" for role in roles}
        own = node.get_fully_qualified_name()
        self.seen: dict[str, str] = {own.removesuffix("_drive"): digest}
        qos = plan_qos()
        self.pub = node.create_publisher(message_class(DIAGNOSTIC_ARRAY), PLAN_TOPIC, qos)
        self.sub = node.create_subscription(message_class(DIAGNOSTIC_ARRAY), PLAN_TOPIC, self._on_digests, qos,
                                            raw=True)
        payload = diagnostics_payload(0, [status(own, OK, "configuration", {DIGEST_KEY: digest})])
        self.pub.publish(payload)
        self.timer = node.create_timer(REPEAT_S, lambda: self.pub.publish(payload),
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_digests(self, payload: bytes) -> None:
        from windtwin.bag.cdr import decode
        from windtwin.cosim.diagnostics import read_statuses

        for entry in read_statuses(decode(DIAGNOSTIC_ARRAY, payload)):
            digest = entry["values"].get(DIGEST_KEY)
            if digest:
                self.seen[entry["name"].removesuffix("_drive")] = str(digest)

    def missing(self) -> list[str]:
        """Nodes of the turbine whose digest has not come yet."""
        return sorted(self.expected - set(self.seen))

    def disagreement(self) -> str:
        """'' while every digest seen is the same; else the refusal line."""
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
