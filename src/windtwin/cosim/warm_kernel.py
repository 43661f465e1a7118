"""Fill the compiled kernels' on-disk cache (`windtwin.compiled`, numba) before any run.

numba compiles a function for the argument types it is first called with, and only the real
units pass the real types (array layouts, scalars, tables), so the cache is filled by stepping
the offline twin a few steps in each configuration whose aero path is compiled: the default
(Oye's dynamic inflow, the station wind per blade: `jitted.aero_step`, `jitted.station_wind`),
the quasi-steady BEM (`jitted.warm_solve`) and the paper's uniform wind; the first step of each
runs the cold search (`jitted.residual_2d`). The default's modal rotor compiles
`windtwin.linear.jitted` on the way. It fills the plan cache for those configurations
too. The Makefile's install step runs it (`python -m windtwin.cosim.warm_kernel`): about 25 s of
CPU on an empty cache, under 2 s on a filled one.
"""

from __future__ import annotations

import os
import time

from windtwin.aero import compiled

WARM_AERO = ({}, {"dynamic_inflow": "off"}, {"dynamic_inflow": "off", "inflow": "rotor_effective"})


def warm(steps: int = 20) -> list[str]:
    """Step the twin `steps` steps with the numba kernel in each configuration of WARM_AERO;
    one line per configuration (its CPU time), none without numba."""
    if compiled.load() is None:
        return []
    from windtwin.cosim.config import load_config
    from windtwin.cosim.master import Master
    from windtwin.cosim.plan import cached_plan

    previous = os.environ.get("WINDTWIN_KERNEL")
    os.environ["WINDTWIN_KERNEL"] = "numba"
    lines = []
    try:
        for aero in WARM_AERO:
            t0 = time.process_time()
            twin = cached_plan(load_config({"aero": aero})).twin()
            Master(twin).run(steps, keep_history=False)
            lines.append(f"aero {aero or 'default'}: {time.process_time() - t0:.1f} s CPU")
    finally:
        if previous is None:
            os.environ.pop("WINDTWIN_KERNEL", None)
        else:
            os.environ["WINDTWIN_KERNEL"] = previous
    return lines


if __name__ == "__main__":
    where = os.environ.get("NUMBA_CACHE_DIR", str(compiled.CACHE_DIR))
    print(f"numba cache {where}:", "; ".join(warm()) or "numba not installed (the numpy kernel runs)")
