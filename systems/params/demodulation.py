"""The coefficients of the plant-aware demodulation, in the translatable subset.

``blocks.dither.Dither`` takes them as its ``demodulation`` vector; the Python build and the
C FMUs (``systems.params.derived``) compute them with these same functions, from the
controller's parameters: the plant's measured complex gains (G1_gain, G1_phase at omega,
G2_gain, G2_phase at 2 omega; in the multivariable loop at omega_i, omega_i + omega_j and
|omega_i - omega_j|) times the washout's own response (``blocks.washout``). docs/theory.md
section 12 derives them. With washout = 0 and every gain 1, every phase 0, the flag ``plain``
is set and the dither computes the paper's M and N exactly (bit for bit).
"""
from __future__ import annotations

import math

import numpy as np

from blocks.washout import washout_gain, washout_phase


def demod_cos(gain, phase, washout, omega_h, w):
    """cos(phi) / g of the loop's response at the frequency w > 0: plant (gain, phase) times washout."""
    return math.cos(phase + washout_phase(washout, omega_h, w)) / (gain * washout_gain(washout, omega_h, w))


def demod_sin(gain, phase, washout, omega_h, w):
    """sin(phi) / g, as ``demod_cos``."""
    return math.sin(phase + washout_phase(washout, omega_h, w)) / (gain * washout_gain(washout, omega_h, w))


def is_plain(washout, gain, phase):
    """Does one frequency leave M and N as the paper's (no washout, gain 1, phase 0)?"""
    return washout == 0 and gain == 1.0 and phase == 0.0


def scalar_demodulation(omega, washout, omega_h, G1_gain, G1_phase, G2_gain, G2_phase, V, o):
    """V[o:o + 9] = the ``demodulation`` vector of a scalar dither (blocks.dither)."""
    plain = is_plain(washout, G1_gain, G1_phase) and is_plain(washout, G2_gain, G2_phase)
    V[o] = 1.0 if plain else 0.0
    V[o + 1] = demod_cos(G1_gain, G1_phase, washout, omega_h, omega)
    V[o + 2] = demod_sin(G1_gain, G1_phase, washout, omega_h, omega)
    V[o + 3] = demod_cos(G2_gain, G2_phase, washout, omega_h, 2.0 * omega)
    V[o + 4] = demod_sin(G2_gain, G2_phase, washout, omega_h, 2.0 * omega)
    for k in range(4):
        V[o + 5 + k] = 0.0


def multivar_demodulation(mult, omega, washout, omega_h, G1_gain, G1_phase, G2_gain, G2_phase, Gd_gain, Gd_phase,
                          V, o):
    """V[o:o + 1 + 4 n + 4 n^2] = the ``demodulation`` vector of an n-channel dither of the
    frequencies w_i = mult_i omega: G1 at w_i (n), G2 at w_i + w_j and Gd at |w_i - w_j| (n x n,
    row-major; the diagonal of G2 is at 2 w_i, that of Gd is not used)."""
    n = mult.shape[0]
    w = np.zeros(mult.size)
    for i in range(n):
        w[i] = mult[i] * omega
    nn = n * n
    plain = True
    for i in range(n):
        if not is_plain(washout, G1_gain[i], G1_phase[i]):
            plain = False
        for j in range(n):
            if not is_plain(washout, G2_gain[i * n + j], G2_phase[i * n + j]):
                plain = False
            if i != j and not is_plain(washout, Gd_gain[i * n + j], Gd_phase[i * n + j]):
                plain = False
    V[o] = 1.0 if plain else 0.0
    for i in range(n):
        V[o + 1 + i] = demod_cos(G1_gain[i], G1_phase[i], washout, omega_h, w[i])
        V[o + 1 + n + i] = demod_sin(G1_gain[i], G1_phase[i], washout, omega_h, w[i])
        ii = i * n + i
        V[o + 1 + 2 * n + i] = demod_cos(G2_gain[ii], G2_phase[ii], washout, omega_h, 2.0 * w[i])
        V[o + 1 + 3 * n + i] = demod_sin(G2_gain[ii], G2_phase[ii], washout, omega_h, 2.0 * w[i])
    q = o + 1 + 4 * n
    for i in range(n):
        for j in range(n):
            k = i * n + j
            pss = 0.0
            pcc = 0.0
            psc = 0.0
            pcs = 0.0
            if j < i:
                # the sum frequency w_i + w_j; the difference w_i - w_j, signed: G(-j x) = conj G(j x)
                d = w[i] - w[j]
                sign = 1.0 if d >= 0 else -1.0
                cs = demod_cos(G2_gain[k], G2_phase[k], washout, omega_h, w[i] + w[j])
                ss = demod_sin(G2_gain[k], G2_phase[k], washout, omega_h, w[i] + w[j])
                cd = demod_cos(Gd_gain[k], Gd_phase[k], washout, omega_h, abs(d))
                sd = sign * demod_sin(Gd_gain[k], Gd_phase[k], washout, omega_h, abs(d))
                pss = cd + cs
                pcc = cd - cs
                psc = ss - sd
                pcs = sd + ss
            V[q + k] = pss
            V[q + nn + k] = pcc
            V[q + 2 * nn + k] = psc
            V[q + 3 * nn + k] = pcs
