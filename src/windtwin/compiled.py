"""Which kernel runs, numpy or numba, and the loader of the compiled modules.

Three parts of a step are compiled under `WINDTWIN_KERNEL=numba`: the aero step
(`windtwin.aero.jitted`, chosen in `windtwin.aero.compiled`), the modulated linear model of
the modal rotor (`windtwin.linear.jitted`, chosen in `windtwin.linear.modulated`) and the
energy audit of a bond of many entries (`windtwin.cosim.bonds_jitted`, chosen in
`windtwin.cosim.bonds`).
numpy is the reference and the fallback; numba is the default wherever it is installed
(`requirements.lock` installs it; extra `fast`, numba==0.68.1). The choice is part of the plan
digest (`cosim.plan.Plan.digest`), so nodes with different kernels refuse to start together
instead of drifting apart at round-off.

The compiled code is cached on disk (`cache=True`) under `NUMBA_CACHE_DIR`, by default
~/.cache/windtwin/numba; `python -m windtwin.cosim.warm_kernel` (the Makefile's install step)
fills it, so no run pays the compilation.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
from pathlib import Path

from windtwin.errors import InputError

KERNELS = ("numba", "numpy")
CACHE_DIR = Path.home() / ".cache" / "windtwin" / "numba"

_numba = None       # None: not asked yet; False: not installed; else the numba module


def kernel_choice() -> str:
    """The kernel WINDTWIN_KERNEL names ("numpy" or "numba"); unset: numba where it is
    installed, else numpy. Unset, it does not import numba (0.5 s of CPU): the plan digest asks
    in every node process, and only the aero and rotor nodes run compiled code."""
    value = os.environ.get("WINDTWIN_KERNEL", "").strip().lower()
    if not value:
        return "numba" if _numba or (_numba is None and importlib.util.find_spec("numba")) else "numpy"
    if value not in KERNELS:
        raise InputError("WINDTWIN_KERNEL", value, f"one of {', '.join(KERNELS)} (or unset: numba if installed)")
    if value == "numba" and load_numba() is None:
        raise InputError("WINDTWIN_KERNEL", value, "numba installed (pip install numba==0.68.1), or numpy")
    return value


def load_numba():
    """numba, imported once with its cache under CACHE_DIR (unless NUMBA_CACHE_DIR says
    otherwise), or None when it is not installed."""
    global _numba
    if _numba is None:
        os.environ.setdefault("NUMBA_CACHE_DIR", str(CACHE_DIR))
        try:
            import numba
        except ImportError:
            _numba = False
            return None
        if not numba.config.CACHE_DIR:      # numba imported before us, without NUMBA_CACHE_DIR
            numba.config.CACHE_DIR = str(CACHE_DIR)
        _without_blas_probe()
        _numba = numba
    return _numba or None


# numba sets up its CPU target at the first compile or cache load, and that imports
# `numba.np.arraymath`, whose `_check_blas` imports scipy.linalg whole (scipy.linalg.cython_blas)
# only to learn whether np.correlate and np.convolve may call BLAS (numba 0.68.1, arraymath.py
# `_HAVE_BLAS`, used nowhere else). That import took 0.26-0.28 s of the 0.54 s the target's set-up
# took here, in every process that runs compiled code. windtwin's kernels call no BLAS, so the
# probe is answered "no" by a module entry of None, which makes that one import fail at once
# (Python's import system: a None in sys.modules halts the import); the entry is removed right
# after, so whatever imports scipy.linalg later gets it, and numba's np.dot and np.linalg still
# find BLAS then (they ask for it when they are compiled, `numba.np.linalg.ensure_blas`).
_BLAS_PROBE = "scipy.linalg.cython_blas"


def _without_blas_probe() -> None:
    """Import numba.np.arraymath with its BLAS probe answered "no" (see above), unless scipy.linalg
    is already imported (then the probe costs nothing) or arraymath is."""
    import sys

    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    sys.modules[_BLAS_PROBE] = None
    try:
        importlib.import_module("numba.np.arraymath")
    finally:
        if sys.modules.get(_BLAS_PROBE, 0) is None:
            del sys.modules[_BLAS_PROBE]


def load(module: str):
    """The compiled module `module` (built or loaded from the cache on first use), or None
    without numba."""
    if load_numba() is None:
        return None
    return importlib.import_module(module)
