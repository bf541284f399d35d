"""Registry of the runnable scenarios: name -> (parameters, diagram builder, defaults, CSV columns).

    sc = SCENARIOS["scalar"]
    p = sc.make_params(T_star=45.0)            # validated parameter set
    res = simulate(sc, p)                      # defaults: sc.t_end, sc.dt, sc.record_every
    res.to_csv("scalar.csv"); print(res.summary())

Every scenario's diagram exports the signals listed in ``columns``, in CSV order. A closed
loop's parameter set is a loop set (``systems.params.loops``): the controller's parameters
plus the paper's map.
This registry is the only list of scenarios: the command line, the docs and
the tests read it.
"""
from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np

from blocks import Result, Simulator
from blocks.engine.divergence import DivergenceError
from blocks.suggest import unknown_name

from systems.algorithms.averaged import averaged_exp, averaged_khv
from systems.algorithms.exp_multivar import exp_multivar_closed_loop
from systems.algorithms.exp_scalar import exp_closed_loop
from systems.algorithms.integrator_demo import integrator_demo
from systems.algorithms.khv_alternative import alt_closed_loop
from systems.algorithms.khv_multivar import multivar_closed_loop
from systems.algorithms.khv_scalar import closed_loop
from systems.params.scalar import IntegratorDemo
from systems.params.loops import AltKHVLoop, MultivarExpLoop, MultivarKHVLoop, ScalarExpLoop, ScalarKHVLoop
from systems.params.plant_lag import LagKHV
from systems.params.nonquadratic import LinexKHVLoop, QuarticKHVLoop
from systems.algorithms.map_loops import map_loop
from systems.algorithms.plant_loops import hammerstein_loop, wiener_loop
from systems.studies.scenario_type import Scenario
from systems.studies import own_scenarios

LOOP_COLUMNS = ("theta_hat", "z", "Gamma", "H_hat", "y", "theta")
ERROR_COLUMNS = ("theta_err", "z_err", "Gamma_err", "H_err")
#: units of the recorded signals ("1": dimensionless, as the paper's maps are; z = theta_hat'
#: and the integrator demo's K_T, u = -K_T x(t - T) and v = x' - u are rates)
UNITS = {"theta_hat": "1", "z": "1/s", "Gamma": "1", "H_hat": "1", "y": "1", "theta": "1",
         "theta_err": "1", "z_err": "1/s", "Gamma_err": "1", "H_err": "1",
         "x": "1", "K_T": "1/s", "u": "1/s", "v": "1/s"}


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("scalar", ScalarKHVLoop, closed_loop, 100.0, 1e-4, LOOP_COLUMNS,
             "KHV PT-ES, scalar map with delay D = 5 s (paper's scalar example)", loop=closed_loop),
    Scenario("scalar-exp", ScalarExpLoop, exp_closed_loop, 100.0, 1e-4, LOOP_COLUMNS,
             "exponential delay-compensated Newton ES baseline, same map and start", loop=exp_closed_loop),
    Scenario("multivar", MultivarKHVLoop, multivar_closed_loop, 60.0, 1e-4, LOOP_COLUMNS,
             "KHV PT multivariable ES, delay-free 2-D map (dither 50 omega, 70 omega; omega = 10)",
             loop=multivar_closed_loop),
    Scenario("multivar-exp", MultivarExpLoop, exp_multivar_closed_loop, 60.0, 1e-4, LOOP_COLUMNS,
             "multivariable exponential Newton ES baseline, same map and start", loop=exp_multivar_closed_loop),
    Scenario("alt", AltKHVLoop, alt_closed_loop, 80.0, 1e-4, LOOP_COLUMNS,
             "alternative delay-free KHV algorithm (no z-filter), T = 5 s, settles in 10T", loop=alt_closed_loop),
    Scenario("integrator", IntegratorDemo, integrator_demo, 6.0, 1e-4, ("x", "K_T", "u", "v"),
             "dead-beat single integrator x' = -K_T x(t - T) + v (Figures 1, 2)"),
    Scenario("averaged", ScalarKHVLoop, averaged_khv, 100.0, 1e-4, ERROR_COLUMNS,
             "averaged error dynamics of the scalar KHV PT-ES (Figure 6)", dither=False),
    Scenario("averaged-exp", ScalarExpLoop, averaged_exp, 100.0, 1e-4, ERROR_COLUMNS,
             "averaged error dynamics of the exponential baseline (Figure 6)", dither=False),
    Scenario("hammerstein", LagKHV, hammerstein_loop, 100.0, 1e-4, LOOP_COLUMNS,
             "scalar KHV PT-ES, Hammerstein plant: the paper's map, then the lag 1/(tau_lag s + 1)", loop=closed_loop),
    Scenario("wiener", LagKHV, wiener_loop, 100.0, 1e-4, LOOP_COLUMNS,
             "scalar KHV PT-ES, Wiener plant: the lag 1/(tau_lag s + 1), then the paper's map", loop=closed_loop),
    Scenario("quartic", QuarticKHVLoop, map_loop, 60.0, 1e-4, LOOP_COLUMNS,
             "scalar KHV PT-ES, quartic map y = y* - c4 (theta - theta*)^4, D = 1 s (docs/tuning.md)",
             loop=closed_loop),
    Scenario("linex", LinexKHVLoop, map_loop, 40.0, 1e-4, LOOP_COLUMNS,
             "scalar KHV PT-ES, asymmetric map y = y* + H*/b^2 (exp(b u) - b u - 1), D = 1 s (docs/tuning.md)",
             loop=closed_loop),
)}


