"""VectorNorm: y = |(u1, ..., uk)|, the Euclidean norm of k scalar signals.

Figure 6 plots |(theta_av, z_av)| of the averaged error dynamics
[eq:Newton_ES_static_maps1_prescribed-pointwise_error_averaged]-
[eq:Newton_ES_static_maps2_prescribed-pointwise_error_averaged] on a log scale.
"""
from __future__ import annotations

import math

from .base import Block


def vector_norm_output_2(t, x, p, u1, u2, y):
    y[0] = math.sqrt(u1[0] * u1[0] + u2[0] * u2[0])


def vector_norm_output_3(t, x, p, u1, u2, u3, y):
    y[0] = math.sqrt(u1[0] * u1[0] + u2[0] * u2[0] + u3[0] * u3[0])


_BY_ARITY = {2: vector_norm_output_2, 3: vector_norm_output_3}


class VectorNorm(Block):
    """y = sqrt(u1^2 + ... + uk^2) for k = 2 or 3 scalar inputs (feedthrough)."""

    def __init__(self, k: int = 2):
        super().__init__()
        if k not in _BY_ARITY:
            raise ValueError(f"k = {k!r} must be one of {sorted(_BY_ARITY)}")
        self.output_fn = _BY_ARITY[k]
        for i in range(k):
            self.add_input(f"u{i + 1}", ())
            self.direct(f"u{i + 1}", "y")
        self.add_output("y", ())
