"""Bond graph elements: sources, detectors, storage, resistors, two-ports and junctions.

Each element is a small record (kind, name, parameter expression); the equations they stand
for are written once, in `equations.py`, after the SCAP has fixed the causality. Parameters are
sympy symbols named as the element unless an expression is given. Conventions (Karnopp,
Margolis and Rosenberg, *System Dynamics*, 5th ed., ch. 3-5; the seed paper's Table 1):

- bond variables e (effort) and f (flow); power e*f flows along the half-arrow, tail to head;
- I: f = p / I, dp/dt = e (I is a mass or inertia); C: e = q / C, dq/dt = f (C is a
  compliance; `C(name, stiffness=True)` takes the stiffness K and uses C = 1/K);
- R: e = R f; TF (modulus m, power from port 0 to port 1): e0 = m e1, f1 = m f0;
  GY (modulus r): e0 = r f1, e1 = r f0;
- Se imposes e, Sf imposes f (their value is an input of the graph named as the element);
  MSe/MSf/MTF/MGY/MR/MC take an expression of named signals (extra inputs) and parameters;
- De measures the effort of a 0-junction (imposes f = 0), Df the flow of a 1-junction
  (imposes e = 0); each is an output named as the element.
"""

from __future__ import annotations

import re

import sympy as sp

from windtwin.errors import InputError

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

# Kind -> number of power ports (None: any number, for junctions).
PORTS = {
    "Se": 1, "Sf": 1, "MSe": 1, "MSf": 1, "De": 1, "Df": 1,
    "R": 1, "C": 1, "I": 1,
    "TF": 2, "GY": 2,
    "0": None, "1": None,
}
SOURCES = {"Se", "MSe", "Sf", "MSf"}
EFFORT_IMPOSERS = {"Se", "MSe", "Df"}   # give effort to their bond
FLOW_IMPOSERS = {"Sf", "MSf", "De"}     # give flow to their bond
DETECTORS = {"De", "Df"}
STORAGE = {"I", "C"}
JUNCTIONS = {"0", "1"}
TWO_PORTS = {"TF", "GY"}


def _check_name(name: str, kind: str) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise InputError("element name", name, f"an identifier (letters, digits, _) for a {kind} element")
    return name


def _expr(value, name: str) -> sp.Expr:
    """Parameter expression: default a symbol named as the element; numbers and strings allowed."""
    if value is None:
        return sp.Symbol(name)
    if isinstance(value, sp.Basic):
        return value
    if isinstance(value, (int, float)):
        return sp.Float(value) if isinstance(value, float) else sp.Integer(value)
    if isinstance(value, str):
        try:
            return sp.sympify(value)
        except (sp.SympifyError, SyntaxError) as exc:
            raise InputError(f"{name}.value", value, "a sympy expression") from exc
    raise InputError(f"{name}.value", value, "a sympy expression, a number or a string")


class Element:
    """One bond graph element. `kind` is one of PORTS; `param` the constitutive parameter.

    `signals` lists the names of modulating signals (inputs) used in `param` (modulated
    elements only). `rule` is the sign rule checked on numeric parameter values:
    'positive', 'nonnegative' or 'nonzero'.
    """

    kind = ""
    rule = ""

    def __init__(self, name: str, param=None, signals=(), rule: str | None = None):
        self.name = _check_name(name, self.kind)
        self.param = param
        self.signals = tuple(signals)
        for s in self.signals:
            _check_name(s, "signal")
        if rule is not None:
            self.rule = rule
        if self.param is not None:
            self._check_numeric()

    def _check_numeric(self):
        if self.param.free_symbols or not self.rule:
            return
        v = float(self.param)
        bad = (self.rule == "positive" and not v > 0) or (self.rule == "nonnegative" and not v >= 0) \
            or (self.rule == "nonzero" and v == 0)
        if bad:
            raise InputError(f"{self.name}", v, f"a {self.rule} {self.kind} parameter")

    @property
    def n_ports(self):
        return PORTS[self.kind]

    def port(self, index: int = 0) -> "Port":
        n = self.n_ports
        if n is not None and not 0 <= index < n:
            raise InputError(f"{self.name}.port", index, f"0..{n - 1}")
        return Port(self, index)

    def parameter_symbols(self) -> set:
        if self.param is None:
            return set()
        return {s for s in self.param.free_symbols if s.name not in self.signals}

    def copy(self, name: str) -> "Element":
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.name = name
        return new

    def __repr__(self):
        return f"{self.kind}({self.name!r})"


class Port:
    """A power port of an element: (element, index); junctions get a fresh index per bond."""

    def __init__(self, element: Element, index: int | None):
        self.element = element
        self.index = index

    def __repr__(self):
        return f"Port({self.element.name!r}, {self.index})"


