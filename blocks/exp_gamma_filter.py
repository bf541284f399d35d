"""ExpGammaFilter: the exponential Riccati filter of the Newton ES baseline.

    Gamma'(t) = w_r Gamma(t) - w_r Gamma(t) N(t) y(t) Gamma(t)

[eq:Newton_ES_static_maps3V2] (scalar: w_r Gamma - w_r N y Gamma^2) and its n x n
form of docs/theory.md section 6. ``Ny`` is the Hessian estimate N(t) y(t); Gamma
converges exponentially (rate w_r) to the inverse Hessian. Output Gamma = state.
"""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite, check_positive


def exp_gamma_filter_output(t, x, p, Ny, Gamma):
    for i in range(Gamma.shape[0]):
        Gamma[i] = x[i]


def exp_gamma_filter_derivative(t, x, p, Ny, dx):
    w = p[0]
    m = dx.shape[0]
    if m == 1:
        dx[0] = w * x[0] - w * x[0] * Ny[0] * x[0]
        return
    n = int(round(m ** 0.5))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for a in range(n):
                g_ia = x[i * n + a]
                for b in range(n):
                    acc += g_ia * Ny[a * n + b] * x[b * n + j]
            dx[i * n + j] = w * x[i * n + j] - w * acc


class ExpGammaFilter(Block):
    """Gamma' = w_r Gamma - w_r Gamma Ny Gamma; Gamma(0) = Gamma0 (scalar or n x n)."""

    output_fn = staticmethod(exp_gamma_filter_output)
    derivative_fn = staticmethod(exp_gamma_filter_derivative)

    def __init__(self, Gamma0=-1.0, w_r=1.0):
        super().__init__()
        Gamma0 = check_finite("Gamma0", Gamma0)
        shape = np.shape(Gamma0)
        self.add_state("Gamma", Gamma0)
        self.add_param("w_r", check_positive("w_r", w_r))
        self.add_input("Ny", shape)
        self.add_output("Gamma", shape)
