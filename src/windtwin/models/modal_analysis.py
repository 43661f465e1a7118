"""Linear analysis of the assumed-modes turbine: frozen linear model, static response, modes.

`linear_model(structure, ...)` evaluates the modal turbine bond graph (frozen azimuth,
pitch and rotor speed: windtwin.models.modal_turbine with modulated=False) at a
windtwin.turbine.modes.ModalStructure's parameters: x' = A x + B u + f0, y = C x + D u + g0
(f0, g0: the weights and the precone's centrifugal load). `static_response` solves the
equilibrium, `parked_modes` gives the natural frequencies, damping ratios and a label per
mode: the dominant group of degrees of freedom by modal strain energy (tower fore-aft or
side-to-side, drivetrain, a blade mode) and, for blade modes, the pattern over the three
blades with blade 1 up (psi_1 = 0): collective (1, 1, 1), cos psi_b (2, -1, -1) or
sin psi_b (0, 1, -1). Out of the rotor plane cos psi_b nods the rotor (asymmetric "pitch"),
sin psi_b turns it ("yaw"); in the plane sin psi_b pushes the hub vertically ("pitch", with
the overhang) and cos psi_b sideways ("yaw"): the names of Jonkman et al. 2009,
NREL/TP-500-38060, Table 9-1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from windtwin.errors import InputError
from windtwin.linear.statespace import NumericStateSpace
from windtwin.models.modal_turbine import modal_turbine_graph


@dataclass
class LinearModel(NumericStateSpace):
    """A numeric state space with the constant terms of the affine model: x' = A x + B u + f0,
    y = C x + D u + g0."""

    f0: np.ndarray
    g0: np.ndarray


@dataclass
class ParkedMode:
    frequency_hz: float
    damping_ratio: float
    label: str
    group: str
    pattern: str
    share: float  # the dominant group's fraction of the modal strain energy


@lru_cache(maxsize=16)
def frozen_graph(n_blades: int, n_points: int, tower_modes: tuple, generator: str):
    """The frozen modal turbine's bond graph (cached)."""
    return modal_turbine_graph(n_blades, n_points, tower_modes, generator, modulated=False)


def frozen_values(structure, azimuth: float = 0.0, pitch: float = 0.0, rotor_speed: float = 0.0) -> dict:
    """The structure's parameters with blade b at azimuth + 2 pi (b - 1) / N."""
    values = structure.parameters()
    for b in range(1, structure.n_blades + 1):
        values[f"psi{b}"] = azimuth + 2 * math.pi * (b - 1) / structure.n_blades
        values[f"pitch{b}"] = pitch
    values["Omega"] = rotor_speed
    return values


def linear_model(structure, generator: str = "locked", azimuth: float = 0.0, pitch: float = 0.0,
                 rotor_speed: float = 0.0) -> LinearModel:
    """The frozen modal turbine at the structure's parameters (see module docstring)."""
    tower_modes = tuple(structure.tower_modes)
    graph = frozen_graph(structure.n_blades, len(structure.load_points), tower_modes, generator)
    eq = graph.equations(cancel=False, values=frozen_values(structure, azimuth, pitch, rotor_speed))
    if eq.params:
        raise InputError("structure", sorted(eq.params)[:5], "values for every parameter of the modal turbine")
    numeric = eq.lambdify({})
    n, m = len(eq.x), len(eq.u)
    # the frozen graph is affine in (x, u): columns from unit vectors, exact up to rounding
    x0, u0 = np.zeros(n), np.zeros(m)
    f0, g0 = numeric.f(x0, u0), numeric.g(x0, u0)
    A, C = np.empty((n, n)), np.empty((len(eq.outputs), n))
    B, D = np.empty((n, m)), np.empty((len(eq.outputs), m))
    for k in range(n):
        unit = np.eye(n)[k]
        A[:, k], C[:, k] = numeric.f(unit, u0) - f0, numeric.g(unit, u0) - g0
    for k in range(m):
        unit = np.eye(m)[k]
        B[:, k], D[:, k] = numeric.f(x0, unit) - f0, numeric.g(x0, unit) - g0
    return LinearModel(list(eq.states), list(eq.inputs), list(eq.outputs), A, B, C, D, f0, g0)


