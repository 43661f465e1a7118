"""The `BondGraph` container: elements, bonds with power direction, exposed ports, sub-models.

A graph is built like BondGraphTools: `bg.add(element)`, `bg.connect(a, b)` (power from a to
b), `bg.expose(element, "name")`. A graph added to another graph (`bg.add(sub, "blade1")`)
is a component of a word bond graph; its exposed ports are joined with
`bg.connect(x, comp.port("root"))`. Before analysis everything is flattened into one global
graph (`flatten()`): element, input, output and state names of a component get the prefix
"<component>." while parameter symbols stay shared (three identical blades share I1, C1...).

An exposed *source* is replaced by the outer bond when its port is connected (the source
stands for the environment while the sub-model runs alone, as in BondGraphTools' SS); an
exposed *junction* gets one more bond. Output expressions use the placeholders
`bg.effort(x)`, `bg.flow(x)` and `bg.state(x)` (momentum p of an I, displacement q of a C).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from windtwin.bondgraph import elements as el
from windtwin.errors import InputError


class Component:
    """A sub-model placed in a larger graph under a name."""

    def __init__(self, graph: "BondGraph", name: str, prefix: bool = True, shared=()):
        self.graph = graph
        self.name = el._check_name(name, "component")
        self.prefix = prefix
        self.shared = frozenset(shared)

    def port(self, name: str) -> "ExternalRef":
        if name not in self.graph.exposed:
            raise InputError(f"{self.name}.port", name,
                             f"one of the exposed ports {sorted(self.graph.exposed)}")
        return ExternalRef(self, name)

    def __repr__(self):
        return f"Component({self.name!r}, {self.graph.name!r})"


@dataclass
class ExternalRef:
    component: Component
    port_name: str


@dataclass
class FlatGraph:
    """The global graph: elements by full name, bonds as ((tail, port), (head, port))."""

    name: str
    elements: dict
    bonds: list
    outputs: dict
    order: list = field(default_factory=list)

    def bonds_of(self, name: str) -> list:
        """Indices of the bonds at an element, in bond order."""
        return [k for k, (t, h) in enumerate(self.bonds) if t[0] == name or h[0] == name]

    def side(self, name: str, k: int) -> str:
        t, h = self.bonds[k]
        return "head" if h[0] == name else "tail"

    def other(self, name: str, k: int) -> str:
        t, h = self.bonds[k]
        return t[0] if h[0] == name else h[0]


class BondGraph:
    """A bond graph under construction (see module docstring)."""

    def __init__(self, name: str = "model"):
        self.name = el._check_name(name, "bond graph")
        self.elements: dict = {}
        self.components: dict = {}
        self.bonds: list = []
        self.exposed: dict = {}
        self.outputs: dict = {}
        self._junction_ports: dict = {}
        self._used: set = set()
        self._cache = None

    # building -------------------------------------------------------------------------
    def add(self, item, name: str | None = None, prefix: bool = True, shared=()):
        """Add an element (returned) or a sub-graph as a component named `name`.

        With prefix=False the component's element, input, output and state names are kept
        as they are (they must not clash with the rest of the graph). `shared` names
        modulating signals of the component that keep their name (signals common to several
        components, like the rotor speed of three blades)."""
        self._cache = None
        if isinstance(item, BondGraph):
            comp = Component(item, name or item.name, prefix, shared)
            if comp.name in self.components or comp.name in self.elements:
                raise InputError("component name", comp.name, "a name not used yet in this graph")
            self.components[comp.name] = comp
            return comp
        if not isinstance(item, el.Element):
            raise InputError("element type", type(item).__name__,
                             "a windtwin.bondgraph element (Se, Sf, MSe, MSf, R, C, I, TF, GY, "
                             "MTF, MGY, 0, 1, De, Df) or a BondGraph")
        if item.name in self.elements or item.name in self.components:
            raise InputError("element name", item.name, "a name not used yet in this graph")
        self.elements[item.name] = item
        return item

    def add_all(self, *items):
        return [self.add(x) for x in items]

    def _resolve_end(self, x, as_tail: bool):
        if isinstance(x, ExternalRef):
            if x.component.name not in self.components:
                raise InputError("component", x.component.name, f"a component of graph {self.name!r}")
            key = ("ext", x.component.name, x.port_name)
            if key in self._used:
                raise InputError(f"{x.component.name}.port", x.port_name, "a port with one bond only")
            self._used.add(key)
            return x
        if isinstance(x, Component):
            raise InputError(f"{x.name}", "component", "a port of the component: comp.port(name)")
        if isinstance(x, el.Element):
            port = None
        elif isinstance(x, el.Port):
            x, port = x.element, x.index
        else:
            raise InputError("bond end", x, "an element, a port or component.port(name)")
        if self.elements.get(x.name) is not x:
            raise InputError("bond end", x.name, f"an element added to graph {self.name!r}")
        n = x.n_ports
        if n is None:
            k = self._junction_ports.get(x.name, 0)
            self._junction_ports[x.name] = k + 1
            return el.Port(x, k)
        if port is None:
            port = 0 if n == 1 else (1 if as_tail else 0)
        key = (x.name, port)
        if key in self._used:
            hint = "" if n == 1 else " (give the other port explicitly: element.port(i))"
            raise InputError(f"{x.name}.port", port, f"a free port: it already has a bond{hint}")
        self._used.add(key)
        return el.Port(x, port)

    def connect(self, a, b):
        """Join a to b with a bond; power is positive from a to b (half-arrow at b)."""
        self._cache = None
        tail = self._resolve_end(a, True)
        head = self._resolve_end(b, False)
        self.bonds.append((tail, head))
        return len(self.bonds) - 1

    def chain(self, *items):
        """connect(items[0], items[1]), connect(items[1], items[2]), ..."""
        for a, b in zip(items, items[1:]):
            self.connect(a, b)

    def expose(self, target, name: str):
        """Make `target` (a source or a junction of this graph) the external port `name`."""
        el._check_name(name, "port")
        if isinstance(target, el.Port):
            target = target.element
        if not isinstance(target, el.Element) or self.elements.get(target.name) is not target:
            raise InputError("expose target", target, f"an element of graph {self.name!r}")
        if target.kind not in el.SOURCES and target.kind not in el.JUNCTIONS:
            raise InputError(f"expose {target.name}", target.kind,
                             "a source (Se, Sf, MSe, MSf) or a junction (0, 1)")
        if name in self.exposed:
            raise InputError("port name", name, "a port name not exposed yet")
        self.exposed[name] = target.name

    # placeholders for output expressions ---------------------------------------------------
    @staticmethod
    def _ph(x, what: str) -> sp.Symbol:
        name = x.name if isinstance(x, el.Element) else str(x)
        return sp.Symbol(f"@{name}:{what}")

    def effort(self, x) -> sp.Symbol:
        """Effort of a one-port element's bond or of a 0-junction."""
        return self._ph(x, "e")

    def flow(self, x) -> sp.Symbol:
        """Flow of a one-port element's bond or of a 1-junction."""
        return self._ph(x, "f")

    def state(self, x) -> sp.Symbol:
        """Energy variable of a storage element: p of an I, q of a C."""
        return self._ph(x, "x")

    def output(self, name: str, expr):
        """A named output y = expr (of placeholders, parameters and inputs)."""
        el._check_name(name, "output")
        if name in self.outputs:
            raise InputError("output name", name, "an output name not used yet")
        self._cache = None
        self.outputs[name] = sp.sympify(expr)

    # flattening ------------------------------------------------------------------------
    def flatten(self) -> FlatGraph:
        """The global graph with component names prefixed and exposed sources replaced."""
        elements, bonds, outputs, exposed = {}, [], {}, {}
        _flatten_into(self, "", elements, bonds, outputs, exposed)
        flat = FlatGraph(self.name, elements, [(t, h) for t, h in bonds], outputs, list(elements))
        _validate(flat)
        return flat

    # analysis (delegated) ---------------------------------------------------------------
    def _analysis(self):
        if self._cache is None:
            from windtwin.bondgraph.causality import assign_causality
            flat = self.flatten()
            self._cache = (flat, assign_causality(flat))
        return self._cache

    def causality(self) -> dict:
        """Element name -> 'fixed' | 'integral' | 'derivative' | 'resistive-impedance' |
        'resistive-admittance' | 'junction' | 'effort-in-port0' ... (see causality.py)."""
        return dict(self._analysis()[1].element)

    def strokes(self) -> list:
        """Per bond (1-based number, tail, head, end holding the causal stroke: 'head'|'tail')."""
        flat, cz = self._analysis()
        return [(k + 1, t[0], h[0], cz.stroke[k]) for k, (t, h) in enumerate(flat.bonds)]

    def causality_report(self):
        return self._analysis()[1]

    def equations(self, cancel: bool = True, values: dict | None = None):
        """Symbolic state equations dx/dt = f(x, u), y = g(x, u) (`StateEquations`).

        cancel=False leaves the output expressions as substituted (no sympy `cancel` into one
        fraction): much faster for large graphs evaluated numerically (lambdify, linearize).
        values (parameter name -> number) puts the numbers into the elements and outputs
        before the derivation: equations with numeric coefficients (parameters named in
        `values` disappear; the rest, and the inputs, stay symbols), far cheaper for large
        graphs than substituting afterwards. The values are not checked against the elements'
        sign rules (use StateSpace.numeric or lambdify for that)."""
        from windtwin.bondgraph.equations import derive
        flat, cz = self._analysis()
        if values is not None:
            flat = _with_values(flat, values)
        return derive(flat, cz, cancel=cancel)

    def state_space(self):
        """`windtwin.linear.StateSpace` of a linear graph."""
        return self.equations().state_space()

    def structural(self):
        """Theorems 1 and 2 of the seed paper (causal paths), see analysis.py."""
        from windtwin.bondgraph.analysis import structural_analysis
        flat, cz = self._analysis()
        return structural_analysis(flat, cz, self.equations())

    def to_dot(self, **kwargs) -> str:
        from windtwin.bondgraph.dot import graph_dot
        return graph_dot(self, **kwargs)


