"""Closed loops of the scalar KHV PT-ES with plant dynamics: Hammerstein and Wiener plants.

    hammerstein:  y = G[Q(theta(t - D_plant))]      wiener:  y = Q((G theta)(t - D_plant))

Each is ``closed_loop(p, plant=dynamic_plant(kind, p, ...))``: the scalar loop with a plant
that has dynamics (systems.plants.dynamics), kept as the scenarios' builders.

G defaults to the first-order lag 1/(tau_lag s + 1); the Python API takes any
SISO control.TransferFunction or StateSpace with G(0) = 1 (``sys=``). What
becomes of the paper's guarantee (docs/practice.md, "Plant dynamics"): the
demodulated gradient is scaled by g1 = Re G(j omega) and the Hessian by
g2 = Re G(2j omega) (Hammerstein) or Re G(j omega)^2 (Wiener); the Newton step
is scaled by r = g1/g2, the dead-beat becomes a contraction by |1 - r| per step
of the scheme, which needs 0 < r < 2 (first-order lag: omega tau_lag < 1/sqrt(2)
Hammerstein, < 1/sqrt(3) Wiener). The remedy for slower plants is the controller's: its washout
and its M, N corrected for G (``washout``, ``G1_gain``, ... of the parameter set, from
``systems.params.plant_gains.plant_gains``; docs/theory.md section 12).
"""
from __future__ import annotations

from systems.algorithms.khv_scalar import closed_loop
from systems.params.plant_lag import LagKHV
from systems.plants.dynamics import dynamic_plant


def _loop(kind, p: LagKHV, sys=None, controller=None):
    plant = dynamic_plant(kind, p, sys, D=p.D_plant, dither_D=p.D)
    return closed_loop(p, plant=plant, controller=controller, name=f"{kind}_loop")


def hammerstein_loop(p: LagKHV, sys=None, controller=None):
    """closed_loop with the plant y = G[Q(theta(t - D_plant))], G = sys or 1/(tau_lag s + 1)."""
    return _loop("hammerstein", p, sys, controller)


def wiener_loop(p: LagKHV, sys=None, controller=None):
    """closed_loop with the plant y = Q((G theta)(t - D_plant)), G = sys or 1/(tau_lag s + 1)."""
    return _loop("wiener", p, sys, controller)
