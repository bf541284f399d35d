"""Numerical guards: oscillators stay on S^1; the Gamma filter is bounded, counts and reports.

The guard (blocks.gamma_filter, documented there) must not change the paper's
examples (no clamp event, bit-identical to the unguarded filter) and must turn a
Riccati finite escape (H_hat through zero) into a bounded, counted, warned event.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from blocks import Constant, Diagram, Simulator
from blocks.engine.divergence import DivergenceError, DivergenceWarning
from blocks.gamma_filter import GammaFilter, default_gamma_max, gamma_filter_project
from blocks.hessian_filter import HessianFilter
from systems.studies.guards import GuardMonitor, NumericalGuardWarning, gamma_clamps, warn_guards
from systems.algorithms.khv_multivar import multivar_closed_loop
from systems.algorithms.khv_scalar import closed_loop
from systems.params.loops import MultivarKHVLoop, ScalarKHVLoop


def _loop(p=None, gamma_max=None, dt=1e-4):
    sim = Simulator(closed_loop(p or ScalarKHVLoop()), dt)
    if gamma_max is not None:
        sim.param("ctrl/Gamma_filter", "gamma_max")[:] = gamma_max
    return sim


def test_oscillators_stay_on_unit_circle():
    """|zeta| = |xi| = 1 to rounding after 1e6 RK4 steps (projection after every step)."""
    sim = _loop()
    res = sim.simulate(100.0, record=["ctrl/osc_T.x1", "ctrl/osc_T.x2", "ctrl/osc_2T.x1",
                                      "ctrl/osc_2T.x2"], every=1000)
    for osc in ("osc_T", "osc_2T"):
        r = np.hypot(res[f"ctrl/{osc}.x1"], res[f"ctrl/{osc}.x2"])
        assert np.max(np.abs(r - 1.0)) <= 4e-16, osc
        chi = sim.state(f"ctrl/{osc}", "chi")
        assert abs(math.hypot(*chi) - 1.0) <= 4e-16
    # phase: zeta_1(t) = sin(pi t / T) (zeta(0) = (0, 1)) to RK4 accuracy
    T = ScalarKHVLoop().T
    assert abs(sim.state("ctrl/osc_T", "chi")[0] - math.sin(math.pi * 100.0 / T)) < 1e-9


def test_paper_example_never_clamps_and_is_unchanged():
    """Default bound: no event on the scalar example; bit-identical to gamma_max = inf."""
    p = ScalarKHVLoop()
    rec = ["theta_hat", "Gamma", "H_hat", "y"]
    a, b = _loop(p), _loop(p, gamma_max=math.inf)
    ra, rb = a.simulate(100.0, record=rec, every=10), b.simulate(100.0, record=rec, every=10)
    assert a.param("ctrl/Gamma_filter", "gamma_max")[0] == 1e3 == default_gamma_max(p.Gamma0)
    assert a.signal("ctrl/Gamma_filter.clamped")[0] == 0.0
    for k in rec:
        assert np.array_equal(ra[k], rb[k]), k
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert warn_guards(a) == []
    m = ra.t >= 50.0
    assert np.max(np.abs(ra["theta_hat"][m] - 2.0)) < 1e-3


def test_multivar_example_never_clamps():
    sim = Simulator(multivar_closed_loop(MultivarKHVLoop()), 1e-4)
    sim.simulate(30.0)
    (rep,) = gamma_clamps(sim)
    assert rep.path == "ctrl/Gamma_filter" and rep.count == 0 and rep.gamma_max == 1e3
    np.testing.assert_allclose(sim.signal("Gamma"), [-1, 0.5, 0.5, -0.5], atol=1e-4)


def test_project_scalar_and_matrix():
    x = np.array([-5e3, 0.0])
    gamma_filter_project(x, np.array([1e3]))
    assert x.tolist() == [-1e3, 1.0]
    gamma_filter_project(x, np.array([1e3]))          # on the bound: not an event
    assert x.tolist() == [-1e3, 1.0]
    G = np.array([[4e3, -1e3], [-1e3, 2e3]])
    x = np.append(G.ravel(), 3.0)
    gamma_filter_project(x, np.array([1e3]))
    np.testing.assert_allclose(x[:4], (G / 4.0).ravel(), rtol=1e-15)
    assert np.max(np.abs(x[:4])) <= 1e3 and x[4] == 4.0
    x = np.array([np.inf, 1.0, -np.inf, 2.0, 0.0])    # overflow: the limit of the scaling
    gamma_filter_project(x, np.array([10.0]))
    assert x.tolist() == [10.0, 0.0, -10.0, 0.0, 1.0]
    x = np.array([np.nan, 0.0])                      # NaN: not clamped, reported elsewhere
    gamma_filter_project(x, np.array([10.0]))
    assert math.isnan(x[0]) and x[1] == 0.0


def test_block_validation():
    with pytest.raises(ValueError, match="gamma_max"):
        GammaFilter(-0.9, gamma_max=0.0)
    with pytest.raises(ValueError, match="gamma_max"):
        GammaFilter(-0.9, gamma_max=float("nan"))
    with pytest.raises(ValueError, match="Gamma0"):
        GammaFilter(-20.0, gamma_max=10.0)
    blk = GammaFilter(np.eye(2))
    assert blk.outputs == {"Gamma": (2, 2), "clamped": ()} and blk.n_states == 5


def _pole_diagram(gamma_max):
    """H' = -K (H_d - Ny) = c, Gamma' = K Gamma^2 (H_d - Ny) = -c Gamma^2 with H(0) = -1:
    H_hat = t - 1 passes through zero at t = 1, exact Gamma = 1/(t - 1) has a pole there."""
    d = Diagram("pole")
    d.add("K", Constant(1.0))
    d.add("Hd", Constant(0.0))
    d.add("Ny", Constant(1.0))
    d.add("H", HessianFilter(-1.0))
    d.add("G", GammaFilter(-1.0, gamma_max=gamma_max))
    for f in ("H", "G"):
        d.connect("K.y", f"{f}.K")
        d.connect("Hd.y", f"{f}.H_delayed")
        d.connect("Ny.y", f"{f}.Ny")
    d.expose_output("Gamma", "G.Gamma")
    d.expose_output("H_hat", "H.H")
    d.expose_output("clamped", "G.clamped")
    return d


def test_riccati_pole_is_bounded_counted_and_warned():
    dt = 1e-3
    free = Simulator(_pole_diagram(math.inf), dt)
    with pytest.raises(DivergenceError, match=r"at t = 1.003 s: block G, state Gamma = -inf") as err:
        free.simulate(1.5, record=["Gamma"])          # unguarded: overflows, the run stops there
    assert err.value.t == free.t and err.value.result.t[-1] == pytest.approx(1.002)
    assert np.all(np.isfinite(err.value.result["Gamma"]))
    free.reset()
    rf = free.simulate(1.5, record=["Gamma"], on_nonfinite="ignore")
    assert not np.all(np.isfinite(rf["Gamma"]))       # not stopped: inf/NaN to the end

    sim = Simulator(_pole_diagram(1e3), dt)
    with pytest.warns(NumericalGuardWarning, match=r"G: Gamma was clamped .* by t = 1.5 s") as seen:
        res = sim.simulate(1.5, record=["Gamma", "H_hat", "clamped"])   # the simulator warns itself
    assert len(seen) == 1
    G, H = res["Gamma"], res["H_hat"]
    assert np.all(np.isfinite(G)) and np.max(np.abs(G)) <= 1e3
    # before the bound is reached the guard is inactive: Gamma = 1/H_hat to RK4 accuracy
    early = res.t <= 0.98
    np.testing.assert_allclose(G[early], 1.0 / H[early], rtol=1e-6)
    np.testing.assert_array_equal(G[early], rf["Gamma"][early])
    first = res.t[np.argmax(res["clamped"] > 0)]
    assert 0.998 <= first <= 1.0                      # |1/(t - 1)| = 1e3 at t = 0.999
    n = int(sim.signal("clamped")[0])
    assert n == int(sim.signal("G.clamped")[0]) > 400  # pinned (sign kept) after the pole
    with pytest.warns(NumericalGuardWarning, match=r"G: Gamma was clamped .*gamma_max = 1000"):
        msgs = warn_guards(sim)
    assert len(msgs) == 1 and f"in {n} accepted step(s)" in msgs[0]


def test_poor_start_in_closed_loop_is_reported():
    """Gamma0 = -20 (H_hat0 = -0.05): the dither makes H_hat cross zero at t ~ 13.7 s.

    Unguarded, Gamma overflows to NaN two steps after the pole; guarded, Gamma stays
    within gamma_max, the events are counted, the monitor reports the first one
    at once and warn_guards names the filter, the bound and the divergence."""
    p = ScalarKHVLoop(Gamma0=-20.0)
    free = _loop(p, gamma_max=math.inf)
    # the pole poisons the whole state in one step: the first non-finite entry is z's
    with pytest.warns(DivergenceWarning, match=r"at t = 13.6736 s: block ctrl/z_filter, state z = nan"):
        rf = free.simulate(16.0, record=["Gamma"], every=1, on_nonfinite="warn")
    assert 13.67 < free.t < 13.68 and rf.meta["diverged"].t == free.t
    assert np.all(np.isfinite(rf["Gamma"])) and rf.t[-1] < free.t

    sim = _loop(p)
    gmax = sim.param("ctrl/Gamma_filter", "gamma_max")[0]
    assert gmax == 2e4
    mon = GuardMonitor(sim)
    t, h, first = 0.0, 0.01, None
    with pytest.warns(NumericalGuardWarning, match="ctrl/Gamma_filter: Gamma was clamped") as seen:
        while t < 16.0 - 1e-9:
            sim.advance(t, h)
            t += h
            msgs = mon.poll()
            if msgs and first is None:
                first = (t, msgs)
    assert len(seen) == 1 and "by t = 13.68 s" in str(seen[0].message)   # once per run, at once
    assert first is not None and 13.0 < first[0] < 14.5
    assert "ctrl/Gamma_filter" in first[1][0] and "gamma_max = 20000" in first[1][0]
    G = sim.signal("Gamma")[0]
    assert math.isfinite(G) and abs(G) <= gmax
    with pytest.warns(NumericalGuardWarning, match="H_hat passed near zero"):
        warn_guards(sim)


def test_fmu_logs_gamma_clamp(fmu_libs):
    """The poor start through the FMUs: the controller must log a warning naming the bound."""
    from fmi_harness import OK

    ctrl, plant = fmu_libs["PTESController"], fmu_libs["DelayedQuadraticMap"]
    c, p = ctrl.instantiate("clamp_c"), plant.instantiate("clamp_p")
    try:
        assert c.init(0.0, reals={"Gamma0": -20.0}) == OK and p.init(0.0) == OK
        t, h = 0.0, 1e-3
        for _ in range(15000):
            assert p.set_real([plant.vr["theta"]], c.reals("theta")) == OK
            assert c.set_real([ctrl.vr["y"]], p.reals("y")) == OK
            assert c.do_step(t, h) == OK and p.do_step(t, h) == OK
            t += h
        # logged in the warning category with the status the call returned (pythonfmu's doStep
        # has no Warning: OK)
        warned = [(st, m) for st, cat, m in c.log if cat == "logStatusWarning" and "gamma_max" in m]
        assert all(st == OK for st, _ in warned), warned
        assert warned, "no warning about the Gamma clamp was logged"
    finally:
        c.free()
        p.free()
