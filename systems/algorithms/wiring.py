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

import math

from blocks import (Block, Diagram, DiagramError, Integrator, Oscillator, Product, PulseGain, PulseGainRate,
                    Sum, TransportDelay)
from blocks.dither import Dither
from blocks.exp_gamma_filter import ExpGammaFilter
from blocks.exp_z_filter import ExpZFilter
from blocks.gamma_filter import GammaFilter
from blocks.hessian_filter import HessianFilter
from blocks.reciprocal import Reciprocal
from blocks.saturating_integrator import SaturatingIntegrator
from blocks.start_gate import StartGate
from blocks.z_filter import ZFilter

MONITORS = ("theta_hat", "z", "Gamma", "H_hat", "theta")


def _shapes(n):
    return ((), ()) if n is None else ((n,), (n, n))


def _demodulation_and_actuation(d: Diagram, dither: Dither | None, vec, mat, washout: Block | None = None):
    """Dither, M y and N y products, theta = theta_hat + S; the input y. dither None: the
    averaged system, whose inputs are the averages My and Ny themselves, and theta = theta_hat.
    washout (a blocks.washout.Washout): y passes it before the products."""
    if dither is None:
        d.add("My", Sum("+", vec))
        d.add("Ny", Sum("+", mat))
        d.add("theta", Sum("+", vec))
        d.expose_input("My", ["My.u1"])
        d.expose_input("Ny", ["Ny.u1"])
        d.connect("theta_hat.y", "theta.u1")
        return
    d.add("dither", dither)
    d.add("My", Product(vec, ()))
    d.add("Ny", Product(mat, ()))
    d.add("theta", Sum("++", vec))
    if washout is None:
        d.expose_input("y", ["My.b", "Ny.b"])
    else:
        d.add("washout", washout)
        d.expose_input("y", ["washout.u"])
        d.connect("washout.y", "My.b")
        d.connect("washout.y", "Ny.b")
    d.connect("dither.M", "My.a")
    d.connect("dither.N", "Ny.a")
    d.connect("theta_hat.y", "theta.u1")
    d.connect("dither.S", "theta.u2")


def add_pulse_gains(d: Diagram, T: float, zeta0, xi0, start: float = 0.0) -> dict:
    """Figure 4: the oscillators of periods T and 2T and their pulse gains K_T, L_T, K_2T.

    Returns the signals that carry K_T, L_T and K_2T (keys "K_T", "L_T", "K_2T").
    start > 0 (a late start, see ``add_start_gate``): the oscillators begin at zeta0 and
    xi0 rotated back by start, so that they pass through zeta0, xi0 at t = start, and
    the three gains are multiplied by the gate g (0 before start, 1 after).
    """
    if start > 0:
        zeta0, xi0 = rotate_back(zeta0, T, start), rotate_back(xi0, 2 * T, start)
    d.add("osc_T", Oscillator(T, zeta0, name="zeta0"))
    d.add("K_T", PulseGain(T))
    d.add("L_T", PulseGainRate(T))
    d.add("osc_2T", Oscillator(2 * T, xi0, name="xi0"))
    d.add("K_2T", PulseGain(2 * T))
    d.connect("osc_T.x1", "K_T.chi1")
    d.connect("osc_T.x1", "L_T.chi1")
    d.connect("osc_T.x2", "L_T.chi2")
    d.connect("osc_2T.x1", "K_2T.chi1")
    out = {"K_T": "K_T.K", "L_T": "L_T.L", "K_2T": "K_2T.K"}
    if start > 0:
        for key, src in list(out.items()):
            out[key] = gated(d, f"{key}_on", src)
    return out


def rotate_back(chi0, tau: float, start: float) -> tuple:
    """The oscillator state at t = 0 that reaches chi0 at t = start under chi' = R(pi/tau) chi."""
    c, s = math.cos(math.pi * start / tau), math.sin(math.pi * start / tau)
    x1, x2 = float(chi0[0]), float(chi0[1])
    return (c * x1 - s * x2, s * x1 + c * x2)


def add_start_gate(d: Diagram, start: float):
    """The gate g of a late start (blocks.start_gate.StartGate), as block "start_gate"."""
    d.add("start_gate", StartGate(start))


def gated(d: Diagram, block: str, source: str, shape=()) -> str:
    """source * g through a Product named ``block``; returns the gated signal."""
    d.add(block, Product(shape, ()))
    d.connect(source, f"{block}.a")
    d.connect("start_gate.g", f"{block}.b")
    return f"{block}.y"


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


