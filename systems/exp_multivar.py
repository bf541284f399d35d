"""Multivariable exponential Newton ES baseline, delay-free map (SPEC section 6).

    theta_hat' = z
    z_i'       = -c_i ( z_i + [K Gamma M y]_i )                 (D = 0 form of [eq:Newton_ES_static_maps2V2])
    Gamma'     = w_r Gamma - w_r Gamma N y Gamma                (n x n form of [eq:Newton_ES_static_maps3V2])
    theta      = theta_hat + S,   S_i = a_i sin(omega_i t)
"""
from __future__ import annotations

from blocks import Diagram, Integrator, Product, Sum
from blocks.delayed_map import DelayedMap
from blocks.dither import Dither
from blocks.exp_gamma_filter import ExpGammaFilter
from blocks.exp_z_filter import ExpZFilter
from blocks.reciprocal import Reciprocal

from .params_multivar import MultivarExp

__all__ = ["MultivarExp", "exp_multivar_controller", "exp_multivar_closed_loop"]


def exp_multivar_controller(p: MultivarExp) -> Diagram:
    """Controller subsystem: input y; outputs theta, theta_hat, z, Gamma, H_hat (= inv(Gamma))."""
    n = p.n
    vec, mat = (n,), (n, n)
    d = Diagram("exp_multivar")
    d.add("dither", Dither(p.a, p.frequencies, D=0.0))
    d.add("My", Product(vec, ()))
    d.add("Ny", Product(mat, ()))
    d.add("z_filter", ExpZFilter(p.z0, p.c, p.K))
    d.add("theta_hat", Integrator(p.theta0))
    d.add("Gamma_filter", ExpGammaFilter(p.Gamma0, p.w_r))
    d.add("H_hat", Reciprocal(mat))
    d.add("theta", Sum("++", vec))

    d.expose_input("y", ["My.b", "Ny.b"])
    d.connect("dither.M", "My.a")
    d.connect("dither.N", "Ny.a")
    d.connect("theta_hat.y", "z_filter.theta")
    d.connect("theta_hat.y", "z_filter.theta_D")         # delay-free: the predictor terms cancel
    d.connect("Gamma_filter.Gamma", "z_filter.Gamma")
    d.connect("My.y", "z_filter.My")
    d.connect("z_filter.z", "theta_hat.u")
    d.connect("Ny.y", "Gamma_filter.Ny")
    d.connect("Gamma_filter.Gamma", "H_hat.u")
    d.connect("theta_hat.y", "theta.u1")
    d.connect("dither.S", "theta.u2")

    d.expose_output("theta", "theta.y")
    d.expose_output("theta_hat", "theta_hat.y")
    d.expose_output("z", "z_filter.z")
    d.expose_output("Gamma", "Gamma_filter.Gamma")
    d.expose_output("H_hat", "H_hat.y")
    return d


def exp_multivar_closed_loop(p: MultivarExp, controller: Diagram | None = None) -> Diagram:
    loop = Diagram("exp_multivar_loop")
    loop.add("ctrl", controller if controller is not None else exp_multivar_controller(p))
    loop.add("plant", DelayedMap(0.0, p.y_star, p.theta_star, p.H_star))
    loop.connect("ctrl.theta", "plant.theta")
    loop.connect("plant.y", "ctrl.y")
    for name in ("theta_hat", "z", "Gamma", "H_hat", "theta"):
        loop.expose_output(name, f"ctrl.{name}")
    loop.expose_output("y", "plant.y")
    return loop
