"""Input extrapolation over a communication step (blocks/engine/input_hold.py)."""
from __future__ import annotations

import math
import random

import numpy as np
import pytest

from blocks import Diagram, Integrator, Simulator
from blocks.engine.input_hold import (CoSimPort, InputHistory, SimulatorInput, extrapolation_coeffs,
                                      step_coeffs)


def cubic_value(c, tau):
    return c[0] + tau * (c[1] + tau * (c[2] + tau * c[3]))


def poly(coeffs):
    return lambda s: sum(a * s ** k for k, a in enumerate(coeffs))


@pytest.mark.parametrize("mode,order", [("hold", 0), ("cubic", 3), ("extrapolate", 4)])
def test_exact_for_polynomials_of_the_mode_order_nonuniform_times(mode, order):
    rng = random.Random(1)
    f = poly([0.3, -1.2, 0.7, 2.0, -0.4][:order + 1])
    times = np.cumsum([0.0] + [rng.uniform(0.5, 2.0) * 1e-2 for _ in range(6)])
    h = 1.3e-2
    c = extrapolation_coeffs(times, f(times), mode, h)[0]
    t = times[-1]
    for tau in ((0.0, 0.5 * h, h) if mode == "extrapolate" else np.linspace(0, h, 7)):
        assert cubic_value(c, tau) == pytest.approx(f(t + tau), rel=1e-9, abs=1e-11)


def test_extrapolate_is_the_quartic_at_the_rk4_stage_times():
    rng = random.Random(2)
    x = [0.0, -1.0e-4, -2.1e-4, -2.9e-4, -4.2e-4]
    f = [rng.uniform(-1, 1) for _ in x]
    h = 1.1e-4
    c = step_coeffs(x, f, h, 4)
    quartic = np.polyfit(x, f, 4)
    for tau in (0.0, 0.5 * h, h, x[1]):
        assert cubic_value(c, tau) == pytest.approx(np.polyval(quartic, tau), rel=1e-7, abs=1e-9)


def test_lower_order_until_enough_samples():
    hist = InputHistory(1, "extrapolate")
    hist.push(0.0, [2.0])
    assert hist.coeffs(0.1) == [(2.0, 0.0, 0.0, 0.0)]
    hist.push(0.1, [3.0])
    assert hist.coeffs(0.1)[0] == pytest.approx((3.0, 10.0, 0.0, 0.0))
    hist.push(0.2, [5.0])                       # quadratic through three samples
    c = hist.coeffs(0.1)[0]
    assert c[3] == 0.0 and cubic_value(c, -0.2) == pytest.approx(2.0)


def test_sample_equals_push_plus_coeffs_bitwise_scalar_and_vector():
    rng = random.Random(3)
    for width in (1, 3):
        for mode in ("extrapolate", "cubic", "hold"):
            a, b = InputHistory(width, mode), InputHistory(width, mode)
            t = 0.25
            for _ in range(9):
                h = rng.uniform(0.5, 1.5) * 1e-4
                row = [math.sin(1000 * t + i) for i in range(width)]
                fast = a.sample(t, h, row)
                b.push(t, row)
                slow = [c for cs in b.coeffs(h) for c in cs]
                assert np.allclose(fast, slow, rtol=1e-12, atol=1e-14)
                t += h


def test_repeated_sample_time_replaces_and_earlier_time_is_rejected():
    hist = InputHistory(1, "cubic")
    hist.push(0.0, [1.0])
    hist.push(0.1, [2.0])
    hist.push(0.1, [4.0])
    assert hist.count == 2 and hist.values[0] == [4.0]
    with pytest.raises(ValueError, match="before the newest"):
        hist.push(0.05, [1.0])
    with pytest.raises(ValueError, match="finite"):
        hist.push(0.2, [float("nan")])
    assert hist.count == 2


def test_mode_is_validated():
    with pytest.raises(ValueError, match="input_mode"):
        InputHistory(1, "linear")


def test_sinusoid_errors_by_mode():
    """cubic errs by ~(nu h)^4 in phase with u; extrapolate by ~(nu h)^5 at the stage times."""
    nu, h = 2000.0, 1e-4
    errs = {}
    for mode in ("hold", "cubic", "extrapolate"):
        hist, worst = InputHistory(1, mode), 0.0
        for k in range(100):
            t = k * h
            c = hist.sample(t, h, [math.sin(nu * t)])
            if k > 8:
                for tau in (0.5 * h, h):
                    worst = max(worst, abs(cubic_value(c, tau) - math.sin(nu * (t + tau))))
        errs[mode] = worst
    assert errs["hold"] > 0.15
    assert 0.5 * (nu * h) ** 4 < errs["cubic"] < 1.5 * (nu * h) ** 4
    assert errs["extrapolate"] < 1.5 * (nu * h) ** 5


