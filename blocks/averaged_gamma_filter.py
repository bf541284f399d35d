"""AveragedGammaFilter: the Riccati-like filter of the KHV averaged error dynamics.

    Gamma_av'(t) = K_2T(t) H_av(t - 2T) (Gamma_av(t) + 1/H*)^2

[eq:Newton_ES_static_maps3_prescribed-pointwise_Riccati_error_averaged] (errors
Gamma_av = Gamma - 1/H*, H_av = H_hat - H*). For n x n it is the average of
[eq:Newton_ES_static_maps3_prescribed-pointwise_Riccati_MULTIVAR]:
Gamma_av' = K_2T (Gamma_av + H*^{-1}) H_av(t - 2T) (Gamma_av + H*^{-1}).
Output Gamma = state.
"""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def averaged_gamma_filter_output(t, x, p, K, H_delayed, Gamma):
    for i in range(Gamma.shape[0]):
        Gamma[i] = x[i]


def averaged_gamma_filter_derivative(t, x, p, K, H_delayed, dx):
    # p = inv(H*) row-major
    k = K[0]
    m = dx.shape[0]
    if m == 1:
        g = x[0] + p[0]
        dx[0] = k * H_delayed[0] * g * g
        return
    n = int(round(m ** 0.5))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for a in range(n):
                g_ia = x[i * n + a] + p[i * n + a]
                for b in range(n):
                    acc += g_ia * H_delayed[a * n + b] * (x[b * n + j] + p[b * n + j])
            dx[i * n + j] = k * acc


class AveragedGammaFilter(Block):
    """Gamma_av' = K (Gamma_av + inv(H*)) H_delayed (Gamma_av + inv(H*)); Gamma_av(0) = Gamma0."""

    output_fn = staticmethod(averaged_gamma_filter_output)
    derivative_fn = staticmethod(averaged_gamma_filter_derivative)

    def __init__(self, Gamma0=0.0, H_star=-1.0):
        super().__init__()
        Gamma0 = check_finite("Gamma0", Gamma0)
        shape = np.shape(Gamma0)
        n = int(round(Gamma0.size ** 0.5))
        H = np.atleast_2d(check_finite("H_star", H_star))
        if H.shape != (n, n):
            raise ValueError(f"H_star has shape {H.shape}, expected ({n}, {n})")
        self.add_state("Gamma", Gamma0)
        self.add_param("H_star_inv", np.linalg.inv(H))
        self.add_input("K", ())
        self.add_input("H_delayed", shape)
        self.add_output("Gamma", shape)
