"""Dither: perturbation S and demodulation signals M, N (scalar or n channels).

Scalar [eq:dither_signal_as_tiago_S], [eq:dither_signal_as_tiago_M], [eq:dither_signal_as_tiago_N]:
    S(t) = a sin(omega (t + D)),  M(t) = (2/a) sin(omega t),
    N(t) = (16/a^2) (sin^2(omega t) - 1/2)
n channels [eq:dither_signal_as_tiago_S_MULTIVAR]-[eq:dither_signal_as_tiago_N_MULTIVAR]:
    S_i = a_i sin(omega_i (t + D)),  M_i = (2/a_i) sin(omega_i t),
    N_ii = (16/a_i^2)(sin^2(omega_i t) - 1/2),  N_ij = (4/(a_i a_j)) sin(omega_i t) sin(omega_j t)
The phase advance D makes S(t - D) = a sin(omega t) at a map with delay D.

Plant-aware demodulation (docs/theory.md section 12; not in the paper): when the dither's
harmonics reach y through a linear part of gain g and phase phi at each frequency, M and N
are divided by that gain and shifted by that phase, so their averages with y are again the
gradient and the Hessian. ``demodulation`` (``demodulation_size(n)`` numbers, made by
``systems.params.demodulation``) holds: the flag ``plain`` (1: the paper's M and N, exactly
the expressions above), then per channel cm_i, sm_i, cn_i, sn_i and per pair (i > j,
row-major n x n) Pss, Pcc, Psc, Pcs:

    M_i  = (2/a_i) (s_i cm_i + c_i sm_i)                    cm = cos(phi_1)/g_1, sm = sin(phi_1)/g_1
    N_ii = (16/a_i^2) ((s_i^2 - 1/2) cn_i + s_i c_i sn_i)   at 2 omega_i
    N_ij = (2/(a_i a_j)) (s_i s_j Pss + c_i c_j Pcc + s_i c_j Psc + c_i s_j Pcs)

with s_i = sin(omega_i t), c_i = cos(omega_i t).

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
    # p = [a_1..a_n, omega_1..omega_n, cos(omega_i D)..., sin(omega_i D)..., t_start, plain,
    #      demodulation coefficients (demodulation_size(n) - 1, see the module docstring)]
    n = M.shape[0]
    tau = t - p[4 * n]
    plain = p[4 * n + 1] > 0.5
    o = 4 * n + 2
    nn = n * n
    for i in range(n):
        a = p[i]
        w = p[n + i]
        s = math.sin(w * tau)
        c = math.cos(w * tau)
        S[i] = a * (s * p[2 * n + i] + c * p[3 * n + i])   # a sin(w (t + D))
        if plain:
            M[i] = (2.0 / a) * s
            N[i * n + i] = (16.0 / (a * a)) * (s * s - 0.5)
        else:
            M[i] = (2.0 / a) * (s * p[o + i] + c * p[o + n + i])
            N[i * n + i] = (16.0 / (a * a)) * ((s * s - 0.5) * p[o + 2 * n + i] + s * c * p[o + 3 * n + i])
        for j in range(i):
            aj = p[j]
            sj = math.sin(p[n + j] * tau)
            if plain:
                v = (4.0 / (a * aj)) * s * sj
            else:
                cj = math.cos(p[n + j] * tau)
                q = o + 4 * n + i * n + j
                v = (2.0 / (a * aj)) * (s * sj * p[q] + c * cj * p[q + nn] + s * cj * p[q + 2 * nn]
                                        + c * sj * p[q + 3 * nn])
            N[i * n + j] = v
            N[j * n + i] = v


def demodulation_size(n: int) -> int:
    """Entries of the ``demodulation`` vector of n channels: plain, 4 n, 4 n^2."""
    return 1 + 4 * n + 4 * n * n


def plain_demodulation(n: int) -> list:
    """The paper's M and N: the flag set, unit cosine and zero sine coefficients."""
    return [1.0] + [1.0] * n + [0.0] * n + [1.0] * n + [0.0] * n + [0.0] * (4 * n * n)


class Dither(Block):
    """Outputs S, M, N; scalar ports for scalar a and omega, else (n,), (n,), (n, n)."""

    output_fn = staticmethod(dither_output)

    def __init__(self, a, omega, D: float = 0.0, t_start: float = 0.0, demodulation=None):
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
        demod = np.asarray(plain_demodulation(n) if demodulation is None else demodulation, dtype=float).ravel()
        if demod.size != demodulation_size(n) or not np.all(np.isfinite(demod)):
            raise ValueError(f"demodulation must be {demodulation_size(n)} finite numbers for {n} channel(s), "
                             f"got {np.size(demod)}")
        self.add_param("demodulation", demod)
        self.t_start = t_start
        self.add_output("S", () if scalar else (n,))
        self.add_output("M", () if scalar else (n,))
        self.add_output("N", () if scalar else (n, n))
