"""KHV PT multivariable ES, delay-free map  [eq:Newton_ES_static_maps*_prescribed-pointwise_MULTIVAR].

    theta_hat' = z
    z'         = -2 K_T z(t - T) + L_T [theta_hat(t) - theta_hat(t - T) - Gamma M y]
    Gamma'     =  K_2T Gamma [H_hat(t - 2T) - N y] Gamma          (n x n)
    H_hat'     = -K_2T [H_hat(t - 2T) - N y]                      (n x n)
    theta      = theta_hat + S,   S_i = a_i sin(omega_i t)

The same wiring as the scalar diagram (Figures 4 and 5) with vector and matrix
wires: the map is delay-free, so the z-filter's theta_D input is theta_hat itself.
"""
from __future__ import annotations

from blocks import Diagram, Integrator, Oscillator, Product, PulseGain, PulseGainRate, Sum, TransportDelay
from blocks.delayed_map import DelayedMap
from blocks.dither import Dither
from blocks.gamma_filter import GammaFilter
from blocks.hessian_filter import HessianFilter
from blocks.z_filter import ZFilter

from .params_multivar import MultivarKHV

__all__ = ["MultivarKHV", "khv_multivar_controller", "multivar_closed_loop"]


def khv_multivar_controller(p: MultivarKHV) -> Diagram:
    """Controller subsystem: input y; outputs theta, theta_hat, z (n), Gamma, H_hat (n x n)."""
    n, T = p.n, p.T
    vec, mat = (n,), (n, n)
    d = Diagram("khv_multivar")
    # blocks (Figure 4: dither, oscillators and gains; Figure 5: the three filters)
    d.add("dither", Dither(p.a, p.frequencies, D=0.0))
    d.add("osc_T", Oscillator(T, p.zeta0, name="zeta0"))
    d.add("K_T", PulseGain(T))
    d.add("L_T", PulseGainRate(T))
    d.add("osc_2T", Oscillator(2 * T, p.xi0, name="xi0"))
    d.add("K_2T", PulseGain(2 * T))
    d.add("My", Product(vec, ()))
    d.add("Ny", Product(mat, ()))
    d.add("z_filter", ZFilter(p.z0))
    d.add("theta_hat", Integrator(p.theta0))
    d.add("z_T", TransportDelay(T, vec, history=p.z0))
    d.add("theta_hat_T", TransportDelay(T, vec, history=p.theta0))
    d.add("H_hat_filter", HessianFilter(p.H_hat0))
    d.add("Gamma_filter", GammaFilter(p.Gamma0))
    d.add("H_hat_2T", TransportDelay(2 * T, mat, history=p.H_hat0))
    d.add("theta", Sum("++", vec))

    # wires
    d.connect("osc_T.x1", "K_T.chi1")
    d.connect("osc_T.x1", "L_T.chi1")
    d.connect("osc_T.x2", "L_T.chi2")
    d.connect("osc_2T.x1", "K_2T.chi1")
    d.expose_input("y", ["My.b", "Ny.b"])
    d.connect("dither.M", "My.a")
    d.connect("dither.N", "Ny.a")
    # z-filter
    d.connect("K_T.K", "z_filter.K")
    d.connect("L_T.L", "z_filter.L")
    d.connect("z_filter.z", "z_T.u")
    d.connect("z_T.y", "z_filter.z_T")
    d.connect("theta_hat.y", "theta_hat_T.u")
    d.connect("theta_hat_T.y", "z_filter.theta_T")
    d.connect("theta_hat.y", "z_filter.theta_D")          # delay-free map: theta_hat(t)
    d.connect("Gamma_filter.Gamma", "z_filter.Gamma")
    d.connect("My.y", "z_filter.My")
    d.connect("z_filter.z", "theta_hat.u")
    # H_hat- and Gamma-filters
    d.connect("K_2T.K", "H_hat_filter.K")
    d.connect("H_hat_filter.H", "H_hat_2T.u")
    d.connect("H_hat_2T.y", "H_hat_filter.H_delayed")
    d.connect("Ny.y", "H_hat_filter.Ny")
    d.connect("K_2T.K", "Gamma_filter.K")
    d.connect("H_hat_2T.y", "Gamma_filter.H_delayed")
    d.connect("Ny.y", "Gamma_filter.Ny")
    # actuation theta = theta_hat + S
    d.connect("theta_hat.y", "theta.u1")
    d.connect("dither.S", "theta.u2")

    d.expose_output("theta", "theta.y")
    d.expose_output("theta_hat", "theta_hat.y")
    d.expose_output("z", "z_filter.z")
    d.expose_output("Gamma", "Gamma_filter.Gamma")
    d.expose_output("H_hat", "H_hat_filter.H")
    return d


def multivar_closed_loop(p: MultivarKHV, controller: Diagram | None = None) -> Diagram:
    """Controller + static map y = y* + 1/2 (theta - theta*)^T H* (theta - theta*)."""
    loop = Diagram("khv_multivar_loop")
    loop.add("ctrl", controller if controller is not None else khv_multivar_controller(p))
    loop.add("plant", DelayedMap(0.0, p.y_star, p.theta_star, p.H_star))
    loop.connect("ctrl.theta", "plant.theta")
    loop.connect("plant.y", "ctrl.y")
    for name in ("theta_hat", "z", "Gamma", "H_hat", "theta"):
        loop.expose_output(name, f"ctrl.{name}")
    loop.expose_output("y", "plant.y")
    return loop
