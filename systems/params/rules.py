"""The value rules of the parameter sets, written once in the translatable subset.

Each rule is a check (``blocks.engine.messages.fail``): Python runs it (a ValueError naming
the parameter, its value and the bound) and the C FMUs run its translation
(``fmu_build.cgen.checks``), with the same message. The parameter classes compose them into
their check functions (``systems.params.checking``); ``design`` and ``validate`` call them for
their own arguments. Numbers arrive as floats, vectors and matrices as flat float arrays.

Numerical requirements enforced here (stated once, used everywhere):

* time-scale ordering 2 pi/omega << D < T  (or << T when D = 0): enforced as
  2 pi/omega_min <= TIME_SCALE_RATIO * D (D > 0), else <= TIME_SCALE_RATIO * T,
  with TIME_SCALE_RATIO = 0.1 (the paper's scalar example has 2 pi/omega = 0.0013 D,
  the literal multivariable reading 50 rad/s has 2 pi/50 = 0.034 T);
* dt resolves the dither: dt <= (2 pi/omega_max) / MIN_STEPS_PER_DITHER_PERIOD;
* an FMU's communication step h samples the dither: h <= (2 pi/omega_max) /
  COMM_STEPS_PER_DITHER_PERIOD, else the FMU warns once (the step goes on);
* every transport delay (D, T, 2T, 4T) is >= dt;
* a matrix start (Gamma0, H_hat0) or Hessian with condition number above MAX_CONDITION is
  singular.
"""
from __future__ import annotations

import math

import numpy as np

from blocks.engine.messages import fail

from systems.params.derived import condition_number, delta_phase_value, khv_bound, phase_constant_value, sym_eigen

#: minimum RK4 steps per dither period 2 pi / omega (dt check); see docs/algorithms.md, "Validation"
MIN_STEPS_PER_DITHER_PERIOD = 20
#: communication steps per dither period below which an FMU warns (comm_step_rule)
COMM_STEPS_PER_DITHER_PERIOD = 10
#: 2 pi / omega <= TIME_SCALE_RATIO * (D if D > 0 else T)
TIME_SCALE_RATIO = 0.1
#: the washout's corner is at most this fraction of the lowest dither frequency (omega/3 works best, docs/practice.md)
WASHOUT_RATIO = 0.5
#: a matrix start (Gamma0, H_hat0) with condition number above this is singular
MAX_CONDITION = 1e12


# --- numbers ------------------------------------------------------------------------------
def finite(name, v):
    if not math.isfinite(v):
        fail("{} = {!r} must be finite", name, v)


def positive(name, v):
    finite(name, v)
    if v <= 0:
        fail("{} = {!r} must be > 0", name, v)


def nonnegative(name, v):
    finite(name, v)
    if v < 0:
        fail("{} = {!r} must be >= 0", name, v)


def amplitude(name, v):
    """Dither amplitude: 0 < a < 1 ([eq:dither_signal_as_tiago_S]: 'where 0 < a < 1')."""
    finite(name, v)
    if not 0 < v < 1:
        fail("{} = {!r} must satisfy 0 < {} < 1 (the paper's dither amplitude bound)", name, v, name)


def scalar_hessian_start(Gamma0, Gamma0_given, H_hat0, H_hat0_given, default):
    """Gamma0 = 1/H_hat0: H_hat0 (when given) nonzero and finite, agreeing with a given Gamma0;
    else Gamma0 (``default`` when not given) nonzero with a finite, nonzero 1/Gamma0."""
    if H_hat0_given:
        finite("H_hat0", H_hat0)
        if H_hat0 == 0:
            fail("H_hat0 = 0.0 must be nonzero (Gamma(0) = 1/H_hat(0) must exist)")
        if Gamma0_given:
            finite("Gamma0", Gamma0)
            if abs(Gamma0 * H_hat0 - 1.0) > 1e-9:
                fail("Gamma0 = {!r} and H_hat0 = {!r} disagree: Gamma0 must be 1/H_hat0 = {!r} (give only "
                     "one of them)", Gamma0, H_hat0, 1.0 / H_hat0)
        return
    G = Gamma0 if Gamma0_given else default
    finite("Gamma0", G)
    if G == 0:
        fail("Gamma0 = 0.0 must be nonzero (H_hat(0) = 1/Gamma0 must exist)")
    H = 1.0 / G
    if H == 0 or not math.isfinite(H):
        fail("Gamma0 = {!r} gives H_hat(0) = 1/Gamma0 = {!r}, which must be finite and nonzero", G, H)


def start_delay_rule(start_delay, D):
    """start_delay finite, >= 0, and 0 or >= D."""
    nonnegative("start_delay", start_delay)
    if 0 < start_delay < D * (1 - 1e-12):
        fail("start_delay = {!r} must be 0 or >= D = {!r}: the algorithm may start only once the map "
             "output carries the dither (t >= D)", start_delay, D)


