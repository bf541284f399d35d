"""Parameter sets of the multivariable (delay-free) examples, validated on construction.

Defaults: the paper's example (SPEC section 8) with dither frequencies 500 and
700 rad/s (omega = 10 times the paper's multipliers 50 and 70); omega = 1 is the
paper's literal reading (50 and 70 rad/s). n is the length of theta_star; every
other vector or matrix must agree with it. Matrices may be given as an n x n
array, as n*n numbers row-major, or as n numbers (the diagonal).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .design import choose_T, dither_frequencies
from .params import (MAX_CONDITION, PhaseStarts, Rebuildable, check_dt, check_time_scales, circle,
                     finite, positive)


def vector(name: str, v, n: int, broadcast: bool = False) -> np.ndarray:
    arr = np.asarray(v, dtype=float)
    if broadcast and arr.size == 1:
        arr = np.full(n, float(arr.ravel()[0]))
    arr = arr.ravel()
    if arr.size != n:
        raise ValueError(f"{name} = {arr.tolist()} has {arr.size} entries, expected {n} "
                         f"(the length of theta_star)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} = {arr.tolist()} must be finite")
    return arr


def matrix(name: str, v, n: int) -> np.ndarray:
    arr = np.asarray(v, dtype=float)
    if arr.size == n * n:
        arr = arr.reshape(n, n)
    elif arr.ndim <= 1 and arr.size == n:
        arr = np.diag(arr.ravel())
    else:
        raise ValueError(f"{name} = {arr.tolist()} has shape {arr.shape}, expected ({n}, {n}) "
                         f"(n*n = {n * n} numbers row-major, or {n} diagonal entries; "
                         f"n = {n} is the length of theta_star)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} = {arr.tolist()} must be finite")
    return arr


def symmetric(name: str, H: np.ndarray) -> np.ndarray:
    asym = float(np.abs(H - H.T).max())
    if asym > 1e-12 * max(1.0, float(np.abs(H).max())):
        raise ValueError(f"{name} = {H.tolist()} must be symmetric (max |{name} - {name}^T| = "
                         f"{asym:.3g} > 0)")
    return H


def nonsingular(name: str, A: np.ndarray) -> np.ndarray:
    cond = float(np.linalg.cond(A))
    if not np.isfinite(cond) or cond > MAX_CONDITION:
        raise ValueError(f"{name} = {A.tolist()} is singular (condition number {cond:.3g} > "
                         f"{MAX_CONDITION:g}); it must be invertible")
    return A


def matrix_start(Gamma0, H_hat0, n: int, default) -> tuple[np.ndarray, np.ndarray]:
    """Resolve (Gamma0, H_hat0 = inv(Gamma0)); both must be invertible."""
    if H_hat0 is not None:
        H = nonsingular("H_hat0", matrix("H_hat0", H_hat0, n))
        G = np.linalg.inv(H)
        if Gamma0 is not None:
            G_user = matrix("Gamma0", Gamma0, n)
            if not np.allclose(G_user @ H, np.eye(n), atol=1e-9):
                raise ValueError(f"Gamma0 = {G_user.tolist()} and H_hat0 = {H.tolist()} disagree: "
                                 "Gamma0 must be inv(H_hat0) (give only one of them)")
        return G, H
    G = matrix("Gamma0", default if Gamma0 is None else Gamma0, n)
    if not np.any(G):
        raise ValueError(f"Gamma0 = {G.tolist()} must be nonzero (H_hat(0) = inv(Gamma0))")
    nonsingular("Gamma0", G)
    return G, np.linalg.inv(G)


def _common(p, default_Gamma0):
    p.theta_star = np.asarray(p.theta_star, dtype=float).ravel()
    n = p.theta_star.size
    if n < 1:
        raise ValueError("theta_star must have at least one entry")
    p.theta_star = vector("theta_star", p.theta_star, n)
    p.H_star = symmetric("H_star", matrix("H_star", p.H_star, n))
    nonsingular("H_star", p.H_star)
    p.y_star = finite("y_star", p.y_star)
    p.theta0 = vector("theta0", p.theta0, n)
    p.z0 = vector("z0", p.z0, n, broadcast=True)
    p.a = vector("a", p.a, n, broadcast=True)
    for i, ai in enumerate(p.a):
        if ai <= 0:
            raise ValueError(f"a = {p.a.tolist()} must be > 0 (channel {i + 1} is {float(ai)!r})")
    p.omega = positive("omega", p.omega)
    p.Gamma0, p.H_hat0 = matrix_start(p.Gamma0, p.H_hat0, n, default_Gamma0)
    p.frequencies = dither_frequencies(n, p.omega)
    return n


_PAPER_GAMMA0 = -np.diag([0.01, 0.005])


@dataclass
class MultivarKHV(PhaseStarts, Rebuildable):
    """KHV PT multivariable ES with a delay-free map [eq:*_MULTIVAR].

    T = T*/(4 - delta_zeta + c) [eq:characteriation_T_for_D=0_MULTIVAR] unless given.
    Dither frequencies: dither_frequencies(n, omega) (n = 2: 50 omega, 70 omega).
    """
    T_star: float = 30.0
    a: object = 0.5
    omega: float = 10.0
    zeta0: tuple = (0.0, 1.0)
    xi0: tuple = (0.0, 1.0)
    theta0: object = (-1.0, 2.0)
    z0: object = (0.0, 0.0)
    Gamma0: object = None
    y_star: float = 1.0
    theta_star: object = (0.0, 1.0)
    H_star: object = ((-2.0, -2.0), (-2.0, -4.0))
    T: float | None = None
    H_hat0: object = None
    frequencies: np.ndarray = field(init=False, repr=False, default=None)

    def __post_init__(self):
        self._capture()
        self.n = _common(self, _PAPER_GAMMA0)
        self.T_star = positive("T_star", self.T_star)
        self.zeta0 = circle("zeta0", self.zeta0)
        self.xi0 = circle("xi0", self.xi0)
        self.T = choose_T(self.T_star, 0.0, self.zeta0, self.xi0) if self.T is None else positive("T", self.T)
        check_time_scales(float(self.frequencies.min()), 0.0, self.T)

    D = 0.0   # delay-free map (class constant, not a parameter)

    def check_dt(self, dt):
        return check_dt(dt, float(self.frequencies.max()), {"T": self.T})


@dataclass
class MultivarExp(Rebuildable):
    """Multivariable exponential Newton ES baseline, delay-free (SPEC section 6):
    z' = -c (z + K Gamma M y) per channel, Gamma' = w_r Gamma - w_r Gamma N y Gamma.
    Paper's tuning: w_r = 0.1, c_1 = c_2 = 20, K = diag(1, 1)."""
    a: object = 0.5
    omega: float = 10.0
    theta0: object = (-1.0, 2.0)
    z0: object = (0.0, 0.0)
    Gamma0: object = None
    y_star: float = 1.0
    theta_star: object = (0.0, 1.0)
    H_star: object = ((-2.0, -2.0), (-2.0, -4.0))
    c: object = 20.0
    K: object = 1.0
    w_r: float = 0.1
    H_hat0: object = None
    frequencies: np.ndarray = field(init=False, repr=False, default=None)

    D = 0.0

    def __post_init__(self):
        self._capture()
        n = self.n = _common(self, _PAPER_GAMMA0)
        self.c = vector("c", self.c, n, broadcast=True)
        K = np.asarray(self.K, dtype=float)
        self.K = np.eye(n) * finite("K", K) if K.size == 1 else matrix("K", K, n)
        self.w_r = positive("w_r", self.w_r)
        for i, ci in enumerate(self.c):
            if ci <= 0:
                raise ValueError(f"c = {self.c.tolist()} must be > 0 (channel {i + 1} is {float(ci)!r})")
        sym = 0.5 * (self.K + self.K.T)
        eig = np.linalg.eigvalsh(sym)
        if eig.min() <= 0:
            raise ValueError(f"K = {self.K.tolist()} must be positive definite (smallest eigenvalue "
                             f"of its symmetric part is {eig.min():.4g} <= 0)")
        if self.c.min() <= eig.max():
            raise ValueError(f"c = {self.c.tolist()} must exceed K (the baseline needs c > K > 0): "
                             f"min c = {self.c.min():g} <= largest eigenvalue of K = {eig.max():g}")

    def check_dt(self, dt):
        return check_dt(dt, float(self.frequencies.max()), {})
