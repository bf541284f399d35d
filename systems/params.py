"""Parameter sets of the paper's examples, validated on construction.

Every check raises ValueError naming the parameter, its value and the bound.
Defaults are the paper's numerical examples (SPEC section 8).

Numerical requirements enforced here (stated once, used everywhere):

* time-scale ordering 2 pi/omega << D < T  (or << T when D = 0): enforced as
  2 pi/omega_min <= TIME_SCALE_RATIO * D (D > 0), else <= TIME_SCALE_RATIO * T,
  with TIME_SCALE_RATIO = 0.1 (the paper's scalar example has 2 pi/omega = 0.0013 D,
  the literal multivariable reading 50 rad/s has 2 pi/50 = 0.034 T);
* dt resolves the dither: dt <= (2 pi/omega_max) / MIN_STEPS_PER_DITHER_PERIOD;
* every transport delay (D, T, 2T, 4T) is >= dt.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from blocks.oscillator import check_on_circle

from blocks.delayed_map import MAP_HISTORIES, check_map_history

from .design import SettleTimes, alt_settle_factor, choose_T, delta_phase, pulses_before, settle_times

#: minimum RK4 steps per dither period 2 pi / omega (dt check); see README.md, "Validation"
MIN_STEPS_PER_DITHER_PERIOD = 20
#: 2 pi / omega <= TIME_SCALE_RATIO * (D if D > 0 else T)
TIME_SCALE_RATIO = 0.1
#: a matrix start (Gamma0, H_hat0) with condition number above this is singular
MAX_CONDITION = 1e12


# --- small validators (shared with params_multivar) ------------------------------
def finite(name, v) -> float:
    """A finite scalar (rejects vectors with the number of entries found)."""
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {v!r} must be a number") from None
    if arr.size != 1:
        raise ValueError(f"{name} = {np.ravel(arr).tolist()} must be a single number "
                         f"(got {arr.size} values)")
    v = float(arr.ravel()[0])
    if not math.isfinite(v):
        raise ValueError(f"{name} = {v!r} must be finite")
    return v


def positive(name, v) -> float:
    v = finite(name, v)
    if v <= 0:
        raise ValueError(f"{name} = {v!r} must be > 0")
    return v


def nonnegative(name, v) -> float:
    v = finite(name, v)
    if v < 0:
        raise ValueError(f"{name} = {v!r} must be >= 0")
    return v


def amplitude(name, v) -> float:
    """Dither amplitude: 0 < a < 1 ([eq:dither_signal_as_tiago_S]: 'where 0 < a < 1')."""
    v = finite(name, v)
    if not 0 < v < 1:
        raise ValueError(f"{name} = {v!r} must satisfy 0 < {name} < 1 "
                         "(the paper's dither amplitude bound)")
    return v


def circle(name, v) -> tuple:
    return tuple(float(s) for s in check_on_circle(name, v))


def scalar_start(Gamma0, H_hat0, default_Gamma0: float) -> tuple[float, float]:
    """Resolve (Gamma0, H_hat0) with Gamma0 = 1/H_hat0; H_hat0 must be nonzero and finite."""
    if H_hat0 is not None:
        H = finite("H_hat0", H_hat0)
        if H == 0:
            raise ValueError("H_hat0 = 0.0 must be nonzero (Gamma(0) = 1/H_hat(0) must exist)")
        G = 1.0 / H
        if Gamma0 is not None and abs(finite("Gamma0", Gamma0) * H - 1.0) > 1e-9:
            raise ValueError(f"Gamma0 = {Gamma0!r} and H_hat0 = {H_hat0!r} disagree: "
                             f"Gamma0 must be 1/H_hat0 = {G!r} (give only one of them)")
        return G, H
    G = finite("Gamma0", default_Gamma0 if Gamma0 is None else Gamma0)
    if G == 0:
        raise ValueError("Gamma0 = 0.0 must be nonzero (H_hat(0) = 1/Gamma0 must exist)")
    H = 1.0 / G
    if H == 0 or not math.isfinite(H):
        raise ValueError(f"Gamma0 = {G!r} gives H_hat(0) = 1/Gamma0 = {H!r}, which must be "
                         "finite and nonzero")
    return G, H


def check_time_scales(omega_min: float, D: float, T: float):
    """2 pi/omega << D < T (D > 0) or << T (D = 0), as 2 pi/omega <= TIME_SCALE_RATIO * (D or T)."""
    period = 2 * math.pi / omega_min
    slow = D if D > 0 else T
    if period > TIME_SCALE_RATIO * slow:
        which = "D" if D > 0 else "T"
        raise ValueError(
            f"omega = {omega_min!r} is too low for the time-scale ordering 2 pi/omega << D < T: "
            f"2 pi/omega = {period:.4g} s must be <= {TIME_SCALE_RATIO:g} * {which} = "
            f"{TIME_SCALE_RATIO * slow:.4g} s (omega >= {2 * math.pi / (TIME_SCALE_RATIO * slow):.4g})")


def check_dt(dt: float, omega_max: float | None, delays: dict) -> float:
    """dt > 0, at least MIN_STEPS_PER_DITHER_PERIOD steps per dither period, delays >= dt."""
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt = {dt!r} must be a finite number > 0")
    if omega_max is not None:
        limit = 2 * math.pi / omega_max / MIN_STEPS_PER_DITHER_PERIOD
        if dt > limit * (1 + 1e-12):
            raise ValueError(
                f"dt = {dt!r} is too coarse to resolve the dither: it must be <= (2 pi/omega)/"
                f"{MIN_STEPS_PER_DITHER_PERIOD} = {limit:.4g} s (omega = {omega_max:g} rad/s, "
                f"at least {MIN_STEPS_PER_DITHER_PERIOD} steps per dither period)")
    for name, tau in delays.items():
        if 0 < tau < dt * (1 - 1e-12):
            raise ValueError(f"dt = {dt!r} is longer than the delay {name} = {tau!r}: "
                             f"every delay must be >= dt")
    return dt


class Rebuildable:
    """Keeps the values a parameter set was given, so that a changed copy re-derives
    everything (T, Gamma0 / H_hat0, ...). Use ``p.with_changes(T_star=45)``, not
    ``dataclasses.replace`` (which would carry the derived T and Hessian start along)."""

    def _capture(self):
        self._given = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}

    def with_changes(self, **changes):
        unknown = [k for k in changes if k not in self._given]
        if unknown:
            raise ValueError(f"unknown parameter {unknown[0]!r} for {type(self).__name__}; "
                             f"accepted: {', '.join(self._given)}")
        return type(self)(**{**self._given, **changes})


class PhaseStarts:
    """The oscillator starts zeta0, xi0 of a KHV parameter set and what follows from them."""

    @property
    def delta_zeta(self) -> float:
        return delta_phase(*self.zeta0)

    @property
    def delta_xi(self) -> float:
        return delta_phase(*self.xi0)

    @property
    def settle(self) -> SettleTimes:
        """The times this run meets: the paper's, shifted by start_delay."""
        return settle_times(self.T_star, self.D, self.zeta0, self.xi0, T=self.T,
                            start_delay=self.start_delay)

    @property
    def pulses_before_D(self) -> list:
        """The pulse gains that act on [0, D) (where a 'hold' map output carries no dither)."""
        return pulses_before(self.T, self.D, self.zeta0, self.xi0)

    @property
    def settle_caveat(self) -> str:
        """'' when ``settle`` is guaranteed, else a sentence saying why it is not."""
        if self.map_history == "paper" or self.start_delay > 0 or self.D == 0:
            return ""
        active = self.pulses_before_D
        if not active:
            return ""
        return (f"map_history = 'hold' with start_delay = 0: {', '.join(active)} act on [0, D) = "
                f"[0, {self.D:g}) s while the map output carries no dither, so the prescribed times "
                f"are not guaranteed; set start_delay >= D (start_delay = {self.D:g} shifts them by D)")