def noise_rule(noise, noise_dt):
    """The measurement noise: noise >= 0, noise_dt > 0 (the seed is an integer: coercion)."""
    nonnegative("noise", noise)
    positive("noise_dt", noise_dt)


def washout_rule(washout, omega_h, omega_h_given, omega_min):
    """washout in {0, 1, 2}; omega_h (when given; else omega_min/3) > 0 and <= WASHOUT_RATIO * the
    lowest dither frequency."""
    if not (washout == 0 or washout == 1 or washout == 2):
        fail("washout = {!r} must be 0 (none), 1 or 2 (the order of the high-pass filter)", washout)
    if omega_h_given:
        positive("omega_h", omega_h)
        if omega_h > WASHOUT_RATIO * omega_min:
            fail("omega_h = {!r} must be well below the dither frequency: omega_h <= {:g} * {:g} = {:.4g} rad/s",
                 omega_h, WASHOUT_RATIO, omega_min, WASHOUT_RATIO * omega_min)


def washout_corner(omega_min):
    """The default corner of the washout: a third of the lowest dither frequency (docs/practice.md)."""
    return omega_min / 3.0


def plant_response(gain_name, gain, phase_name, phase):
    """A measured complex gain of the plant: gain > 0 and finite, phase finite."""
    positive(gain_name, gain)
    finite(phase_name, phase)


# --- the period T and the time scales ---------------------------------------------------------
def t_star_rule(T_star, D, zeta0, xi0):
    """The bound of [eq:restriction_choice_T_star]: T* > (2 - delta_zeta + c) D (T* > 0 for D = 0);
    D is a checked delay (finite, >= 0)."""
    if not (math.isfinite(T_star) and T_star > 0):
        fail("T_star = {!r} must be finite and > 0", T_star)
    dz = delta_phase_value(zeta0[0], zeta0[1])
    c = phase_constant_value(dz, delta_phase_value(xi0[0], xi0[1]))
    bound = khv_bound(D, dz, c)
    if D > 0 and not T_star > bound:
        fail("T_star = {!r} is too small: [eq:restriction_choice_T_star] requires T_star > (2 - delta_zeta + c) "
             "D = (2 - {:g} + {:d}) * {:g} = {:g}", T_star, dz, c, D, bound)


def given_period(T, D):
    """A T given instead of T_star: T > 0 and T > D."""
    positive("T", T)
    if T <= D:
        fail("T = {!r} must be > D = {!r}", T, D)


def time_scales(omega_min, D, T):
    """2 pi/omega << D < T (D > 0) or << T (D = 0), as 2 pi/omega <= TIME_SCALE_RATIO * (D or T)."""
    period = 2 * math.pi / omega_min
    slow = D if D > 0 else T
    if period > TIME_SCALE_RATIO * slow:
        need = 2 * math.pi / (TIME_SCALE_RATIO * slow) if TIME_SCALE_RATIO * slow > 0 else math.inf
        fail("omega = {!r} is too low for the time-scale ordering 2 pi/omega << D < T: 2 pi/omega = {:.4g} s "
             "must be <= {:g} * {} = {:.4g} s (omega >= {:.4g})", omega_min, period, TIME_SCALE_RATIO,
             "D" if D > 0 else "T", TIME_SCALE_RATIO * slow, need)


# --- the step dt -----------------------------------------------------------------------------------
def dt_rule(dt, omega_max):
    """dt finite and > 0; with omega_max > 0 at least MIN_STEPS_PER_DITHER_PERIOD steps per period."""
    if not (math.isfinite(dt) and dt > 0):
        fail("dt = {!r} must be a finite number > 0", dt)
    if omega_max > 0:
        limit = 2 * math.pi / omega_max / MIN_STEPS_PER_DITHER_PERIOD
        if dt > limit * (1 + 1e-12):
            fail("dt = {!r} is too coarse to resolve the dither: it must be <= (2 pi/omega)/{} = {:.4g} s "
                 "(omega = {:g} rad/s, at least {} steps per dither period)", dt, MIN_STEPS_PER_DITHER_PERIOD,
                 limit, omega_max, MIN_STEPS_PER_DITHER_PERIOD)


def comm_step_rule(h, omega_max):
    """An FMU's communication step h samples the dither: h <= (2 pi/omega_max)/COMM_STEPS_PER_DITHER_PERIOD
    (a class's ``comm_checks``; a failure is the FMU's warning, not a refusal)."""
    if omega_max > 0:
        limit = 2 * math.pi / omega_max / COMM_STEPS_PER_DITHER_PERIOD
        if h > limit * (1 + 1e-12):
            fail("communication step h = {!r} s is longer than the dither tolerates: at most (2 pi/omega)/{} = "
                 "{:.4g} s (omega = {:g} rad/s); the inputs are sampled too coarsely for the results to mean "
                 "anything", h, COMM_STEPS_PER_DITHER_PERIOD, limit, omega_max)


