"""The specs of the modal structure's units (structure.model: modal), made at plan time.

`modal_specs(plant, h, op)` reduces the turbine to its assumed modes
(windtwin.turbine.modes.modal_structure, load points at the blade elements' nodes as the
chain's), takes each element's shape values and lever arm as its aerodynamic load sees them
(`load_weighted`), derives the rotor's and the tower's bond graphs
(windtwin.models.modal_turbine.modal_rotor_graph, modal_tower_graph) with the turbine's
numbers, turns them into their signal-modulated linear form (windtwin.linear.modulated) and
trims them at the operating point `op` (windtwin.cosim.trim): blades at their static
deflection under the trimmed element forces with blade 1 up, tower under the rotor's loads.
The drivetrain keeps the paper's graph with the rotor's rigid spin inertia J_rot as its first
inertia (the edge modes carry the rest of the blades' inertia about the shaft).
"""

from __future__ import annotations

import math

import numpy as np

from windtwin.errors import InputError
from windtwin.linear.modulated import modulated_form, substeps_for

TOWER_MODES = ("fa_1", "fa_2", "ss_1")
# The rotor's collective edge modes and the drivetrain's spin inertia form a 3.8 Hz mode across
# the rotor-drivetrain bond (NREL 5-MW). With the rotor's inputs held over the step the
# exchange's one-step lag took damping from it (at 8 m/s its torque oscillation doubled every
# 5-10 s at 100 Hz); the rotor now extrapolates its inputs (windtwin.cosim.modal_units), and the
# mode decays at 100 Hz. At 50 Hz the run still diverges, so the modal structure couples at
# 100 Hz or faster (docs/structure.md).
MIN_RATE_HZ = 100.0


def check_rate(rate_hz: float) -> None:
    if rate_hz < MIN_RATE_HZ:
        raise InputError("rate_hz", rate_hz, f"at least {MIN_RATE_HZ:g} Hz with structure.model: modal (the rotor's "
                         "edge modes and the drivetrain are coupled across a bond; slower coupling makes their "
                         "3.8 Hz mode grow)")


def modal_parts(plant):
    """The ModalStructure of the plant's turbine with the chain's load points."""
    from windtwin.turbine.modes import modal_structure

    points = np.asarray(plant.reduced.blade_nodes, dtype=float)
    return modal_structure(plant.turbine, load_points=points, tower_modes=TOWER_MODES)


def load_weighted(structure, bem, result) -> dict:
    """Shape values phi_<k>_<i> and lever arms r_<i> of each element as its distributed load
    sees them (the BEM result's station loads per unit length, fn and ft).

    The element force F_i = int_i f dr does the work int_i f phi_k dr on mode k (the
    consistent generalized force, Meirovitch 2001 sec. 8.5), so its shape value is the
    load-weighted mean of phi_k over the element: flap modes with the out-of-plane load fn,
    the edge mode with the in-plane load ft. The lever arm is the in-plane load's centroid
    (the radius at which F_ip,i gives the BEM's element torque), so the shaft carries the
    aerodynamic torque. Three lumped points at the elements' mass nodes instead give 2.25 m
    of tip deflection where the stations give 2.99 m (NREL 5-MW, 8 m/s)."""
    rotor = bem.rotor
    span = np.clip(np.asarray(rotor.r, dtype=float) - structure.geometry["hub_radius"], 0.0, None)
    fn, ft = (np.mean(np.asarray(a, dtype=float), axis=0, keepdims=True) for a in (result.fn, result.ft))
    values = {}
    for k, mode in structure.blade_modes.items():
        load = fn if mode.direction == "flap" else ft
        phi = mode.shape.at(span)[None, :]
        mean = rotor.element_mean(load * phi)[0] / rotor.element_mean(load)[0]
        values.update({f"phi_{k}_{i}": float(v) for i, v in enumerate(mean, start=1)})
    radius = np.asarray(rotor.r, dtype=float)[None, :]
    lever = rotor.element_mean(ft * radius)[0] / rotor.element_mean(ft)[0]
    values.update({f"r_{i}": float(v) for i, v in enumerate(lever, start=1)})
    return values


