"""The checks of the scalar parameter sets (``systems.params.scalar``), in the translatable subset.

Each set names its functions in ``checks`` and ``dt_checks`` (``systems.params.checking``);
the arguments are its fields by name. The messages are the ValueErrors of the Python sets
and, translated, the refusals of the C FMUs.
"""
from __future__ import annotations

import math

from blocks.engine.messages import fail
from blocks.oscillator import on_circle
from blocks.saturating_integrator import scalar_bounds

from systems.params.derived import alt_factor_value, delta_phase_value, khv_T
from systems.params.rules import (amplitude, comm_step_rule, delay_rule, dt_rule, finite, given_period, noise_rule,
                                  nonnegative, plant_response, positive, scalar_hessian_start, start_delay_rule,
                                  t_star_rule, time_scales, washout_rule)

#: Gamma on [-2T, 0] when neither Gamma0 nor H_hat0 is given (the paper's example)
GAMMA0_DEFAULT = -0.9
#: T of the alternative algorithm when D = 0 and neither T nor T_star is given
ALT_T_DEFAULT = 5.0


def khv_period(T, T_given, T_star, D, zeta0, xi0):
    """T as given, else (2D + T*)/(4 - delta_zeta + c) [eq:characteriation_T]."""
    if T_given:
        return T
    return khv_T(T_star, D, zeta0[0], zeta0[1], xi0[0], xi0[1])


def newton_start(D, a, omega, Gamma0, Gamma0_given, H_hat0, H_hat0_given):
    """What every scalar Newton ES set checks: D >= 0, 0 < a < 1, omega > 0, the Hessian start."""
    nonnegative("D", D)
    amplitude("a", a)
    positive("omega", omega)
    scalar_hessian_start(Gamma0, Gamma0_given, H_hat0, H_hat0_given, GAMMA0_DEFAULT)


def scalar_khv_checks(T_star, D, a, omega, zeta0, xi0, theta0, z0, Gamma0, Gamma0_given, H_hat0, H_hat0_given,
                      T, T_given, start_delay, theta_min, theta_max, washout, omega_h, omega_h_given, G1_gain, G1_phase,
                      G2_gain, G2_phase):
    finite("T_star", T_star)
    finite("theta0", theta0)
    finite("z0", z0)
    newton_start(D, a, omega, Gamma0, Gamma0_given, H_hat0, H_hat0_given)
    start_delay_rule(start_delay, D)
    scalar_bounds(theta_min, theta_max, a, theta0)
    on_circle("zeta0", zeta0)
    on_circle("xi0", xi0)
    if T_given:
        given_period(T, D)
    else:
        t_star_rule(T_star, D, zeta0, xi0)
    time_scales(omega, D, khv_period(T, T_given, T_star, D, zeta0, xi0))
    washout_rule(washout, omega_h, omega_h_given, omega)
    plant_response("G1_gain", G1_gain, "G1_phase", G1_phase)
    plant_response("G2_gain", G2_gain, "G2_phase", G2_phase)


def scalar_khv_dt(dt, dither, omega, D, T, T_given, T_star, zeta0, xi0):
    dt_rule(dt, omega if dither else 0.0)
    period = khv_period(T, T_given, T_star, D, zeta0, xi0)
    delay_rule(dt, "D", D)
    delay_rule(dt, "T", period)
    delay_rule(dt, "2T", 2 * period)


def dither_comm(h, omega):
    """The communication step of an FMU of a scalar controller (its dither omega)."""
    comm_step_rule(h, omega)


def scalar_exp_checks(D, a, omega, theta0, z0, Gamma0, Gamma0_given, H_hat0, H_hat0_given, c, K, w_r):
    finite("theta0", theta0)
    finite("z0", z0)
    newton_start(D, a, omega, Gamma0, Gamma0_given, H_hat0, H_hat0_given)
    positive("c", c)
    positive("K", K)
    if not K < c:
        fail("K = {!r} must be < c = {!r} (the baseline needs c > K > 0)", K, c)
    positive("w_r", w_r)
    if D > 0:
        time_scales(omega, D, math.inf)


