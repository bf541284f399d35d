"""AveragedExpGammaFilter: the Riccati equation of the baseline's averaged error dynamics.

    Gamma_av'(t) = -w_r Gamma_av(t) - w_r H* Gamma_av(t)^2

[eq:Newton_ES_static_averaged3] (error Gamma_av = Gamma - 1/H*): exponential
convergence with rate w_r near Gamma_av = 0. Scalar. Output Gamma = state.
"""
from __future__ import annotations

from .base import Block, check_finite, check_positive


def averaged_exp_gamma_filter_output(t, x, p, Gamma):
    Gamma[0] = x[0]


def averaged_exp_gamma_filter_derivative(t, x, p, dx):
    # p = [w_r, H*]
    dx[0] = -p[0] * x[0] - p[0] * p[1] * x[0] * x[0]


class AveragedExpGammaFilter(Block):
    """Gamma_av' = -w_r Gamma_av - w_r H* Gamma_av^2; Gamma_av(0) = Gamma0."""

    output_fn = staticmethod(averaged_exp_gamma_filter_output)
    derivative_fn = staticmethod(averaged_exp_gamma_filter_derivative)

    def __init__(self, Gamma0=0.0, w_r=1.0, H_star=-1.0):
        super().__init__()
        self.add_state("Gamma", float(check_finite("Gamma0", Gamma0)))
        self.add_param("w_r", check_positive("w_r", w_r))
        self.add_param("H_star", float(check_finite("H_star", H_star)))
        self.add_output("Gamma", ())
