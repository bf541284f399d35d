"""A plant with dynamics and its own variable names: the paper's map behind a first-order lag.

    P(t) = lag[Q(lambda_cmd(t))],  Q = y* + H*/2 (theta - theta*)^2,  lag = 1/(tau s + 1)

input ``lambda_cmd``, output ``P``, the lag's time constant a declared parameter.
"""
from dataclasses import dataclass

from blocks import Diagram
from systems.params.declare import param
from systems.params.validate import positive
from systems.plants.dynamics import hammerstein, lag


@dataclass
class LagParams:
    tau: float = param(0.5, unit="s", bounds="> 0", doc="time constant of the lag")

    def __post_init__(self):
        self.tau = positive("tau", self.tau)


def lag_plant(p):
    """lambda_cmd -> Q -> 1/(tau s + 1) -> P (the lag starts at rest at Q(-1))."""
    d = Diagram("lag_plant")
    d.add("plant", hammerstein(lag(p.tau), 0.0, 5.0, 2.0, -0.8, theta_history=-1.0))
    d.expose_input("lambda_cmd", "plant.theta", unit="1", description="the actuation")
    d.expose_output("P", "plant.y", unit="1", description="the lagged map output")
    return d
