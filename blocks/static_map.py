"""StaticMap: y = Q(theta), quadratic or user-supplied.

Quadratic [eq:static_map_without_perturbation], [eq:outout_function_static_maps_MULTIVAR]:
    Q(theta) = y* + 1/2 (theta - theta*)^T H* (theta - theta*)
User map: StaticMap.from_function(fn, n) with fn(theta) -> float, theta a flat
float array of length n. For compiled runs fn must be numba-compilable
(plain arithmetic, math and numpy functions); it is compiled with the diagram.
Direct feedthrough theta -> y.
"""
from __future__ import annotations

import numpy as np

from .base import Block, check_finite


def quadratic_map_output(t, x, p, theta, y):
    # p = [y*, theta*_1..n, H*_11..H*_nn]
    n = theta.shape[0]
    acc = 0.0
    for i in range(n):
        ei = theta[i] - p[1 + i]
        for j in range(n):
            acc += ei * p[1 + n + i * n + j] * (theta[j] - p[1 + j])
    y[0] = p[0] + 0.5 * acc


def user_map_output(t, x, p, theta, y, fn):
    y[0] = fn(theta)


def check_hessian(H, n: int, name: str = "H_star") -> np.ndarray:
    H = np.atleast_2d(check_finite(name, H))
    if H.shape != (n, n):
        raise ValueError(f"{name} has shape {H.shape}, expected ({n}, {n}) for theta of length {n}")
    if not np.allclose(H, H.T, rtol=0, atol=1e-12 * max(1.0, np.abs(H).max())):
        raise ValueError(f"{name} = {H.tolist()} must be symmetric (|H - H^T| = "
                         f"{np.abs(H - H.T).max():.3g} > 0)")
    return H


class StaticMap(Block):
    """y = y_star + 1/2 (theta - theta_star)^T H_star (theta - theta_star)."""

    output_fn = staticmethod(quadratic_map_output)

    def __init__(self, y_star=0.0, theta_star=0.0, H_star=-1.0):
        super().__init__()
        theta_star = check_finite("theta_star", theta_star)
        n = theta_star.size
        scalar = theta_star.ndim == 0
        H = check_hessian(H_star, n)
        self.add_param("y_star", float(check_finite("y_star", y_star)))
        self.add_param("theta_star", theta_star)
        self.add_param("H_star", H)
        self.add_input("theta", () if scalar else (n,))
        self.add_output("y", ())
        self.direct("theta", "y")

    @classmethod
    def from_function(cls, fn, n: int = 1) -> "StaticMap":
        if not callable(fn):
            raise TypeError(f"fn = {fn!r} must be callable")
        blk = Block.__new__(cls)
        Block.__init__(blk)
        blk.output_fn = user_map_output
        blk.extra_funcs = (fn,)
        blk.add_input("theta", () if n == 1 else (int(n),))
        blk.add_output("y", ())
        blk.direct("theta", "y")
        return blk
