"""A plant of your own: a map with its maximum at `opt`, behind an output delay D and a lag.

    y(t) = lag[Q(theta(t - D))],  Q(theta) = top - c2 e^2 - c4 e^4,  e = theta - opt

Two blocks (their maths in the C subset: plain arithmetic on the views x, p, inputs, outputs),
a parameter class declared with systems.params.declare.param, and the diagram builder.
"""
from dataclasses import dataclass

from blocks import Diagram, TransportDelay
from blocks.base import Block
from systems.params.declare import param
from systems.params.validate import finite, positive


def bowl_output(t, x, p, theta, y):
    e = theta[0] - p[1]
    y[0] = p[0] - p[2] * e * e - p[3] * e * e * e * e


class Bowl(Block):
    """y = top - c2 (theta - opt)^2 - c4 (theta - opt)^4."""

    output_fn = staticmethod(bowl_output)

    def __init__(self, top, opt, c2, c4):
        super().__init__()
        for name, value in (("top", top), ("opt", opt), ("c2", c2), ("c4", c4)):
            self.add_param(name, value)
        self.add_input("theta", ())
        self.add_output("y", ())
        self.direct("theta", "y")


def lag_output(t, x, p, u, y):
    y[0] = x[0]


def lag_derivative(t, x, p, u, dx):
    dx[0] = (u[0] - x[0]) / p[0]


class Lag(Block):
    """y' = (u - y) / tau, y(0) = y0."""

    output_fn = staticmethod(lag_output)
    derivative_fn = staticmethod(lag_derivative)

    def __init__(self, tau, y0):
        super().__init__()
        self.add_param("tau", tau)
        self.add_state("x", y0)
        self.add_input("u", ())
        self.add_output("y", ())


@dataclass
class BowlPlant:
    D: float = param(5.0, unit="s", bounds="> 0", doc="output delay D")
    top: float = param(5.0, doc="the map's maximum")
    opt: float = param(2.0, doc="where the map is largest")
    c2: float = param(0.4, bounds=">= 0", doc="quadratic coefficient")
    c4: float = param(0.001, bounds=">= 0", doc="quartic coefficient")
    tau: float = param(1e-4, unit="s", bounds="> 0", doc="time constant of the lag (a sensor's)")
    theta_history: float = param(-5.0, doc="theta on [-D, 0) (the controller's theta0)")
    y0: float = param(-17.001, doc="the lag's output at t = 0 (Q(theta_history): at rest)")

    def __post_init__(self):
        for name in ("top", "opt", "c2", "c4", "theta_history", "y0"):
            setattr(self, name, finite(name, getattr(self, name)))
        self.D, self.tau = positive("D", self.D), positive("tau", self.tau)
        if self.c2 < 0 or self.c4 < 0:
            raise ValueError(f"c2 = {self.c2!r} and c4 = {self.c4!r} must be >= 0 (a maximum at opt)")


def bowl_plant(p: BowlPlant) -> Diagram:
    """The bowl map behind an output delay and a lag (input theta, output y)."""
    d = Diagram("bowl")
    d.add("delay", TransportDelay(p.D, history=p.theta_history))
    d.add("map", Bowl(p.top, p.opt, p.c2, p.c4))
    d.add("lag", Lag(p.tau, p.y0))
    d.connect("delay.y", "map.theta")
    d.connect("map.y", "lag.u")
    d.expose_input("theta", "delay.u", unit="1", description="the actuation theta(t)")
    d.expose_output("y", "lag.y", unit="1", description="the lagged map output")
    return d


def default_bowl_plant() -> Diagram:
    """bowl_plant with the class's defaults: FUNC() for ptes simulate SCENARIO --plant FILE.py:FUNC."""
    return bowl_plant(BowlPlant())