class Se(Element):
    """Effort source; its value is the input named as the element."""
    kind = "Se"

    def __init__(self, name: str):
        super().__init__(name, sp.Symbol(name))


class Sf(Element):
    """Flow source; its value is the input named as the element."""
    kind = "Sf"

    def __init__(self, name: str):
        super().__init__(name, sp.Symbol(name))


class MSe(Element):
    """Modulated effort source: e = expr(signals, parameters)."""
    kind = "MSe"

    def __init__(self, name: str, expr=None, signals=None):
        signals = tuple(signals) if signals is not None else (name,)
        super().__init__(name, _expr(expr if expr is not None else signals[0], name), signals)


class MSf(Element):
    """Modulated flow source: f = expr(signals, parameters)."""
    kind = "MSf"

    def __init__(self, name: str, expr=None, signals=None):
        signals = tuple(signals) if signals is not None else (name,)
        super().__init__(name, _expr(expr if expr is not None else signals[0], name), signals)


class De(Element):
    """Effort detector (imposes zero flow); output named as the element."""
    kind = "De"

    def __init__(self, name: str):
        super().__init__(name, None)


class Df(Element):
    """Flow detector (imposes zero effort); output named as the element."""
    kind = "Df"

    def __init__(self, name: str):
        super().__init__(name, None)


class R(Element):
    """Linear resistor e = R f (R >= 0); `value` may be an expression of `signals` (MR)."""
    kind = "R"
    rule = "nonnegative"

    def __init__(self, name: str, value=None, signals=()):
        super().__init__(name, _expr(value, name), signals)


class C(Element):
    """Capacitor e = q / C; with stiffness=True the parameter is the stiffness K = 1/C.

    `value` may be an expression of `signals` (a modulated C, MC): e = K(signals) q, as the
    centrifugal stiffening K_0 + Omega^2 K_O of a rotating blade mode. Modulation supplies
    power (the stored energy changes with the signal), like an MTF's; allowed in integral
    causality only."""
    kind = "C"
    rule = "positive"

    def __init__(self, name: str, value=None, stiffness: bool = False, signals=()):
        self.stiffness = stiffness
        super().__init__(name, _expr(value, name), signals)

    @property
    def compliance(self) -> sp.Expr:
        return 1 / self.param if self.stiffness else self.param


class I(Element):  # noqa: E742  (the bond graph name of the element)
    """Inertia f = p / I (mass or rotational inertia, > 0)."""
    kind = "I"
    rule = "positive"

    def __init__(self, name: str, value=None):
        super().__init__(name, _expr(value, name))


class TF(Element):
    """Transformer, power from port 0 to port 1: e0 = m e1, f1 = m f0 (m != 0)."""
    kind = "TF"
    rule = "nonzero"

    def __init__(self, name: str, modulus=None, signals=()):
        super().__init__(name, _expr(modulus, name), signals)


class GY(Element):
    """Gyrator, power from port 0 to port 1: e0 = r f1, e1 = r f0 (r != 0)."""
    kind = "GY"
    rule = "nonzero"

    def __init__(self, name: str, modulus=None, signals=()):
        super().__init__(name, _expr(modulus, name), signals)


def MTF(name: str, modulus, signals) -> TF:
    """Modulated transformer: modulus is an expression of the named signals."""
    return TF(name, modulus, signals)


def MGY(name: str, modulus, signals) -> GY:
    """Modulated gyrator: modulus is an expression of the named signals."""
    return GY(name, modulus, signals)


def MR(name: str, value, signals) -> R:
    """Modulated resistor."""
    return R(name, value, signals)


def MC(name: str, value, signals, stiffness: bool = True) -> C:
    """Modulated capacitor (by default `value` is a stiffness expression of the signals)."""
    return C(name, value, stiffness=stiffness, signals=signals)


class Zero(Element):
    """0-junction: common effort, flows sum to zero."""
    kind = "0"

    def __init__(self, name: str):
        super().__init__(name, None)


class One(Element):
    """1-junction: common flow, efforts sum to zero."""
    kind = "1"

    def __init__(self, name: str):
        super().__init__(name, None)


Junction0 = Zero
Junction1 = One

KINDS = {"Se": Se, "Sf": Sf, "MSe": MSe, "MSf": MSf, "De": De, "Df": Df, "R": R, "C": C,
         "I": I, "TF": TF, "GY": GY, "MTF": MTF, "MGY": MGY, "MR": MR, "MC": MC, "0": Zero, "1": One}


def make(kind: str, name: str, *args, **kwargs) -> Element:
    """Build an element from its kind name ('Se', 'I', '0', 'MTF', ...)."""
    if kind not in KINDS:
        raise InputError("element type", kind, f"one of {', '.join(KINDS)}")
    return KINDS[kind](name, *args, **kwargs)
