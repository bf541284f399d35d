"""HessianFilter: the H_hat-filter of the paper's Figure 5 (middle), scalar or n x n.

    H_hat'(t) = -K_2T(t) [ H_hat(t - 2T) - N(t) y(t) ]

[eq:Newton_ES_static_maps3_prescribed-pointwise_Hessian] and
[eq:Newton_ES_static_maps3_prescribed-pointwise_Hessian_MULTIVAR]; ``Ny`` is the
Hessian estimate N(t) y(t). With K = K_4T and 4T delays it is also the filter of
the alternative delay-free algorithm. Output H = state (no feedthrough).
"""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def hessian_filter_output(t, x, p, K, H_delayed, Ny, H):
    for i in range(H.shape[0]):
        H[i] = x[i]


def hessian_filter_derivative(t, x, p, K, H_delayed, Ny, dx):
    k = K[0]
    for i in range(dx.shape[0]):
        dx[i] = -k * (H_delayed[i] - Ny[i])


class HessianFilter(Block):
    """H' = -K [H_delayed - Ny]; H(0) = H0 (scalar or n x n)."""

    output_fn = staticmethod(hessian_filter_output)
    derivative_fn = staticmethod(hessian_filter_derivative)

    def __init__(self, H0=-1.0):
        super().__init__()
        H0 = check_finite("H0", H0)
        shape = np.shape(H0)
        self.add_state("H", H0)
        self.add_input("K", ())
        self.add_input("H_delayed", shape)
        self.add_input("Ny", shape)
        self.add_output("H", shape)
