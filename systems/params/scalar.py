"""Parameter sets of the paper's scalar controllers (and of the plant FMUs' map), validated on
construction.

A controller's set carries no map: the paper's map of a closed loop is added by the loop sets
of ``systems.params.loops``; a plant of your own needs no parameters here.
Every field is declared once with ``systems.params.declare.param`` (unit, description,
bounds, FMU role); each class names its checks (``systems.params.scalar_checks``, written once
for Python and the C FMUs: ``systems.params.checking``), which raise ValueError naming the
parameter, its value and the bound. Defaults are the paper's numerical examples
(docs/theory.md, "The paper's numerical examples").
"""
from __future__ import annotations

from dataclasses import dataclass

from blocks.delayed_map import MAP_HISTORIES, check_map_history

from systems.params import practice as pp
from systems.params import scalar_checks as sc
from systems.params.checking import Checked
from systems.params.declare import param
from systems.params.design import SettleTimes, alt_settle_factor, choose_T, delta_phase, pulses_before, settle_times
from systems.params.validate import (MAX_CONDITION, MIN_STEPS_PER_DITHER_PERIOD, TIME_SCALE_RATIO,  # noqa: F401
                                     Rebuildable, number, optional_number, pair)

__all__ = ["ScalarKHV", "ScalarExp", "AltKHV", "IntegratorDemo", "MapPlant", "PhaseStarts", "Rebuildable",
           "MAX_CONDITION", "MIN_STEPS_PER_DITHER_PERIOD", "TIME_SCALE_RATIO"]

C = "controller"
_PHASE = "on the unit circle: s1^2 + s2^2 = 1"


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

    def history_caveat(self, map_history: str) -> str:
        """'' when ``settle`` is guaranteed with a map of this history, else why it is not."""
        if map_history == "paper" or self.start_delay > 0 or self.D == 0:
            return ""
        active = self.pulses_before_D
        if not active:
            return ""
        return (f"map_history = 'hold' with start_delay = 0: {', '.join(active)} act on [0, D) = "
                f"[0, {self.D:g}) s while the map output carries no dither, so the prescribed times "
                f"are not guaranteed; set start_delay >= D (start_delay = {self.D:g} shifts them by D)")


def coerce_numbers(p, names, optional=(), pairs=()) -> None:
    """The named fields as floats (optional ones may stay None), pairs as two floats, in place."""
    for name in names:
        setattr(p, name, number(name, getattr(p, name)))
    for name in optional:
        setattr(p, name, optional_number(name, getattr(p, name)))
    for name in pairs:
        setattr(p, name, pair(name, getattr(p, name)))


def hessian_start(p) -> None:
    """Gamma0 and H_hat0 = 1/Gamma0 from the one given (checked: sc.scalar_hessian_start)."""
    if p.H_hat0 is not None:
        p.Gamma0 = 1.0 / p.H_hat0
    else:
        p.Gamma0 = sc.GAMMA0_DEFAULT if p.Gamma0 is None else p.Gamma0
        p.H_hat0 = 1.0 / p.Gamma0


# --- scalar KHV ----------------------------------------------------------------
@dataclass
class ScalarKHV(PhaseStarts, Checked):
    """Scalar KHV PT-ES with map delay D; defaults: the paper's scalar example.

    T is derived with choose_T from T_star, D and the oscillator phases unless given.
    Give the Hessian start either as Gamma0 or as H_hat0 = 1/Gamma0.
    """
    T_star: float = param(40.0, unit="s", fmu=C,
                          doc="prescribed convergence time T* (T = (2D + T*)/(4 - delta_zeta + c))",
                          bounds="> (2 - delta_zeta + c) D")
    D: float = param(5.0, unit="s", fmu=C, bounds=">= 0",
                     doc="known map delay D (dither phase advance and theta_hat(t - D))")
    a: float = param(0.5, fmu=C, bounds="0 < a < 1", doc="dither amplitude a")
    omega: float = param(1000.0, unit="rad/s", fmu=C, doc="dither frequency omega",
                         bounds="2 pi/omega <= 0.1 D (0.1 T when D = 0)")
    zeta0: tuple = param((0.0, 1.0), kind="phase", fmu=C, bounds=_PHASE,
                         doc="initial state of the T-oscillator zeta")
    xi0: tuple = param((0.0, 1.0), kind="phase", fmu=C, bounds=_PHASE,
                       doc="initial state of the 2T-oscillator xi")
    theta0: float = param(-5.0, fmu=C, doc="theta_hat on the initial interval [-2T, 0]")
    z0: float = param(0.1, unit="1/s", fmu=C, doc="z on the initial interval [-2T, 0]")
    Gamma0: float | None = param(None, fmu=C, optional=True, bounds="!= 0", default_doc="-0.9",
                                 doc="Gamma on [-2T, 0] (H_hat = 1/Gamma0 there)")
    T: float | None = param(None, unit="s", optional=True, bounds="> D", default_doc="from T_star",
                            doc="period T of the pulse gains (derived from T_star unless given)")
    H_hat0: float | None = param(None, optional=True, bounds="!= 0", default_doc="1/Gamma0",
                                 doc="H_hat on [-2T, 0]: the Hessian start instead of Gamma0")
    start_delay: float = param(0.0, unit="s", fmu=C, bounds="0, or >= D", structural=True,
                               doc="start of the algorithm: 0 (the paper's loop) or >= D; with a plant "
                                   "whose history is 'hold', start_delay = D keeps the prescribed times, "
                                   "shifted by start_delay (the dither runs from t = 0, the states rest "
                                   "at their initial values until then)")
    theta_min: float = pp.theta_min(fmu=C)
    theta_max: float = pp.theta_max(fmu=C)
    washout: int = pp.washout(fmu=C)
    omega_h: float | None = pp.omega_h(fmu=C)
    G1_gain: float = pp.plant_gain(1, fmu=C)
    G1_phase: float = pp.plant_phase(1, fmu=C)
    G2_gain: float = pp.plant_gain(2, fmu=C)
    G2_phase: float = pp.plant_phase(2, fmu=C)

    checks = (sc.scalar_khv_checks,)
    dt_checks = (sc.scalar_khv_dt,)     # dither=False: the averaged system, which has no dither
    comm_checks = (sc.dither_comm,)     # an FMU's communication step (a warning)

    def _coerce(self):
        coerce_numbers(self, ("T_star", "D", "a", "omega", "theta0", "z0", "start_delay", "theta_min",
                              "theta_max"), ("Gamma0", "H_hat0", "T"), ("zeta0", "xi0"))
        pp.coerce_washout(self)

    def _derive(self):
        hessian_start(self)
        if self.T is None:
            self.T = choose_T(self.T_star, self.D, self.zeta0, self.xi0)
        pp.derive_washout(self, self.omega)


