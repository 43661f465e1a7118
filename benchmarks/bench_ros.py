"""Speed of the ROS 2 twin: steps/s and real-time factor per layout, ratio to the offline master,
and the pacing lateness at 100 Hz real time (p50/p99 of publish time minus due time, wind node).

    .venv/bin/python benchmarks/bench_ros.py [--duration 20] [--paced 10]

The embedded default configuration (NREL 5-MW, 100 Hz). Steps/s are the bring-up summary's:
timed from the second computed step to the last, so the start-up (processes importing and
building the twin, the start barrier, stamp 0) is not counted.
The six-process runs go twice, with the twin's processes under SCHED_BATCH (the default) and
under the default policy (`WINDTWIN_SCHED=normal`, `windtwin_ros.scheduling`), alternating. The
runs of one process go twice too: its nodes handing their payloads over in memory (the default,
`windtwin_ros.intra`) and through DDS only (`up --no-intra-process`); then one turbine process
(`--layout turbines`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per free-running run")
    parser.add_argument("--paced", type=float, default=10.0, help="simulated seconds of the real-time run")
    parser.add_argument("--domain-id", type=int, default=200 + os.getpid() % 30)
    args = parser.parse_args()

    from windtwin.cosim.config import load_config
    from windtwin.cosim.master import Master
    from windtwin.cosim.twin import build_twin
    from windtwin_ros.bringup import run

    twin = build_twin(load_config(duration_s=args.duration))
    t0 = time.perf_counter()
    result = Master(twin).run(twin.n_steps)
    offline = result.steps / (time.perf_counter() - t0)
    h = twin.step_ns * 1e-9
    print(f"offline master: {offline:8.0f} steps/s  real-time factor {offline * h:6.1f}")

    for layout, policy, intra in LAYOUTS + THROUGH_DDS:
        with policy_set(policy):
            s = run({"duration_s": args.duration}, layout=layout, domain_id=args.domain_id, intra_process=intra,
                    echo=None)
        assert s.exit_code == 0, s.format()
        how = "" if layout == "processes" else (" in memory" if intra else " DDS only")
        print(f"--layout {layout:9s} {policy:6s}{how:10s}: {s.steps_per_s:8.0f} steps/s  real-time factor "
              f"{s.real_time_factor:6.1f}  ratio to offline {s.steps_per_s / offline:5.2f}")

    for layout, policy, _ in LAYOUTS:
        with policy_set(policy):
            s = run({"duration_s": args.paced}, layout=layout, pace="realtime", domain_id=args.domain_id, echo=None)
        assert s.exit_code == 0, s.format()
        print(f"--pace realtime --layout {layout:9s} {policy:6s}: real-time factor {s.real_time_factor:5.3f}, "
              f"lateness p50 {s.lateness_ms('p50'):.3f} ms, p99 {s.lateness_ms('p99'):.3f} ms")


LAYOUTS = (("processes", "batch", True), ("processes", "normal", True), ("single", "batch", True))
THROUGH_DDS = (("single", "batch", False), ("turbines", "batch", True), ("turbines", "batch", False))


@contextlib.contextmanager
def policy_set(policy: str):
    """WINDTWIN_SCHED for one bring-up (its node processes inherit the environment)."""
    from windtwin_ros.scheduling import VARIABLE

    old = os.environ.get(VARIABLE)
    os.environ[VARIABLE] = policy
    try:
        yield
    finally:
        if old is None:
            del os.environ[VARIABLE]
        else:
            os.environ[VARIABLE] = old


if __name__ == "__main__":
    main()
