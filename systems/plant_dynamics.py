"""Closed loops of the scalar KHV PT-ES with plant dynamics: Hammerstein and Wiener plants.

    hammerstein:  y = G[Q(theta(t - D_plant))]      wiener:  y = Q((G theta)(t - D_plant))

G defaults to the first-order lag 1/(tau_lag s + 1); the Python API takes any
SISO control.TransferFunction or StateSpace with G(0) = 1 (``sys=``). What
becomes of the paper's guarantee (docs/practice.md, "Plant dynamics"): the
demodulated gradient is scaled by g1 = Re G(j omega) and the Hessian by
g2 = Re G(2j omega) (Hammerstein) or Re G(j omega)^2 (Wiener); the Newton step
is scaled by r = g1/g2, the dead-beat becomes a contraction by |1 - r| per step
of the scheme, which needs 0 < r < 2 (first-order lag: omega tau_lag < 1/sqrt(2)
Hammerstein, < 1/sqrt(3) Wiener).
"""
from __future__ import annotations

from dataclasses import dataclass

from . import practice_params as pp
from .khv_scalar import khv_controller
from .params import MapPlant, ScalarKHV
from .plants import hammerstein, measured, wiener
from .validate import positive
from .wiring import loop_with_map


def lag(tau: float):
    """The first-order lag 1/(tau s + 1) as a control.TransferFunction."""
    import control
    return control.tf([1.0], [positive("tau_lag", tau), 1.0])


@dataclass
class LagKHV(ScalarKHV):
    """ScalarKHV with a plant lag tau_lag (scenarios hammerstein and wiener)."""
    tau_lag: float = pp.tau_lag()

    def __post_init__(self):
        super().__post_init__()
        self.tau_lag = positive("tau_lag", self.tau_lag)


@dataclass
class LagMapPlant(MapPlant):
    """MapPlant with a first-order lag (the HammersteinPlant and WienerPlant FMUs)."""
    tau_lag: float = pp.tau_lag(fmu="plant")

    def __post_init__(self):
        super().__post_init__()
        self.tau_lag = positive("tau_lag", self.tau_lag)


def dynamic_plant(kind: str, q, sys=None, D=None, dither_D=None, theta_history=None):
    """The Hammerstein or Wiener plant of parameter set q (LagKHV or LagMapPlant), noise included."""
    build = {"hammerstein": hammerstein, "wiener": wiener}[kind]
    th = q.theta0 if theta_history is None else theta_history
    plant = build(lag(q.tau_lag) if sys is None else sys, q.D if D is None else D, q.y_star,
                  q.theta_star, q.H_star, th, q.map_history, q.a, q.omega, dither_D,
                  name="process" if q.noise > 0 else "plant")
    return measured(plant, q)


def _loop(kind, p: LagKHV, sys=None, controller=None):
    plant = dynamic_plant(kind, p, sys, D=p.D_plant, dither_D=p.D)
    return loop_with_map(f"{kind}_loop", controller if controller is not None else khv_controller(p),
                         D=p.D_plant, y_star=p.y_star, theta_star=p.theta_star, H_star=p.H_star,
                         plant=plant)


def hammerstein_loop(p: LagKHV, sys=None, controller=None):
    """KHV controller + y = G[Q(theta(t - D_plant))], G = sys or 1/(tau_lag s + 1)."""
    return _loop("hammerstein", p, sys, controller)


def wiener_loop(p: LagKHV, sys=None, controller=None):
    """KHV controller + y = Q((G theta)(t - D_plant)), G = sys or 1/(tau_lag s + 1)."""
    return _loop("wiener", p, sys, controller)
