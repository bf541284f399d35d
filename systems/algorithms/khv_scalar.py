"""KHV PT-ES, scalar, with map delay D  [eq:Newton_ES_static_maps*_prescribed-pointwise*].

    theta_hat' = z
    z'         = -2 K_T z(t - T) + L_T [theta_hat(t - D) - theta_hat(t - T) - Gamma M y]
    Gamma'     =  K_2T Gamma^2 [H_hat(t - 2T) - N y]
    H_hat'     = -K_2T [H_hat(t - 2T) - N y]
    theta      = theta_hat + S_D

Wired like the paper's Figures 4 and 5: two oscillators feed the pulse gains,
the dither feeds the demodulators, three filters and four delays close the loop.

The plant is a port: ``closed_loop(p, plant)`` takes any block with input theta and
output y. The paper's plant (a loop set's map, ``systems.params.loops.ScalarKHVLoop``) sees
on [-D, 0) the input ``p.map_history``: "paper" (default) is theta_hat^0 + S_D(s), the
dither running before t = 0 as in the paper's RFDE [eq:RFDE-f2]-[eq:RFDE-f4]; "hold" is
theta_hat^0 alone. ``p.start_delay`` > 0 starts the algorithm late (wiring.khv_diagram):
the remedy for a "hold" plant.
"""
from __future__ import annotations

from blocks import Diagram
from blocks.dither import Dither

from systems.params.scalar import ScalarKHV
from systems.params.maps import ScalarMap
from systems.plants.maps import paper_plant
from systems.params.practice import bounds_of_theta_hat
from systems.params.plant_gains import scalar_demodulation_of, washout_of
from systems.algorithms.wiring import khv_diagram, loop_with_plant, needs_map


def khv_controller(p: ScalarKHV) -> Diagram:
    """Controller subsystem: input y; outputs theta, theta_hat, z, Gamma, H_hat.

    p.washout > 0 puts a washout on y; p.G1_*, p.G2_* (and the washout's own response) correct
    M and N (plant-aware demodulation, docs/theory.md section 12); the defaults build the
    paper's diagram."""
    dither = Dither(p.a, p.omega, D=p.D, t_start=p.start_delay, demodulation=scalar_demodulation_of(p))
    return khv_diagram("khv", dither, T=p.T, D=p.D,
                       zeta0=p.zeta0, xi0=p.xi0, theta0=p.theta0, z0=p.z0, Gamma0=p.Gamma0,
                       H_hat0=p.H_hat0, start_delay=p.start_delay, theta_bounds=bounds_of_theta_hat(p),
                       washout=washout_of(p))


def closed_loop(p: ScalarKHV, plant=None, controller: Diagram | None = None, name: str = "khv_loop") -> Diagram:
    """Controller + plant in feedback; exports the monitors and y.

    plant: any Block or Diagram with input theta (shape ()) and output y (shape ()), e.g.
    ``systems.plants.custom.delayed_plant``; p is then any ScalarKHV. None: the paper's plant
    y = Q(theta(t - D_plant)) (+ noise, docs/practice.md) of the loop set p (ScalarKHVLoop).
    """
    if plant is None:
        needs_map(p, ScalarMap, "closed_loop")
        plant = paper_plant(p)
    return loop_with_plant(name, controller if controller is not None else khv_controller(p), plant)
