"""PulseGain: K_tau(t) = (2/tau) max{0, -chi_1 |chi_1|}, fed by an Oscillator(tau).

One family for the paper's pulse gains: K_T [eq:mathcalK_T] (tau = T, 2T-periodic),
K_2T [eq:mathcalK_tau] (tau = 2T, 4T-periodic) and K_4T of the alternative
delay-free algorithm [eq:Newton_ES_static_maps3_prescribed-pointwise_Riccati_pure_map_delay].
Over each active half-period (length tau) its integral is 1, so its mean there is 1/tau.
"""
from __future__ import annotations

from .base import Block, check_positive


def pulse_gain_output(t, x, p, chi1, K):
    c = chi1[0]
    v = -c * abs(c)
    K[0] = (2.0 / p[0]) * v if v > 0.0 else 0.0


class PulseGain(Block):
    """K = (2/tau) max{0, -chi1 |chi1|}; direct feedthrough chi1 -> K."""

    output_fn = staticmethod(pulse_gain_output)

    def __init__(self, tau: float):
        super().__init__()
        self.add_param("tau", check_positive("tau", tau))
        self.add_input("chi1", ())
        self.add_output("K", ())
        self.direct("chi1", "K")
