"""Plants of the practical extensions (docs/practice.md): noise on y, the plant's own delay,
Hammerstein and Wiener plants. Wiring only; the maths are in the blocks.

    measured(plant, p)        y = plant.y + n(t)             (MeasurementNoise, when p.noise > 0)
    map_plant(q, D, ...)      y = Q(theta(t - D))            (DelayedMap, as the paper's loop)
    hammerstein(sys, ...)     y = G[Q(theta(t - D))]         (the map, then an LTI system G)
    wiener(sys, ...)          y = Q((G theta)(t - D))        (an LTI system G, then the map)

G is any control.TransferFunction or StateSpace (SISO) with G(0) = 1 for the
optimiser to stay theta*; it starts in the steady state of its initial input.
"""
from __future__ import annotations

import numpy as np

from blocks import Diagram, Sum
from blocks.delayed_map import DelayedMap
from blocks.lti_system import LTISystem
from blocks.measurement_noise import MeasurementNoise


def measured(plant, p, name: str = "plant"):
    """The plant with measurement noise on its output when p.noise > 0; else the plant itself."""
    if p.noise <= 0:
        return plant
    d = Diagram(name)
    d.add("process", plant)
    d.add("noise", MeasurementNoise(p.noise, p.seed, p.noise_dt))
    d.add("y_meas", Sum("++", ()))
    d.expose_input("theta", ["process.theta"])
    d.connect("process.y", "y_meas.u1")
    d.connect("noise.n", "y_meas.u2")
    d.expose_output("y", "y_meas.y")
    return d


def _map_kw(y_star, theta_star, H_star, theta_history, history, a, omega, dither_D):
    kw = dict(y_star=y_star, theta_star=theta_star, H_star=H_star, theta_history=theta_history,
              history=history, dither_D=dither_D)
    if history == "paper":
        kw.update(a=a, omega=omega)
    return kw


def map_plant(D, y_star, theta_star, H_star, theta_history=0.0, history="hold", a=None, omega=None,
              dither_D=None, name: str = "plant") -> DelayedMap:
    """y = Q(theta(t - D)): the paper's plant (dither_D: the controller's D when it differs)."""
    return DelayedMap(D, name=name, **_map_kw(y_star, theta_star, H_star, theta_history, history,
                                              a, omega, dither_D))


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


def hammerstein(sys, D, y_star, theta_star, H_star, theta_history=0.0, history="hold", a=None,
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


def wiener(sys, D, y_star, theta_star, H_star, theta_history=0.0, history="hold", a=None,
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
