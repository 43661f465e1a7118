"""The compiled modulated linear models (`windtwin.linear.jitted`) against the numpy reference
path of `ModulatedLinear`: the matrix at the signals, one RK4 step with inputs held and moving,
the outputs, on the NREL 5-MW modal rotor; the tower's closed-form RK4 against RK4's stages;
and the plan, which trims on numpy so that
its bytes do not depend on the kernel."""

from __future__ import annotations

import numpy as np
import pytest

from windtwin import compiled
from windtwin.cosim.config import load_config
from windtwin.cosim.plan import cached_plan
from windtwin.errors import InputError
from windtwin.linear.modulated import ModulatedLinear

pytestmark = pytest.mark.skipif(compiled.load_numba() is None, reason="numba not installed")


@pytest.fixture(scope="module")
def specs():
    plan = cached_plan(load_config({"structure": {"model": "modal"}, "duration_s": 1.0}))
    return plan.specs["rotor"]["model"], plan.specs["tower"]["model"]


def _pair(spec, monkeypatch):
    monkeypatch.setenv("WINDTWIN_KERNEL", "numpy")
    reference = ModulatedLinear(**spec)
    monkeypatch.setenv("WINDTWIN_KERNEL", "numba")
    fast = ModulatedLinear(**spec)
    assert reference._jit is None and fast._jit is not None
    return reference, fast


