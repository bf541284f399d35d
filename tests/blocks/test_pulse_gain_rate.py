"""PulseGainRate L_T = -(4 pi / T^2) max{0, -zeta_1} zeta_2 = dK_T/dt  [eq:mathcalL_T]."""
from __future__ import annotations

import math

import numpy as np
import pytest

from blocks import Diagram, Oscillator, PulseGain, PulseGainRate, Simulator
from blocks.pulse_gain_rate import pulse_gain_rate_output


@pytest.mark.parametrize("T, delta", [(1.0, 0.0), (2.0, 0.0), (1.0, 0.4)])
def test_rate_matches_finite_difference_of_gain(T, delta):
    dt = 1e-3
    d = Diagram("kl")
    d.add("osc", Oscillator(T, (math.sin(math.pi * delta), math.cos(math.pi * delta))))
    d.add("K", PulseGain(T))
    d.add("L", PulseGainRate(T))
    d.connect("osc.x1", "K.chi1")
    d.connect("osc.x1", "L.chi1")
    d.connect("osc.x2", "L.chi2")
    res = Simulator(d, dt, compiled=False).simulate(4.0 * T, record=["K.K", "L.L"])
    t, K, L = res.t, res["K.K"], res["L.L"]
    fd = (K[2:] - K[:-2]) / (2 * dt)
    err = np.abs(fd - L[1:-1])
    # K_T is C^1 but its second derivative jumps where zeta_1 crosses 0 (t + delta T = k T):
    # central differences are O(dt^2) away from those points, O(dt) next to them
    phase = (t[1:-1] / T + delta) % 1.0
    near = np.minimum(phase, 1.0 - phase) * T < 2 * dt
    Kppp = 8 * math.pi ** 3 / T ** 4                   # max |K'''|
    assert np.max(err[~near]) < Kppp * dt ** 2 / 6 * 1.05
    assert np.max(err[near]) < 2 * math.pi ** 2 / T ** 3 * dt   # (|K''| / 2) dt
    assert np.max(np.abs(L)) == pytest.approx(2 * math.pi / T ** 2, rel=1e-5)
    # L vanishes exactly wherever K does
    assert np.all(L[K == 0.0] == 0.0)


def test_rate_formula_direct():
    L = np.zeros(1)
    T = 1.5
    pulse_gain_rate_output(0.0, np.zeros(0), np.array([T]), np.array([-0.6]), np.array([0.8]), L)
    assert L[0] == pytest.approx(-(4 * math.pi / T ** 2) * 0.6 * 0.8, rel=1e-15)
    pulse_gain_rate_output(0.0, np.zeros(0), np.array([T]), np.array([0.6]), np.array([0.8]), L)
    assert L[0] == 0.0


def test_feedthrough_and_validation():
    blk = PulseGainRate(1.0)
    assert blk.feedthrough == {("chi1", "L"), ("chi2", "L")}
    with pytest.raises(ValueError, match=r"T = 0.*> 0"):
        PulseGainRate(0.0)
