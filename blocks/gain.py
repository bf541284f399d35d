"""Gain: y = k u, elementwise, for a scalar gain k on a port of any shape."""
from __future__ import annotations

from .base import Block, check_finite


def gain_output(t, x, p, u, y):
    k = p[0]
    for i in range(y.shape[0]):
        y[i] = k * u[i]


class Gain(Block):
    """y = k u (direct feedthrough u -> y)."""

    output_fn = staticmethod(gain_output)

    def __init__(self, k: float, shape=()):
        super().__init__()
        self.add_param("k", float(check_finite("k", k)))
        self.add_input("u", shape)
        self.add_output("y", shape)
        self.direct("u", "y")
