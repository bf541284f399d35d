"""A runnable scenario: name, parameter set, diagram builder, defaults and CSV columns (the registry
is systems.studies.scenarios; scenarios of your own, systems.studies.own_scenarios)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from blocks.suggest import unknown_name

from systems.params.declare import declared


@dataclass(frozen=True)
class Scenario:
    name: str
    params: type
    build: Callable
    t_end: float
    dt: float
    columns: tuple
    description: str
    record_every: float = 0.01
    dither: bool = True          # False: no dither in the diagram (averaged systems), dt not tied to omega
    loop: Callable | None = None  # loop(p, plant=...): the scenario's controller on another plant
    optimum: bool = True         # the parameter set's theta_star, H_star are the plant's optimum

    def parameters(self) -> list:
        """The declared parameters (systems.params.declare.Declared) of this scenario."""
        return declared(self.params)

    def parameter_names(self) -> list[str]:
        return [d.name for d in self.parameters()]

    def make_params(self, **overrides):
        """A validated parameter set: the paper's defaults with ``overrides``."""
        names = self.parameter_names()
        unknown = [k for k in overrides if k not in names]
        if unknown:
            raise ValueError(unknown_name("parameter", unknown[0], names,
                                          f" for scenario {self.name!r}"))
        return self.params(**overrides)
