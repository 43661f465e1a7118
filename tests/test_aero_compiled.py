"""The compiled BEM residual (`windtwin.aero.compiled`) against the numpy reference path of
`StationKernel.residual`: the same terms to round-off, in every shape the solvers call it with,
in the momentum and the Buhl region, with the polar piece pinned or looked up; and the
WINDTWIN_KERNEL switch."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import windtwin.compiled
from windtwin.aero import BEM
from windtwin.aero import compiled
from windtwin.errors import InputError
from windtwin.turbine import load

pytestmark = pytest.mark.skipif(compiled.load() is None, reason="numba not installed")


@pytest.fixture(scope="module")
def bems():
    turbine = load("nrel5mw")
    mp = pytest.MonkeyPatch()
    mp.setenv("WINDTWIN_KERNEL", "numpy")
    reference = BEM(turbine)
    mp.setenv("WINDTWIN_KERNEL", "numba")
    fast = BEM(turbine)
    mp.undo()
    return reference, fast


@pytest.fixture(scope="module")
def kernels(bems):
    return bems[0].kernel, bems[1].kernel


def _args(kernel, wind=11.4, omega=1.2, pitch=0.05):
    return kernel.inflow(kernel.operating_point(wind, omega, pitch))


def _close(a, b, rtol=1e-13):
    a, b = np.asarray(a, float), np.asarray(b, float)
    both_nan = np.isnan(a) & np.isnan(b)
    scale = np.maximum(np.abs(a), 1e-12)
    assert np.all(both_nan | (np.abs(a - b) <= rtol * scale) | (a == b))


def test_the_switch_picks_the_path(kernels):
    reference, fast = kernels
    assert reference.implementation == "numpy" and reference._compiled is None
    assert fast.implementation == "numba" and fast._compiled is not None


def test_unset_means_numba_where_it_is_installed(monkeypatch):
    monkeypatch.delenv("WINDTWIN_KERNEL", raising=False)
    assert compiled.kernel_choice() == "numba"
    monkeypatch.setattr(windtwin.compiled, "_numba", False)   # as load_numba() leaves it without numba
    assert compiled.kernel_choice() == "numpy"
    monkeypatch.undo()
    monkeypatch.setenv("WINDTWIN_KERNEL", "numpy")
    assert compiled.kernel_choice() == "numpy"
    monkeypatch.setenv("WINDTWIN_KERNEL", " NumBa ")
    assert compiled.kernel_choice() == "numba"


def test_a_bad_kernel_name_is_one_input_error(monkeypatch):
    monkeypatch.setenv("WINDTWIN_KERNEL", "fortran")
    with pytest.raises(InputError, match="WINDTWIN_KERNEL"):
        compiled.kernel_choice()


@pytest.mark.parametrize("wind, omega, pitch", [(11.4, 1.2, 0.05), (5.0, 1.26, 0.0),
                                                (25.0, 1.26, 0.4), (3.0, 1.3, -0.05)])
def test_flat_stations_match_the_numpy_path(kernels, wind, omega, pitch):
    reference, fast = kernels
    args = _args(reference, wind, omega, pitch)
    rng = np.random.default_rng(4)
    phi = rng.uniform(-np.pi, np.pi, len(args.vx))
    with np.errstate(all="ignore"):
        R0, t0 = reference.residual(phi, args)
        R1, t1 = fast.residual(phi, args)
    _close(R0, R1)
    for name in ("s", "c", "cl", "cd", "cn", "ct", "F", "k", "kp", "inv1ma"):
        _close(getattr(t0, name), getattr(t1, name))
    assert np.array_equal(t0.seg, t1.seg)
    assert (t0.a_buhl is None) == (t1.a_buhl is None)


def test_the_buhl_region_matches(kernels):
    reference, fast = kernels
    args = _args(reference, 4.0, 1.26, 0.0)     # high tip speed ratio: k > 2/3 near the tip
    phi = np.full(len(args.vx), 0.02)
    with np.errstate(all="ignore"):
        R0, t0 = reference.residual(phi, args)
        R1, t1 = fast.residual(phi, args)
    assert t0.a_buhl is not None and t1.a_buhl is not None
    big = t0.k > 2.0 / 3.0
    assert big.any()
    _close(t0.a_buhl[big], t1.a_buhl[big])
    _close(R0, R1)


def test_broadcast_columns_and_a_pinned_piece_match(kernels):
    reference, fast = kernels
    args = _args(reference)
    m = len(args.vx)
    phis = np.linspace(0.01, 1.5, 5)[None, :] + np.zeros((m, 1))       # (stations, K), args as columns
    with np.errstate(all="ignore"):
        R0, _ = reference.residual(phis, args.take(None))
        R1, _ = fast.residual(phis, args.take(None))
    _close(R0, R1)
    stencil = np.stack([np.full(m, 0.3), np.full(m, 0.31), np.full(m, 0.32)])  # (3, stations)
    args3 = type(args)(*(np.broadcast_to(a, stencil.shape).copy() for a in args))
    segment = reference.polars.segment_index(np.full(m, 0.31) - args.theta)
    with np.errstate(all="ignore"):
        R0, t0 = reference.residual(stencil, args3, segment)
        R1, t1 = fast.residual(stencil, args3, segment)
    _close(R0, R1)
    assert t1.seg is segment and R1.shape == stencil.shape


def test_a_scalar_phi_takes_the_numpy_path(kernels):
    reference, fast = kernels
    args = _args(reference)
    with np.errstate(all="ignore"):
        R0, _ = reference.residual(0.3, args)
        R1, _ = fast.residual(0.3, args)
    assert np.array_equal(R0, R1)


def test_a_warm_sequence_stays_within_round_off(bems):
    s0, s1 = (bem.warm_solver() for bem in bems)
    rng = np.random.default_rng(7)
    for _ in range(200):
        x = (11.4 + rng.normal(0, 1.0), 1.2 + rng.normal(0, 0.02), abs(rng.normal(0, 0.02)))
        r0, r1 = s0.solve(*x), s1.solve(*x)
        assert np.max(np.abs(r0.phi - r1.phi)) < 1e-9             # the solver tolerance (1e-10) scale
        assert abs(r0.torque - r1.torque) <= 1e-9 * abs(r0.torque)
    assert s0.stats == s1.stats                                     # the same iterations


def test_the_plan_digest_holds_the_kernel(monkeypatch):
    # nodes that run different kernels agree to round-off only: their plans' digests differ, so
    # the start barrier (windtwin_ros.consensus) refuses to pair them
    from windtwin.cosim.config import load_config
    from windtwin.cosim.plan import cached_plan

    plan = cached_plan(load_config({"aero": {"dynamic_inflow": "off"}}, duration_s=1.0))
    digests = {}
    for kernel in ("numpy", "numba"):
        monkeypatch.setenv("WINDTWIN_KERNEL", kernel)
        digests[kernel] = plan.digest()
        assert plan.digest() == digests[kernel]
    assert digests["numpy"] != digests["numba"]


def test_compiled_code_runs_without_importing_scipy_linalg_and_blas_stays_available():
    """numba's BLAS probe is answered "no" at its set-up (`windtwin.compiled._without_blas_probe`):
    a process that loads and runs a compiled aero function has not imported scipy.linalg, and a
    numba function that does call BLAS (np.dot) still compiles and runs there afterwards."""
    script = """
import sys
import numpy as np
import windtwin.compiled
jitted = windtwin.compiled.load("windtwin.aero.jitted")
print("pairwise_sum:", jitted.pairwise_sum(np.arange(4.0)))
print("scipy.linalg imported:", "scipy.linalg" in sys.modules)
import numba
dot = numba.njit(lambda a, b: np.dot(a, b))
print("dot:", dot(np.arange(3.0), np.ones(3)))
"""
    env = dict(os.environ, WINDTWIN_KERNEL="numba")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "pairwise_sum: 6.0" in out.stdout
    assert "scipy.linalg imported: False" in out.stdout
    assert "dot: 3.0" in out.stdout