def _model_spec(eq, signal_map: dict, h: float) -> dict:
    form = modulated_form(eq, signal_map)
    n = len(form["states"])
    # the fastest rates the rotor meets: parked and at twice a fast rotor speed
    A_max = max((np.tensordot(_weights(form["exponents"], psi, 0.0, omega), form["blocks"], 1)[:n, :n]
                 for psi in (0.0, 1.0) for omega in (0.0, 3.0)), key=lambda A: np.max(np.abs(np.linalg.eigvals(A))))
    return dict(form, h=h, substeps=substeps_for(A_max, h), x0=np.zeros(n))


def _weights(exponents, psi, pitch, omega):
    features = np.array([math.cos(psi), math.sin(psi), math.cos(pitch), math.sin(pitch), omega])
    return np.prod(features ** exponents, axis=1)


def modal_specs(plant, h: float, op=None) -> dict:
    """Specs of the rotor, tower and drivetrain units (module docstring)."""
    from windtwin.cosim.modal_units import ModalRotorUnit, ModalTowerUnit
    from windtwin.cosim.subsystems import DrivetrainUnit
    from windtwin.models import state_space
    from windtwin.models.modal_turbine import modal_rotor_graph, modal_tower_graph

    structure = modal_parts(plant)
    values = structure.parameters()
    if op is not None:
        values.update(load_weighted(structure, plant.bem, op.bem))
    nb, ne = structure.n_blades, plant.n_elements
    signals = {f"psi{b}": ("psi", 2 * math.pi * (b - 1) / nb) for b in range(1, nb + 1)}
    signals.update({f"pitch{b}": ("pitch", 0.0) for b in range(1, nb + 1)})
    signals["Omega"] = ("Omega", 0.0)
    rotor_eq = modal_rotor_graph(nb, ne, TOWER_MODES).equations(cancel=False, values=values)
    tower_eq = modal_tower_graph(TOWER_MODES).equations(cancel=False, values=values)
    facts = {k: float(v) for k, v in values.items() if not k.startswith(("phi_", "r_"))}
    rotor = ModalRotorUnit(_model_spec(rotor_eq, signals, h), nb, ne, list(TOWER_MODES), parameters=facts)
    tower = ModalTowerUnit(_model_spec(tower_eq, {}, h), list(TOWER_MODES),
                           parameters={f"frequency_{k}_hz": v for k, v in structure.frequencies().items()})
    params = dict(plant.reduced.drivetrain, J_ls=structure.spin_inertia)
    drive = DrivetrainUnit.from_bond_graph(state_space("drivetrain").numeric(params), h, params)
    if op is not None:
        rotor.model.on_numpy(), tower.model.on_numpy()    # trimmed on numpy: the plan does not depend on the kernel
        rotor.trim({"element_force": np.asarray(op.bem.element_force, dtype=float).ravel(),
                    "element_force_ip": np.asarray(op.bem.element_inplane_force, dtype=float).ravel(),
                    "tower_velocity": np.zeros(len(TOWER_MODES)), "rotor_speed": np.array([op.rotor_speed]),
                    "rotor_angle": np.zeros(1), "pitch": np.array([op.pitch])})
        loads = rotor.outputs()
        tower.trim({"tower_force": loads["tower_force"], "base_moment_y": loads["base_moment_y"],
                    "base_moment_x": loads["base_moment_x"]})
        drive.trim(float(loads["hub_torque"][0]), op.generator_torque, op.rotor_speed)
    return {"rotor": rotor.spec(), "tower": tower.spec(), "drivetrain": drive.spec(),
            "dims": {"tower_modes": len(TOWER_MODES)}}
