"""Parameter sets of the multivariable (delay-free) examples, validated on construction.

Defaults: the paper's example (docs/theory.md, "The paper's numerical examples")
with dither frequencies 500 and 700 rad/s (omega = 10 times the paper's
multipliers 50 and 70); omega = 1 is the paper's literal reading (50 and 70
rad/s). A controller's n comes from its own vectors (``controller_dimension``: the
first of theta0, z0, a, ... given; a loop set of ``systems.params.loops`` takes it
from the map's theta_star); every other vector or matrix must agree with it, and
those not given follow n (``example(n)``: the paper's n = 2 values, repeated
blockwise). Matrices may be given as an n x n array, as n*n numbers row-major, or
as n numbers (the diagonal). The controllers carry no map parameters.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from systems.params import practice as pp
from systems.params import multivar_checks as mc
from systems.params import scalar_checks as sc
from systems.params.checking import Checked
from systems.params.declare import param
from systems.params.design import choose_T, dither_multipliers
from systems.params.scalar import PhaseStarts, coerce_numbers
from systems.params.validate import number


def example(n: int) -> dict:
    """The paper's multivariable example for n = 2; for other n the same pattern, blockwise:
    H* of 2 x 2 blocks ((-2, -2), (-2, -4)) (and -2 for an odd last one), theta* = (0, 1, 0, ...),
    theta0 = theta* + (-1, 1, -1, ...), Gamma0 = -diag(0.01, 0.005, 0.01, ...)."""
    n = int(n)
    if n < 1:
        raise ValueError(f"dim = {n!r} must be >= 1")
    H = np.zeros((n, n))
    for k in range(0, n - 1, 2):
        H[k:k + 2, k:k + 2] = [[-2.0, -2.0], [-2.0, -4.0]]
    if n % 2:
        H[n - 1, n - 1] = -2.0
    theta_star = np.array([float(i % 2) for i in range(n)])
    return {"theta_star": theta_star, "H_star": H, "y_star": 1.0,
            "theta0": theta_star + np.array([-1.0 if i % 2 == 0 else 1.0 for i in range(n)]),
            "Gamma0": -np.diag([0.01 if i % 2 == 0 else 0.005 for i in range(n)]),
            "z0": np.zeros(n)}


def vector(name: str, v, n: int, broadcast: bool = False, sets_n: str = "the length of theta_star") -> np.ndarray:
    """n floats (one number broadcast when ``broadcast``): ValueError naming the length otherwise."""
    arr = np.asarray(v, dtype=float)
    if broadcast and arr.size == 1:
        arr = np.full(n, float(arr.ravel()[0]))
    arr = arr.ravel()
    if arr.size != n:
        raise ValueError(f"{name} = {arr.tolist()} has {arr.size} entries, expected {n} ({sets_n})")
    return arr


def matrix(name: str, v, n: int, sets_n: str = "the length of theta_star") -> np.ndarray:
    """An n x n float array from n*n numbers (row-major) or n (the diagonal)."""
    arr = np.asarray(v, dtype=float)
    if arr.size == n * n:
        arr = arr.reshape(n, n)
    elif arr.ndim <= 1 and arr.size == n:
        arr = np.diag(arr.ravel())
    else:
        raise ValueError(f"{name} = {arr.tolist()} has shape {arr.shape}, expected ({n}, {n}) "
                         f"(n*n = {n * n} numbers row-major, or {n} diagonal entries; "
                         f"n = {n} is {sets_n})")
    return arr


def controller_dimension(p) -> tuple[int, str]:
    """(n, what sets it): the length of the first of the controller's own vectors that is
    given as more than one number (theta0, z0, a, c, theta_min, theta_max), else the rows of a
    Gamma0, H_hat0 or K given as an n x n array, else the paper's n = 2."""
    for name in ("theta0", "z0", "a", "c", "theta_min", "theta_max"):
        v = getattr(p, name, None)
        if v is not None and np.size(v) > 1:
            return int(np.size(v)), f"the length of {name}"
    for name in ("Gamma0", "H_hat0", "K"):
        v = getattr(p, name, None)
        if v is not None and np.ndim(v) == 2:
            return int(np.shape(v)[0]), f"the rows of {name}"
    return 2, "the paper's example"


def coerce_controller(p, n: int, sets_n: str) -> None:
    """The controller's vectors and Hessian start shaped to n, the defaults that follow n
    (``example(n)``) filled in, the dither multipliers of n (``sets_n`` names what sets n)."""
    ex = example(n)
    p.n = n
    p.theta0 = vector("theta0", ex["theta0"] if p.theta0 is None else p.theta0, n, sets_n=sets_n)
    p.z0 = vector("z0", ex["z0"] if p.z0 is None else p.z0, n, broadcast=True, sets_n=sets_n)
    p.a = vector("a", p.a, n, broadcast=True, sets_n=sets_n)
    p.omega = number("omega", p.omega)
    if p.H_hat0 is not None:
        p.H_hat0 = matrix("H_hat0", p.H_hat0, n, sets_n)
    if p.Gamma0 is not None or p.H_hat0 is None:
        p.Gamma0 = matrix("Gamma0", ex["Gamma0"] if p.Gamma0 is None else p.Gamma0, n, sets_n)
    p.multipliers = dither_multipliers(n)


