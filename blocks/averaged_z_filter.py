"""AveragedZFilter: the z-equation of the KHV averaged error dynamics.

    z_av'(t) = -2 K_T(t) z_av(t - T)
               - L_T(t) [ theta_av(t - T) + Gamma_av(t) H* theta_av(t - D) ]

[eq:Newton_ES_static_maps2_prescribed-pointwise_error_averaged], with the tilde
(error) variables theta_av = theta_hat - theta*, Gamma_av = Gamma - 1/H*. For n
channels Gamma_av and H* are n x n and the bracket reads
theta_av(t - T) + Gamma_av H* theta_av(t - D). Output z = state.
"""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def averaged_z_filter_output(t, x, p, K, L, z_T, theta_T, theta_D, Gamma, z):
    for i in range(z.shape[0]):
        z[i] = x[i]


def averaged_z_filter_derivative(t, x, p, K, L, z_T, theta_T, theta_D, Gamma, dx):
    # p = H*_11..H*_nn
    n = dx.shape[0]
    k = K[0]
    lt = L[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            h_theta = 0.0
            for m in range(n):
                h_theta += p[j * n + m] * theta_D[m]
            acc += Gamma[i * n + j] * h_theta
        dx[i] = -2.0 * k * z_T[i] - lt * (theta_T[i] + acc)


class AveragedZFilter(Block):
    """z' = -2 K z_T - L [theta_T + Gamma H* theta_D]; z(0) = z0."""

    output_fn = staticmethod(averaged_z_filter_output)
    derivative_fn = staticmethod(averaged_z_filter_derivative)

    def __init__(self, z0=0.0, H_star=-1.0):
        super().__init__()
        z0 = check_finite("z0", z0)
        vec = np.shape(z0)
        n = z0.size
        H = np.atleast_2d(check_finite("H_star", H_star))
        if H.shape != (n, n):
            raise ValueError(f"H_star has shape {H.shape}, expected ({n}, {n}) for z0 of length {n}")
        self.add_state("z", z0)
        self.add_param("H_star", H)
        self.add_input("K", ())
        self.add_input("L", ())
        self.add_input("z_T", vec)
        self.add_input("theta_T", vec)
        self.add_input("theta_D", vec)
        self.add_input("Gamma", (n, n) if vec else ())
        self.add_output("z", vec)
