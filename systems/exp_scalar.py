"""Exponential delay-compensated Newton ES (baseline; Oliveira, Krstic, Tsubakino 2017).

    theta_hat' = z                                                   [eq:Newton_ES_static_maps1V2]
    z'         = -c z - c K Gamma M y - c K theta_hat + c K theta_hat(t - D)   [..._maps2V2]
    Gamma'     = w_r Gamma - w_r N y Gamma^2                         [eq:Newton_ES_static_maps3V2]
    theta      = theta_hat + S_D

H_hat = 1/Gamma is shown through a Reciprocal block (the baseline has no Hessian filter).
"""
from __future__ import annotations

from blocks import Diagram, Integrator, Product, Sum, TransportDelay
from blocks.delayed_map import DelayedMap
from blocks.dither import Dither
from blocks.exp_gamma_filter import ExpGammaFilter
from blocks.exp_z_filter import ExpZFilter
from blocks.reciprocal import Reciprocal

from .params import ScalarExp

__all__ = ["ScalarExp", "exp_controller", "exp_closed_loop"]


def exp_controller(p: ScalarExp) -> Diagram:
    """Controller subsystem: input y; outputs theta, theta_hat, z, Gamma, H_hat (= 1/Gamma)."""
    d = Diagram("exp")
    d.add("dither", Dither(p.a, p.omega, D=p.D))
    d.add("My", Product())
    d.add("Ny", Product())
    d.add("z_filter", ExpZFilter(p.z0, p.c, p.K))
    d.add("theta_hat", Integrator(p.theta0))
    d.add("Gamma_filter", ExpGammaFilter(p.Gamma0, p.w_r))
    d.add("H_hat", Reciprocal())
    d.add("theta", Sum("++"))

    d.expose_input("y", ["My.b", "Ny.b"])
    d.connect("dither.M", "My.a")
    d.connect("dither.N", "Ny.a")
    d.connect("theta_hat.y", "z_filter.theta")
    if p.D > 0:
        d.add("theta_hat_D", TransportDelay(p.D, history=p.theta0))
        d.connect("theta_hat.y", "theta_hat_D.u")
        d.connect("theta_hat_D.y", "z_filter.theta_D")
    else:
        d.connect("theta_hat.y", "z_filter.theta_D")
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


def exp_closed_loop(p: ScalarExp, controller: Diagram | None = None) -> Diagram:
    """Controller + DelayedMap plant y = Q(theta(t - D)); exports the monitors and y."""
    loop = Diagram("exp_loop")
    loop.add("ctrl", controller if controller is not None else exp_controller(p))
    loop.add("plant", DelayedMap(p.D, p.y_star, p.theta_star, p.H_star, theta_history=p.theta0))
    loop.connect("ctrl.theta", "plant.theta")
    loop.connect("plant.y", "ctrl.y")
    for name in ("theta_hat", "z", "Gamma", "H_hat", "theta"):
        loop.expose_output(name, f"ctrl.{name}")
    loop.expose_output("y", "plant.y")
    return loop