# --- scalar exponential baseline --------------------------------------------------
@dataclass
class ScalarExp(Checked):
    """Exponential delay-compensated Newton ES [eq:Newton_ES_static_maps*V2]; defaults: the
    paper's comparison (same start as ScalarKHV, w_r = 0.02, c = 0.1, K = 0.05)."""
    D: float = param(5.0, unit="s", fmu=C, bounds=">= 0",
                     doc="known map delay D (predictor term and dither phase advance)")
    a: float = param(0.5, fmu=C, bounds="0 < a < 1", doc="dither amplitude a")
    omega: float = param(1000.0, unit="rad/s", fmu=C, doc="dither frequency omega",
                         bounds="2 pi/omega <= 0.1 D (when D > 0)")
    theta0: float = param(-5.0, fmu=C, doc="theta_hat on the initial interval [-D, 0]")
    z0: float = param(0.1, unit="1/s", fmu=C, doc="initial z")
    Gamma0: float | None = param(None, fmu=C, optional=True, bounds="!= 0", default_doc="-0.9",
                                 doc="initial Gamma (estimate of 1/H*)")
    c: float = param(0.1, unit="1/s", fmu=C, bounds="c > K > 0", doc="z-filter gain c")
    K: float = param(0.05, unit="1/s", fmu=C, bounds="0 < K < c", doc="Newton gain K")
    w_r: float = param(0.02, unit="1/s", fmu=C, bounds="> 0", doc="Riccati filter gain w_r")
    H_hat0: float | None = param(None, optional=True, bounds="!= 0", default_doc="1/Gamma0",
                                 doc="initial H_hat: the Hessian start instead of Gamma0")

    checks = (sc.scalar_exp_checks,)
    dt_checks = (sc.scalar_exp_dt,)
    comm_checks = (sc.dither_comm,)     # an FMU's communication step (a warning)

    def _coerce(self):
        coerce_numbers(self, ("D", "a", "omega", "theta0", "z0", "c", "K", "w_r"), ("Gamma0", "H_hat0"))

    def _derive(self):
        hessian_start(self)


