"""The derived values of the FMU parameter sets, in the subset that ``blocks.engine.c_translate``
turns into C (the standalone C FMUs compute them at fmi2ExitInitializationMode).

One source for both paths: ``systems.params.design`` (``delta_phase``, ``phase_constant``,
``choose_T``) computes with these helpers, and the C FMUs run their translation,
so T, the oscillator phases and the phase constant are the same numbers in the
Python and the C FMUs. The ``*_values`` functions take the FMU parameters by their
FMU names and write the values a diagram needs beyond them into ``V``
(``fmu_build.cgen.model_unit`` finds, by probing the Python build, which array entry takes which
value). Inputs are validated before these run (the dataclasses in Python, the generated
checks in C), so nothing here raises.
"""
from __future__ import annotations

import math

from blocks.gamma_filter import GAMMA_MAX_FACTOR

from systems.params.demodulation import multivar_demodulation, scalar_demodulation


def delta_phase_value(s1, s2):
    """The paper's Delta(s1, s2) in (-1, 1] for a finite (s1, s2) != (0, 0) (design.delta_phase)."""
    if s2 > 0:
        return math.atan(s1 / s2) / math.pi
    if s2 < 0:
        if s1 >= 0:
            return math.atan(s1 / s2) / math.pi + 1.0
        return math.atan(s1 / s2) / math.pi - 1.0
    if s1 > 0:
        return 0.5
    if s1 < 0:
        return -0.5
    return 0.0


def phase_constant_value(delta_zeta, delta_xi):
    """c = 2 ceil((4 - (2 delta_xi - delta_zeta)) / 2) (design.phase_constant), as a float."""
    return 2.0 * math.ceil((4.0 - (2.0 * delta_xi - delta_zeta)) / 2.0 - 1e-12)


def khv_period(T_star, D, delta_zeta, c):
    """T = (2D + T*) / (4 - delta_zeta + c) [eq:characteriation_T]."""
    return (2.0 * D + T_star) / (4.0 - delta_zeta + c)


def khv_bound(D, delta_zeta, c):
    """(2 - delta_zeta + c) D, the lower bound of T* [eq:restriction_choice_T_star]."""
    return (2.0 - delta_zeta + c) * D


def alt_factor_value(dz, dc):
    """m of the alternative algorithm (design.alt_settle_factor): theta_av = 0 from m T on."""
    return 2.0 - dz + 2.0 * math.ceil((8.0 - 4.0 * dc + dz) / 2.0 - 1e-12)


def khv_T(T_star, D, zeta0_1, zeta0_2, xi0_1, xi0_2):
    dz = delta_phase_value(zeta0_1, zeta0_2)
    return khv_period(T_star, D, dz, phase_constant_value(dz, delta_phase_value(xi0_1, xi0_2)))


#: the number of values khv_scalar_values writes
KHV_SCALAR_VALUES = 15


def khv_scalar_values(T_star, D, omega, zeta0_1, zeta0_2, xi0_1, xi0_2, Gamma0, washout, omega_h, G1_gain,
                      G1_phase, G2_gain, G2_phase, V):
    """PTESController: T, 2T, H_hat0 = 1/Gamma0, gamma_max, cos/sin(omega D) (the dither's
    phase advance), the dither's demodulation vector (9 entries)."""
    T = khv_T(T_star, D, zeta0_1, zeta0_2, xi0_1, xi0_2)
    V[0] = T
    V[1] = 2 * T
    V[2] = 1.0 / Gamma0
    V[3] = GAMMA_MAX_FACTOR * max(1.0, abs(Gamma0))
    V[4] = math.cos(omega * D)
    V[5] = math.sin(omega * D)
    scalar_demodulation(omega, washout, omega_h, G1_gain, G1_phase, G2_gain, G2_phase, V, 6)


def exp_scalar_values(D, omega, V):
    """ExpNewtonController: cos/sin(omega D)."""
    V[0] = math.cos(omega * D)
    V[1] = math.sin(omega * D)


def khv_multivar_values_size(n):
    """The number of values khv_multivar_values writes for n channels."""
    return 3 + n + 3 * n * n + 1 + 4 * n + 4 * n * n


