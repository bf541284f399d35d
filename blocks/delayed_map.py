"""DelayedMap: the plant y(t) = Q(theta(t - D)), a subsystem TransportDelay + StaticMap.

[outputmap]. For D = 0 it is the static map alone (no delay block). The delay's
initial history is ``theta_history`` (a constant or a function of time): the
input assumed on [-D, 0).
"""
from __future__ import annotations

from .diagram import Diagram
from .static_map import StaticMap
from .transport_delay import TransportDelay
from .base import check_positive


class DelayedMap(Diagram):
    """Input theta, output y = Q(theta(t - D)); Q quadratic or any StaticMap."""

    def __init__(self, D: float = 0.0, y_star=0.0, theta_star=0.0, H_star=-1.0,
                 theta_history=0.0, static_map: StaticMap | None = None, name: str = "plant"):
        super().__init__(name)
        D = check_positive("D", D, strict=False)
        q = static_map if static_map is not None else StaticMap(y_star, theta_star, H_star)
        self.add("map", q)
        if D > 0:
            self.add("delay", TransportDelay(D, shape=q.inputs["theta"], history=theta_history))
            self.connect("delay.y", "map.theta")
            self.expose_input("theta", "delay.u")
        else:
            self.expose_input("theta", "map.theta")
        self.expose_output("y", "map.y")
        self.D = D