def _with_values(flat: FlatGraph, values: dict) -> FlatGraph:
    """A copy of the flat graph with parameter values substituted (elements and outputs)."""
    subs = {sp.Symbol(name): sp.Float(float(value)) for name, value in values.items()}
    elements = {}
    for name, e in flat.elements.items():
        new = e.copy(name)
        if e.param is not None and e.kind not in ("Se", "Sf"):
            new.param = e.param.xreplace(subs)
        elements[name] = new
    outputs = {name: expr.xreplace(subs) for name, expr in flat.outputs.items()}
    return FlatGraph(flat.name, elements, list(flat.bonds), outputs, list(flat.order))


def _rename(expr, prefix: str, signal_names) -> sp.Expr:
    """Prefix the output placeholders and the named signals of an expression."""
    if not prefix or expr is None:
        return expr
    sub = {}
    for s in expr.free_symbols:
        if s.name.startswith("@"):
            sub[s] = sp.Symbol("@" + prefix + s.name[1:])
        elif s.name in signal_names:
            sub[s] = sp.Symbol(prefix + s.name)
    return expr.xreplace(sub)


def _flatten_into(g: BondGraph, prefix: str, elements, bonds, outputs, exposed, shared=frozenset()):
    signals = set()
    for e in g.elements.values():
        signals.update(e.signals)
        if e.kind in ("Se", "Sf"):
            signals.add(e.name)
    signals -= shared
    for e in g.elements.values():
        full = prefix + e.name
        if full in elements:
            raise InputError("element name", full, "a unique name in the global graph")
        new = e.copy(full)
        new.param = _rename(e.param, prefix, signals)
        new.signals = tuple(s if s in shared else prefix + s for s in e.signals)
        elements[full] = new
    sub_exposed = {}
    for c in g.components.values():
        inner_exp = {}
        _flatten_into(c.graph, prefix + c.name + "." if c.prefix else prefix, elements, bonds, outputs,
                      inner_exp, shared | c.shared)
        sub_exposed[c.name] = inner_exp

    def end(x):
        if isinstance(x, ExternalRef):
            target = sub_exposed[x.component.name][x.port_name]
            tel = elements[target]
            if tel.kind in el.JUNCTIONS:
                return [target, None]
            # replace the exposed source by this bond: find the source's own bond
            for k, (t, h) in enumerate(bonds):
                if t[0] == target or h[0] == target:
                    partner = h if t[0] == target else t
                    bonds.pop(k)
                    del elements[target]
                    return list(partner)
            raise InputError(f"{x.component.name}.port", x.port_name, "an exposed source with a bond")
        return [prefix + x.element.name, x.index]

    for tail, head in g.bonds:
        bonds.append((end(tail), end(head)))
    for name, target in g.exposed.items():
        exposed[name] = prefix + target
    for name, expr in g.outputs.items():
        if prefix + name in outputs:
            raise InputError("output name", prefix + name, "a unique output name in the global graph")
        outputs[prefix + name] = _rename(expr, prefix, signals)
    for e in g.elements.values():
        if e.kind in el.DETECTORS:
            outputs[prefix + e.name] = sp.Symbol(f"@{prefix}{e.name}:{'e' if e.kind == 'De' else 'f'}")


def _validate(flat: FlatGraph):
    count = {n: [] for n in flat.elements}
    for k, (t, h) in enumerate(flat.bonds):
        for end in (t, h):
            if end[0] not in flat.elements:
                raise InputError("bond", k + 1, f"an end on an existing element, not {end[0]!r}")
            count[end[0]].append(end[1])
        if t[0] == h[0]:
            raise InputError("bond", k + 1, f"two different elements, not {t[0]!r} to itself")
    for name, e in flat.elements.items():
        n = e.n_ports
        got = count[name]
        if n is None:
            if len(got) < 2:
                raise InputError(f"junction {name!r}", len(got), "at least 2 bonds (dangling port)")
        elif n == 1 and len(got) != 1:
            raise InputError(f"element {name!r}", f"{len(got)} bonds",
                             "exactly 1 bond (dangling port)" if not got else "exactly 1 bond")
        elif n == 2 and sorted(got) != [0, 1]:
            raise InputError(f"element {name!r}", f"bonds on ports {sorted(got)}",
                             "one bond on port 0 and one on port 1 (dangling port)")
    if not flat.bonds:
        raise InputError(f"bond graph {flat.name!r}", "no bonds", "at least one bond")
