"""The twin's processes under Linux's SCHED_BATCH policy: a reader that a message wakes does not
preempt the writer that is still publishing.

A node's publish goes to several readers in other processes: Fast DDS hands the message to each
matched reader in turn, and every hand-off wakes a thread of the reader's process. Under the
default policy (SCHED_OTHER) the kernel lets a woken thread preempt the running one when it
has waited long, and a node that has been waiting for its inputs has. The reader then runs its
whole step on the writer's core while the writer's publish, half done, waits. sched(7) on
SCHED_BATCH: the scheduler assumes the thread is CPU-bound and "will apply a small scheduling
penalty with respect to wakeup behavior"; in the kernel's fair class a woken SCHED_BATCH
thread never preempts the running one (`check_preempt_wakeup_fair`). The woken reader takes
an idle core or waits for the writer's slice to end. Its work is the same; only the order
changes. Measured here (docs/performance.md, "Scheduling"), six node processes paced at 1x:
- publish of the wind node's topic: p50 0.18 ms, p90 0.94 ms, p99 1.46 ms under SCHED_OTHER,
  against a p50 of 0.024 ms for its /clock, which nothing read in that run;
- the pacing lateness of the wind node: p99 1.38-2.36 ms under SCHED_OTHER (11 runs),
  0.29-0.45 ms with every process under SCHED_BATCH (5 runs).
Free-running runs and a farm of one process per turbine gained too.

The policy is set on the calling thread; the threads it starts after that (DDS's) and the
processes it spawns (the bring-up's node processes) inherit it. windtwin's tools that read or
write the twin's topics beside it (`windtwin record`, `monitor`, `topics`, `replay`) run under
it too (`batched`): a `windtwin record` under the default policy beside a paced twin raised its
p99 lateness to 2.7-3.7 ms (4 runs), against 0.47-1.14 ms under SCHED_BATCH (4 runs).

A thread under any other policy (a real-time one a user set with `chrt`) is left as it is.
`WINDTWIN_SCHED=normal` keeps the default policy (for comparisons: `benchmarks/bench_ros.py`
runs both).
"""

from __future__ import annotations

import contextlib
import os
from typing import Callable, Iterator

VARIABLE = "WINDTWIN_SCHED"
NORMAL = "normal"


def wanted(env=None) -> bool:
    """SCHED_BATCH is asked for (the default) and the platform has it."""
    env = os.environ if env is None else env
    value = env.get(VARIABLE, "batch").strip().lower()
    if value not in ("batch", NORMAL, ""):
        from windtwin.errors import InputError

        raise InputError(VARIABLE, env.get(VARIABLE), "batch (the default) or normal")
    return value != NORMAL and hasattr(os, "SCHED_BATCH")


def batch() -> Callable[[], None]:
    """Put the calling thread under SCHED_BATCH if it is under SCHED_OTHER (and `wanted()`);
    returns the call that puts it back (a no-op when nothing was changed)."""
    if not wanted():
        return _nothing
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            return _nothing
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    except OSError:     # not permitted here (a seccomp profile, for one): run as before
        return _nothing
    return _back_to_other


@contextlib.contextmanager
def batched() -> Iterator[None]:
    """`batch()` for the duration of a block (a tool's run: `windtwin record`, `monitor`,
    `topics`, `replay`, which read or write the twin's topics beside its nodes)."""
    restore = batch()
    try:
        yield
    finally:
        restore()


def _back_to_other() -> None:
    try:
        if os.sched_getscheduler(0) == os.SCHED_BATCH:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except OSError:
        pass


def _nothing() -> None:
    return None
