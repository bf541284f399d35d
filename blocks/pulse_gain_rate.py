"""PulseGainRate: L_T(t) = -(4 pi / T^2) max{0, -zeta_1} zeta_2 = dK_T/dt  [eq:mathcalL_T].

Fed by the Oscillator(T) that feeds K_T: with zeta_1 < 0, K_T = (2/T) zeta_1^2 and
dK_T/dt = (4/T) zeta_1 zeta_1' = (4 pi / T^2) zeta_1 zeta_2.
"""
from __future__ import annotations

import math

from .base import Block, check_positive


def pulse_gain_rate_output(t, x, p, chi1, chi2, L):
    T = p[0]
    m = -chi1[0]
    L[0] = -(4.0 * math.pi / (T * T)) * m * chi2[0] if m > 0.0 else 0.0


class PulseGainRate(Block):
    """L = -(4 pi / T^2) max{0, -chi1} chi2; feedthrough from chi1 and chi2."""

    output_fn = staticmethod(pulse_gain_rate_output)

    def __init__(self, T: float):
        super().__init__()
        self.add_param("T", check_positive("T", T))
        self.add_input("chi1", ())
        self.add_input("chi2", ())
        self.add_output("L", ())
        self.direct("chi1", "L")
        self.direct("chi2", "L")