# --- alternative delay-free algorithm (docs/theory.md section 7) ---------------------------------------
@dataclass
class AltKHV(Checked):
    """The alternative KHV algorithm of the Remark after Corollary 1.

    D = 0 (default): y(t - T) is formed inside the controller and T is free
    (T = T_star / m, m = alt_settle_factor = 10 for zero phases; default T = 5 s).
    D > 0: the map delay is used, T = D and T_star = m D.
    xi0 is the start of the oscillator of K_4T.
    """
    T_star: float | None = param(None, unit="s", optional=True, default_doc="m T",
                                 bounds="= m T (m = 10 for zero phases); = m D when D > 0",
                                 doc="prescribed convergence time T*")
    D: float = param(0.0, unit="s", bounds=">= 0", doc="map delay D (D > 0: T = D)")
    a: float = param(0.5, bounds="0 < a < 1", doc="dither amplitude a")
    omega: float = param(1000.0, unit="rad/s", doc="dither frequency omega",
                         bounds="2 pi/omega <= 0.1 D (0.1 T when D = 0)")
    zeta0: tuple = param((0.0, 1.0), kind="phase", bounds=_PHASE,
                         doc="initial state of the T-oscillator zeta")
    xi0: tuple = param((0.0, 1.0), kind="phase", bounds=_PHASE,
                       doc="initial state of the oscillator of K_4T")
    theta0: float = param(-5.0, doc="theta_hat on the initial interval")
    Gamma0: float | None = param(None, optional=True, bounds="!= 0", default_doc="-0.9",
                                 doc="Gamma on the initial interval (1/H_hat0)")
    T: float | None = param(None, unit="s", optional=True, bounds="> 0; = D when D > 0",
                            default_doc="5 (D = 0), D (D > 0)", doc="period T of the pulse gains")
    H_hat0: float | None = param(None, optional=True, bounds="!= 0", default_doc="1/Gamma0",
                                 doc="H_hat on the initial interval: instead of Gamma0")

    checks = (sc.alt_khv_checks,)
    dt_checks = (sc.alt_khv_dt,)
    comm_checks = (sc.dither_comm,)     # an FMU's communication step (a warning)

    def _coerce(self):
        coerce_numbers(self, ("D", "a", "omega", "theta0"), ("T_star", "Gamma0", "H_hat0", "T"), ("zeta0", "xi0"))

    def _derive(self):
        hessian_start(self)
        self.T = sc.alt_period(self.D, self.T, self.T is not None, self.T_star, self.T_star is not None,
                               self.zeta0, self.xi0)
        self.T_star = alt_settle_factor(self.zeta0, self.xi0) * self.T

    @property
    def settle(self) -> SettleTimes:
        """H_hat, Gamma exact from 8T - 4 delta_xi T (the K_4T filter); theta_hat from m T."""
        hessian = (8.0 - 4.0 * delta_phase(*self.xi0)) * self.T
        return SettleTimes(hessian, self.T_star, self.T_star + self.D)


# --- dead-beat single integrator (Section "Key idea", Lemma 1) --------------------------
@dataclass
class IntegratorDemo(Checked):
    """x' = -K_T(t) x(t - T) + v(t), x = x0 on [-T, 0]; v(t) = v for t < t_v, 0 after.

    Figure 1: v = 0 (dead-beat at 2T - delta_zeta T); Figure 2: v = 1, t_v = 1 s
    (dead-beat at 2T - delta_zeta T + 2T ceil((t_v + delta_zeta T) / 2T) = 4 s).
    """
    T: float = param(1.0, unit="s", bounds="> 0", doc="period T of the pulse gain K_T")
    x0: float = param(-1.0, doc="x on the initial interval [-T, 0]")
    zeta0: tuple = param((0.0, 1.0), kind="phase", bounds=_PHASE, doc="initial oscillator state")
    v: float = param(0.0, doc="input disturbance v(t) = v for t < t_v")
    t_v: float = param(1.0, unit="s", bounds="> 0", doc="time at which the disturbance vanishes")

    checks = (sc.integrator_checks,)
    dt_checks = (sc.integrator_dt,)

    def _coerce(self):
        coerce_numbers(self, ("T", "x0", "v", "t_v"), pairs=("zeta0",))

    @property
    def deadbeat(self) -> float:
        from systems.params.design import deadbeat_time
        return deadbeat_time(self.T, self.zeta0, self.t_v if self.v != 0 else None)


# --- the map as a plant (the plant FMUs) ----------------------------------------------
P = "plant"


@dataclass
class MapPlant(Checked):
    """The paper's scalar map with output delay, y(t) = y* + H*/2 (theta(t - D) - theta*)^2."""
    D: float = param(5.0, unit="s", fmu=P, bounds=">= 0", doc="output delay D: y(t) = Q(theta(t - D))")
    y_star: float = param(5.0, fmu=P, doc="extremum value y*")
    theta_star: float = param(2.0, fmu=P, doc="optimiser theta*")
    H_star: float = param(-0.8, fmu=P, doc="Hessian H* of Q(theta) = y* + H*/2 (theta - theta*)^2")
    theta_history: float = param(-5.0, fmu=P,
                                 doc="theta_hat assumed on [-D, 0) (the native closed loop uses theta0)")
    map_history: str = param("paper", kind="choice", choices=MAP_HISTORIES, fmu=P,
                             doc="the map input on [-D, 0): 'paper' (default) theta_history + "
                                 "a sin(omega (s + D)), the dither already running as in the paper's "
                                 "closed loop; 'hold' theta_history alone (a plant that saw no dither "
                                 "before t = 0)")
    a: float = param(0.5, fmu=P, doc="dither amplitude of the 'paper' history (the controller's a)")
    omega: float = param(1000.0, unit="rad/s", fmu=P,
                         doc="dither frequency of the 'paper' history (the controller's omega)")
    noise: float = pp.noise(fmu=P)
    seed: int = pp.seed(fmu=P)
    noise_dt: float = pp.noise_dt(fmu=P)

    checks = (sc.map_plant_checks,)
    dt_checks = (sc.plant_dt,)

    def _coerce(self):
        pp.coerce_noise(self)
        coerce_numbers(self, ("D", "y_star", "theta_star", "H_star", "theta_history", "a", "omega"))
        self.map_history = check_map_history(self.map_history)
        self.paper_history = self.map_history == "paper"      # the checks' view of the choice
