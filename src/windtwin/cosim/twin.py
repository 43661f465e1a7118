"""A twin: the units of a plan, the wiring table that couples them and the codec it implies.

`build_twin(config)` plans the run (`windtwin.cosim.plan.make_plan`) and builds every unit:
the offline master, the monolithic reference, the steady-state tools and the single-process
bring-up use it. A node process builds a Twin with only its own unit
(`Plan.twin(nodes=[role])`). Either way the units come from the same specs, so all of them
start from the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from windtwin.cosim.codec import TopicCodec
from windtwin.cosim.plan import Plan, build_plant, make_plan, trim_plant  # noqa: F401 (re-exported)
from windtwin.cosim.wiring import Wiring


@dataclass
class Twin:
    """The built units of a plan (all of them, or one node's), with their wiring and codec."""

    plan: Plan
    wiring: Wiring
    units: Mapping[str, object]
    codec: TopicCodec = field(init=False)

    def __post_init__(self):
        self.wiring.check_units(self.units, self.plan.dims)
        self.codec = TopicCodec(self.wiring, self.plan.dims, self.plan.namespace, self.units)

    @property
    def config(self) -> dict:
        return self.plan.config

    @property
    def step_ns(self) -> int:
        return self.plan.step_ns

    @property
    def n_steps(self) -> int:
        return self.plan.n_steps

    @property
    def namespace(self) -> str:
        return self.plan.namespace

    @property
    def plant(self):
        return self.plan.plant

    @property
    def trim(self):
        return self.plan.trim


def build_twin(config: dict | None = None) -> Twin:
    """Every unit of one turbine's twin (config merged over the defaults)."""
    return make_plan(config).twin()
