"""One sub-model of the seed paper as a state space with its checks: the `windtwin model` report.

`model_report(model, preset, n_elements, n_blades, overrides, params_file)` returns the dict
that `windtwin model ... --json` prints: states, inputs, outputs, parameters {name: {value,
unit, note}} (blade C{i} are compliances, m/N), A, B, C, D, eigenfrequencies_hz and
damping_ratios of the poles, undamped_eigenfrequencies_hz (every damper set to zero),
causality per element, lagrange_residual (0.0 when the bond graph and the independent Lagrange
derivation, windtwin.models.lagrange, are the same equations), structurally_controllable and
structurally_observable (windtwin.bondgraph's structural analysis).

Parameters come from a preset (windtwin.models.presets: `paper`, or a turbine preset or turbine
file reduced as the twin runs it) or a JSON/YAML file, then overrides;
each is checked against the kind of element that uses it (masses, inertias, compliances,
stiffnesses, moduli and ratios > 0, dampers >= 0). Error fields name the command-line option
a value came from (`--set`, `--params`, `--elements`, `--blades`), the way users give them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np

from windtwin.bounds import check
from windtwin.errors import InputError
from windtwin.yamlio import load_yaml

_KIND_WORDS = {"I": "mass or inertia", "C": "compliance or stiffness", "TF": "ratio or modulus",
               "GY": "gyrator modulus", "R": "damping coefficient"}
OVERRIDE_NOTE = "set on the command line"


# -- parameters --------------------------------------------------------------------------

def parameter_kinds(graph) -> dict:
    """Parameter name -> kind of the element that uses it (I, C, R, TF, ...)."""
    kinds = {}
    for element in graph.flatten().elements.values():
        if element.param is not None and element.kind not in ("Se", "Sf", "MSe", "MSf"):
            for sym in element.param.free_symbols:
                kinds.setdefault(sym.name, element.kind)
    return kinds


PARAMS_MAX_BYTES = 1024 * 1024  # a parameter file is a few dozen numbers


def _number(field: str, text) -> float:
    """A parameter's value: a number whose magnitude is within the `model_parameter` bound."""
    try:
        value = float(text)
    except (TypeError, ValueError, OverflowError):
        raise InputError(field, text, "a number (SI units)") from None
    if not math.isfinite(value):
        raise InputError(field, text, "a finite number")
    check("model_parameter", abs(value), field)
    return value


def read_params_file(path: str) -> dict:
    """name -> value from a JSON or YAML mapping (a value may be {value: v, unit: ...}), read
    within windtwin.yamlio's limits (JSON is YAML, so one bounded reader takes both)."""
    p = Path(path)
    if not p.is_file():
        raise InputError("--params", path, "an existing JSON or YAML file")
    data = load_yaml(p, "--params", max_bytes=PARAMS_MAX_BYTES)
    if not isinstance(data, dict):
        raise InputError("--params", path, "a mapping parameter name -> value")
    out = {}
    for name, v in data.items():
        if isinstance(v, dict):
            if "value" not in v:
                raise InputError(f"--params {name}", v, "a number or {value: number, unit: ...}")
            v = v["value"]
        out[str(name)] = _number(f"parameter {name}", v)
    return out


def _from_file(model: str, params_file: str, names: list, table: dict) -> dict:
    given = read_params_file(params_file)
    unknown = sorted(set(given) - set(names))
    if unknown:
        raise InputError(f"--params parameter {unknown[0]!r}", None,
                         f"one of the {model} parameters: {', '.join(names)}")
    chosen = {}
    for name in names:
        if name not in given:
            raise InputError(f"parameter {name!r}", None,
                             f"a value in {params_file} (the {model} needs {', '.join(names)})")
        unit = table[name][1] if name in table else ""
        chosen[name] = {"value": given[name], "unit": unit, "note": f"from {params_file}"}
    return chosen


def _from_preset(preset: str, names: list, table: dict) -> dict:
    chosen = {}
    for name in names:
        if name not in table:
            raise InputError(f"parameter {name!r}", None,
                             f"a value in preset {preset!r} (missing; give it with --set)")
        value, unit, note = table[name]
        chosen[name] = {"value": float(value), "unit": unit, "note": note}
    return chosen


def _check_signs(chosen: dict, kinds: dict) -> None:
    for name, entry in chosen.items():
        v = entry["value"]
        kind = kinds.get(name, "")
        word = _KIND_WORDS.get(kind, "parameter")
        if kind == "R":
            if not v >= 0:
                raise InputError(f"parameter {name}", v, f"a {word} >= 0 (R element)")
        elif not v > 0:
            raise InputError(f"parameter {name}", v, f"a {word} > 0 ({kind} element)")