def test_history_state_round_trip():
    hist = InputHistory(2, "extrapolate")
    for k in range(7):
        hist.push(k * 0.1, [k, -k])
    other = InputHistory(2, "extrapolate")
    other.set_state(hist.get_state())
    assert other.coeffs(0.1) == hist.coeffs(0.1)
    with pytest.raises(ValueError):
        InputHistory(3, "extrapolate").set_state(hist.get_state())


def integrator_of_input():
    d = Diagram("int")
    d.add("i", Integrator(0.0))
    d.expose_input("u", "i.u")
    d.expose_output("x", "i.y")
    return d


@pytest.mark.parametrize("compiled", [False, True])
def test_cosim_port_step_is_bitwise_set_inputs_plus_advance(compiled):
    """CoSimPort.step == history.push + sim.set_inputs(coeffs=...) + sim.advance, incl. off-grid steps."""
    a = Simulator(integrator_of_input(), 1e-3, compiled=compiled)
    b = Simulator(integrator_of_input(), 1e-3, compiled=compiled)
    port = CoSimPort(a, "u", "extrapolate")
    hist = InputHistory(1, "extrapolate")
    t = 0.0
    for k, h in enumerate([1e-3, 1e-3, 2.5e-3, 0.4e-3, 0.6e-3, 1e-3, 3.3e-3, 1e-3]):
        u = math.sin(50.0 * t)
        assert port.step(t, h, [u])
        hist.push(t, [u])
        b.set_inputs(coeffs={"u": np.array(hist.coeffs(h))})
        b.advance(t, h)
        t += h
        assert np.array_equal(a.F, b.F)
        assert np.array_equal(a.I, b.I)
    assert a.outputs()["x"] == pytest.approx((1 - math.cos(50.0 * t)) / 50.0, rel=2e-2)


def test_cosim_port_refuses_a_wrong_start_time_without_changing_anything():
    sim = Simulator(integrator_of_input(), 1e-3, compiled=False)
    port = CoSimPort(sim, "u")
    F = sim.F.copy()
    assert not port.step(0.5, 1e-3, [1.0])
    assert not port.step(0.0, 0.0, [1.0])
    assert not port.step(0.0, float("inf"), [1.0])
    assert np.array_equal(sim.F, F) and port.history.count == 0


def test_simulator_input_write_matches_set_inputs_and_checks():
    a = Simulator(integrator_of_input(), 1e-3, compiled=False)
    b = Simulator(integrator_of_input(), 1e-3, compiled=False)
    a.advance(0.0, 1e-3)
    b.advance(0.0, 1e-3)
    SimulatorInput(a, "u").write([(1.0, 2.0, 3.0, 4.0)])
    b.set_inputs(coeffs={"u": [[1.0, 2.0, 3.0, 4.0]]})
    a.advance(1e-3, 1e-3)
    b.advance(1e-3, 1e-3)
    assert np.array_equal(a.F, b.F)
    with pytest.raises(ValueError, match="finite"):
        SimulatorInput(a, "u").write([(1.0, float("inf"), 0.0, 0.0)])
    with pytest.raises(ValueError, match="unknown input"):
        SimulatorInput(a, "v")


@pytest.mark.parametrize("compiled", [False, True])
def test_delay_only_shortcut_gives_the_same_numbers(compiled):
    """An input that feeds only a delay needs no polynomial on steps of <= dt from the grid."""
    from blocks.delayed_map import DelayedMap

    dt = 1e-3
    a = Simulator(DelayedMap(5 * dt, 1.0, 0.5, -2.0, theta_history=0.2), dt, compiled=compiled)
    b = Simulator(DelayedMap(5 * dt, 1.0, 0.5, -2.0, theta_history=0.2), dt, compiled=compiled)
    pa, pb = CoSimPort(a, "theta", delay_only=True), CoSimPort(b, "theta", delay_only=False)
    lay = a.layout
    signals = slice(lay.os + lay.n_ext, lay.op)      # every signal but the input's own value
    t = 0.0
    for h in [dt] * 6 + [0.4 * dt, 0.6 * dt, 2.5 * dt, 0.5 * dt, dt, dt, 3 * dt] + [dt] * 8:
        u = [math.sin(300.0 * t)]
        assert pa.step(t, h, u) and pb.step(t, h, u)
        t += h
        assert np.array_equal(a.F[signals], b.F[signals])
        assert np.array_equal(a.F[lay.odb:], b.F[lay.odb:])
        assert np.array_equal(a.I, b.I) and a.t == b.t
    assert pa.history.get_state() == pb.history.get_state()
