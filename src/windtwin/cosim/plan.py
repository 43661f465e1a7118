"""The plan of a run: every unit's spec, computed once from a run configuration.

Planning is the expensive part of starting a twin: load and reduce the turbine, derive the
sub-models' state equations (sympy), discretise them (matrix exponentials), tune the controller
and trim the closed loop at the initial wind. `make_plan(config)` does all of it once and keeps
the result as plain data: for each node of the wiring table the spec its unit is built from
(`Subsystem.from_spec`), plus the run's timing and dimensions. Then

- the offline master and the single-process bring-up build every unit from the plan;
- the bring-up writes the plan to a file (`Plan.save`: numpy's .npz with a JSON header, no
  pickle) and each node process builds only its own unit from it, importing neither sympy nor
  the other subsystems;
- `Plan.digest()` identifies a configuration across processes and hosts.

Building from a plan is deterministic, so every process holds bit for bit the same unit.
"""

from __future__ import annotations

import hashlib
import importlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from windtwin.errors import InputError

DEFAULT_WIRING = "windtwin.cosim.wiring:TWIN_WIRING"
MODAL_WIRING = "windtwin.cosim.wiring:MODAL_WIRING"  # structure.model: modal
PLAN_FORMAT = "windtwin-plan-1"


def import_object(spec: str, what: str = "object"):
    """The attribute named by 'module:attribute'."""
    module, _, name = str(spec).partition(":")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError):
        raise InputError(what, spec, "module:attribute of something importable") from None


@dataclass
class Plan:
    """What every unit of a run is built from (see the module docstring).

    config: the run configuration (`windtwin.cosim.config.RunConfig`); wiring: 'module:attribute'
    of the `Wiring` table; dims: {"blades", "elements"}; specs: node -> unit spec; summary:
    facts for reports (the trimmed operating point).
    """

    config: Any  # RunConfig
    wiring: str
    dims: dict[str, int]
    step_ns: int
    n_steps: int
    namespace: str
    specs: dict[str, dict]
    summary: dict = field(default_factory=dict)
    # in-process only (not saved): the physical pieces and the trim planning used
    plant: Any = field(default=None, repr=False, compare=False)
    trim: Any = field(default=None, repr=False, compare=False)

    def wiring_table(self):
        return import_object(self.wiring, "wiring")

    def build(self, node: str):
        """A fresh unit of `node`, in the state the plan starts it from."""
        wiring = self.wiring_table()
        cls = import_object(wiring.node(node).unit, f"unit of {node}")
        return cls.from_spec(self.specs[node])

    def twin(self, nodes=None):
        """The Twin of this plan with the units of `nodes` (default all) built."""
        from windtwin.cosim.twin import Twin

        wiring = self.wiring_table()
        names = wiring.node_names if nodes is None else tuple(nodes)
        units = {name: self.build(name) for name in names}
        return Twin(self, wiring, units)

    # -- files ------------------------------------------------------------------------------
    def to_bytes(self) -> bytes:
        arrays: dict[str, np.ndarray] = {}
        header = {
            "format": PLAN_FORMAT, "config": _jsonable(self.config.to_dict(), arrays),
            "extensions": sorted(self.config.extensions), "wiring": self.wiring,
            "dims": self.dims, "step_ns": self.step_ns, "n_steps": self.n_steps, "namespace": self.namespace,
            "specs": _jsonable(self.specs, arrays), "summary": _jsonable(self.summary, arrays),
        }
        text = json.dumps(header, sort_keys=True, allow_nan=True).encode()
        buf = io.BytesIO()
        np.savez(buf, __plan__=np.frombuffer(text, dtype=np.uint8), **arrays)
        return buf.getvalue()

    def save(self, path: str | Path) -> Path:
        """Write the plan atomically (a reader never sees half a file)."""
        path = Path(path)
        tmp = path.with_name(path.name + ".part")
        tmp.write_bytes(self.to_bytes())
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "Plan":
        path = Path(path)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise InputError("plan_file", str(path), f"a readable plan file ({exc.strerror})") from None
        return cls.from_bytes(data, str(path))

    @classmethod
    def from_bytes(cls, data: bytes, where: str = "plan") -> "Plan":
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as npz:
                header = json.loads(bytes(npz["__plan__"]).decode())
                arrays = {k: npz[k] for k in npz.files if k != "__plan__"}
        except (OSError, ValueError, KeyError, UnicodeDecodeError, EOFError) as exc:
            raise InputError("plan_file", where, f"a plan written by windtwin ({type(exc).__name__})") from None
        if not isinstance(header, dict) or header.get("format") != PLAN_FORMAT:
            raise InputError("plan_file", where, f"a plan of format {PLAN_FORMAT}")
        from windtwin.cosim.config import RunConfig

        try:
            config = RunConfig.from_dict(_restore(header["config"], arrays), "", extensions=header.get("extensions", ()))
        except (InputError, KeyError, TypeError) as exc:
            raise InputError("plan_file", where, f"a plan with a valid run configuration ({exc})") from None
        return cls(config=config, wiring=header["wiring"], dims=header["dims"],
                   step_ns=int(header["step_ns"]), n_steps=int(header["n_steps"]), namespace=header["namespace"],
                   specs=_restore(header["specs"], arrays), summary=_restore(header["summary"], arrays))

    def digest(self) -> str:
        """sha256 of the plan's content and of the aero kernel this process runs (what every
        node of one run must share: the numpy and numba kernels agree to round-off only,
        `aero.compiled`)."""
        from windtwin.aero.compiled import kernel_choice

        return hashlib.sha256(self.to_bytes() + b"\0kernel=" + kernel_choice().encode()).hexdigest()


