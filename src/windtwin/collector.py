"""The cyclic garbage collector, held off while a process builds its run and then frozen.

Before its first step a windtwin process makes a few hundred thousand objects that live as long
as it does: modules, numba's dispatchers and type tables, the plan and the twin's units, rclpy's
nodes. While they are being made, CPython's collector runs a young pass every 700 new container
objects and, now and then, a pass over all of them (`gc` docs, "generations"), and none of them
is garbage. So a process entry calls `hold()` (the collector off; reference counting still frees
every object that is not in a cycle), and the run calls `release()` as it begins: what exists
then is frozen (`gc.freeze`: moved to a permanent generation that no pass walks) and the
collector is on again for the run. A step makes almost no cyclic garbage (2 young passes in the
3000 steps of an offline run), so the run itself is not changed.

Measured (docs/performance.md, "The collector at start-up"): `windtwin simulate --duration 3`
1.33 -> 1.06 s from start to exit, medians of 8 runs alternated with the tree before.

`release()` is idempotent and does nothing when nobody held the collector, so any run may call
it; a command that never reaches a run has its collector released by the command line before it
starts (`windtwin.cli.main`).
"""

from __future__ import annotations

import gc

_held = False


def hold() -> None:
    """Turn the collector off until `release()` (at a process entry, before the run is built)."""
    global _held
    if gc.isenabled():
        gc.disable()
        _held = True


def release() -> None:
    """Freeze the objects made so far and turn the collector back on, if `hold()` turned it off."""
    global _held
    if _held:
        _held = False
        gc.freeze()
        gc.enable()


def held() -> bool:
    return _held
