"""Design helpers of the paper: oscillator phases, the choice of T, settle times.

delta_phase      [eq:definition_variation_atan2_function]
choose_T         [eq:restriction_choice_T_star], [eq:characteriation_T]
settle_times     Lemma 2 / Theorem 1: H_hat and Gamma exact from 4T - 2 delta_xi T,
                 theta_hat from T* + 2D, y from T* + 3D.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from blocks.oscillator import check_on_circle


def delta_phase(s1: float, s2: float) -> float:
    """The paper's Delta(s1, s2) in (-1, 1]: the phase of (s1, s2) on S^1 in units of pi.

    With chi(0) = (s1, s2) = (sin(pi delta), cos(pi delta)), chi_1(t) = sin(pi/tau (t + delta tau)).
    """
    s1, s2 = float(s1), float(s2)
    if s2 > 0:
        return math.atan(s1 / s2) / math.pi
    if s2 < 0:
        return math.atan(s1 / s2) / math.pi + (1.0 if s1 >= 0 else -1.0)
    if s1 > 0:
        return 0.5
    if s1 < 0:
        return -0.5
    raise ValueError("delta_phase: (s1, s2) = (0, 0) is not on the unit circle")


def phase_constant(delta_zeta: float, delta_xi: float) -> int:
    """c = 2 ceil((4 - (2 delta_xi - delta_zeta)) / 2) of [eq:characteriation_T]."""
    return 2 * math.ceil((4.0 - (2.0 * delta_xi - delta_zeta)) / 2.0 - 1e-12)


def min_T_star(D: float, zeta0=(0.0, 1.0), xi0=(0.0, 1.0)) -> float:
    """The bound of [eq:restriction_choice_T_star]: T* must exceed (2 - delta_zeta + c) D."""
    dz = delta_phase(*check_on_circle("zeta0", zeta0))
    dx = delta_phase(*check_on_circle("xi0", xi0))
    return (2.0 - dz + phase_constant(dz, dx)) * float(D)


def choose_T(T_star: float, D: float = 0.0, zeta0=(0.0, 1.0), xi0=(0.0, 1.0)) -> float:
    """T = (2D + T*) / (4 - delta_zeta + c), after checking T* against its bound."""
    T_star, D = float(T_star), float(D)
    if not math.isfinite(D) or D < 0:
        raise ValueError(f"D = {D!r} must be finite and >= 0")
    if not math.isfinite(T_star) or T_star <= 0:
        raise ValueError(f"T_star = {T_star!r} must be finite and > 0")
    dz = delta_phase(*check_on_circle("zeta0", zeta0))
    dx = delta_phase(*check_on_circle("xi0", xi0))
    c = phase_constant(dz, dx)
    bound = (2.0 - dz + c) * D
    if D > 0 and not T_star > bound:
        raise ValueError(
            f"T_star = {T_star!r} is too small: [eq:restriction_choice_T_star] requires "
            f"T_star > (2 - delta_zeta + c) D = (2 - {dz:g} + {c}) * {D:g} = {bound:g}")
    return (2.0 * D + T_star) / (4.0 - dz + c)


@dataclass(frozen=True)
class SettleTimes:
    hessian: float      # H_hat, Gamma exact from here (4T - 2 delta_xi T)
    theta: float        # theta_hat = theta*, z = 0 from here (T* + 2D)
    output: float       # y = y* from here (T* + 3D)


def settle_times(T_star: float, D: float = 0.0, zeta0=(0.0, 1.0), xi0=(0.0, 1.0)) -> SettleTimes:
    """The paper's predicted convergence times for the averaged system."""
    T = choose_T(T_star, D, zeta0, xi0)
    dx = delta_phase(*check_on_circle("xi0", xi0))
    return SettleTimes(4 * T - 2 * dx * T, float(T_star) + 2 * D, float(T_star) + 3 * D)


def _resonant(w: np.ndarray, tol: float = 1e-9) -> bool:
    n = len(w)
    idx = range(n)
    for i in idx:
        others = [j for j in idx if j != i]
        for j in others:
            if abs(w[i] - w[j]) < tol:
                return True
            for k in others:
                if k == j:
                    continue
                if abs(w[i] - 0.5 * (w[j] + w[k])) < tol or abs(w[i] - (w[j] + 2 * w[k])) < tol:
                    return True
                for l in others:
                    if l in (j, k):
                        continue
                    if abs(w[i] - (w[j] + w[k] + w[l])) < tol or abs(w[i] - (w[j] + w[k] - w[l])) < tol:
                        return True
    return False


def is_non_resonant(omegas) -> bool:
    """The condition of the multivariable section on omega_i' (distinct i, j, k, l)."""
    w = np.asarray(omegas, dtype=float)
    return not _resonant(w / w.min())


def dither_frequencies(n: int, omega: float) -> np.ndarray:
    """n distinct frequencies omega_i' omega meeting the non-resonance condition.

    Starts from the paper's pair (50, 70) and adds integer multipliers greedily
    (smallest above the previous that keeps the set non-resonant).
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"n = {n!r} must be >= 1")
    if not (math.isfinite(omega) and omega > 0):
        raise ValueError(f"omega = {omega!r} must be finite and > 0")
    mult = [50.0, 70.0][:n]
    cand = 71.0
    while len(mult) < n:
        if not _resonant(np.array(mult + [cand])):
            mult.append(cand)
        cand += 1.0
    return np.array(mult) * float(omega)
