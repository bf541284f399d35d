"""TransportDelay y(t) = u(t - tau): Hermite reads of committed samples, exact for cubics."""
from __future__ import annotations

import math

import numpy as np
import pytest

from blocks import (Constant, Diagram, Gain, Integrator, Product, Simulator, StaticMap, Sum, Time,
                    TransportDelay)
from blocks.transport_delay import delay_capacity

C = (0.5, -1.5, 0.75, 2.0)     # p(t) = c0 + c1 t + c2 t^2 + c3 t^3


def cubic(t):
    t = np.asarray(t, dtype=float)
    return C[0] + t * (C[1] + t * (C[2] + t * C[3]))


def cubic_integral(a, b):
    P = lambda t: C[0] * t + C[1] * t ** 2 / 2 + C[2] * t ** 3 / 3 + C[3] * t ** 4 / 4
    return P(b) - P(a)


def cubic_diagram(tau):
    """p(t) from Time, Product, Gain, Constant and Sum blocks, delayed, then integrated."""
    d = Diagram("cubic")
    d.add("t", Time())
    d.add("t2", Product())
    d.add("t3", Product())
    d.add("c0", Constant(C[0]))
    for i in (1, 2, 3):
        d.add(f"g{i}", Gain(C[i]))
    d.add("p", Sum("++++"))
    d.add("delay", TransportDelay(tau, history=cubic))
    d.add("int", Integrator(0.0))
    d.connect("t.y", "t2.a").connect("t.y", "t2.b")
    d.connect("t2.y", "t3.a").connect("t.y", "t3.b")
    d.connect("t.y", "g1.u").connect("t2.y", "g2.u").connect("t3.y", "g3.u")
    d.connect("c0.y", "p.u1").connect("g1.y", "p.u2").connect("g2.y", "p.u3").connect("g3.y", "p.u4")
    d.connect("p.y", "delay.u")
    d.connect("delay.y", "int.u")
    return d


@pytest.mark.parametrize("tau", [0.3725, 0.01, 0.0137])
def test_cubic_input_is_reproduced_exactly(tau):
    # Samples carry the 4-point backward-difference derivative, exact for cubics,
    # so the Hermite read is exact at every time, grid point or RK stage: the
    # delayed output at the grid and its integral (RK4 = Simpson, exact for a
    # cubic integrand evaluated at the stage times) match to rounding.
    dt = 0.01
    sim = Simulator(cubic_diagram(tau), dt, compiled=False)
    res = sim.simulate(1.5, record=["p.y", "delay.y", "int.y"])
    t = res.t
    scale = np.max(np.abs(cubic(t)))
    np.testing.assert_allclose(res["p.y"], cubic(t), rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(res["delay.y"], cubic(t - tau), rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(res["int.y"], cubic_integral(-tau, t - tau), rtol=0, atol=1e-11 * scale)


W = 5.0


def sine_errors(dt, tau=1.0 / 3.0):
    d = Diagram("sine_delay")
    d.add("t", Time())
    d.add("u", StaticMap.from_function(lambda th: math.sin(5.0 * th[0])))
    d.add("delay", TransportDelay(tau, history=lambda s: np.sin(W * s)))
    d.add("int", Integrator(0.0))
    d.connect("t.y", "u.theta")
    d.connect("u.y", "delay.u")
    d.connect("delay.y", "int.u")
    res = Simulator(d, dt, compiled=False).simulate(2.0, record=["delay.y", "int.y"])
    t = res.t
    e_out = np.max(np.abs(res["delay.y"] - np.sin(W * (t - tau))))
    e_int = np.max(np.abs(res["int.y"] - (np.cos(-W * tau) - np.cos(W * (t - tau))) / W))
    return e_out, e_int


def test_sine_to_rk4_order(observed_order):
    # tau/dt is not an integer, so grid reads interpolate between samples
    dts = [0.04, 0.02, 0.01, 0.005, 0.0025]
    errs = np.array([sine_errors(dt) for dt in dts])
    p_out = observed_order(dts, errs[:, 0])
    p_int = observed_order(dts, errs[:, 1])
    print("\nTransportDelay, u = sin(5 t), tau = 1/3")
    for dt, (e1, e2) in zip(dts, errs):
        print(f"  dt = {dt:<7g} |y - u(t - tau)| = {e1:.3e}   |int y - exact| = {e2:.3e}")
    print(f"  observed order: delayed output {p_out:.2f}, integral of it {p_int:.2f}")
    assert 3.5 < p_out < 4.6
    assert 3.5 < p_int < 4.6
    assert errs[-1, 0] < 1e-9 and errs[-1, 1] < 1e-9


def test_vector_delay_with_history_function():
    x0, c = np.array([1.0, -2.0]), np.array([0.5, 3.0])
    tau, dt = 0.25, 0.01
    d = Diagram("vec")
    d.add("c", Constant(c))
    d.add("x", Integrator(x0))
    d.add("delay", TransportDelay(tau, shape=(2,), history=lambda s: x0 + np.multiply.outer(s, c)))
    d.connect("c.y", "x.u")
    d.connect("x.y", "delay.u")
    res = Simulator(d, dt, compiled=False).simulate(1.0, record=["delay.y"])
    assert res["delay.y"].shape == (101, 2)
    exact = x0 + np.multiply.outer(res.t - tau, c)
    np.testing.assert_allclose(res["delay.y"], exact, rtol=0, atol=1e-12)


def test_constant_history_and_memory_bound():
    tau, dt = 0.5, 0.01
    d = Diagram("const")
    d.add("c", Constant(2.0))
    d.add("delay", TransportDelay(tau, history=-1.0))
    d.connect("c.y", "delay.u")
    sim = Simulator(d, dt, compiled=False)
    size = sim.F.size
    res = sim.simulate(2.0, record=["delay.y"])
    y, t = res["delay.y"], res.t
    assert np.all(y[t <= tau - dt - 1e-12] == -1.0)
    np.testing.assert_allclose(y[t >= tau + 1e-12], 2.0, rtol=0, atol=1e-14)
    # the inconsistent history at t0 shows up as a jump spread over [tau - dt, tau]
    assert y[np.searchsorted(t, tau - 1e-9)] == pytest.approx(2.0, abs=1e-14)
    assert sim.F.size == size                           # ring buffer: memory fixed by tau / dt
    assert delay_capacity(tau, dt) == 55
    assert delay_capacity(1.0, 1e-3) == 1005


def test_validation():
    with pytest.raises(ValueError, match=r"tau = 0.*> 0"):
        TransportDelay(0.0)
    with pytest.raises(ValueError, match="history"):
        TransportDelay(1.0, history=math.nan)
    blk = TransportDelay(1.0)
    assert blk.feedthrough == set() and blk.delay_line() is not None
    d = Diagram("short")
    d.add("c", Constant(1.0))
    d.add("delay", TransportDelay(1e-3))
    d.connect("c.y", "delay.u")
    with pytest.raises(ValueError, match=r"tau = 0.001 must be >= dt = 0.01"):
        Simulator(d, 0.01, compiled=False)
    Simulator(d, 1e-3, compiled=False)                  # tau = dt is allowed
