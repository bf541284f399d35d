"""Oscillator on S^1 [eq:oscillator_system_periodic_time-varying_feedbacks(_tau)], docs/theory.md section 2."""
from __future__ import annotations

import math

import numpy as np
import pytest

from blocks import Diagram, Oscillator, Simulator
from blocks.oscillator import oscillator_derivative, oscillator_project


def _phase_start(delta):
    """zeta(0) for phase delta: zeta_1 = sin(pi delta), zeta_2 = cos(pi delta)."""
    return (math.sin(math.pi * delta), math.cos(math.pi * delta))


def test_closed_forms_sin_cos():
    # docs/theory.md section 2: zeta_1(t) = sin(pi/T (t + delta_zeta T)), zeta_2 = cos(...), and
    # xi_1(t) = sin(pi/(2T) (t + 2 delta_xi T)) for the tau = 2T oscillator.
    T = 1.3
    cases = {"z0": (T, 0.0), "z1": (T, 0.5), "z2": (T, -0.5), "z3": (T, 0.3),
             "x0": (2 * T, 0.0), "x1": (2 * T, -0.7), "x2": (2 * T, 1.0)}
    d = Diagram("osc")
    for name, (tau, delta) in cases.items():
        d.add(name, Oscillator(tau, _phase_start(delta)))
    sim = Simulator(d, 1e-3, compiled=False)
    refs = [f"{n}.{p}" for n in cases for p in ("x1", "x2")]
    res = sim.simulate(3.0, record=refs)
    t = res.t
    assert t[-1] == pytest.approx(3.0) and len(t) == 3001
    for name, (tau, delta) in cases.items():
        phase = math.pi / tau * (t + delta * tau)
        # RK4's phase error is (omega dt)^5 / 120 per step: 2e-12 after 3000 steps at T = 1.3
        tol = 3000 * (math.pi / tau * 1e-3) ** 5 / 120 + 1e-13
        np.testing.assert_allclose(res[f"{name}.x1"], np.sin(phase), rtol=0, atol=tol)
        np.testing.assert_allclose(res[f"{name}.x2"], np.cos(phase), rtol=0, atol=tol)


def test_stays_on_circle_over_1e7_steps():
    # 1e7 RK4 steps of dt = 1e-3 (t = 1e4 s). The block renormalises chi onto
    # S^1 after every accepted step (project_fn), so |chi| = 1 to rounding; the
    # phase error of RK4 at omega dt = pi 1e-3 stays ~(omega dt)^5/120 per step.
    tau, dt, n = 1.0, 1e-3, 10_000_000
    d = Diagram("osc_only")
    d.add("osc", Oscillator(tau, (0.0, 1.0)))
    sim = Simulator(d, dt)
    res = sim.simulate(n * dt, record=["osc.x1", "osc.x2"], every=10_000)
    assert sim.grid_index == n
    r = np.hypot(res["osc.x1"], res["osc.x2"])
    assert len(r) == 1001
    assert np.max(np.abs(r - 1.0)) < 1e-12
    chi = sim.state("osc", "chi")
    assert abs(math.hypot(*chi) - 1.0) < 1e-12
    # t = 1e4 = an even number of half-periods: chi returns to (0, 1)
    assert abs(chi[0]) < 1e-6 and abs(chi[1] - 1.0) < 1e-12


def test_projection_is_what_keeps_it_on_circle():
    # Without the projection RK4 shrinks |chi| by ~(omega dt)^6/144 per step.
    class Unprojected(Oscillator):
        project_fn = None

    d = Diagram("osc_unprojected")
    d.add("osc", Unprojected(0.05, (0.0, 1.0)))
    sim = Simulator(d, 1e-3, compiled=False)
    sim.simulate(2.0)
    drift = abs(math.hypot(*sim.state("osc", "chi")) - 1.0)
    assert drift > 1e-10       # (pi/0.05 * 1e-3)^6 / 144 * 2000 steps ~ 8.5e-10
    x = np.array([0.6, 0.8]) * 1.001
    oscillator_project(x, np.array([1.0]))
    assert math.hypot(*x) == pytest.approx(1.0, abs=1e-15)


def test_derivative_is_rotation():
    dx = np.zeros(2)
    oscillator_derivative(0.0, np.array([0.6, 0.8]), np.array([2.0]), dx)
    s = math.pi / 2.0
    np.testing.assert_allclose(dx, [s * 0.8, -s * 0.6], rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", ["chi0", "zeta0", "xi0"])
def test_rejects_start_off_circle(name):
    with pytest.raises(ValueError, match=name) as err:
        Oscillator(1.0, (0.5, 0.5), name=name)
    assert "unit circle" in str(err.value) and "0.707" in str(err.value)


def test_rejects_bad_start_and_tau():
    with pytest.raises(ValueError, match=r"chi0 = \[1.0, 0.0, 0.0\]"):
        Oscillator(1.0, (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="chi0"):
        Oscillator(1.0, (math.nan, 1.0))
    with pytest.raises(ValueError, match=r"tau = 0.*> 0"):
        Oscillator(0.0)
    with pytest.raises(ValueError, match="tau"):
        Oscillator(math.inf)
    # just within the tolerance is accepted
    Oscillator(1.0, (0.0, 1.0 + 1e-10))
