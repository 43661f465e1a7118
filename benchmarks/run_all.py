"""Every benchmark of benchmarks/, one after the other (`make bench`).

Each prints its own figures; this only runs them in a fixed order with short durations so the
whole set takes a few minutes. Timings on a shared machine are noisy: compare the ratios each
benchmark prints within its own run.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
RUNS = [
    ("bench_aero.py", []),
    ("bench_bag.py", []),
    ("bench_twin.py", ["--duration", "20"]),
    ("bench_kernel.py", []),
    ("profile_step.py", ["--steps", "1000", "--rounds", "2"]),
    ("bench_simulate.py", ["--duration", "60", "--repeat", "2", "--up"]),
    ("compare_kernels.py", ["--cases", "default_5s,ntm_10min_8s"]),
    ("bench_bringup.py", ["--repeat", "2"]),
    ("bench_ros.py", ["--duration", "10", "--paced", "5"]),
    ("bench_monitor.py", []),
]


def main() -> int:
    failed = []
    for script, args in RUNS:
        print(f"== {script} {' '.join(args)}", flush=True)
        if subprocess.run([sys.executable, str(HERE / script), *args]).returncode != 0:
            failed.append(script)
    if failed:
        print("failed: " + ", ".join(failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