def get(name: str) -> Scenario:
    """A registered scenario, or one of your own by its key (systems.studies.own_scenarios)."""
    if own_scenarios.is_own(name):
        return own_scenarios.get(name, SCENARIOS)
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(unknown_name("scenario", name, SCENARIOS, listing="one of")) from None


def decimation(record_every: float, dt: float) -> int:
    """Grid steps between recorded rows (record_every rounded to a multiple of dt, >= 1)."""
    record_every = float(record_every)
    if not math.isfinite(record_every) or record_every <= 0:
        raise ValueError(f"record_every = {record_every!r} must be a finite number > 0")
    return max(1, int(round(record_every / dt)))


def settle_marks(p) -> dict:
    """The prescribed times that a run with parameter set ``p`` meets (label -> time)."""
    settle = getattr(p, "settle", None)
    if settle is not None:
        return {"Gamma, H_hat": settle.hessian, "theta_hat": settle.theta, "y": settle.output}
    deadbeat = getattr(p, "deadbeat", None)
    return {"x (dead-beat)": deadbeat} if deadbeat is not None else {}


def design_values(p) -> dict:
    """The derived design values worth printing (T and T*, where the algorithm has them)."""
    return {k: float(getattr(p, k)) for k in ("T", "T_star") if getattr(p, k, None) is not None}


def simulate(sc: Scenario, p, t_end: float | None = None, dt: float | None = None,
             record_every: float | None = None, progress: Callable | None = None,
             chunks: int = 100, backend: str | None = None, on_nonfinite: str = "raise",
             optimum: bool | None = None) -> Result:
    """Run scenario ``sc`` with parameters ``p`` and return the record.

    backend: "c" (the generated C kernel, built with the system C compiler), "numba" or
    "python" (interpreted); the three give the same numbers. None (default): "c" where a
    C compiler is found, else "numba"; ``meta["backend"]`` says which ran.
    progress(t, t_end) is called after each of ``chunks`` grid-aligned pieces (the
    pieces give the same numbers as one call: a piece ends on the step grid).
    on_nonfinite: as in Simulator.simulate; the DivergenceError's result (and the
    records 'warn' returns) are this function's record up to the divergence.
    optimum: meta["optimum"], whether p's theta_star and H_star are the plant's optimum, against
    which systems.studies.settling.check_run checks the prescribed times (default ``sc.optimum``:
    True for the scenario's map, False for a plant of your own, systems.studies.own_scenarios).
    """
    wall = time.perf_counter()
    if t_end is None and math.isnan(sc.t_end):
        raise ValueError(f"--t-end: {sc.description} has no default horizon; give --t-end S")
    t_end = sc.t_end if t_end is None else float(t_end)
    if not math.isfinite(t_end) or t_end <= 0:
        raise ValueError(f"t_end = {t_end!r} must be a finite number > 0")
    dt = sc.dt if dt is None else dt
    if not hasattr(p, "check_dt"):           # a diagram of your own without a parameter class's check
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"--dt {dt!r} must be a finite number > 0")
    else:
        dt = p.check_dt(dt) if sc.dither else p.check_dt(dt, dither=False)
    every = decimation(sc.record_every if record_every is None else record_every, dt)
    diagram = sc.build(p)
    sim = Simulator(diagram, dt, backend=backend)
    record = list(sc.columns)
    units = {c: diagram.port_doc.get(c, (UNITS.get(c),))[0] or UNITS.get(c) for c in record}
    units = {c: u for c, u in units.items() if u}
    n_total = int(math.floor(t_end / dt + 1e-9))
    ends = [t_end]
    if progress is not None:
        ks = np.unique(np.linspace(0, n_total, chunks + 1).astype(np.int64)[1:])
        ends = [k * dt for k in ks if k * dt < t_end - 0.5 * dt] + [t_end]
    parts = []

    def joined(**more):
        meta = {"title": f"{sc.name}: {sc.description}", "scenario": sc.name, "params": p, "dt": dt,
                "backend": sim.backend, "units": units,
                "design": design_values(p), "settle": settle_marks(p),
                "notes": [p.settle_caveat] if getattr(p, "settle_caveat", "") else [],
                "wall_s": time.perf_counter() - wall, **more}
        return Result.concat(parts, meta).select(record)
    try:
        for t_stop in ends:        # the Simulator warns guard events and stops at a divergence
            res = sim.simulate(t_stop, record=record, every=every, on_nonfinite=on_nonfinite)
            parts.append(res)
            if progress is not None:
                progress(sim.t, t_end)
            if "diverged" in res.meta:
                return joined(diverged=res.meta["diverged"])
    except DivergenceError as exc:
        parts.append(exc.result)
        exc.result = joined(diverged=exc)
        raise
    return joined(optimum=sc.optimum if optimum is None else bool(optimum))
