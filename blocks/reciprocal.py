"""Reciprocal: y = 1/u (scalar) or Y = inv(U) (n x n), by Gauss-Jordan elimination.

Used to show the Hessian estimate H_hat = 1/Gamma of the exponential baseline,
whose Riccati filter [eq:Newton_ES_static_maps3V2] carries only Gamma (the
relation Gamma = H_hat^{-1} of the KHV scheme,
[eq:Newton_ES_static_maps3_prescribed-pointwise_Riccati]). A zero (singular)
input gives inf (nan) instead of raising, so a monitor never stops a run.
Direct feedthrough u -> y. A matrix Reciprocal also has an output ``work`` of shape
(n, 2n): the augmented matrix [U | I] reduced in place (block functions may not
allocate), to be left unconnected.
"""
from __future__ import annotations

import math


from .base import Block, as_shape


def reciprocal_output(t, x, p, u, y):
    y[0] = 1.0 / u[0] if u[0] != 0.0 else math.inf


def reciprocal_matrix_output(t, x, p, u, y, work):
    m = y.shape[0]
    n = int(round(m ** 0.5))
    a = work.reshape((n, 2 * n))
    for i in range(n):
        for j in range(n):
            a[i, j] = u[i * n + j]
            a[i, n + j] = 1.0 if i == j else 0.0
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if a[piv, col] == 0.0:
            for i in range(m):
                y[i] = math.nan
            return
        if piv != col:
            for j in range(2 * n):
                tmp = a[col, j]
                a[col, j] = a[piv, j]
                a[piv, j] = tmp
        d = a[col, col]
        for j in range(2 * n):
            a[col, j] = a[col, j] / d
        for r in range(n):
            if r != col:
                f = a[r, col]
                if f != 0.0:
                    for j in range(2 * n):
                        a[r, j] = a[r, j] - f * a[col, j]
    for i in range(n):
        for j in range(n):
            y[i * n + j] = a[i, n + j]


class Reciprocal(Block):
    """y = 1/u for a scalar port, inv(U) for a square matrix port."""

    output_fn = staticmethod(reciprocal_output)

    def __init__(self, shape=()):
        super().__init__()
        shape = as_shape(shape)
        if len(shape) == 1 or (len(shape) == 2 and shape[0] != shape[1]):
            raise ValueError(f"Reciprocal: shape {shape} must be scalar or square (n, n)")
        self.add_input("u", shape)
        self.add_output("y", shape)
        self.direct("u", "y")
        if shape:
            self.output_fn = reciprocal_matrix_output
            self.add_output("work", (shape[0], 2 * shape[0]))
            self.direct("u", "work")
