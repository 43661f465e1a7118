"""The compiled aero step (`windtwin.aero.jitted`, WINDTWIN_KERNEL=numba) against the numpy path:
the warm solver's stencil loop, the whole Oye step (`UnsteadyBEM.step`) and the station wind
give the same results to round-off (phi within 1e-9 rad, loads within 1e-9 of their scale) and
the same solver statistics (kernel evaluations, cold hand-offs, quasi-steady stations), on a
turbulent sequence and through the edge cases (cold fallback, reverse flow, parked, zero wind);
an offline run of the default twin agrees on rotor speed and power; the numpy default never
imports numba."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from windtwin.aero import BEM, compiled
from windtwin.aero.inflow import StationInflow
from windtwin.aero.unsteady import UnsteadyBEM
from windtwin.turbine import load

pytestmark = pytest.mark.skipif(compiled.load() is None, reason="numba not installed")

PHI_TOL = 1e-9          # rad
LOAD_TOL = 1e-9         # of the load's scale


def _with_kernel(kernel: str, build):
    mp = pytest.MonkeyPatch()
    mp.setenv("WINDTWIN_KERNEL", kernel)
    try:
        return build()
    finally:
        mp.undo()


@pytest.fixture(scope="module")
def bems():
    turbine = load("nrel5mw")
    return tuple(_with_kernel(k, lambda: BEM(turbine, n_elements=3)) for k in ("numpy", "numba"))


def _assert_close(ref, fast, tol, what):
    ref, fast = np.asarray(ref, float), np.asarray(fast, float)
    scale = max(float(np.max(np.abs(ref))), 1.0)
    assert np.max(np.abs(ref - fast)) <= tol * scale, what


def _assert_same_result(r0, r1):
    _assert_close(r0.phi, r1.phi, PHI_TOL, "phi")
    for name in ("element_force", "element_inplane_force", "element_torque", "fn", "ft"):
        _assert_close(getattr(r0, name), getattr(r1, name), LOAD_TOL, name)
    for name in ("torque", "thrust", "power"):
        assert abs(getattr(r0, name) - getattr(r1, name)) <= LOAD_TOL * max(abs(getattr(r0, name)), 1.0), name
    for name in ("W", "cl", "cd", "F", "alpha", "v_rel"):
        _assert_close(getattr(r0, name), getattr(r1, name), 1e-8, name)
    # a = k / (1 + k) and a' = k' / (1 - k') amplify a difference dk by (1 - a)^2 and (1 + a')^2
    # (a station with k near -1, Vx ~ 0, has a of several hundred), and dk = dk/dphi dphi reaches
    # 1e-8 where phi is small (k ~ 1 / sin^2 phi) and the two roots differ within the solver's tol
    assert np.all(np.abs(r0.a - r1.a) <= 1e-8 * np.maximum(1.0, (1.0 - r0.a) ** 2)), "a"
    assert np.all(np.abs(r0.ap - r1.ap) <= 1e-8 * np.maximum(1.0, (1.0 + r0.ap) ** 2)), "ap"
    assert np.array_equal(r0.station_converged, r1.station_converged)
    assert r0.converged == r1.converged
    for name in ("cp", "ct", "cq", "tsr", "wind"):
        assert getattr(r0, name) == pytest.approx(getattr(r1, name), rel=1e-9, abs=1e-12), name


def test_the_numba_kernel_compiles_the_warm_loop_and_the_step(bems):
    reference, fast = bems
    assert reference.warm_solver().tables is None
    assert fast.warm_solver().tables is not None
    assert UnsteadyBEM(reference, "oye")._compiled is None
    assert UnsteadyBEM(fast, "oye")._compiled is not None
    assert UnsteadyBEM(fast, "oye", "hgm")._compiled is None      # the unsteady airfoil stays numpy


@pytest.mark.parametrize("n", [1, 5, 8, 9, 17, 51, 127, 128, 129, 300, 1000])
def test_pairwise_sum_is_numpys_sum_bit_for_bit(n):
    x = np.random.default_rng(n).normal(size=n) * 10.0 ** np.random.default_rng(n + 1).integers(-8, 8, n)
    assert compiled.load().pairwise_sum(x) == np.sum(x)


def _edge_sequence(rng):
    """(wind, omega, pitch) calls: turbulence, then a parked rotor, zero wind, reverse rotation
    and a jump large enough for the cold search, then turbulence again."""
    calls = [(11.4 + rng.normal(0, 1.0), 1.2 + rng.normal(0, 0.02), abs(rng.normal(0, 0.02))) for _ in range(60)]
    calls += [(20.0, 0.0, 1.5)] * 3 + [(0.0, 1.0, 0.0)] * 3 + [(8.0, -0.5, 0.0)] * 3
    calls += [(25.0, 1.26, 0.4), (4.0, 0.8, 0.0), (11.4, 1.2, 0.0)]
    calls += [(11.4 + rng.normal(0, 1.0), 1.2 + rng.normal(0, 0.02), abs(rng.normal(0, 0.02))) for _ in range(30)]
    return calls


def test_warm_solves_agree_through_the_edge_cases(bems):
    s0, s1 = (bem.warm_solver() for bem in bems)
    rng = np.random.default_rng(12)
    v_struct = np.zeros((3, 3))
    for k, (wind, omega, pitch) in enumerate(_edge_sequence(rng)):
        v_struct += rng.normal(0, 0.05, v_struct.shape)
        x = (wind, omega, pitch, v_struct, None, 0.1 * k)
        _assert_same_result(s0.solve(*x), s1.solve(*x))
    assert s0.stats == s1.stats
    assert s0.stats["cold_stations"] > 0                  # the fallback was exercised


def _unsteady_ops(kernel, rng, n_turbulent=150):
    """Operating points with the wind per station (shear, tower potential, per-blade azimuth)."""
    inflow = StationInflow(kernel.rotor, "per_blade", 0.2, None, True)
    angle, ops = 0.0, []
    plan = [(11.4, 1.2, 0.0)] * n_turbulent + [(20.0, 0.0, 1.5)] * 5 + [(0.0, 1.0, 0.0)] * 3
    plan += [(8.0, -0.3, 0.0)] * 3 + [(11.4, 1.2, 0.0)] * 40
    v_struct = np.zeros((3, 3))
    for wind, omega, pitch in plan:
        turbulent = wind > 0 and omega > 0
        w = wind + (rng.normal(0, 1.0) if turbulent else 0.0)
        om = omega + (rng.normal(0, 0.02) if turbulent else 0.0)
        angle += om * 0.01
        v_struct = 0.9 * v_struct + rng.normal(0, 0.05, v_struct.shape)
        ops.append(kernel.operating_point(inflow.wind(0.0, w, angle), om, pitch, v_struct.copy(), None,
                                          inflow.azimuth(angle)))
    return ops


def test_the_compiled_oye_step_agrees_with_numpy(bems):
    u0, u1 = (UnsteadyBEM(bem, "oye") for bem in bems)
    rng = np.random.default_rng(3)
    ops = _unsteady_ops(bems[0].kernel, rng)
    _assert_same_result(u0.start(ops[0]), u1.start(ops[0]))
    zero_wind = 150 + 5                                   # _unsteady_ops: where the zero-wind calls start
    for k, op in enumerate(ops[1:], 1):
        _assert_same_result(u0.step(op, 0.01), u1.step(op, 0.01))
        # a station at Vx ~ 0 takes the quasi-steady W = -a Vx, a near the momentum relation's
        # pole (above): its state keeps that round-off (1e-7 m/s) until Oye's lag forgets it
        tol = 1e-9 if k < zero_wind else 1e-6
        _assert_close(u0.state_vector(), u1.state_vector(), tol, "Oye states")
    assert u0.stats == u1.stats
    assert u0.solver.stats == u1.solver.stats
    assert u0.solver.stats["cold_stations"] > 0           # steps that went on with the numpy stages
    assert u0.stats["quasi_steady_stations"] > 0          # stations where the filtered factors do not hold


def test_a_step_for_its_loads_only_gives_the_loads_of_the_full_result(bems):
    """`UnsteadyBEM.step(..., loads_only=True)` (the twin's aero unit): the compiled warm step
    returns its element forces, torque and thrust without the BEMResult of every station, bit for
    bit those of the full result; a step that needs the cold search still returns a BEMResult."""
    full, lean = (UnsteadyBEM(bems[1], "oye") for _ in range(2))
    rng = np.random.default_rng(3)
    ops = _unsteady_ops(bems[1].kernel, rng)
    full.start(ops[0])
    lean.start(ops[0])
    kinds = set()
    for op in ops[1:]:
        r0, r1 = full.step(op, 0.01), lean.step(op, 0.01, loads_only=True)
        kinds.add(type(r1).__name__)
        for name in ("element_force", "element_inplane_force"):
            assert np.array_equal(getattr(r0, name), getattr(r1, name)), name
        assert (r0.torque, r0.thrust) == (r1.torque, r1.thrust)
        assert np.array_equal(full.state_vector(), lean.state_vector())
    assert kinds == {"RotorLoads", "BEMResult"}       # warm steps lean, cold hand-offs full
    assert full.solver.stats == lean.solver.stats


def test_the_compiled_station_wind_agrees_with_numpy(bems):
    rotor = bems[0].rotor
    for shear, tower in ((0.2, True), (0.14, False), (0.0, True)):
        w0 = _with_kernel("numpy", lambda: StationInflow(rotor, "per_blade", shear, None, tower))
        w1 = _with_kernel("numba", lambda: StationInflow(rotor, "per_blade", shear, None, tower))
        assert w0._compiled is None and w1._compiled is not None
        for angle in np.linspace(0.0, 2 * np.pi, 73):
            for speed in (0.0, 3.0, 11.4, 25.0):
                _assert_close(w0.wind(0.0, speed, angle), w1.wind(0.0, speed, angle), 1e-13, "station wind")


def test_an_offline_default_run_agrees_on_speed_and_power():
    from windtwin.cosim.config import load_config
    from windtwin.cosim.master import Master
    from windtwin.cosim.plan import cached_plan

    cfg = load_config(duration_s=10.0)
    runs = []
    for kernel in ("numpy", "numba"):
        twin = _with_kernel(kernel, lambda: cached_plan(cfg).twin())
        result = Master(twin).run(twin.n_steps)
        runs.append((result, twin.units["aero"]))
    (r0, a0), (r1, a1) = runs
    assert a1.dynamics._compiled is not None and a0.dynamics._compiled is None
    for node, port in (("drivetrain", "rotor_speed"), ("controller", "electrical_power"), ("aero", "rotor_torque"),
                       ("aero", "thrust")):
        _assert_close(r0.series(node, port), r1.series(node, port), 1e-9, f"{node}.{port}")
    assert a0.solver.stats == a1.solver.stats
    assert a0.dynamics.stats == a1.dynamics.stats


def test_the_numpy_kernel_does_not_import_numba():
    code = ("import sys; from windtwin.cosim.config import load_config; from windtwin.cosim.plan import cached_plan; "
            "cached_plan(load_config(duration_s=1.0)).twin(); print('numba' in sys.modules)")
    env = dict(os.environ, WINDTWIN_KERNEL="numpy")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "False"