def check_start(p) -> None:
    """map_history in MAP_HISTORIES; start_delay finite, >= 0, and 0 or >= D (in place)."""
    p.map_history = check_map_history(p.map_history)
    p.start_delay = nonnegative("start_delay", p.start_delay)
    if 0 < p.start_delay < p.D * (1 - 1e-12):
        raise ValueError(f"start_delay = {p.start_delay!r} must be 0 or >= D = {p.D!r}: the "
                         "algorithm may start only once the map output carries the dither "
                         "(t >= D)")


def check_scalar_newton(p, finite_names) -> None:
    """The checks every scalar Newton ES parameter set shares, in place: the named values
    finite, D >= 0, 0 < a < 1, omega > 0, H_star != 0, and the Hessian start."""
    for name in finite_names:
        setattr(p, name, finite(name, getattr(p, name)))
    p.D = nonnegative("D", p.D)
    p.a = amplitude("a", p.a)
    p.omega = positive("omega", p.omega)
    if p.H_star == 0:
        raise ValueError("H_star = 0.0 must be nonzero (the Newton scheme estimates 1/H_star)")
    p.Gamma0, p.H_hat0 = scalar_start(p.Gamma0, p.H_hat0, -0.9)


# --- scalar KHV ----------------------------------------------------------------
@dataclass
class ScalarKHV(PhaseStarts, Rebuildable):
    """Scalar KHV PT-ES with map delay D; defaults: the paper's scalar example.

    T is derived with choose_T from T_star, D and the oscillator phases unless given.
    Give the Hessian start either as Gamma0 or as H_hat0 = 1/Gamma0.

    map_history (plant): the map's input on [-D, 0), "paper" (theta0 + S_D, the dither
    running before t = 0 as in the RFDE [eq:RFDE-f2]-[eq:RFDE-f4]) or "hold" (theta0).
    start_delay (controller, s): 0, or >= D to start the algorithm at start_delay with the
    dither running from t = 0 (the remedy for "hold"); ``settle`` is shifted by it.
    """
    T_star: float = 40.0
    D: float = 5.0
    a: float = 0.5
    omega: float = 1000.0
    zeta0: tuple = (0.0, 1.0)
    xi0: tuple = (0.0, 1.0)
    theta0: float = -5.0
    z0: float = 0.1
    Gamma0: float | None = None
    y_star: float = 5.0
    theta_star: float = 2.0
    H_star: float = -0.8
    T: float | None = None
    H_hat0: float | None = None
    map_history: str = "paper"
    start_delay: float = 0.0

    def __post_init__(self):
        self._capture()
        check_scalar_newton(self, ("T_star", "theta0", "z0", "y_star", "theta_star", "H_star"))
        check_start(self)
        self.zeta0 = circle("zeta0", self.zeta0)
        self.xi0 = circle("xi0", self.xi0)
        if self.T is None:
            self.T = choose_T(self.T_star, self.D, self.zeta0, self.xi0)
        else:
            self.T = positive("T", self.T)
            if self.T <= self.D:
                raise ValueError(f"T = {self.T!r} must be > D = {self.D!r}")
        check_time_scales(self.omega, self.D, self.T)

    def check_dt(self, dt, dither: bool = True):
        """dither=False: for the averaged system, which has no dither to resolve."""
        return check_dt(dt, self.omega if dither else None, {"D": self.D, "T": self.T, "2T": 2 * self.T})


