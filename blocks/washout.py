"""Washout: a high-pass filter of order 1 or 2 on the measured output, before demodulation.

    W(s) = (s / (s + omega_h))^order          order 1: y = u - x,  x' = omega_h (u - x)
                                              order 2: two such stages in cascade

The state of each stage is its low-pass part, so the output is the input less its slow part:
the constant part of y (y* and the slow motion of the map's value) is removed while the
dither's harmonics at omega >> omega_h pass with the gain and phase ``washout_gain`` and ``washout_phase``
(the demodulation corrects for both, docs/theory.md section 12). The states start at 0: the
first input passes whole and decays with the time constant 1/omega_h.

Not one of the paper's blocks: the classical washout of extremum seeking (Krstic and Wang
2000), which the plant-aware demodulation needs when the plant's gain at 2 omega is small.
"""
from __future__ import annotations

import math

from .base import Block, check_positive

ORDERS = (1, 2)


def washout_gain(order, omega_h, w):
    """|W(j w)| = (w / sqrt(w^2 + omega_h^2))^order (1 for order 0)."""
    g = 1.0
    for k in range(int(order)):
        g = g * (w / math.sqrt(w * w + omega_h * omega_h))
    return g


def washout_phase(order, omega_h, w):
    """arg W(j w) = order atan2(omega_h, w), a lead (0 for order 0)."""
    return order * math.atan2(omega_h, w)


def washout_output(t, x, p, u, y):
    # p = [omega_h]; x = the low-pass state of each stage
    v = u[0]
    for k in range(x.shape[0]):
        v = v - x[k]
    y[0] = v


def washout_derivative(t, x, p, u, dx):
    v = u[0]
    for k in range(x.shape[0]):
        dx[k] = p[0] * (v - x[k])
        v = v - x[k]


class Washout(Block):
    """y = (s / (s + omega_h))^order u, scalar; input ``u``, output ``y`` (direct feedthrough)."""

    output_fn = staticmethod(washout_output)
    derivative_fn = staticmethod(washout_derivative)

    def __init__(self, order: int, omega_h: float):
        super().__init__()
        if order not in ORDERS:
            raise ValueError(f"washout order = {order!r} must be one of {list(ORDERS)}")
        self.order = int(order)
        self.add_param("omega_h", check_positive("omega_h", omega_h))
        self.add_state("x", [0.0] * self.order)
        self.add_input("u", ())
        self.add_output("y", ())
        self.direct("u", "y")
