"""The per-part profile of `profile_step.py` for two trees in one session, alternating.

Each round runs `profile_step.profile` of each tree's own `benchmarks/profile_step.py` in a fresh
process with that tree's `src` first on the path (the numba kernel, the default, or `--kernel
numpy`), so main's tree and a branch's are
measured under the same load; figures are medians over the rounds (CPU microseconds per step).
A tree whose `profile` has no quasi-steady option gets its configuration patched the same way.

Run: .venv/bin/python benchmarks/profile_step_ab.py BEFORE_TREE AFTER_TREE [--steps N]
     [--rounds R] [--quasi-steady] [--kernel numba|numpy]
(a tree of an older commit: `git worktree add /tmp/before COMMIT`)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = r'''
import importlib.util, json, sys
spec = importlib.util.spec_from_file_location("profile_step", sys.argv[1])
ps = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ps)
if sys.argv[3] == "1":
    plain = ps.load_config
    ps.load_config = lambda *a, **kw: plain(dict(a[0] if a else {}, aero={"dynamic_inflow": "off",
                                                "inflow": "rotor_effective"}, **kw))
print(json.dumps(ps.profile(sys.argv[4], int(sys.argv[2]))))
'''


def profile_tree(tree: str, steps: int, quasi_steady: bool, kernel: str) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=os.path.join(tree, "src"), WINDTWIN_KERNEL=kernel)
    out = subprocess.run([sys.executable, "-c", CHILD, os.path.join(tree, "benchmarks", "profile_step.py"),
                          str(steps), "1" if quasi_steady else "0", kernel], env=env, capture_output=True, text=True,
                         check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--quasi-steady", action="store_true")
    parser.add_argument("--kernel", choices=("numba", "numpy"), default="numba")
    args = parser.parse_args()
    trees = (args.before, args.after)
    runs: dict[str, list] = {t: [] for t in trees}
    for _ in range(args.rounds):
        for t in trees:
            runs[t].append(profile_tree(t, args.steps, args.quasi_steady, args.kernel))
    from profile_step import row_order   # this folder's profile_step.py: the same table rows

    order = row_order(runs[args.after][0])
    aero = ", quasi-steady aero" if args.quasi_steady else ""
    print(f"offline step, embedded default{aero}, {args.kernel} kernel, {args.steps} steps, median of {args.rounds} rounds, "
          f"us of CPU per step")
    print(f"{'':48s} {'before':>9s} {'after':>9s}")
    for label in order:
        before, after = (statistics.median(r.get(label, float("nan")) for r in runs[t]) for t in trees)
        print(f"{label:48s} {before:9.1f} {after:9.1f}")
    not_aero = {t: statistics.median(r["step (CPU)"] - sum(v for k, v in r.items() if k.startswith("aero "))
                                     for r in runs[t]) for t in trees}
    step = {t: statistics.median(r["step (CPU)"] for r in runs[t]) for t in trees}
    print(f"steps per CPU second: before {1e6 / step[trees[0]]:.0f}, after {1e6 / step[trees[1]]:.0f}; "
          f"the step without the aero unit's own work: {not_aero[trees[0]]:.0f} -> {not_aero[trees[1]]:.0f} us")


if __name__ == "__main__":
    main()
