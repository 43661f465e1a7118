"""Bond graph engine: build a graph, assign causality (SCAP), derive state equations.

    from windtwin.bondgraph import BondGraph, Se, I, C, R, One
    bg = BondGraph("rlc")
    u, j, r, l, c = bg.add_all(Se("u"), One("j"), R("R1"), I("L"), C("C1"))
    for x in (r, l, c): ...
    bg.connect(u, j); bg.connect(j, r); bg.connect(j, l); bg.connect(j, c)
    bg.causality(); bg.equations(); bg.state_space().numeric({...})

See docs/bondgraph.md for conventions and the SCAP details.
"""

from windtwin.bondgraph.elements import (GY, MC, MGY, MR, MSe, MSf, MTF, TF, C, De, Df, Element, I, Junction0,
                                         Junction1, One, Port, R, Se, Sf, Zero, make)
from windtwin.bondgraph.graph import BondGraph, Component, FlatGraph

__all__ = ["BondGraph", "Component", "FlatGraph", "Element", "Port", "Se", "Sf", "MSe", "MSf", "De", "Df",
           "R", "MR", "C", "MC", "I", "TF", "GY", "MTF", "MGY", "Zero", "One", "Junction0", "Junction1", "make"]