def _jsonable(obj, arrays: dict[str, np.ndarray]):
    if isinstance(obj, np.ndarray):
        key = f"a{len(arrays)}"
        arrays[key] = np.ascontiguousarray(obj)
        return {"__array__": key}
    if isinstance(obj, dict):  # in key order, so that the arrays' names do not depend on insertion order
        return {str(k): _jsonable(obj[k], arrays) for k in sorted(obj, key=str)}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v, arrays) for v in obj]
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _restore(obj, arrays: dict[str, np.ndarray]):
    if isinstance(obj, dict):
        if set(obj) == {"__array__"}:
            return arrays[obj["__array__"]]
        return {k: _restore(v, arrays) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_restore(v, arrays) for v in obj]
    return obj


# -- the real twin's plan -----------------------------------------------------------------------
@dataclass
class Plant:
    """The physical pieces a configuration resolves to (shared by twin, trim and reference)."""

    turbine: object
    reduced: object
    blade_ss: object
    drivetrain_ss: object
    tower_ss: object
    bem: object
    controller: dict  # description (windtwin.cosim.controllers.controller_for)
    controller_info: dict
    n_elements: int


def build_plant(config) -> Plant:
    from windtwin.aero import BEM
    from windtwin.cosim.controllers import controller_for
    from windtwin.models import state_space
    from windtwin.turbine import load
    from windtwin.turbine.reduction import reduce

    turbine = load(config.turbine)
    n = config.elements
    reduced = reduce(turbine, n_elements=n)
    blade_ss = state_space("blade", n_elements=n).numeric(reduced.blade)
    drivetrain_ss = state_space("drivetrain").numeric(reduced.drivetrain)
    tower_ss = state_space("tower").numeric(reduced.tower)
    bem = BEM(turbine, n_elements=n)
    description, info = controller_for(config.controller, turbine, bem)
    return Plant(turbine, reduced, blade_ss, drivetrain_ss, tower_ss, bem, description, info, n)


def trim_plant(plant: Plant, wind_speed: float):
    from windtwin.cosim.trim import operating_point

    info = plant.controller_info
    return operating_point(
        plant.bem,
        plant.drivetrain_ss,
        plant.reduced.drivetrain["n_g"],
        info["torque_law"],
        wind_speed,
        info["speed_reference"],
        info["rated_torque"],
        info["efficiency"],
        pitch_min=info.get("pitch_min", 0.0),
    )


PAPER_TURBINE = "paper"   # the `name` of the paper preset's turbine (a copy of its file keeps it)