def scalar_exp_dt(dt, dither, omega, D):
    dt_rule(dt, omega if dither else 0.0)
    delay_rule(dt, "D", D)


def alt_factor(zeta0, xi0):
    """m with theta_av = 0 from m T on (design.alt_settle_factor)."""
    return alt_factor_value(delta_phase_value(zeta0[0], zeta0[1]), delta_phase_value(xi0[0], xi0[1]))


def alt_period(D, T, T_given, T_star, T_star_given, zeta0, xi0):
    """T of the alternative algorithm: D when D > 0, else T, T_star / m or ALT_T_DEFAULT."""
    if D > 0:
        return D
    if T_given:
        return T
    if T_star_given:
        return T_star / alt_factor(zeta0, xi0)
    return ALT_T_DEFAULT


def alt_khv_checks(T_star, T_star_given, D, a, omega, zeta0, xi0, theta0, Gamma0, Gamma0_given, H_hat0,
                   H_hat0_given, T, T_given):
    finite("theta0", theta0)
    newton_start(D, a, omega, Gamma0, Gamma0_given, H_hat0, H_hat0_given)
    on_circle("zeta0", zeta0)
    on_circle("xi0", xi0)
    m = alt_factor(zeta0, xi0)
    if D > 0:
        if T_given:
            finite("T", T)
            if abs(T - D) > 1e-12 * D:
                fail("T = {!r} must equal D = {!r}: with a map delay the alternative algorithm takes T = D", T, D)
        if T_star_given:
            finite("T_star", T_star)
            if abs(T_star - m * D) > 1e-9 * m * D:
                fail("T_star = {!r} cannot be chosen when D > 0: it is fixed to {:g} D = {:g} (T = D)",
                     T_star, m, m * D)
    elif T_given:
        positive("T", T)
        if T_star_given:
            finite("T_star", T_star)
            if abs(T_star - m * T) > 1e-9 * m * T:
                fail("T_star = {!r} and T = {!r} disagree: T_star = {:g} T = {:g} (give only one of them)",
                     T_star, T, m, m * T)
    elif T_star_given:
        positive("T_star", T_star)
    time_scales(omega, D, alt_period(D, T, T_given, T_star, T_star_given, zeta0, xi0))


def alt_khv_dt(dt, dither, omega, D, T, T_given, T_star, T_star_given, zeta0, xi0):
    dt_rule(dt, omega if dither else 0.0)
    period = alt_period(D, T, T_given, T_star, T_star_given, zeta0, xi0)
    delay_rule(dt, "D", D)
    delay_rule(dt, "T", period)
    delay_rule(dt, "4T", 4 * period)


def integrator_checks(T, x0, zeta0, v, t_v):
    positive("T", T)
    finite("x0", x0)
    finite("v", v)
    positive("t_v", t_v)
    on_circle("zeta0", zeta0)


def integrator_dt(dt, T):
    dt_rule(dt, 0.0)
    delay_rule(dt, "T", T)


def map_plant_checks(noise, noise_dt, D, y_star, theta_star, H_star, theta_history, paper_history, a, omega):
    """The plant FMU's map (paper_history: its map_history is 'paper', which needs the dither)."""
    noise_rule(noise, noise_dt)
    nonnegative("D", D)
    finite("y_star", y_star)
    finite("theta_star", theta_star)
    finite("H_star", H_star)
    finite("theta_history", theta_history)
    if paper_history:
        finite("a", a)
        finite("omega", omega)


def plant_dt(dt, D, noise, noise_dt):
    """A plant's step: its delay D and, with noise, the noise sample time are >= dt."""
    dt_rule(dt, 0.0)
    delay_rule(dt, "D", D)
    if noise > 0:
        delay_rule(dt, "noise_dt", noise_dt)


def lag_checks(tau_lag):
    positive("tau_lag", tau_lag)