def step_checks(dt):
    """The step alone (an FMU's dt; its model's dt checks take it up again)."""
    dt_rule(dt, 0.0)


def delay_rule(dt, name, tau):
    """A transport delay tau (0: none) is >= dt."""
    if 0 < tau < dt * (1 - 1e-12):
        fail("dt = {!r} is longer than the delay {} = {!r}: every delay must be >= dt", dt, name, tau)


# --- vectors and matrices --------------------------------------------------------------------------
def finite_vector(name, v):
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            fail("{} = {!l} must be finite", name, v)


def finite_matrix(name, A):
    for i in range(A.shape[0]):
        if not math.isfinite(A[i]):
            fail("{} = {!m} must be finite", name, A)


def positive_channels(name, v):
    """Every channel finite and > 0."""
    finite_vector(name, v)
    for i in range(v.shape[0]):
        if v[i] <= 0:
            fail("{} = {!l} must be > 0 (channel {} is {!r})", name, v, i + 1, v[i])


def positive_entries(name, A):
    """Every entry of a matrix (flat) finite and > 0."""
    finite_matrix(name, A)
    for k in range(A.shape[0]):
        if A[k] <= 0:
            fail("{} = {!m} must be > 0 (entry {} is {!r})", name, A, k + 1, A[k])


def symmetric(name, A):
    """A (n x n, flat) finite and symmetric to 1e-12 relative."""
    finite_matrix(name, A)
    n = math.isqrt(A.shape[0])
    asym = 0.0
    big = 1.0
    for i in range(n):
        for j in range(n):
            asym = max(asym, abs(A[i * n + j] - A[j * n + i]))
            big = max(big, abs(A[i * n + j]))
    if asym > 1e-12 * big:
        fail("{} = {!m} must be symmetric (max |{} - {}^T| = {:.3g} > 0)", name, A, name, name, asym)


def nonsingular(name, A):
    """A (n x n, flat) has a condition number <= MAX_CONDITION."""
    W = np.zeros(A.size)
    cond = condition_number(A, W, math.isqrt(A.shape[0]))
    if not (math.isfinite(cond) and cond <= MAX_CONDITION):
        fail("{} = {!m} is singular (condition number {:.3g} > {:g}); it must be invertible", name, A, cond,
             MAX_CONDITION)


def inverse_pair(G, H):
    """Is G H = I (np.allclose's tolerances: 1e-9 + 1e-5 |I|)?"""
    n = math.isqrt(G.shape[0])
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += G[i * n + k] * H[k * n + j]
            e = 1.0 if i == j else 0.0
            if abs(s - e) > 1e-9 + 1e-5 * abs(e):
                return False
    return True


def matrix_hessian_start(Gamma0, Gamma0_given, H_hat0, H_hat0_given):
    """Gamma0 = inv(H_hat0): H_hat0 (when given) finite and invertible, agreeing with a given Gamma0;
    else Gamma0 (its default when not given) finite, nonzero and invertible."""
    if H_hat0_given:
        finite_matrix("H_hat0", H_hat0)
        nonsingular("H_hat0", H_hat0)
        if Gamma0_given:
            finite_matrix("Gamma0", Gamma0)
            if not inverse_pair(Gamma0, H_hat0):
                fail("Gamma0 = {!m} and H_hat0 = {!m} disagree: Gamma0 must be inv(H_hat0) (give only one of "
                     "them)", Gamma0, H_hat0)
        return
    finite_matrix("Gamma0", Gamma0)
    nonzero = False
    for k in range(Gamma0.shape[0]):
        if Gamma0[k] != 0:
            nonzero = True
    if not nonzero:
        fail("Gamma0 = {!m} must be nonzero (H_hat(0) = inv(Gamma0))", Gamma0)
    nonsingular("Gamma0", Gamma0)


def positive_definite_gain(K, c):
    """The baseline's gains: K (n x n) positive definite and c > K (each c_i above K's eigenvalues)."""
    finite_matrix("K", K)
    n = math.isqrt(K.shape[0])
    W = np.zeros(K.size)
    for i in range(n):
        for j in range(n):
            W[i * n + j] = 0.5 * (K[i * n + j] + K[j * n + i])
    sym_eigen(W, n)
    lo = W[0]
    hi = W[0]
    cmin = c[0]
    for i in range(n):
        lo = min(lo, W[i * n + i])
        hi = max(hi, W[i * n + i])
        cmin = min(cmin, c[i])
    if lo <= 0:
        fail("K = {!m} must be positive definite (smallest eigenvalue of its symmetric part is {:.4g} <= 0)",
             K, lo)
    if cmin <= hi:
        fail("c = {!l} must exceed K (the baseline needs c > K > 0): min c = {:g} <= largest eigenvalue of "
             "K = {:g}", c, cmin, hi)
