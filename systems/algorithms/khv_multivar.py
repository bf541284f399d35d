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

from blocks import Diagram
from blocks.dither import Dither

from systems.params.multivar import MultivarKHV
from systems.params.maps import MultivarMap
from systems.plants.maps import paper_plant_n
from systems.params.practice import bounds_of_theta_hat
from systems.params.plant_gains import multivar_demodulation_of, washout_of
from systems.algorithms.wiring import khv_diagram, loop_with_plant, needs_map

__all__ = ["MultivarKHV", "khv_multivar_controller", "multivar_closed_loop"]


def khv_multivar_controller(p: MultivarKHV) -> Diagram:
    """Controller subsystem: input y; outputs theta, theta_hat, z (n), Gamma, H_hat (n x n)."""
    dither = Dither(p.a, p.frequencies, D=0.0, demodulation=multivar_demodulation_of(p))
    return khv_diagram("khv_multivar", dither, T=p.T, D=0.0,
                       zeta0=p.zeta0, xi0=p.xi0, theta0=p.theta0, z0=p.z0, Gamma0=p.Gamma0,
                       H_hat0=p.H_hat0, n=p.n, theta_bounds=bounds_of_theta_hat(p, p.n), washout=washout_of(p))


def multivar_closed_loop(p: MultivarKHV, plant=None, controller: Diagram | None = None) -> Diagram:
    """Controller + plant (any block with input theta of shape (n,) and output y of shape ());
    None: the paper's static map y = y* + 1/2 (theta - theta*)^T H* (theta - theta*) (+ noise)
    of the loop set p (MultivarKHVLoop)."""
    if plant is None:
        needs_map(p, MultivarMap, "multivar_closed_loop")
        plant = paper_plant_n(p)
    return loop_with_plant("khv_multivar_loop",
                           controller if controller is not None else khv_multivar_controller(p), plant, (p.n,))
