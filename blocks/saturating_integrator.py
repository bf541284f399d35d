"""SaturatingIntegrator: an integrator with anti-windup bounds (actuator bounds on theta_hat).

    x' = 0   if x >= hi and u > 0,  or  x <= lo and u < 0     (anti-windup: stop at a bound)
    x' = u   otherwise
    y  = x,  x projected onto [lo, hi] after every accepted step

per channel. Used for theta_hat when the actuation theta = theta_hat + S must stay
in [theta_min, theta_max]: with |S_i| <= a_i, the bounds of theta_hat are the
actuator bounds shrunk by the dither amplitude, lo = theta_min + a, hi = theta_max - a
(``actuator_bounds``), so theta stays within [theta_min, theta_max]. An infinite
bound is no bound. Not one of the paper's blocks (the paper's theta_hat' = z is unbounded).
"""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def saturating_integrator_output(t, x, p, u, y):
    for i in range(y.shape[0]):
        y[i] = x[i]


def saturating_integrator_derivative(t, x, p, u, dx):
    # p = [lo_1..n, hi_1..n]
    n = dx.shape[0]
    for i in range(n):
        v = u[i]
        if (x[i] >= p[n + i] and v > 0.0) or (x[i] <= p[i] and v < 0.0):
            v = 0.0
        dx[i] = v


def saturating_integrator_project(x, p):
    n = x.shape[0]
    for i in range(n):
        x[i] = min(max(x[i], p[i]), p[n + i])


def actuator_bounds(theta_min, theta_max, a, n=None, theta0=None) -> tuple:
    """(lo, hi) = (theta_min + a, theta_max - a) per channel, checked.

    ValueError naming the parameter, the value and the bound when a bound is NaN,
    theta_max - theta_min <= 2 a (no room for the dither), or theta0 lies outside
    [lo, hi]. Scalars for n None, else arrays of length n (a scalar is broadcast).
    """
    shape = () if n is None else (int(n),)
    vals = {}
    for name, v in (("theta_min", theta_min), ("theta_max", theta_max), ("a", a)):
        arr = np.broadcast_to(np.asarray(v, dtype=float), shape) if np.size(v) == 1 or n is None \
            else np.asarray(v, dtype=float).ravel()
        if arr.shape != shape:
            raise ValueError(f"{name} = {np.asarray(v).tolist()} has {arr.size} entries, expected {n} "
                             "(one per channel, or one number for all)")
        if np.any(np.isnan(arr)):
            raise ValueError(f"{name} = {np.asarray(v).tolist()} must not be NaN")
        vals[name] = arr.astype(float)
    lo, hi = vals["theta_min"] + vals["a"], vals["theta_max"] - vals["a"]
    for i in np.ndindex(shape):
        if not lo[i] < hi[i]:
            ch = f" (channel {i[0] + 1})" if shape else ""
            raise ValueError(f"theta_max - theta_min = {float(vals['theta_max'][i] - vals['theta_min'][i])!r}"
                             f"{ch} must be > 2 a = {float(2 * vals['a'][i])!r}: the bounds of theta_hat "
                             "are the actuator bounds shrunk by the dither amplitude")
    if theta0 is not None:
        t0 = np.broadcast_to(np.asarray(theta0, dtype=float), shape)
        for i in np.ndindex(shape):
            if not lo[i] <= t0[i] <= hi[i]:
                ch = f" (channel {i[0] + 1})" if shape else ""
                raise ValueError(f"theta0 = {float(t0[i])!r}{ch} must lie in [theta_min + a, theta_max - a]"
                                 f" = [{float(lo[i])!r}, {float(hi[i])!r}]")
    if n is None:
        return float(lo), float(hi)
    return lo, hi


class SaturatingIntegrator(Block):
    """x' = u unless x is at a bound and u points out; y = x; x(0) = initial in [lo, hi]."""

    output_fn = staticmethod(saturating_integrator_output)
    derivative_fn = staticmethod(saturating_integrator_derivative)
    project_fn = staticmethod(saturating_integrator_project)

    def __init__(self, initial=0.0, lo=-np.inf, hi=np.inf):
        super().__init__()
        initial = check_finite("initial", initial)
        shape = np.shape(initial)
        lo = np.broadcast_to(np.asarray(lo, dtype=float), shape)
        hi = np.broadcast_to(np.asarray(hi, dtype=float), shape)
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
            raise ValueError(f"lo = {lo.tolist()} and hi = {hi.tolist()} must satisfy lo <= hi")
        if np.any(initial < lo) or np.any(initial > hi):
            raise ValueError(f"initial = {initial.tolist()} must lie in [lo, hi] = [{lo.tolist()}, {hi.tolist()}]")
        self.add_param("lo", lo)
        self.add_param("hi", hi)
        self.add_state("x", initial)
        self.add_input("u", shape)
        self.add_output("y", shape)
