"""Constant: y = value (scalar, vector or matrix)."""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def constant_output(t, x, p, y):
    for i in range(y.shape[0]):
        y[i] = p[i]


class Constant(Block):
    """y = value."""

    output_fn = staticmethod(constant_output)

    def __init__(self, value):
        super().__init__()
        value = check_finite("value", value)
        self.add_param("value", value)
        self.add_output("y", np.shape(value))