def khv_multivar_values(T_star, omega, zeta0_1, zeta0_2, xi0_1, xi0_2, Gamma0, mult, washout, omega_h, G1_gain,
                        G1_phase, G2_gain, G2_phase, Gd_gain, Gd_phase, V):
    """PTESController_n<N>: T, 2T, gamma_max, omega_i = mult_i omega, then inv(Gamma0)
    (Gauss-Jordan, partial pivoting; n^2 scratch after it), then the dither's demodulation vector
    (khv_multivar_values_size(n) entries in all)."""
    n = mult.shape[0]
    T = khv_T(T_star, 0.0, zeta0_1, zeta0_2, xi0_1, xi0_2)
    V[0] = T
    V[1] = 2 * T
    m = 1.0
    for k in range(n * n):
        m = max(m, abs(Gamma0[k]))
    V[2] = GAMMA_MAX_FACTOR * m
    for i in range(n):
        V[3 + i] = mult[i] * omega
    invert(Gamma0, V, 3 + n, 3 + n + n * n, n)
    multivar_demodulation(mult, omega, washout, omega_h, G1_gain, G1_phase, G2_gain, G2_phase, Gd_gain, Gd_phase,
                          V, 3 + n + 3 * n * n)


def invert(A, V, out, work, n):
    """V[out:out + n^2] = inv(A) (row-major), V[work:work + n^2] scratch."""
    for k in range(n * n):
        V[work + k] = A[k]
        V[out + k] = 0.0
    for i in range(n):
        V[out + i * n + i] = 1.0
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(V[work + r * n + col]) > abs(V[work + piv * n + col]):
                piv = r
        if piv != col:
            for j in range(n):
                tmp = V[work + col * n + j]
                V[work + col * n + j] = V[work + piv * n + j]
                V[work + piv * n + j] = tmp
                tmp = V[out + col * n + j]
                V[out + col * n + j] = V[out + piv * n + j]
                V[out + piv * n + j] = tmp
        d = V[work + col * n + col]
        for j in range(n):
            V[work + col * n + j] = V[work + col * n + j] / d
            V[out + col * n + j] = V[out + col * n + j] / d
        for r in range(n):
            if r != col:
                f = V[work + r * n + col]
                for j in range(n):
                    V[work + r * n + j] = V[work + r * n + j] - f * V[work + col * n + j]
                    V[out + r * n + j] = V[out + r * n + j] - f * V[out + col * n + j]


def rotate_columns(W, n, p, q, c, s):
    """Columns p, q of the n x n matrix W (row-major) rotated by (c, s) in place."""
    for k in range(n):
        wp = W[k * n + p]
        wq = W[k * n + q]
        W[k * n + p] = c * wp - s * wq
        W[k * n + q] = s * wp + c * wq


def sym_eigen(W, n):
    """Diagonalise the symmetric n x n matrix W (row-major) in place by cyclic Jacobi
    rotations: its eigenvalues end on the diagonal."""
    for sweep in range(100):
        off = 0.0
        diag = 0.0
        for i in range(n):
            diag += W[i * n + i] * W[i * n + i]
            for j in range(n):
                if i != j:
                    off += W[i * n + j] * W[i * n + j]
        if off <= 1e-32 * diag:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = W[p * n + q]
                if apq != 0.0:
                    theta = (W[q * n + q] - W[p * n + p]) / (2.0 * apq)
                    t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                    c = 1.0 / math.sqrt(t * t + 1.0)
                    s = t * c
                    rotate_columns(W, n, p, q, c, s)
                    for k in range(n):
                        apk = W[p * n + k]
                        aqk = W[q * n + k]
                        W[p * n + k] = c * apk - s * aqk
                        W[q * n + k] = s * apk + c * aqk


def condition_number(A, W, n):
    """2-norm condition number of the n x n matrix A (row-major): its largest over its smallest
    singular value, by one-sided Jacobi on the columns (accurate for small singular values;
    W holds n^2 scratch); inf when singular."""
    for k in range(n * n):
        W[k] = A[k]
    for sweep in range(60):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(n):
                    alpha += W[i * n + p] * W[i * n + p]
                    beta += W[i * n + q] * W[i * n + q]
                    gamma += W[i * n + p] * W[i * n + q]
                if gamma != 0.0 and abs(gamma) > 1e-15 * math.sqrt(alpha * beta):
                    rotated = True
                    zeta = (beta - alpha) / (2.0 * gamma)
                    t = (1.0 if zeta >= 0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                    c = 1.0 / math.sqrt(1.0 + t * t)
                    s = c * t
                    rotate_columns(W, n, p, q, c, s)
        if not rotated:
            break
    lo = math.inf
    hi = 0.0
    for j in range(n):
        acc = 0.0
        for i in range(n):
            acc += W[i * n + j] * W[i * n + j]
        lo = min(lo, math.sqrt(acc))
        hi = max(hi, math.sqrt(acc))
    if not lo > 0.0:
        return math.inf
    return hi / lo