# --- scalar exponential baseline --------------------------------------------------
@dataclass
class ScalarExp(Rebuildable):
    """Exponential delay-compensated Newton ES [eq:Newton_ES_static_maps*V2]; defaults: the
    paper's comparison (same map and start as ScalarKHV, w_r = 0.02, c = 0.1, K = 0.05).
    map_history: as for ScalarKHV ("paper" or "hold")."""
    D: float = 5.0
    a: float = 0.5
    omega: float = 1000.0
    theta0: float = -5.0
    z0: float = 0.1
    Gamma0: float | None = None
    y_star: float = 5.0
    theta_star: float = 2.0
    H_star: float = -0.8
    c: float = 0.1
    K: float = 0.05
    w_r: float = 0.02
    H_hat0: float | None = None
    map_history: str = "paper"

    def __post_init__(self):
        self._capture()
        check_scalar_newton(self, ("theta0", "z0", "y_star", "theta_star", "H_star"))
        self.map_history = check_map_history(self.map_history)
        self.c = positive("c", self.c)
        self.K = positive("K", self.K)
        if not self.K < self.c:
            raise ValueError(f"K = {self.K!r} must be < c = {self.c!r} (the baseline needs c > K > 0)")
        self.w_r = positive("w_r", self.w_r)
        if self.D > 0:
            check_time_scales(self.omega, self.D, math.inf)

    def check_dt(self, dt, dither: bool = True):
        return check_dt(dt, self.omega if dither else None, {"D": self.D})


