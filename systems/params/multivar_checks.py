"""The checks of the multivariable parameter sets (``systems.params.multivar``), in the
translatable subset (vectors and matrices arrive flat; see ``systems.params.checking``)."""
from __future__ import annotations

from blocks.oscillator import on_circle
from blocks.saturating_integrator import vector_bounds

from systems.params.derived import khv_T
from systems.params.rules import (comm_step_rule, delay_rule, dt_rule, finite, finite_vector, matrix_hessian_start,
                                  noise_rule, nonnegative, positive, positive_channels, positive_definite_gain,
                                  positive_entries, symmetric, time_scales, washout_rule)


def lowest(v):
    lo = v[0]
    for i in range(v.shape[0]):
        lo = min(lo, v[i])
    return lo


def highest(v):
    hi = v[0]
    for i in range(v.shape[0]):
        hi = max(hi, v[i])
    return hi


def multivar_period(T, T_given, T_star, zeta0, xi0):
    """T as given, else T*/(4 - delta_zeta + c) [eq:characteriation_T_for_D=0_MULTIVAR]."""
    if T_given:
        return T
    return khv_T(T_star, 0.0, zeta0[0], zeta0[1], xi0[0], xi0[1])


def multivar_khv_checks(theta0, z0, a, omega, Gamma0, Gamma0_given, H_hat0, H_hat0_given, theta_min, theta_max,
                        T_star, zeta0, xi0, T, T_given, multipliers, washout, omega_h, omega_h_given, G1_gain,
                        G1_phase, G2_gain, G2_phase, Gd_gain, Gd_phase):
    finite_vector("theta0", theta0)
    finite_vector("z0", z0)
    positive_channels("a", a)
    positive("omega", omega)
    matrix_hessian_start(Gamma0, Gamma0_given, H_hat0, H_hat0_given)
    vector_bounds(theta_min, theta_max, a, theta0)
    positive("T_star", T_star)
    on_circle("zeta0", zeta0)
    on_circle("xi0", xi0)
    if T_given:
        positive("T", T)
    time_scales(lowest(multipliers) * omega, 0.0, multivar_period(T, T_given, T_star, zeta0, xi0))
    washout_rule(washout, omega_h, omega_h_given, lowest(multipliers) * omega)
    positive_channels("G1_gain", G1_gain)
    finite_vector("G1_phase", G1_phase)
    positive_entries("G2_gain", G2_gain)
    symmetric("G2_gain", G2_gain)
    symmetric("G2_phase", G2_phase)
    positive_entries("Gd_gain", Gd_gain)
    symmetric("Gd_gain", Gd_gain)
    symmetric("Gd_phase", Gd_phase)


def multivar_khv_dt(dt, dither, omega, multipliers, T, T_given, T_star, zeta0, xi0):
    dt_rule(dt, highest(multipliers) * omega if dither else 0.0)
    delay_rule(dt, "T", multivar_period(T, T_given, T_star, zeta0, xi0))


def multivar_comm(h, omega, multipliers):
    """The communication step of an FMU of a multivariable controller (its highest dither)."""
    comm_step_rule(h, highest(multipliers) * omega)


def multivar_exp_checks(theta0, z0, a, omega, Gamma0, Gamma0_given, H_hat0, H_hat0_given, c, K, w_r):
    finite_vector("theta0", theta0)
    finite_vector("z0", z0)
    positive_channels("a", a)
    positive("omega", omega)
    matrix_hessian_start(Gamma0, Gamma0_given, H_hat0, H_hat0_given)
    finite_vector("c", c)
    positive("w_r", w_r)
    positive_channels("c", c)
    positive_definite_gain(K, c)


def multivar_exp_dt(dt, dither, omega, multipliers):
    dt_rule(dt, highest(multipliers) * omega if dither else 0.0)


def multivar_map_plant_checks(noise, noise_dt, D, y_star, theta_star, H_star, theta_history):
    noise_rule(noise, noise_dt)
    nonnegative("D", D)
    finite("y_star", y_star)
    finite_vector("theta_star", theta_star)
    symmetric("H_star", H_star)
    finite_vector("theta_history", theta_history)