def inflow_spec(config) -> dict:
    """The aero unit's inflow options (`windtwin.aero.inflow`): `aero.inflow` (default per_blade,
    rotor_effective for the paper's turbine, named `paper`), `wind.shear_exponent`, `aero.tower_potential`
    (default: on where the turbine gives its tower's diameter) and the wind section when it is a
    TurbSim full field, which the unit samples at every station."""
    from windtwin.turbine import load

    turbine = load(config.turbine)
    inflow = config.aero.inflow or ("rotor_effective" if turbine.name == PAPER_TURBINE else "per_blade")
    tower = config.aero.tower_potential
    if tower is None:
        tower = inflow == "per_blade" and turbine.tower.diameter is not None
    wind = config.wind.to_dict()
    full_field = wind.get("type") == "file" and wind.get("format") == "bts"
    return {"inflow": inflow, "shear_exponent": float(config.wind.get("shear_exponent", 0.0)),
            "tower_potential": bool(tower), "wind": wind if full_field and inflow == "per_blade" else None}


def aero_spec(config, n_elements: int, rho: float, start: dict) -> dict:
    """The aero unit's spec: the models of `config.aero` and, with states, their values at rest
    at the start (computed here once, so every process builds the same states)."""
    from windtwin.cosim.subsystems import AeroUnit

    spec = {"turbine": config.turbine, "n_elements": n_elements, "rho": rho, "initial_inputs": start,
            "dynamic_inflow": config.aero.dynamic_inflow, "unsteady_airfoil": config.aero.unsteady_airfoil,
            **inflow_spec(config)}
    if spec["dynamic_inflow"] == "off" and spec["unsteady_airfoil"] == "off":
        return dict(spec, states=None)
    return AeroUnit(**spec).spec()


def chain_specs(plant, h: float, op=None) -> dict:
    """Specs of the paper's structure (structure.model: chain): the rotor of flap chains, the
    drivetrain and the tower's first fore-aft mode, trimmed at the operating point `op` (the
    rotor under the trimmed element forces, the tower under the rotor's hub force); the modal
    structure's are `windtwin.cosim.modal_plan.modal_specs`."""
    from windtwin.cosim import subsystems as units

    nb, ne = plant.turbine.n_blades, plant.n_elements
    rotor = units.RotorUnit.from_blade(plant.blade_ss, nb, ne, h, plant.reduced.blade)
    drive = units.DrivetrainUnit.from_bond_graph(plant.drivetrain_ss, h, plant.reduced.drivetrain)
    tower = units.TowerUnit.from_bond_graph(plant.tower_ss, h, plant.reduced.tower)
    if op is not None:
        rotor.trim({"element_force": np.asarray(op.bem.element_force, dtype=float).ravel(),
                    "hub_velocity": np.zeros(1)})
        tower.trim(float(rotor.outputs()["hub_force"][0]))
        drive.trim(op.aero_torque, op.generator_torque, op.rotor_speed)
    return {"rotor": rotor.spec(), "drivetrain": drive.spec(), "tower": tower.spec()}


def make_plan(config=None) -> Plan:
    """The plan of one turbine's twin (anything `windtwin.cosim.config.load_config` takes)."""
    from windtwin.cosim import subsystems as units
    from windtwin.cosim.config import load_config

    config = load_config(config)  # a RunConfig comes back as it is
    step_ns = config.step_ns
    h = step_ns * 1e-9
    plant = build_plant(config)
    turbine = plant.turbine
    structure = config.structure.resolved(turbine)
    if structure == "modal":
        from windtwin.cosim.modal_plan import check_rate

        check_rate(config.rate_hz)
    nb, ne = turbine.n_blades, plant.n_elements

    wind = units.WindUnit(config.wind.to_dict(), turbine.hub_height, 2.0 * turbine.tip_radius,
                          _wind_record_s(config))
    op = None
    u0 = float(wind.wind.speed(0.0))
    aero_start = {"wind_speed": np.array([u0]), "rotor_speed": np.zeros(1), "pitch": np.zeros(1),
                  "element_velocity": np.zeros(nb * ne), "rotor_angle": np.zeros(1)}
    initial = None
    if config.initial.trim:
        op = trim_plant(plant, u0)
        initial = {"generator_speed": op.generator_speed, "pitch": op.pitch, "torque": op.generator_torque}
        aero_start.update(rotor_speed=np.array([op.rotor_speed]), pitch=np.array([op.pitch]))
    specs = {
        "wind": wind.spec(),
        "controller": {"controller": plant.controller, "initial": initial},
        "aero": aero_spec(config, ne, float(turbine.air_density), aero_start),
    }
    summary = {"operating_point": op.as_dict() if op is not None else None, "structure": structure}
    wiring, dims = DEFAULT_WIRING, {"blades": nb, "elements": ne}
    if structure == "modal":
        from windtwin.cosim.modal_plan import modal_specs

        structural = modal_specs(plant, h, op)
        dims.update(structural.pop("dims"))
        wiring = MODAL_WIRING
    else:
        structural = chain_specs(plant, h, op)
    specs.update((node, structural[node]) for node in ("rotor", "drivetrain", "tower"))
    return Plan(config, wiring, dims, step_ns, config.n_steps, config.namespace, specs, summary, plant=plant, trim=op)


