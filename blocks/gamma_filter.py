"""GammaFilter: the Riccati-like Gamma-filter of the paper's Figure 5 (bottom).

    Gamma'(t) = K_2T(t) Gamma(t) [ H_hat(t - 2T) - N(t) y(t) ] Gamma(t)

[eq:Newton_ES_static_maps3_prescribed-pointwise_Riccati] (scalar: K Gamma^2 [...])
and [eq:Newton_ES_static_maps3_prescribed-pointwise_Riccati_MULTIVAR] (n x n),
obtained from Gamma = H_hat^{-1} through Gamma' = -Gamma H_hat' Gamma. It
estimates the inverse Hessian 1/H* in prescribed time. Output Gamma = state.

Numerical guard (not part of the paper's algorithm; inactive on its examples).
The Riccati equation has finite escape: when the Hessian estimate passes near
zero (a poor start, for example |Gamma0| large, or a disturbed map whose N y
drives H_hat through zero) Gamma = 1/H_hat goes through a pole, which a
fixed-step integrator cannot follow (it overflows to inf/NaN and the NaN then
spreads through the loop). After every accepted step ``gamma_filter_project``
therefore bounds the estimate:

    scalar:   |Gamma| <= gamma_max          (Gamma := sign(Gamma) gamma_max)
    matrix:   max_ij |Gamma_ij| <= gamma_max (Gamma := Gamma gamma_max / max_ij |Gamma_ij|)

and counts the events in an extra state element ``clamped`` (derivative 0, so
the integrator never changes it; output port ``clamped``). In terms of
w = 1/Gamma (scalar), whose derivative -K [H_hat(t - 2T) - N y] does not depend
on Gamma, a clamp moves w by less than 1/gamma_max: the bound costs at most
that much in the Hessian estimate, but it also keeps w out of the band
|w| < 1/gamma_max, so Gamma cannot change sign through the pole. A start with
the wrong sign (the true H* of the other sign) therefore stays wrong; the clamp
count reports it. Default bound: GAMMA_MAX_FACTOR * max(1, max_ij |Gamma0_ij|)
(1e3 for the paper's examples, whose |Gamma| stays below 1.3). A NaN input
is not clamped (it is reported by the finiteness checks of the callers).
``gamma_max = inf`` switches the guard off. The block declares the guard
(``guards()``): the engine's ``GuardMonitor`` reads the count and reports it
with ``clamp_message``.
"""
from __future__ import annotations

import math

import numpy as np

from .base import Block, Guard, check_finite

#: default gamma_max = GAMMA_MAX_FACTOR * max(1, max |Gamma0|)
GAMMA_MAX_FACTOR = 1e3


def gamma_filter_output(t, x, p, K, H_delayed, Ny, Gamma, clamped):
    for i in range(Gamma.shape[0]):
        Gamma[i] = x[i]
    clamped[0] = x[Gamma.shape[0]]


def gamma_filter_derivative(t, x, p, K, H_delayed, Ny, dx):
    """Block state [Gamma (1 or n*n), clamp count]: the Riccati equation and count' = 0."""
    k = K[0]
    m = dx.shape[0] - 1
    dx[m] = 0.0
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


def gamma_filter_project(x, p):
    """Bound max |Gamma_ij| by p[0] = gamma_max (scaling); count the event in x[-1].

    An infinite entry becomes +-gamma_max and the finite ones 0 (the limit of the
    scaling); a NaN is left alone (not a clamp).
    """
    gmax = p[0]
    m = x.shape[0] - 1
    big = 0.0
    for i in range(m):
        v = abs(x[i])
        if v > big:
            big = v
    if not big > gmax:
        return
    if math.isinf(big):
        for i in range(m):
            if math.isinf(x[i]):
                x[i] = gmax if x[i] > 0 else -gmax
            else:
                x[i] = 0.0
    else:
        s = gmax / big
        for i in range(m):
            x[i] = x[i] * s
        # rounding may leave the largest entry a hair above the bound
        for i in range(m):
            if x[i] > gmax:
                x[i] = gmax
            elif x[i] < -gmax:
                x[i] = -gmax
    x[m] += 1.0


def default_gamma_max(Gamma0) -> float:
    """GAMMA_MAX_FACTOR * max(1, max |Gamma0|)."""
    return GAMMA_MAX_FACTOR * max(1.0, float(np.max(np.abs(np.asarray(Gamma0, dtype=float)))))


def clamp_message(path: str, count: int, gamma_max: float, t: float | None = None) -> str:
    """What a clamp event means for the run (logged by the FMUs, warned by ``ptes simulate``)."""
    when = f" by t = {t:.6g} s" if t is not None else ""
    return (f"{path}: Gamma was clamped to max |Gamma| = gamma_max = {gamma_max:g} "
            f"in {count} accepted step(s){when}: the Hessian estimate H_hat passed near zero "
            "(a poor start such as |Gamma0| large or of the wrong sign, or a disturbed map); "
            "Gamma is no longer 1/H_hat and the prescribed-time guarantee does not hold for "
            f"this run (signal '{path}.clamped')")


class GammaFilter(Block):
    """Gamma' = K Gamma [H_delayed - Ny] Gamma; Gamma(0) = Gamma0 (scalar or n x n).

    Guarded: max |Gamma_ij| <= gamma_max after every step (default
    ``default_gamma_max(Gamma0)``; ``math.inf`` disables it), events counted on
    the output ``clamped`` (state ``clamped``).
    """

    output_fn = staticmethod(gamma_filter_output)
    derivative_fn = staticmethod(gamma_filter_derivative)
    project_fn = staticmethod(gamma_filter_project)

    def __init__(self, Gamma0=-1.0, gamma_max: float | None = None):
        super().__init__()
        Gamma0 = check_finite("Gamma0", Gamma0)
        shape = np.shape(Gamma0)
        if gamma_max is None:
            gamma_max = default_gamma_max(Gamma0)
        gamma_max = float(gamma_max)
        if math.isnan(gamma_max) or gamma_max <= 0:
            raise ValueError(f"gamma_max = {gamma_max!r} must be > 0 (math.inf disables the bound)")
        big = float(np.max(np.abs(Gamma0))) if Gamma0.size else 0.0
        if big > gamma_max:
            raise ValueError(f"Gamma0 = {Gamma0.tolist()} exceeds gamma_max = {gamma_max!r} "
                             f"(max |Gamma0| = {big:g})")
        self.gamma_max = gamma_max
        self.add_param("gamma_max", gamma_max)
        self.add_state("Gamma", Gamma0)
        self.add_state("clamped", 0.0)
        self.add_input("K", ())
        self.add_input("H_delayed", shape)
        self.add_input("Ny", shape)
        self.add_output("Gamma", shape)
        self.add_output("clamped", ())

    def guards(self) -> list:
        return [Guard("clamped", "gamma_max", clamp_message)]
