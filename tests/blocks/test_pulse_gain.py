"""PulseGain K_tau = (2/tau) max{0, -chi_1 |chi_1|}  [eq:mathcalK_T], [eq:mathcalK_tau]."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from blocks import Diagram, Integrator, Oscillator, PulseGain, Simulator
from blocks.pulse_gain import pulse_gain_output

TAUS = (1.0, 2.0, 4.0)   # K_T, K_2T and K_4T for T = 1


def _K(tau, t, delta=0.0):
    """The block's output function fed with the closed-form chi_1(t)."""
    k = np.zeros(1)
    pulse_gain_output(t, np.zeros(0), np.array([tau]),
                      np.array([math.sin(math.pi / tau * (t + delta * tau))]), k)
    return k[0]


@pytest.mark.parametrize("tau", TAUS)
def test_quadrature_over_active_half_period_is_one(tau):
    # chi0 = (0, 1): chi_1 = sin(pi t / tau) < 0 on (tau, 2 tau), the active half-period
    val, _ = quad(lambda t: _K(tau, t), tau, 2 * tau, epsabs=1e-13, epsrel=1e-13)
    assert abs(val - 1.0) < 1e-12
    assert quad(lambda t: _K(tau, t), 0.0, tau)[0] == 0.0
    # mean over the active half-period is 1/tau, peak 2/tau at its middle
    assert _K(tau, 1.5 * tau) == pytest.approx(2.0 / tau, rel=1e-15)


def test_integrator_of_pulse_is_one_per_period():
    # Integrate K_tau with an Integrator in the diagram (RK4, dt = 1e-3):
    # 0 over the idle half-period, 1 over the active one, for each tau and
    # for a shifted phase (any window of length 2 tau holds one full pulse).
    dt = 1e-3
    d = Diagram("pulse_integral")
    cases = [(tau, 0.0) for tau in TAUS] + [(2.0, 0.3)]
    for i, (tau, delta) in enumerate(cases):
        d.add(f"osc{i}", Oscillator(tau, (math.sin(math.pi * delta), math.cos(math.pi * delta))))
        d.add(f"K{i}", PulseGain(tau))
        d.add(f"I{i}", Integrator(0.0))
        d.connect(f"osc{i}.x1", f"K{i}.chi1")
        d.connect(f"K{i}.K", f"I{i}.u")
    sim = Simulator(d, dt, compiled=False)
    res = sim.simulate(8.0, record=[f"I{i}.y" for i in range(len(cases))])
    t = res.t
    for i, (tau, delta) in enumerate(cases):
        acc = res[f"I{i}.y"]
        k_idle, k_end = int(round(tau / dt)), int(round(2 * tau / dt))
        assert t[k_end] == pytest.approx(2 * tau, abs=1e-12)
        if delta == 0.0:
            assert abs(acc[k_idle]) < 1e-15           # K = 0 while chi_1 >= 0
            assert abs(acc[k_end] - 1.0) < 1e-9, (tau, acc[k_end] - 1.0)
        else:
            assert abs(acc[k_end] - acc[0] - 1.0) < 1e-9
        n_periods = int(8.0 // (2 * tau))
        k_last = int(round(n_periods * 2 * tau / dt))
        assert abs(acc[k_last] - n_periods) < 1e-9 * n_periods


def test_product_with_delayed_pulse_vanishes():
    # K_T(t) K_T(t - T) = 0 for t >= T: the pulses of two consecutive half-periods never overlap
    T, dt = 1.0, 1e-3
    for delta in (0.0, 0.37, -0.81):
        d = Diagram("kt")
        d.add("osc", Oscillator(T, (math.sin(math.pi * delta), math.cos(math.pi * delta))))
        d.add("K", PulseGain(T))
        d.connect("osc.x1", "K.chi1")
        res = Simulator(d, dt, compiled=False).simulate(5.0, record=["K.K"])
        K = res["K.K"]
        lag = int(round(T / dt))
        prod = K[lag:] * K[:-lag]
        assert np.max(prod) <= 1e-28             # zero up to the rounding of chi_1 at crossings
        assert np.max(K) == pytest.approx(2.0 / T, rel=1e-6)
        # K equals the closed form (2/T) sin^2 on the active half-periods, 0 elsewhere
        # (up to the oscillator's RK4 phase error, (pi dt / T)^5 / 120 per step)
        s = np.sin(math.pi / T * (res.t + delta * T))
        np.testing.assert_allclose(K, np.where(s < 0, 2.0 / T * s * s, 0.0), rtol=0, atol=5e-11)


def test_feedthrough_and_validation():
    blk = PulseGain(2.0)
    assert blk.feedthrough == {("chi1", "K")}
    assert blk.inputs == {"chi1": ()} and blk.outputs == {"K": ()}
    with pytest.raises(ValueError, match=r"tau = -1.*> 0"):
        PulseGain(-1.0)
    with pytest.raises(ValueError, match="tau"):
        PulseGain(math.nan)
