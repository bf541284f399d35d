"""Plants with dynamics: Hammerstein and Wiener plants (docs/practice.md, "Plant dynamics").

    hammerstein(sys, ...)     y = G[Q(theta(t - D))]         (the map, then an LTI system G)
    wiener(sys, ...)          y = Q((G theta)(t - D))        (an LTI system G, then the map)
    behind(plant, sys, y0)    y = G[plant(theta)]            (any plant, then G)

G is any control.TransferFunction or StateSpace (SISO) with G(0) = 1 for the
optimiser to stay theta*; it starts in the steady state of its initial input. ``history``
is the map's input on [-D, 0) ('paper' or 'hold', required when D > 0: see DelayedMap).
``dynamic_plant`` builds either of them from a parameter set with a lag tau_lag.
"""
from __future__ import annotations

import numpy as np

from blocks import Diagram
from blocks.lti_system import LTISystem
from systems.params.validate import positive
from systems.plants.maps import map_plant, measured


def steady_state(lti: LTISystem, u0: float) -> np.ndarray:
    """x0 = -A^-1 B u0 (the state at rest under the constant input u0); zeros if A is singular."""
    A, B = np.asarray(lti.sys.A, float), np.asarray(lti.sys.B, float)
    if A.size == 0:
        return np.zeros(0)
    try:
        return -np.linalg.solve(A, B[:, 0] * u0)
    except np.linalg.LinAlgError:
        return np.zeros(A.shape[0])


def _lti(sys, u0):
    probe = LTISystem(sys)
    if probe.inputs["u"] != () or probe.outputs["y"] != ():
        raise ValueError(f"sys = {sys!r} must be SISO (one input, one output) for a scalar plant")
    return LTISystem(sys, x0=steady_state(probe, u0) if probe.order else None)


def hammerstein(sys, D, y_star, theta_star, H_star, theta_history=0.0, history=None, a=None,
                omega=None, dither_D=None, name: str = "plant") -> Diagram:
    """Input theta, output y = G[Q(theta(t - D))]; G at rest at Q(theta_history)."""
    d = Diagram(name)
    d.add("map", map_plant(D, y_star, theta_star, H_star, theta_history, history, a, omega, dither_D,
                           name="map"))
    q0 = y_star + 0.5 * H_star * (float(theta_history) - theta_star) ** 2
    d.add("lti", _lti(sys, q0))
    d.expose_input("theta", ["map.theta"])
    d.connect("map.y", "lti.u")
    d.expose_output("y", "lti.y")
    return d


def wiener(sys, D, y_star, theta_star, H_star, theta_history=0.0, history=None, a=None,
           omega=None, dither_D=None, name: str = "plant") -> Diagram:
    """Input theta, output y = Q((G theta)(t - D)); G at rest at theta_history."""
    d = Diagram(name)
    d.add("lti", _lti(sys, float(theta_history)))
    d.add("map", map_plant(D, y_star, theta_star, H_star, theta_history, history, a, omega, dither_D,
                           name="map"))
    d.expose_input("theta", ["lti.u"])
    d.connect("lti.y", "map.theta")
    d.expose_output("y", "map.y")
    return d


def behind(plant, sys, y0: float, name: str = "plant") -> Diagram:
    """Input theta, output y = G[plant(theta)]: any plant (input theta, output y) followed by the
    SISO LTI system G, at rest at y0 (the plant's output where it starts)."""
    d = Diagram(name)
    d.add("static", plant)
    d.add("lti", _lti(sys, float(y0)))
    d.expose_input("theta", ["static.theta"])
    d.connect("static.y", "lti.u")
    d.expose_output("y", "lti.y")
    return d


def lag(tau: float):
    """The first-order lag 1/(tau s + 1) as a control.TransferFunction."""
    import control
    return control.tf([1.0], [positive("tau_lag", tau), 1.0])


def dynamic_plant(kind: str, q, sys=None, D=None, dither_D=None, theta_history=None):
    """The Hammerstein or Wiener plant of parameter set q (LagKHV or LagMapPlant), noise included."""
    build = {"hammerstein": hammerstein, "wiener": wiener}[kind]
    th = q.theta0 if theta_history is None else theta_history
    plant = build(lag(q.tau_lag) if sys is None else sys, q.D if D is None else D, q.y_star,
                  q.theta_star, q.H_star, th, q.map_history, q.a, q.omega, dither_D,
                  name="process" if q.noise > 0 else "plant")
    return measured(plant, q)
