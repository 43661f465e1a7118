"""How far the compiled BEM residual moves an offline run: every output channel of the cases of
tests/test_regression_digests.py run with WINDTWIN_KERNEL=numpy and =numba, and per case the
largest difference relative to the channel's size (max |numba - numpy| / max |numpy|, with
both figures: a channel that stays near zero, as the blade velocities of a trimmed steady
run, shows a large ratio of two round-off-sized numbers), and
whether the twin's payload digest is the same.

The two kernels evaluate the same expressions in the same order; they differ where libm's
sin, cos, exp and acos round differently from numpy's SIMD loops (a unit in the last place),
which the warm solver then carries into its roots within its tolerance (1e-10 rad).
Run: .venv/bin/python benchmarks/compare_kernels.py [--cases a,b]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_regression_digests import CASES, DIGESTS, MAIN_LAYOUT, TWIN_TOPICS, _config  # noqa: E402  the cases

from windtwin.cosim.plan import Plan  # noqa: E402

from windtwin.bag.reader import payload_digest  # noqa: E402
from windtwin.cosim.runs import simulate  # noqa: E402


def run(case: str, kernel: str, folder: Path):
    os.environ["WINDTWIN_KERNEL"] = kernel
    Plan.wiring_table = lambda self: MAIN_LAYOUT      # main's layout of aero/loads, as the digest test runs
    bag = folder / f"{case}-{kernel}.mcap"
    result, _ = simulate(_config(DIGESTS[case]), bag)
    return result.outputs, payload_digest(bag, topics=TWIN_TOPICS)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cases", default=",".join(CASES))
    args = parser.parse_args()
    print(f"{'case':20s} {'numpy = main':>12s} {'numba = main':>12s} {'max rel diff':>13s}  channel")
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases.split(","):
            ref, ref_digest = run(case, "numpy", Path(tmp))
            fast, fast_digest = run(case, "numba", Path(tmp))
            worst, where, absolute, size = 0.0, "", 0.0, 0.0
            for node, ports in ref.items():
                for port, series in ports.items():
                    scale = np.max(np.abs(series))
                    if scale == 0.0:
                        continue
                    diff = float(np.max(np.abs(fast[node][port] - series)))
                    if diff / scale > worst:
                        worst, where, absolute, size = diff / scale, f"{node}.{port}", diff, scale
            main_digest = DIGESTS[case]["twin"]
            print(f"{case:20s} {str(ref_digest == main_digest):>12s} {str(fast_digest == main_digest):>12s} "
                  f"{worst:13.2e}  {where} (max |diff| {absolute:.2e} of max |value| {size:.2e})")


if __name__ == "__main__":
    main()