def _close(a, b, rtol=1e-12):
    """Equal to round-off relative to the largest entry (BLAS sums in another order)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    assert np.max(np.abs(a - b)) <= rtol * max(np.max(np.abs(a)), 1e-300)


SIGNALS = [(0.0, 0.0, 0.0), (0.3, 0.05, 1.2), (2.5, 0.3, 1.27), (-4.0, -0.02, 0.8), (7.1, 0.4, 3.0)]


@pytest.mark.parametrize("psi, pitch, omega", SIGNALS)
def test_the_rotor_matrix_matches_numpy(specs, monkeypatch, psi, pitch, omega):
    reference, fast = _pair(specs[0], monkeypatch)
    K = fast.matrix(psi, pitch, omega)
    _close(reference.matrix(psi, pitch, omega), K)
    assert K.shape == (reference.n + len(reference.outputs), reference.n + reference.m + 1)
    # every entry no monomial reaches is an exact zero, as the dense sum leaves it
    assert np.all(K.flat[np.setdiff1d(np.arange(K.size), reference._used)] == 0.0)


@pytest.mark.parametrize("psi, pitch, omega", SIGNALS[1:])
def test_a_rotor_step_and_its_outputs_match_numpy(specs, monkeypatch, psi, pitch, omega):
    reference, fast = _pair(specs[0], monkeypatch)
    rng = np.random.default_rng(7)
    x0 = rng.normal(size=reference.n) * 0.1
    u = rng.normal(size=reference.m) * 1e4
    du = rng.normal(size=reference.m) * 1e2
    for moving in (None, du):
        reference.x, fast.x = x0.copy(), x0.copy()
        reference.step_at(psi, pitch, omega, u, moving)
        fast.step_at(psi, pitch, omega, u, moving)
        _close(reference.x, fast.x)
        assert not np.array_equal(fast.x, x0)
        _close(reference.output_at(psi, pitch, omega, u), fast.output_at(psi, pitch, omega, u))
        K = reference.matrix(psi, pitch, omega)
        fast.x = x0.copy()
        fast.step(K, u, moving)                   # the compiled step on a given matrix
        _close(reference.x, fast.x)


def test_several_substeps_match_numpy(specs, monkeypatch):
    spec = dict(specs[0], substeps=3)
    reference, fast = _pair(spec, monkeypatch)
    u = np.linspace(-1e4, 2e4, reference.m)
    for model in (reference, fast):
        model.x = np.full(model.n, 0.01)
        for _ in range(50):
            model.step_at(1.1, 0.1, 1.2, u, 0.01 * u)
    _close(reference.x, fast.x)


@pytest.mark.parametrize("substeps", [1, 3])
def test_the_tower_steps_rk4_in_closed_form(specs, monkeypatch, substeps):
    """The tower has no signals: it steps x <- P x + R c (`step_unmodulated`), RK4's own update
    for a constant matrix, on numpy under either kernel (its node never imports numba)."""
    monkeypatch.setenv("WINDTWIN_KERNEL", "numba")
    spec = dict(specs[1], substeps=substeps)
    closed, stages = ModulatedLinear(**spec), ModulatedLinear(**spec)
    assert not closed.modulated and closed._jit is None
    K = stages.matrix(0.0, 0.0, 0.0)
    u = np.array([3e5, -2e4, 1e4])
    for k in range(300):
        v = u * (1.0 + 0.1 * np.sin(0.05 * k))
        closed.step_unmodulated(v)
        stages.step(K, v)
        _close(stages.output(K, v), closed.output_unmodulated(v))
    _close(stages.x, closed.x)
    assert np.max(np.abs(closed.x)) > 1e-3


def test_only_a_model_without_signals_steps_in_closed_form(specs):
    rotor = ModulatedLinear(**specs[0])
    assert rotor.modulated
    with pytest.raises(InputError, match="step_unmodulated"):
        rotor.step_unmodulated(np.zeros(rotor.m))


def test_on_numpy_pins_the_reference_path(specs, monkeypatch):
    _, fast = _pair(specs[0], monkeypatch)
    assert fast.on_numpy() is fast and fast._jit is None


def test_a_modal_plan_does_not_depend_on_the_kernel(monkeypatch):
    """The trim runs on numpy whatever the kernel (modal_plan), so the specs a plan holds, and
    with them its cache entry and digest, are the same bits under either kernel."""
    from windtwin.cosim.modal_plan import modal_specs
    from windtwin.cosim.plan import build_plant, trim_plant

    config = load_config({"structure": {"model": "modal"}, "duration_s": 1.0})
    plant = build_plant(config)
    op = trim_plant(plant, 11.0)
    states = {}
    for kernel in ("numba", "numpy"):
        monkeypatch.setenv("WINDTWIN_KERNEL", kernel)
        specs = modal_specs(plant, 0.01, op)
        states[kernel] = [specs[node]["model"]["x0"] for node in ("rotor", "tower")]
    for a, b in zip(states["numba"], states["numpy"]):
        assert np.array_equal(a, b) and np.any(a != 0.0)


def _modules_loaded(cfg: dict, build: str, modules: str) -> list[str]:
    """The names of `modules` (a Python expression over sys.modules) loaded by a fresh interpreter
    that runs `build` with `plan`, the cached plan of cfg (built here first if it was not)."""
    import os
    import subprocess
    import sys

    cached_plan(load_config(cfg))
    code = ("import sys; from windtwin.cosim.config import load_config; from windtwin.cosim.plan import cached_plan; "
            f"from windtwin.cosim.master import Master; plan = cached_plan(load_config({cfg!r})); {build}; "
            f"print(sorted({modules}))")
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ), capture_output=True, text=True,
                         check=True)
    return eval(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("model", ["modal", "chain"])
def test_a_twin_from_its_cached_plan_imports_no_sympy(model):
    """sympy derives the equations when a plan is built; a twin built from the cached plan (a
    command, a node process) steps without it, since importing it cost 0.38 s of every start."""
    loaded = _modules_loaded({"structure": {"model": model}, "duration_s": 0.05},
                             "twin = plan.twin(); Master(twin).run(twin.n_steps)",
                             "m for m in sys.modules if m.split('.')[0] == 'sympy'")
    assert loaded == []


def test_the_modal_tower_node_imports_neither_numba_nor_scipy_linalg():
    """The tower's unit steps in closed form on numpy (step_unmodulated): its node process needs no
    compiled kernel and no scipy.linalg (windtwin.linear no longer imports zoh.py with the package)."""
    loaded = _modules_loaded({"structure": {"model": "modal"}, "duration_s": 0.05}, "plan.twin(nodes=['tower'])",
                             "m for m in ('numba', 'scipy.linalg', 'sympy') if m in sys.modules")
    assert loaded == []


LOADED_AT_BUILD = """
import numpy as np
from windtwin.cosim.config import load_config
from windtwin.cosim.plan import cached_plan
from windtwin.linear import jitted
from windtwin.linear.modulated import ModulatedLinear
spec = cached_plan(load_config({"structure": {"model": "modal"}, "duration_s": 1.0})).specs["rotor"]["model"]
before = (len(jitted.step_at.signatures), len(jitted.output_at.signatures))
model = ModulatedLinear(**spec)
print(before, (len(jitted.step_at.signatures), len(jitted.output_at.signatures)),
      bool(np.array_equal(model.x, np.asarray(spec["x0"], dtype=float))))
"""


def test_the_rotor_loads_its_compiled_step_when_built_and_keeps_its_state(specs):
    """In a fresh interpreter (numba's first call there is the costly one): no compiled rotor
    function is loaded before the model is built, both are after, and the state is the spec's.
    A rotor node paid that first call after its start barrier, with the other nodes waiting."""
    import os
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", LOADED_AT_BUILD], capture_output=True, text=True,
                          env={**os.environ, "WINDTWIN_KERNEL": "numba"}, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["(0,", "0)", "(1,", "1)", "True"], done.stdout