def resolve_parameters(model: str, preset: str, n_elements: int, overrides: Mapping[str, object],
                       params_file: str | None, names: list, kinds: dict) -> dict:
    """name -> {"value", "unit", "note"} for exactly the model's parameters, checked.

    From `params_file` if given (it must name every parameter), else from the preset; then
    `overrides` (name -> number or its text) on top."""
    from windtwin import models

    table = models.preset(preset, n_elements)
    chosen = _from_file(model, params_file, names, table) if params_file else _from_preset(preset, names, table)
    for name, value in overrides.items():
        if name not in names:
            raise InputError(f"--set {name}", None, f"one of the {model} parameters: {', '.join(names)}")
        chosen[name] = dict(chosen[name], value=_number(f"--set {name}", value), note=OVERRIDE_NOTE)
    _check_signs(chosen, kinds)
    return chosen


# -- modal figures ------------------------------------------------------------------------

def modes(A: np.ndarray) -> tuple[list, list]:
    """Frequencies |lambda| / 2 pi (Hz) and damping ratios -Re(lambda) / |lambda| of the
    poles: one entry per complex-conjugate pair and one per real pole, by frequency. A pole
    within rounding of 0 (the free rotation of a drivetrain without bearing friction, B_r = 0,
    as in the turbine presets) is 0 Hz with damping ratio 0, not +-1 from its rounding sign."""
    lam = np.linalg.eigvals(A)
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    keep = [l for l in lam if l.imag >= -1e-9 * scale]  # drop the lower member of each pair
    keep = [complex(l.real, 0.0) if abs(l.imag) <= 1e-9 * scale else l for l in keep]
    keep = [0j if abs(l) <= 1e-12 * scale else l for l in keep]
    keep.sort(key=lambda l: (abs(l), l.imag))
    freqs = [abs(l) / (2 * math.pi) for l in keep]
    zetas = [(-l.real / abs(l)) if abs(l) > 0 else 0.0 for l in keep]
    return freqs, zetas


def undamped_frequencies(ss, values: dict, dampers: set) -> list:
    """sqrt of the stiffness-to-mass eigenvalues (Hz): poles of A with every damper at 0."""
    zeroed = dict(values, **{n: 0.0 for n in dampers})
    lam = np.linalg.eigvals(ss.numeric(zeroed).A)
    w = np.sort(np.abs(lam[lam.imag >= 0]))
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    w[w < 1e-7 * scale] = 0.0
    return [float(x) / (2 * math.pi) for x in w]


# -- the report -----------------------------------------------------------------------------

def _count(field: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(field, value, "an integer >= 1")
    return value


def model_report(model: str, preset: str = "paper", n_elements: int = 3, n_blades: int = 3,
                 overrides: Mapping[str, object] | None = None, params_file: str | None = None) -> dict:
    """The report of one sub-model (see the module docstring); `overrides`: name -> value."""
    from windtwin import models
    from windtwin.models import lagrange_compare

    _count("--elements", n_elements)
    _count("--blades", n_blades)
    graph = models.build(model, n_elements=n_elements, n_blades=n_blades)
    ss = models.state_space(model, n_elements=n_elements, n_blades=n_blades)
    names = sorted(ss.params)
    kinds = parameter_kinds(graph)
    dampers = {n for n, k in kinds.items() if k == "R"}
    params = resolve_parameters(model, preset, n_elements, overrides or {}, params_file, names, kinds)
    values = {k: v["value"] for k, v in params.items()}
    num = ss.numeric(values)
    if not np.isfinite(num.A).all():
        raise InputError("parameters", values, "values whose state matrix is finite "
                         "(a ratio of two of them overflows float64)")
    freqs, zetas = modes(num.A)
    comparison = lagrange_compare.check(model, n_elements=n_elements, n_blades=n_blades)
    structural = graph.structural()
    return {
        "model": model,
        "preset": preset if not params_file else None,
        "n_elements": n_elements if model in ("blade", "turbine") else None,
        "states": list(num.states),
        "inputs": list(num.inputs),
        "outputs": list(num.outputs),
        "parameters": params,
        "A": num.A.tolist(),
        "B": num.B.tolist(),
        "C": num.C.tolist(),
        "D": num.D.tolist(),
        "eigenfrequencies_hz": freqs,
        "damping_ratios": zetas,
        "undamped_eigenfrequencies_hz": undamped_frequencies(ss, values, dampers),
        "causality": dict(graph.causality()),
        "lagrange_residual": comparison.residual(values),
        "lagrange_symbolic_identity": comparison.symbolic_zero,
        "lagrange_residual_numeric": comparison.numeric_residual(values),
        "structurally_controllable": bool(structural.controllable),
        "structurally_observable": bool(structural.observable),
    }
