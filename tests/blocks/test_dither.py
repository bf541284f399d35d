"""Dither S, M, N  [eq:dither_signal_as_tiago_S/M/N] and the MULTIVAR forms; averaging properties."""
from __future__ import annotations

import math

import numpy as np
import pytest

from blocks import Dither
from blocks.dither import dither_output


def _signals(blk, t):
    n = blk.params["a"].size
    S, M, N = np.zeros(n), np.zeros(n), np.zeros(n * n)
    dither_output(t, np.zeros(0), blk.param_vector(), S, M, N)
    return S, M, N.reshape(n, n)


def test_scalar_formulas_and_phase_advance():
    a, w, D = 0.5, 7.0, 0.3
    blk = Dither(a, w, D=D)
    assert blk.outputs == {"S": (), "M": (), "N": ()}
    for t in (0.0, 0.1, 1.234):
        S, M, N = _signals(blk, t)
        assert S[0] == pytest.approx(a * math.sin(w * (t + D)), abs=1e-15)
        assert M[0] == pytest.approx(2 / a * math.sin(w * t), abs=1e-14)
        assert N[0, 0] == pytest.approx(16 / a ** 2 * (math.sin(w * t) ** 2 - 0.5), abs=1e-13)
        # S_D(t - D) = a sin(omega t): the map sees the undelayed dither
        assert _signals(blk, t - D)[0][0] == pytest.approx(a * math.sin(w * t), abs=1e-15)


def test_scalar_averages_give_gradient_and_hessian():
    # mean over one dither period of M y = H* (theta_hat - theta*), of N y = H*   (docs/theory.md section 1, D = 0)
    a, w, H, ys, ts, th = 0.5, 10.0, -0.8, 5.0, 2.0, -1.3
    blk = Dither(a, w)
    ts_grid = np.arange(64) * (2 * math.pi / w / 64)      # trapezoid rule: exact for trig polynomials
    My = Ny = 0.0
    for t in ts_grid:
        S, M, N = _signals(blk, t)
        y = ys + H / 2 * (th + S[0] - ts) ** 2
        My += M[0] * y / len(ts_grid)
        Ny += N[0, 0] * y / len(ts_grid)
    assert My == pytest.approx(H * (th - ts), abs=1e-12)
    assert Ny == pytest.approx(H, abs=1e-12)


def test_multivariable_averages():
    a = np.array([0.5, 0.3])
    w = np.array([5.0, 7.0])                              # common period 2 pi
    H = np.array([[-2.0, -2.0], [-2.0, -4.0]])
    th_star, th = np.array([0.0, 1.0]), np.array([-1.0, 2.0])
    blk = Dither(a, w)
    assert blk.outputs == {"S": (2,), "M": (2,), "N": (2, 2)}
    grid = np.arange(256) * (2 * math.pi / 256)
    My, Ny = np.zeros(2), np.zeros((2, 2))
    for t in grid:
        S, M, N = _signals(blk, t)
        np.testing.assert_allclose(S, a * np.sin(w * t), rtol=0, atol=1e-15)
        assert N[0, 1] == N[1, 0] == pytest.approx(4 / (a[0] * a[1]) * math.sin(5 * t) * math.sin(7 * t))
        e = th + S - th_star
        y = 1.0 + 0.5 * e @ H @ e
        My += M * y / len(grid)
        Ny += N * y / len(grid)
    np.testing.assert_allclose(My, H @ (th - th_star), rtol=0, atol=1e-11)
    np.testing.assert_allclose(Ny, H, rtol=0, atol=1e-11)


def test_validation():
    with pytest.raises(ValueError, match=r"a = -0.5 must be > 0"):
        Dither(-0.5, 10.0)
    with pytest.raises(ValueError, match=r"omega = \[1.0, 0.0\] must be > 0 \(channel 2"):
        Dither([1.0, 1.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="equal-length"):
        Dither([1.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"D = -1.0 must be >= 0"):
        Dither(1.0, 1.0, D=-1.0)
