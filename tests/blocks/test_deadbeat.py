"""Dead-beat demo of docs/theory.md section 2 (paper's Figures 1 and 2, Lemma 1).

    x'(t) = -K_T(t) x(t - T) + v(t),  T = 1,  zeta(0) = (0, 1),  x = -1 on [-T, 0]

K_T = 0 on [0, T] and has mean 1/T on [T, 2T], so x(2T) = x(T) (1 - int K_T) = 0:
x reaches 0 at t = 2T and stays there. With v = 1 for t < 1 s and 0 after,
x(1) = 0, x(2) = int_1^2 K_T(s) (2 - s) ds = 1/2, and the second pulse kills
it at t = 4 s.
"""
from __future__ import annotations

import numpy as np
import pytest

from blocks import (Diagram, Gain, Integrator, Oscillator, Product, PulseGain, Simulator, StaticMap,
                    Sum, Time, TransportDelay)


def _loop(with_v: bool, v_as_input: bool = False) -> Diagram:
    T = 1.0
    d = Diagram("deadbeat")
    d.add("osc", Oscillator(T, (0.0, 1.0), name="zeta0"))
    d.add("K", PulseGain(T))
    d.add("x_T", TransportDelay(T, history=-1.0))
    d.add("Kx", Product())
    d.add("x", Integrator(-1.0))
    d.connect("osc.x1", "K.chi1")
    d.connect("K.K", "Kx.a")
    d.connect("x_T.y", "Kx.b")
    d.connect("x.y", "x_T.u")
    d.add("dx", Sum("-+") if with_v else Gain(-1.0))
    if with_v:
        d.connect("Kx.y", "dx.u1")
        if v_as_input:
            d.expose_input("v", "dx.u2")
        else:
            d.add("clock", Time())
            d.add("v", StaticMap.from_function(lambda th: 1.0 if th[0] < 1.0 else 0.0))
            d.connect("clock.y", "v.theta")
            d.connect("v.y", "dx.u2")
    else:
        d.connect("Kx.y", "dx.u")
    d.connect("dx.y", "x.u")
    d.expose_output("x", "x.y")
    return d


def _at(res, t):
    return res["x"][int(np.argmin(np.abs(res.t - t)))]


@pytest.mark.parametrize("dt", [1e-3, 1e-4])
def test_deadbeat_at_2T(dt):
    res = Simulator(_loop(False), dt).simulate(8.0, record=["x"])
    x, t = res["x"], res.t
    assert np.all(x[t <= 1.0] == -1.0)                  # zero gain on [0, T]: x holds
    assert np.max(np.abs(x[t >= 2.0 - 1e-12])) < 1e-9
    assert np.max(np.abs(x[(t > 1.2) & (t < 1.8)] + 1.0)) > 0.1   # it does move in between


@pytest.mark.parametrize("dt", [1e-3, 1e-4])
def test_deadbeat_with_vanishing_input_at_4s(dt):
    res = Simulator(_loop(True), dt).simulate(8.0, record=["x"])
    x, t = res["x"], res.t
    assert np.max(np.abs(x[t >= 4.0 - 1e-12])) < 1e-9
    assert np.min(np.abs(x[(t > 2.0) & (t < 3.0)])) > 0.49  # not yet at 0 after the first pulse
    # v jumps on the grid point t = 1, where RK4's last stage of [1 - dt, 1] already
    # reads v = 0: x(1) and x(2) are off by dt/6; the dead-beat at 4 s does not care
    assert abs(_at(res, 1.0)) < dt / 6 * 1.001
    assert abs(_at(res, 2.0) - 0.5) < dt / 6 * 1.001


def test_deadbeat_with_input_held_exactly():
    # v as a diagram input held over each advance (zero-order hold): exact Lemma 1 values
    dt = 1e-3
    sim = Simulator(_loop(True, v_as_input=True), dt)
    sim.advance(0.0, 1.0, {"v": 1.0})
    assert abs(sim.outputs()["x"]) < 1e-12               # x(1) = -1 + int_0^1 v = 0
    sim.set_inputs({"v": 0.0})
    res = sim.simulate(8.0, record=["x"])
    assert abs(_at(res, 2.0) - 0.5) < 1e-10              # RK4 quadrature of K_T(s) (2 - s)
    assert _at(res, 3.0) == _at(res, 2.0)                # K_T = 0 on [2, 3]: x holds exactly
    assert np.max(np.abs(res["x"][res.t >= 4.0 - 1e-12])) < 1e-9
