"""Dither: perturbation S and demodulation signals M, N (scalar or n channels).

Scalar [eq:dither_signal_as_tiago_S], [eq:dither_signal_as_tiago_M], [eq:dither_signal_as_tiago_N]:
    S(t) = a sin(omega (t + D)),  M(t) = (2/a) sin(omega t),
    N(t) = (16/a^2) (sin^2(omega t) - 1/2)
n channels [eq:dither_signal_as_tiago_S_MULTIVAR]-[eq:dither_signal_as_tiago_N_MULTIVAR]:
    S_i = a_i sin(omega_i (t + D)),  M_i = (2/a_i) sin(omega_i t),
    N_ii = (16/a_i^2)(sin^2(omega_i t) - 1/2),  N_ij = (4/(a_i a_j)) sin(omega_i t) sin(omega_j t)
The phase advance D makes S(t - D) = a sin(omega t) at a map with delay D.

``t_start`` (default 0) moves the dither's time origin: every sin(omega t) above
becomes sin(omega (t - t_start)). A controller that starts its algorithm at
t_start (``start_delay`` of the scalar parameter sets) runs its dither on the
same shifted clock, so that from t_start on the loop is the paper's loop in
tau = t - t_start (t_start = 0 leaves every value bit-identical).
"""
from __future__ import annotations

import math

import numpy as np

from .base import Block, check_finite


def dither_output(t, x, p, S, M, N):
    # p = [a_1..a_n, omega_1..omega_n, cos(omega_i D)..., sin(omega_i D)..., t_start]
    n = M.shape[0]
    tau = t - p[4 * n]
    for i in range(n):
        a = p[i]
        w = p[n + i]
        s = math.sin(w * tau)
        c = math.cos(w * tau)
        S[i] = a * (s * p[2 * n + i] + c * p[3 * n + i])   # a sin(w (t + D))
        M[i] = (2.0 / a) * s
        N[i * n + i] = (16.0 / (a * a)) * (s * s - 0.5)
        for j in range(i):
            aj = p[j]
            sj = math.sin(p[n + j] * tau)
            v = (4.0 / (a * aj)) * s * sj
            N[i * n + j] = v
            N[j * n + i] = v


class Dither(Block):
    """Outputs S, M, N; scalar ports for scalar a and omega, else (n,), (n,), (n, n)."""

    output_fn = staticmethod(dither_output)

    def __init__(self, a, omega, D: float = 0.0, t_start: float = 0.0):
        super().__init__()
        a_arr = np.atleast_1d(check_finite("a", a)).astype(float)
        w_arr = np.atleast_1d(check_finite("omega", omega)).astype(float)
        if a_arr.ndim != 1 or w_arr.shape != a_arr.shape:
            raise ValueError(f"a (length {a_arr.size}) and omega (length {w_arr.size}) must be "
                             "equal-length vectors or both scalars")
        for i, v in enumerate(a_arr):
            if v <= 0:
                raise ValueError(f"a = {a!r} must be > 0 (channel {i + 1} is {v!r})")
        for i, v in enumerate(w_arr):
            if v <= 0:
                raise ValueError(f"omega = {omega!r} must be > 0 (channel {i + 1} is {v!r})")
        D = float(check_finite("D", D))
        if D < 0:
            raise ValueError(f"D = {D!r} must be >= 0")
        t_start = float(check_finite("t_start", t_start))
        if t_start < 0:
            raise ValueError(f"t_start = {t_start!r} must be >= 0")
        n = a_arr.size
        scalar = np.ndim(a) == 0 and np.ndim(omega) == 0
        self.D = D
        self.add_param("a", a_arr)
        self.add_param("omega", w_arr)
        # the phase advance enters through cos/sin(omega D), fixed at construction
        self.add_param("cos_phase", np.cos(w_arr * D))
        self.add_param("sin_phase", np.sin(w_arr * D))
        self.add_param("t_start", t_start)
        self.t_start = t_start
        self.add_output("S", () if scalar else (n,))
        self.add_output("M", () if scalar else (n,))
        self.add_output("N", () if scalar else (n, n))
