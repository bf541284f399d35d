"""The wiring shared by the scalar and the multivariable controllers.

KHV PT-ES, Figures 4 and 5 of the paper (shape () for the scalar form of
[eq:Newton_ES_static_maps*_prescribed-pointwise*], (n,) and (n, n) for
[eq:*_MULTIVAR]):

    theta_hat' = z
    z'         = -2 K_T z(t - T) + L_T [theta_hat(t - D) - theta_hat(t - T) - Gamma M y]
    Gamma'     =  K_2T Gamma [H_hat(t - 2T) - N y] Gamma
    H_hat'     = -K_2T [H_hat(t - 2T) - N y]
    theta      = theta_hat + S

and the exponential baseline [eq:Newton_ES_static_maps1V2-3V2] (D = 0 removes
its predictor terms). Blocks first, then wires by port name.
"""
from __future__ import annotations

from blocks import (Diagram, Integrator, Oscillator, Product, PulseGain, PulseGainRate, Sum,
                    TransportDelay)
from blocks.delayed_map import DelayedMap
from blocks.dither import Dither
from blocks.exp_gamma_filter import ExpGammaFilter
from blocks.exp_z_filter import ExpZFilter
from blocks.gamma_filter import GammaFilter
from blocks.hessian_filter import HessianFilter
from blocks.reciprocal import Reciprocal
from blocks.z_filter import ZFilter

MONITORS = ("theta_hat", "z", "Gamma", "H_hat", "theta")


def _shapes(n):
    return ((), ()) if n is None else ((n,), (n, n))


def _demodulation_and_actuation(d: Diagram, dither: Dither, vec, mat):
    """Dither, M y and N y products, theta = theta_hat + S; the input y."""
    d.add("dither", dither)
    d.add("My", Product(vec, ()))
    d.add("Ny", Product(mat, ()))
    d.add("theta", Sum("++", vec))
    d.expose_input("y", ["My.b", "Ny.b"])
    d.connect("dither.M", "My.a")
    d.connect("dither.N", "Ny.a")
    d.connect("theta_hat.y", "theta.u1")
    d.connect("dither.S", "theta.u2")


def add_pulse_gains(d: Diagram, T: float, zeta0, xi0):
    """Figure 4: the oscillators of periods T and 2T and their pulse gains K_T, L_T, K_2T."""
    d.add("osc_T", Oscillator(T, zeta0, name="zeta0"))
    d.add("K_T", PulseGain(T))
    d.add("L_T", PulseGainRate(T))
    d.add("osc_2T", Oscillator(2 * T, xi0, name="xi0"))
    d.add("K_2T", PulseGain(2 * T))
    d.connect("osc_T.x1", "K_T.chi1")
    d.connect("osc_T.x1", "L_T.chi1")
    d.connect("osc_T.x2", "L_T.chi2")
    d.connect("osc_2T.x1", "K_2T.chi1")


def connect_delayed(d: Diagram, block: str, D: float, history, source: str, target: str, shape=()):
    """source(t - D) into ``target``: a transport delay named ``block``, or a wire when D = 0."""
    if D > 0:
        d.add(block, TransportDelay(D, shape, history=history))
        d.connect(source, f"{block}.u")
        d.connect(f"{block}.y", target)
    else:
        d.connect(source, target)


def _theta_hat_D(d: Diagram, D: float, theta0, vec, target: str):
    """theta_hat(t - D) into ``target``."""
    connect_delayed(d, "theta_hat_D", D, theta0, "theta_hat.y", target, vec)


def _expose_monitors(d: Diagram, H_hat_source: str):
    d.expose_output("theta", "theta.y")
    d.expose_output("theta_hat", "theta_hat.y")
    d.expose_output("z", "z_filter.z")
    d.expose_output("Gamma", "Gamma_filter.Gamma")
    d.expose_output("H_hat", H_hat_source)


def khv_diagram(name: str, dither: Dither, *, T: float, D: float, zeta0, xi0, theta0, z0,
                Gamma0, H_hat0, n=None) -> Diagram:
    """KHV PT-ES controller subsystem: input y; outputs theta, theta_hat, z, Gamma, H_hat."""
    vec, mat = _shapes(n)
    d = Diagram(name)
    add_pulse_gains(d, T, zeta0, xi0)
    # Figure 5: the three filters and their delays
    d.add("z_filter", ZFilter(z0))
    d.add("theta_hat", Integrator(theta0))
    d.add("z_T", TransportDelay(T, vec, history=z0))
    d.add("theta_hat_T", TransportDelay(T, vec, history=theta0))
    d.add("H_hat_filter", HessianFilter(H_hat0))
    d.add("Gamma_filter", GammaFilter(Gamma0))
    d.add("H_hat_2T", TransportDelay(2 * T, mat, history=H_hat0))
    _demodulation_and_actuation(d, dither, vec, mat)

    # z-filter
    d.connect("K_T.K", "z_filter.K")
    d.connect("L_T.L", "z_filter.L")
    d.connect("z_filter.z", "z_T.u")
    d.connect("z_T.y", "z_filter.z_T")
    d.connect("theta_hat.y", "theta_hat_T.u")
    d.connect("theta_hat_T.y", "z_filter.theta_T")
    _theta_hat_D(d, D, theta0, vec, "z_filter.theta_D")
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
    _expose_monitors(d, "H_hat_filter.H")
    return d


def exp_diagram(name: str, dither: Dither, *, D: float, theta0, z0, Gamma0, c, K, w_r,
                n=None) -> Diagram:
    """Exponential Newton ES controller subsystem; H_hat = 1/Gamma (inv(Gamma))."""
    vec, mat = _shapes(n)
    d = Diagram(name)
    d.add("z_filter", ExpZFilter(z0, c, K))
    d.add("theta_hat", Integrator(theta0))
    d.add("Gamma_filter", ExpGammaFilter(Gamma0, w_r))
    d.add("H_hat", Reciprocal(mat))
    _demodulation_and_actuation(d, dither, vec, mat)

    d.connect("theta_hat.y", "z_filter.theta")
    _theta_hat_D(d, D, theta0, vec, "z_filter.theta_D")
    d.connect("Gamma_filter.Gamma", "z_filter.Gamma")
    d.connect("My.y", "z_filter.My")
    d.connect("z_filter.z", "theta_hat.u")
    d.connect("Ny.y", "Gamma_filter.Ny")
    d.connect("Gamma_filter.Gamma", "H_hat.u")
    _expose_monitors(d, "H_hat.y")
    return d


def loop_with_map(name: str, controller: Diagram, *, D: float, y_star, theta_star, H_star,
                  theta_history=0.0) -> Diagram:
    """Controller + DelayedMap plant y = Q(theta(t - D)); exports the monitors and y."""
    loop = Diagram(name)
    loop.add("ctrl", controller)
    loop.add("plant", DelayedMap(D, y_star, theta_star, H_star, theta_history=theta_history))
    loop.connect("ctrl.theta", "plant.theta")
    loop.connect("plant.y", "ctrl.y")
    for out in MONITORS:
        loop.expose_output(out, f"ctrl.{out}")
    loop.expose_output("y", "plant.y")
    return loop