def static_response(model: LinearModel, loads: dict | None = None) -> dict:
    """Outputs at equilibrium under constant inputs `loads` (name -> value; others 0) and
    the weights: 0 = A x + B u + f0 (A invertible: generator locked)."""
    u = np.zeros(len(model.inputs))
    for name, value in (loads or {}).items():
        if name not in model.inputs:
            raise InputError("loads", name, "an input of the modal turbine")
        u[model.inputs.index(name)] = value
    x = np.linalg.solve(model.A, -(model.B @ u + model.f0))
    y = model.C @ x + model.D @ u + model.g0
    return dict(zip(model.outputs, y))


def _strain_groups(structure, states: list) -> dict:
    """Group name -> list of (state index, stiffness) of the springs whose energy counts."""
    params = structure.parameters()
    groups: dict[str, list] = {}
    for i, name in enumerate(states):
        prefix, _, local = name.rpartition(".")
        if not local.startswith("q_"):
            continue
        element = local[2:]
        if prefix.startswith("blade"):
            groups.setdefault(f"blade_{element[2:]}", []).append((i, params[element], int(prefix[5:])))
        elif element.startswith("K_fa") or element.startswith("K_ss"):
            groups.setdefault(f"tower_{element[2:]}", []).append((i, params[element], 0))
        else:
            groups.setdefault("drivetrain", []).append((i, params.get(element, 0.0), 0))
    return groups


def _pattern(amplitudes: np.ndarray, n_blades: int, direction: str) -> str:
    """collective / pitch / yaw from the blades' amplitudes (blade 1 at azimuth 0)."""
    psi = 2 * math.pi * np.arange(n_blades) / n_blades
    a = np.real(amplitudes * np.exp(-1j * np.angle(amplitudes[np.argmax(np.abs(amplitudes))])))
    norm = np.linalg.norm(a)
    collective = abs(np.sum(a)) / (math.sqrt(n_blades) * norm)
    cos_part = abs(a @ np.cos(psi)) / (math.sqrt(n_blades / 2) * norm)
    sin_part = abs(a @ np.sin(psi)) / (math.sqrt(n_blades / 2) * norm)
    best = max((collective, "collective"), (cos_part, "cos"), (sin_part, "sin"))[1]
    if best == "collective":
        return "collective"
    out_of_plane = direction.startswith("flap")
    return ("pitch" if best == "cos" else "yaw") if out_of_plane else ("pitch" if best == "sin" else "yaw")


def parked_modes(structure, generator: str = "locked", azimuth: float = 0.0, max_hz: float = 4.0,
                 model: LinearModel | None = None) -> list[ParkedMode]:
    """Natural frequencies, damping ratios and labels (see module docstring), ascending."""
    model = model or linear_model(structure, generator, azimuth)
    values, vectors = np.linalg.eig(model.A)
    groups = _strain_groups(structure, model.states)
    out = []
    for k in np.argsort(np.abs(values)):
        lam = values[k]
        if lam.imag <= 1e-9 or abs(lam) / (2 * math.pi) > max_hz:
            continue
        v = vectors[:, k]
        energy = {g: sum(stiff * abs(v[i]) ** 2 for i, stiff, _ in members) for g, members in groups.items()}
        total = sum(energy.values())
        group = max(energy, key=energy.get)
        pattern = ""
        if group.startswith("blade"):
            amplitudes = np.zeros(structure.n_blades, dtype=complex)
            for i, _, b in groups[group]:
                amplitudes[b - 1] = v[i]
            pattern = _pattern(amplitudes, structure.n_blades, group[len("blade_"):])
        label = group if not pattern else f"{group}_{pattern}"
        out.append(ParkedMode(abs(lam) / (2 * math.pi), -lam.real / abs(lam), label, group, pattern,
                              energy[group] / total))
    return out


