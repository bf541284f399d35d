"""GammaFilter: the Riccati-like Gamma-filter of the paper's Figure 5 (bottom).

    Gamma'(t) = K_2T(t) Gamma(t) [ H_hat(t - 2T) - N(t) y(t) ] Gamma(t)

[eq:Newton_ES_static_maps3_prescribed-pointwise_Riccati] (scalar: K Gamma^2 [...])
and [eq:Newton_ES_static_maps3_prescribed-pointwise_Riccati_MULTIVAR] (n x n),
obtained from Gamma = H_hat^{-1} through Gamma' = -Gamma H_hat' Gamma. It
estimates the inverse Hessian 1/H* in prescribed time. Output Gamma = state.
"""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def gamma_filter_output(t, x, p, K, H_delayed, Ny, Gamma):
    for i in range(Gamma.shape[0]):
        Gamma[i] = x[i]


def gamma_filter_derivative(t, x, p, K, H_delayed, Ny, dx):
    k = K[0]
    m = dx.shape[0]
    if m == 1:
        dx[0] = k * x[0] * x[0] * (H_delayed[0] - Ny[0])
        return
    n = int(round(m ** 0.5))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for a in range(n):
                g_ia = x[i * n + a]
                for b in range(n):
                    acc += g_ia * (H_delayed[a * n + b] - Ny[a * n + b]) * x[b * n + j]
            dx[i * n + j] = k * acc


class GammaFilter(Block):
    """Gamma' = K Gamma [H_delayed - Ny] Gamma; Gamma(0) = Gamma0 (scalar or n x n)."""

    output_fn = staticmethod(gamma_filter_output)
    derivative_fn = staticmethod(gamma_filter_derivative)

    def __init__(self, Gamma0=-1.0):
        super().__init__()
        Gamma0 = check_finite("Gamma0", Gamma0)
        shape = np.shape(Gamma0)
        self.add_state("Gamma", Gamma0)
        self.add_input("K", ())
        self.add_input("H_delayed", shape)
        self.add_input("Ny", shape)
        self.add_output("Gamma", shape)
