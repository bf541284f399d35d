"""Input extrapolation over a communication step (blocks/engine/input_history.py)."""
from __future__ import annotations

import math
import random

import numpy as np
import pytest

from blocks.engine.input_history import InputHistory, extrapolation_coeffs, step_coeffs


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
            hist.push(t, [math.sin(nu * t)])
            c = hist.coeffs(h)[0]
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
