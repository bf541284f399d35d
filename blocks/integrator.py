"""Integrator: x' = u, y = x (no direct feedthrough)."""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def integrator_output(t, x, p, u, y):
    for i in range(y.shape[0]):
        y[i] = x[i]


def integrator_derivative(t, x, p, u, dx):
    for i in range(dx.shape[0]):
        dx[i] = u[i]


class Integrator(Block):
    """x' = u, y = x, x(0) = initial. The single integrator of [eq:single_integrator_in_coreIDEA]."""

    output_fn = staticmethod(integrator_output)
    derivative_fn = staticmethod(integrator_derivative)

    def __init__(self, initial=0.0):
        super().__init__()
        initial = check_finite("initial", initial)
        self.add_state("x", initial)
        self.add_input("u", np.shape(initial))
        self.add_output("y", np.shape(initial))