# --- alternative delay-free algorithm (SPEC 7) ---------------------------------------
@dataclass
class AltKHV(Rebuildable):
    """The alternative KHV algorithm of the Remark after Corollary 1.

    D = 0 (default): y(t - T) is formed inside the controller and T is free
    (T = T_star / m, m = alt_settle_factor = 10 for zero phases; default T = 5 s).
    D > 0: the map delay is used, T = D and T_star = m D.
    xi0 is the start of the oscillator of K_4T.
    map_history (D > 0 only): "paper" (theta0 + a sin(omega (s + T)) on [-D, 0)) or "hold".
    """
    T_star: float | None = None
    D: float = 0.0
    a: float = 0.5
    omega: float = 1000.0
    zeta0: tuple = (0.0, 1.0)
    xi0: tuple = (0.0, 1.0)
    theta0: float = -5.0
    Gamma0: float | None = None
    y_star: float = 5.0
    theta_star: float = 2.0
    H_star: float = -0.8
    T: float | None = None
    H_hat0: float | None = None
    map_history: str = "paper"

    def __post_init__(self):
        self._capture()
        check_scalar_newton(self, ("theta0", "y_star", "theta_star", "H_star"))
        self.map_history = check_map_history(self.map_history)
        self.zeta0 = circle("zeta0", self.zeta0)
        self.xi0 = circle("xi0", self.xi0)
        m = alt_settle_factor(self.zeta0, self.xi0)
        if self.D > 0:
            if self.T is not None and abs(finite("T", self.T) - self.D) > 1e-12 * self.D:
                raise ValueError(f"T = {self.T!r} must equal D = {self.D!r}: with a map delay the "
                                 "alternative algorithm takes T = D")
            self.T = self.D
            if self.T_star is not None and abs(finite("T_star", self.T_star) - m * self.D) > 1e-9 * m * self.D:
                raise ValueError(f"T_star = {self.T_star!r} cannot be chosen when D > 0: it is fixed "
                                 f"to {m:g} D = {m * self.D:g} (T = D)")
        elif self.T is not None:
            self.T = positive("T", self.T)
            if self.T_star is not None and abs(finite("T_star", self.T_star) - m * self.T) > 1e-9 * m * self.T:
                raise ValueError(f"T_star = {self.T_star!r} and T = {self.T!r} disagree: "
                                 f"T_star = {m:g} T = {m * self.T:g} (give only one of them)")
        elif self.T_star is not None:
            self.T = positive("T_star", self.T_star) / m
        else:
            self.T = 5.0
        self.T_star = m * self.T
        check_time_scales(self.omega, self.D, self.T)

    @property
    def settle(self) -> SettleTimes:
        """H_hat, Gamma exact from 8T - 4 delta_xi T (the K_4T filter); theta_hat from m T."""
        hessian = (8.0 - 4.0 * delta_phase(*self.xi0)) * self.T
        return SettleTimes(hessian, self.T_star, self.T_star + self.D)

    def check_dt(self, dt):
        return check_dt(dt, self.omega, {"D": self.D, "T": self.T, "4T": 4 * self.T})


# --- dead-beat single integrator (Section "Key idea", Lemma 1) --------------------------
@dataclass
class IntegratorDemo(Rebuildable):
    """x' = -K_T(t) x(t - T) + v(t), x = x0 on [-T, 0]; v(t) = v for t < t_v, 0 after.

    Figure 1: v = 0 (dead-beat at 2T - delta_zeta T); Figure 2: v = 1, t_v = 1 s
    (dead-beat at 2T - delta_zeta T + 2T ceil((t_v + delta_zeta T) / 2T) = 4 s).
    """
    T: float = 1.0
    x0: float = -1.0
    zeta0: tuple = (0.0, 1.0)
    v: float = 0.0
    t_v: float = 1.0

    def __post_init__(self):
        self._capture()
        self.T = positive("T", self.T)
        self.x0 = finite("x0", self.x0)
        self.v = finite("v", self.v)
        self.t_v = positive("t_v", self.t_v)
        self.zeta0 = circle("zeta0", self.zeta0)

    @property
    def deadbeat(self) -> float:
        from .design import deadbeat_time
        return deadbeat_time(self.T, self.zeta0, self.t_v if self.v != 0 else None)

    def check_dt(self, dt):
        return check_dt(dt, None, {"T": self.T})