def khv_diagram(name: str, dither: Dither | None, *, T: float, D: float, zeta0, xi0, theta0, z0,
                Gamma0, H_hat0, n=None, start_delay: float = 0.0, theta_bounds=None,
                washout: Block | None = None) -> Diagram:
    """KHV PT-ES controller subsystem: input y; outputs theta, theta_hat, z, Gamma, H_hat.

    start_delay > 0: the algorithm starts at t = start_delay (the remedy for a plant
    whose map saw no dither before t = 0, see ScalarKHV.start_delay): the pulse gains
    and the learning law theta_hat' = z are multiplied by a StartGate, the oscillators
    reach zeta0, xi0 at start_delay, and ``dither`` must run on the same clock
    (Dither(..., t_start=start_delay)). Every state then rests at its initial value on
    [0, start_delay), and the delays fill with those constant values, as the constant
    initial functions say. start_delay = 0 builds exactly the paper's diagram.
    dither None: the averaged controller, with the inputs My and Ny instead of y
    (systems.algorithms.averaged.averaged_map_khv).
    theta_bounds (lo, hi): theta_hat is a SaturatingIntegrator kept in [lo, hi]
    (actuator bounds with anti-windup, docs/practice.md); None: the paper's Integrator.
    washout: a high-pass filter on y before the demodulation (blocks.washout.Washout), for a
    plant with dynamics (docs/theory.md section 12); None: the paper's loop.
    """
    vec, mat = _shapes(n)
    d = Diagram(name)
    if start_delay > 0:
        if abs(dither.t_start - start_delay) > 1e-12 * max(1.0, start_delay):
            raise ValueError(f"the dither starts at t_start = {dither.t_start!r}, the algorithm at "
                             f"start_delay = {start_delay!r}: they must agree")
        add_start_gate(d, start_delay)
    gains = add_pulse_gains(d, T, zeta0, xi0, start_delay)
    # Figure 5: the three filters and their delays
    d.add("z_filter", ZFilter(z0))
    d.add("theta_hat", Integrator(theta0) if theta_bounds is None
          else SaturatingIntegrator(theta0, *theta_bounds))
    d.add("z_T", TransportDelay(T, vec, history=z0))
    d.add("theta_hat_T", TransportDelay(T, vec, history=theta0))
    d.add("H_hat_filter", HessianFilter(H_hat0))
    d.add("Gamma_filter", GammaFilter(Gamma0))
    d.add("H_hat_2T", TransportDelay(2 * T, mat, history=H_hat0))
    _demodulation_and_actuation(d, dither, vec, mat, washout)

    # z-filter
    d.connect(gains["K_T"], "z_filter.K")
    d.connect(gains["L_T"], "z_filter.L")
    d.connect("z_filter.z", "z_T.u")
    d.connect("z_T.y", "z_filter.z_T")
    d.connect("theta_hat.y", "theta_hat_T.u")
    d.connect("theta_hat_T.y", "z_filter.theta_T")
    _theta_hat_D(d, D, theta0, vec, "z_filter.theta_D")
    d.connect("Gamma_filter.Gamma", "z_filter.Gamma")
    d.connect("My.y", "z_filter.My")
    if start_delay > 0:
        d.connect(gated(d, "z_on", "z_filter.z", vec), "theta_hat.u")
    else:
        d.connect("z_filter.z", "theta_hat.u")
    # H_hat- and Gamma-filters
    d.connect(gains["K_2T"], "H_hat_filter.K")
    d.connect("H_hat_filter.H", "H_hat_2T.u")
    d.connect("H_hat_2T.y", "H_hat_filter.H_delayed")
    d.connect("Ny.y", "H_hat_filter.Ny")
    d.connect(gains["K_2T"], "Gamma_filter.K")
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


def check_plant(plant, theta_shape: tuple, loop: str) -> None:
    """A plant is any Block or Diagram with the one input theta (shape ``theta_shape``, the
    controller's theta) and an output y of shape (); ValueError naming the plant, the port and
    the shape expected otherwise."""
    if not isinstance(plant, Block):
        raise DiagramError(f"{loop}: plant = {plant!r} is a {type(plant).__name__}, not a Block or Diagram "
                           f"(a plant has the input theta of shape {theta_shape} and the output y of shape ())")
    who = f"plant {type(plant).__name__}" + (f" {plant.name!r}" if isinstance(getattr(plant, "name", None), str)
                                             else "")
    want = {"input": ("theta", theta_shape, plant.inputs, "the controller's theta"),
            "output": ("y", (), plant.outputs, "the measured output y")}
    for kind, (port, shape, ports, what) in want.items():
        if port not in ports:
            raise DiagramError(f"{loop}: {who} has no {kind} {port!r} ({kind}s {list(ports)}); a plant needs "
                               f"the {kind} {port!r} of shape {shape} ({what})")
        if tuple(ports[port]) != tuple(shape):
            raise DiagramError(f"{loop}: {who}: {kind} {port!r} has shape {tuple(ports[port])}, expected "
                               f"{shape} ({what})")
    extra = [k for k in plant.inputs if k != "theta"]
    if extra:
        raise DiagramError(f"{loop}: {who} has the inputs {list(plant.inputs)}: a plant takes theta only "
                           f"({extra} would be left unconnected)")


def loop_with_plant(name: str, controller: Diagram, plant, theta_shape: tuple = ()) -> Diagram:
    """Controller + plant (checked by ``check_plant``) in feedback; exports the monitors and y."""
    check_plant(plant, theta_shape, name)
    loop = Diagram(name)
    loop.add("ctrl", controller)
    loop.add("plant", plant)
    loop.connect("ctrl.theta", "plant.theta")
    loop.connect("plant.y", "ctrl.y")
    for out in MONITORS:
        loop.expose_output(out, f"ctrl.{out}")
    loop.expose_output("y", "plant.y")
    return loop


def needs_map(p, map_cls, builder: str):
    """The plant of ``closed_loop(p)`` without plant=: p must be a loop set (the controller's
    set with the paper's map); ValueError saying what to pass otherwise."""
    if not isinstance(p, map_cls):
        raise ValueError(f"{builder}(p): {type(p).__name__} is a controller's parameter set and carries no map: "
                         f"give plant=... (any block with input theta and output y, e.g. "
                         f"systems.plants.custom.delayed_plant) or a loop set with the paper's map "
                         f"({type(p).__name__}Loop of systems.params.loops)")
