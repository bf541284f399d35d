"""ExpZFilter: the z-filter of the exponential delay-compensated Newton ES (baseline).

    z'(t) = -c z(t) - c K Gamma(t) M(t) y(t) - c K theta_hat(t) + c K theta_hat(t - D)

[eq:Newton_ES_static_maps2V2] (Oliveira, Krstic, Tsubakino 2017, written with the
fundamental theorem of calculus instead of the distributed term of
[eq:Newton_ES_static_maps2]). For n channels c is a vector (c_1..c_n) and K an
n x n matrix (the paper's multivariable tuning c_1 = c_2 = 20, K = diag(1, 1)):

    z_i' = -c_i ( z_i + [ K (Gamma M y + theta_hat - theta_hat(t - D)) ]_i ).

With a delay-free map (D = 0) wire ``theta_D`` to theta_hat itself: the last
two terms cancel, leaving z' = -c z - c K Gamma M y (docs/theory.md section 6).
Output z = state (no direct feedthrough).
"""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def exp_z_filter_output(t, x, p, theta, theta_D, Gamma, My, z):
    for i in range(z.shape[0]):
        z[i] = x[i]


def exp_z_filter_derivative(t, x, p, theta, theta_D, Gamma, My, dx):
    # p = [c_1..c_n, K_11..K_nn] (row-major)
    n = dx.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            newton = 0.0
            for m in range(n):
                newton += Gamma[j * n + m] * My[m]
            acc += p[n + i * n + j] * (newton + theta[j] - theta_D[j])
        dx[i] = -p[i] * (x[i] + acc)


class ExpZFilter(Block):
    """z' = -c (z + K (Gamma My + theta - theta_D)); z(0) = z0 (scalar or n-vector)."""

    output_fn = staticmethod(exp_z_filter_output)
    derivative_fn = staticmethod(exp_z_filter_derivative)

    def __init__(self, z0=0.0, c=1.0, K=1.0):
        super().__init__()
        z0 = check_finite("z0", z0)
        vec = np.shape(z0)
        n = z0.size
        c = np.broadcast_to(check_finite("c", c), (n,)).astype(float)
        K = check_finite("K", K)
        K = np.eye(n) * float(K) if K.ndim == 0 else np.atleast_2d(K)
        if K.shape != (n, n):
            raise ValueError(f"K has shape {K.shape}, expected ({n}, {n}) for z0 of length {n}")
        self.add_state("z", z0)
        self.add_param("c", c)
        self.add_param("K", K)
        self.add_input("theta", vec)
        self.add_input("theta_D", vec)
        self.add_input("Gamma", (n, n) if vec else ())
        self.add_input("My", vec)
        self.add_output("z", vec)
