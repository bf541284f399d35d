"""AveragedExpZFilter: the z-equation of the exponential baseline's averaged error dynamics.

    z_av'(t) = -c z_av(t) - c K theta_av(t) - c K Gamma_av(t) H* theta_av(t - D)

[eq:Newton_ES_static_averaged2] (errors theta_av = theta_hat - theta*,
Gamma_av = Gamma - 1/H*); with [eq:Newton_ES_static_averaged1] theta_av' = z_av
and [eq:Newton_ES_static_averaged3] for Gamma_av. Scalar. Output z = state.
"""
from __future__ import annotations

from .base import Block, check_finite


def averaged_exp_z_filter_output(t, x, p, theta, theta_D, Gamma, z):
    z[0] = x[0]


def averaged_exp_z_filter_derivative(t, x, p, theta, theta_D, Gamma, dx):
    # p = [c, K, H*]
    c, k, h = p[0], p[1], p[2]
    dx[0] = -c * x[0] - c * k * theta[0] - c * k * Gamma[0] * h * theta_D[0]


class AveragedExpZFilter(Block):
    """z' = -c z - c K theta - c K Gamma H* theta_D; z(0) = z0."""

    output_fn = staticmethod(averaged_exp_z_filter_output)
    derivative_fn = staticmethod(averaged_exp_z_filter_derivative)

    def __init__(self, z0=0.0, c=1.0, K=1.0, H_star=-1.0):
        super().__init__()
        self.add_state("z", float(check_finite("z0", z0)))
        self.add_param("c", float(check_finite("c", c)))
        self.add_param("K", float(check_finite("K", K)))
        self.add_param("H_star", float(check_finite("H_star", H_star)))
        self.add_input("theta", ())
        self.add_input("theta_D", ())
        self.add_input("Gamma", ())
        self.add_output("z", ())
