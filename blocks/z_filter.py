"""ZFilter: the z-filter of the paper's Figure 5 (top), scalar or n-vector.

    z'(t) = -2 K_T(t) z(t - T) + L_T(t) [ theta_D - theta_T - Gamma(t) M(t) y(t) ]

[eq:Newton_ES_static_maps2_prescribed-pointwise] with theta_D = theta_hat(t - D),
and [eq:Newton_ES_static_maps2_prescribed-pointwise_MULTIVAR] with theta_D =
theta_hat(t) (delay-free map); theta_T = theta_hat(t - T). ``My`` is the
gradient estimate M(t) y(t); Gamma is the inverse-Hessian estimate (n x n).
Output z = state (no direct feedthrough).
"""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def z_filter_output(t, x, p, K, L, z_T, theta_D, theta_T, Gamma, My, z):
    for i in range(z.shape[0]):
        z[i] = x[i]


def z_filter_derivative(t, x, p, K, L, z_T, theta_D, theta_T, Gamma, My, dx):
    n = dx.shape[0]
    k = K[0]
    lt = L[0]
    for i in range(n):
        newton = 0.0
        for j in range(n):
            newton += Gamma[i * n + j] * My[j]
        dx[i] = -2.0 * k * z_T[i] + lt * (theta_D[i] - theta_T[i] - newton)


class ZFilter(Block):
    """z' = -2 K z_T + L [theta_D - theta_T - Gamma My]; z(0) = z0."""

    output_fn = staticmethod(z_filter_output)
    derivative_fn = staticmethod(z_filter_derivative)

    def __init__(self, z0=0.0):
        super().__init__()
        z0 = check_finite("z0", z0)
        vec = np.shape(z0)
        n = z0.size
        self.add_state("z", z0)
        self.add_input("K", ())
        self.add_input("L", ())
        self.add_input("z_T", vec)
        self.add_input("theta_D", vec)
        self.add_input("theta_T", vec)
        self.add_input("Gamma", (n, n) if vec else ())
        self.add_input("My", vec)
        self.add_output("z", vec)
