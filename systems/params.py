"""Parameter sets of the paper's examples, validated on construction.

Every check raises ValueError naming the parameter, its value and the bound.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from blocks.oscillator import check_on_circle

from .design import choose_T

#: minimum RK steps per dither period 2 pi / omega (dt check)
MIN_STEPS_PER_DITHER_PERIOD = 20
#: the time-scale ordering 2 pi / omega << D < T is enforced as 2 pi / omega <= this * min(D or T, T)
TIME_SCALE_RATIO = 0.1


def _finite(name, v):
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{name} = {v!r} must be finite")
    return v


def check_time_scales(omega_min: float, D: float, T: float):
    period = 2 * math.pi / omega_min
    slow = D if D > 0 else T
    if period > TIME_SCALE_RATIO * slow:
        which = "D" if D > 0 else "T"
        raise ValueError(
            f"omega = {omega_min!r} is too low for the time-scale ordering 2 pi/omega << D < T: "
            f"2 pi/omega = {period:.4g} s must be <= {TIME_SCALE_RATIO:g} * {which} = "
            f"{TIME_SCALE_RATIO * slow:.4g} s (omega >= {2 * math.pi / (TIME_SCALE_RATIO * slow):.4g})")


def check_dt(dt: float, omega_max: float):
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt = {dt!r} must be a finite number > 0")
    limit = 2 * math.pi / omega_max / MIN_STEPS_PER_DITHER_PERIOD
    if dt > limit:
        raise ValueError(
            f"dt = {dt!r} is too coarse to resolve the dither: it must be <= (2 pi/omega)/"
            f"{MIN_STEPS_PER_DITHER_PERIOD} = {limit:.4g} s (omega = {omega_max:g})")
    return dt


@dataclass
class ScalarKHV:
    """Scalar KHV PT-ES with map delay; defaults: the paper's scalar example."""
    T_star: float = 40.0
    D: float = 5.0
    a: float = 0.5
    omega: float = 1000.0
    zeta0: tuple = (0.0, 1.0)
    xi0: tuple = (0.0, 1.0)
    theta0: float = -5.0
    z0: float = 0.1
    Gamma0: float = -0.9
    y_star: float = 5.0
    theta_star: float = 2.0
    H_star: float = -0.8
    T: float | None = None

    def __post_init__(self):
        for name in ("T_star", "D", "a", "omega", "theta0", "z0", "Gamma0", "y_star",
                     "theta_star", "H_star"):
            setattr(self, name, _finite(name, getattr(self, name)))
        if self.D < 0:
            raise ValueError(f"D = {self.D!r} must be >= 0")
        if self.a <= 0:
            raise ValueError(f"a = {self.a!r} must be > 0")
        if self.omega <= 0:
            raise ValueError(f"omega = {self.omega!r} must be > 0")
        if self.Gamma0 == 0:
            raise ValueError("Gamma0 = 0.0 must be nonzero (H_hat(0) = 1/Gamma0 must exist)")
        self.zeta0 = tuple(check_on_circle("zeta0", self.zeta0))
        self.xi0 = tuple(check_on_circle("xi0", self.xi0))
        if self.T is None:
            self.T = choose_T(self.T_star, self.D, self.zeta0, self.xi0)
        else:
            self.T = _finite("T", self.T)
            if self.T <= self.D:
                raise ValueError(f"T = {self.T!r} must be > D = {self.D!r}")
        check_time_scales(self.omega, self.D, self.T)

    def check_dt(self, dt):
        dt = check_dt(dt, self.omega)
        if self.D > 0 and dt > self.D:
            raise ValueError(f"dt = {dt!r} must be <= D = {self.D!r} (a delay shorter than dt)")
        return dt