def derive_controller(p) -> None:
    """Gamma0 and H_hat0 = inv(Gamma0) from the one given; the dither frequencies."""
    if p.H_hat0 is not None:
        p.Gamma0 = np.linalg.inv(p.H_hat0)
    else:
        p.H_hat0 = np.linalg.inv(p.Gamma0)
    p.frequencies = p.multipliers * p.omega


C = "controller"
_FOLLOWS = "the paper's, repeated for n"
_PHASE = "on the unit circle: s1^2 + s2^2 = 1"


@dataclass
class MultivarKHV(PhaseStarts, Checked):
    """KHV PT multivariable ES with a delay-free map [eq:*_MULTIVAR].

    T = T*/(4 - delta_zeta + c) [eq:characteriation_T_for_D=0_MULTIVAR] unless given.
    Dither frequencies: dither_frequencies(n, omega) (n = 2: 50 omega, 70 omega).
    """
    T_star: float = param(30.0, unit="s", fmu=C, bounds="> 0",
                          doc="prescribed convergence time T* (T = T*/(4 - delta_zeta + c))")
    a: object = param(0.5, kind="vector", fmu=C, bounds="> 0 per channel",
                      doc="dither amplitude of each channel (one number: all channels)")
    omega: float = param(10.0, unit="rad/s", fmu=C, bounds="2 pi/omega_1 <= 0.1 T",
                         doc="base dither frequency; channel i runs at omega_i' omega "
                             "(n = 2: 50 omega, 70 omega)")
    zeta0: tuple = param((0.0, 1.0), kind="phase", fmu=C, bounds=_PHASE,
                         doc="initial state of the T-oscillator zeta")
    xi0: tuple = param((0.0, 1.0), kind="phase", fmu=C, bounds=_PHASE,
                       doc="initial state of the 2T-oscillator xi")
    theta0: object = param(None, kind="vector", fmu=C, optional=True,
                           default_doc="-1,2 (" + _FOLLOWS + ")", doc="theta_hat on [-2T, 0]")
    z0: object = param(None, kind="vector", unit="1/s", fmu=C, optional=True,
                       default_doc="0,0 (zeros(n))", doc="z on [-2T, 0]")
    Gamma0: object = param(None, kind="matrix", fmu=C, optional=True, bounds="invertible",
                           default_doc="-diag(0.01, 0.005) (" + _FOLLOWS + ")",
                           doc="Gamma on [-2T, 0] (H_hat = inv(Gamma0) there)")
    T: float | None = param(None, unit="s", optional=True, bounds="> 0", default_doc="from T_star",
                            doc="period T of the pulse gains (derived from T_star unless given)")
    H_hat0: object = param(None, kind="matrix", optional=True, bounds="invertible",
                           default_doc="inv(Gamma0)", doc="H_hat on [-2T, 0]: instead of Gamma0")
    theta_min: object = pp.theta_min(kind="vector", fmu=C)
    theta_max: object = pp.theta_max(kind="vector", fmu=C)
    washout: int = pp.washout(fmu=C)
    omega_h: float | None = pp.omega_h(fmu=C)
    G1_gain: object = pp.plant_gain(1, kind="vector", fmu=C)
    G1_phase: object = pp.plant_phase(1, kind="vector", fmu=C)
    G2_gain: object = pp.plant_gain(2, kind="matrix", fmu=C)
    G2_phase: object = pp.plant_phase(2, kind="matrix", fmu=C)
    Gd_gain: object = pp.plant_gain("d", kind="matrix", fmu=C)
    Gd_phase: object = pp.plant_phase("d", kind="matrix", fmu=C)
    frequencies: np.ndarray = field(init=False, repr=False, default=None)

    checks = (mc.multivar_khv_checks,)
    dt_checks = (mc.multivar_khv_dt,)
    comm_checks = (mc.multivar_comm,)   # an FMU's communication step (a warning)

    def _coerce(self):
        n, sets_n = self._dimension()
        coerce_controller(self, n, sets_n)
        pp.coerce_bounds(self, n)
        coerce_numbers(self, ("T_star",), ("T",), ("zeta0", "xi0"))
        pp.coerce_washout(self, gains=())
        pp.coerce_gains(self, n)

    def _derive(self):
        derive_controller(self)
        if self.T is None:
            self.T = choose_T(self.T_star, 0.0, self.zeta0, self.xi0)
        pp.derive_washout(self, float(np.min(self.frequencies)))

    D = 0.0   # delay-free map (class constants, not parameters): no late start
    start_delay = 0.0

    def _dimension(self) -> tuple[int, str]:
        return controller_dimension(self)