# -- the plan cache ---------------------------------------------------------------------------
# the environment variables that change which kernels numpy and OpenBLAS run (read when they load)
KERNEL_VARIABLES = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES")


def cache_dir() -> Path:
    """Where plans are kept between runs: $WINDTWIN_CACHE, else ~/.cache/windtwin."""
    import os

    base = os.environ.get("WINDTWIN_CACHE")
    return Path(base) if base else Path.home() / ".cache" / "windtwin"


def _source_digest() -> str:
    """sha256 over windtwin's own files (code and data) and the numeric libraries' versions:
    a cached plan is used only by the code that made it."""
    import scipy

    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
    for path in sorted(root.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts:
            h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def _kernels() -> str:
    """The kernels a plan is made with: windtwin's (the trim runs the kernel's aero, and the
    numpy and numba kernels agree to round-off only) and the variables that choose numpy's and
    OpenBLAS's (OpenBLAS's SkylakeX and Haswell kernels, and numpy's AVX-512 and AVX2 loops,
    round differently in the last place, and a plan's linear algebra carries that into every
    payload: tests/conftest.py)."""
    import os

    from windtwin.compiled import kernel_choice

    return " ".join([f"kernel={kernel_choice()}"] + [f"{v}={os.environ.get(v, '')}" for v in KERNEL_VARIABLES])


def _wind_record_s(config) -> float:
    """The length the wind unit is planned for: the one thing the run's duration changes in a
    plan (a turbulence record without its own `duration` covers max(600 s, the run))."""
    wind = config.wind.to_dict()
    if wind.get("type") in ("ntm", "etm") and "duration" not in wind:
        return max(600.0, float(config.duration_s))
    return 600.0


def _cache_key(config: dict) -> str:
    """What a plan depends on: the configuration without its namespace, outputs and duration
    (a longer run needs no other plan, unless its turbulence record must be longer), the
    bytes of the files it names, the code, and the kernels (`_kernels`)."""
    data = config.to_dict()
    keyed = {k: v for k, v in data.items() if k not in ("namespace", "outputs", "duration_s")}
    keyed["wind_record_s"] = _wind_record_s(config)
    h = hashlib.sha256(json.dumps(_jsonable(keyed, {}), sort_keys=True).encode())
    turbine = Path(str(config.turbine))
    if turbine.is_file():
        h.update(turbine.read_bytes())
    for key in ("path", "library", "infile"):
        for section in ("wind", "controller"):
            value = data.get(section, {}).get(key)
            if isinstance(value, str) and Path(value).is_file():
                h.update(Path(value).read_bytes())
    h.update(_source_digest().encode() + b"\0" + _kernels().encode())
    return h.hexdigest()[:32]


def cached_plan(config: dict | None = None) -> Plan:
    """`make_plan(config)`, kept on disk (`cache_dir()/plans`) and reused while the
    configuration, its files and the code are unchanged. A cached plan is the very plan
    `make_plan` gives (its arrays are stored exactly), without the in-process plant."""
    from windtwin.cosim.config import load_config

    config = load_config(config)
    path = cache_dir() / "plans" / f"{_cache_key(config)}.npz"
    if path.is_file():
        try:
            plan = Plan.load(path)
        except InputError:
            plan = None
        if plan is not None:
            plan.config = config
            plan.namespace = config.namespace
            plan.n_steps = config.n_steps  # the run's length is not part of the key
            return plan
    plan = make_plan(config)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        plan.save(path)
    except OSError:
        pass  # a read-only or full disk only costs the next run its cache
    return plan