@dataclass
class MultivarExp(Checked):
    """Multivariable exponential Newton ES baseline, delay-free (docs/theory.md section 6):
    z' = -c (z + K Gamma M y) per channel, Gamma' = w_r Gamma - w_r Gamma N y Gamma.
    Paper's tuning: w_r = 0.1, c_1 = c_2 = 20, K = diag(1, 1)."""
    a: object = param(0.5, kind="vector", bounds="> 0 per channel",
                      doc="dither amplitude of each channel (one number: all channels)")
    omega: float = param(10.0, unit="rad/s", bounds="> 0",
                         doc="base dither frequency (channel i at omega_i' omega)")
    theta0: object = param(None, kind="vector", optional=True,
                           default_doc="-1,2 (" + _FOLLOWS + ")", doc="initial theta_hat")
    z0: object = param(None, kind="vector", unit="1/s", optional=True,
                       default_doc="0,0 (zeros(n))", doc="initial z")
    Gamma0: object = param(None, kind="matrix", optional=True, bounds="invertible",
                           default_doc="-diag(0.01, 0.005) (" + _FOLLOWS + ")",
                           doc="initial Gamma (estimate of inv(H*))")
    c: object = param(20.0, kind="vector", unit="1/s", bounds="> largest eigenvalue of K",
                      doc="z-filter gain of each channel")
    K: object = param(1.0, kind="matrix", unit="1/s", bounds="positive definite",
                      doc="Newton gain matrix (one number: that times the identity)")
    w_r: float = param(0.1, unit="1/s", bounds="> 0", doc="Riccati filter gain w_r")
    H_hat0: object = param(None, kind="matrix", optional=True, bounds="invertible",
                           default_doc="inv(Gamma0)", doc="initial H_hat: instead of Gamma0")
    frequencies: np.ndarray = field(init=False, repr=False, default=None)

    D = 0.0

    checks = (mc.multivar_exp_checks,)
    dt_checks = (mc.multivar_exp_dt,)
    comm_checks = (mc.multivar_comm,)   # an FMU's communication step (a warning)

    def _dimension(self) -> tuple[int, str]:
        return controller_dimension(self)

    def _coerce(self):
        n, sets_n = self._dimension()
        coerce_controller(self, n, sets_n)
        self.c = vector("c", self.c, n, broadcast=True, sets_n=sets_n)
        K = np.asarray(self.K, dtype=float)
        self.K = np.eye(n) * number("K", K) if K.size == 1 else matrix("K", K, n, sets_n)
        self.w_r = number("w_r", self.w_r)

    def _derive(self):
        derive_controller(self)


P = "plant"


@dataclass
class MultivarMapPlant(Checked):
    """The quadratic map of n inputs with output delay D,
    y(t) = y* + 1/2 (theta(t - D) - theta*)^T H* (theta(t - D) - theta*); n = len(theta_star)."""
    D: float = param(0.0, unit="s", fmu=P, bounds=">= 0",
                     doc="output delay D: y(t) = Q(theta(t - D)) (the paper's example is delay-free)")
    y_star: float = param(1.0, fmu=P, doc="extremum value y*")
    theta_star: object = param((0.0, 1.0), kind="vector", fmu=P, doc="optimiser theta* (sets n)")
    H_star: object = param(None, kind="matrix", fmu=P, optional=True, bounds="symmetric",
                           default_doc="-2,-2; -2,-4 (" + _FOLLOWS + ")",
                           doc="symmetric Hessian H* of Q = y* + 1/2 (theta - theta*)^T H* (theta - theta*)")
    theta_history: object = param(None, kind="vector", fmu=P, optional=True,
                                  default_doc="-1,2 (" + _FOLLOWS + ")",
                                  doc="input theta assumed on [-D, 0) (used when D > 0)")
    noise: float = pp.noise(fmu=P)
    seed: int = pp.seed(fmu=P)
    noise_dt: float = pp.noise_dt(fmu=P)

    checks = (mc.multivar_map_plant_checks,)
    dt_checks = (sc.plant_dt,)

    def _coerce(self):
        pp.coerce_noise(self)
        n = self.n = np.asarray(self.theta_star, dtype=float).size
        ex = example(n)
        coerce_numbers(self, ("D", "y_star"))
        self.theta_star = vector("theta_star", self.theta_star, n)
        self.H_star = matrix("H_star", ex["H_star"] if self.H_star is None else self.H_star, n)
        self.theta_history = vector("theta_history", ex["theta0"] if self.theta_history is None
                                    else self.theta_history, n)
