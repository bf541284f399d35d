"""The three filters of the paper's Figure 5: z-, H_hat- and Gamma-filter (derivative formulas)."""
from __future__ import annotations

import numpy as np
import pytest

from blocks import GammaFilter, HessianFilter, ZFilter
from blocks.gamma_filter import gamma_filter_derivative
from blocks.hessian_filter import hessian_filter_derivative
from blocks.z_filter import z_filter_derivative

rng = np.random.default_rng(7)


def test_z_filter_formula():
    # z' = -2 K z(t - T) + L [theta_D - theta_T - Gamma M y]
    n = 3
    K, L = 0.7, -1.3
    zT, thD, thT, My = (rng.normal(size=n) for _ in range(4))
    G = rng.normal(size=(n, n))
    dx = np.zeros(n)
    z_filter_derivative(0.0, np.zeros(n), np.zeros(0), np.array([K]), np.array([L]), zT, thD, thT,
                        G.ravel(), My, dx)
    np.testing.assert_allclose(dx, -2 * K * zT + L * (thD - thT - G @ My), rtol=0, atol=1e-14)
    blk = ZFilter([0.1, 0.2, 0.3])
    assert blk.inputs["Gamma"] == (3, 3) and blk.outputs == {"z": (3,)} and not blk.feedthrough
    assert ZFilter(0.1).inputs["Gamma"] == ()


def test_gamma_is_inverse_of_hessian_filter():
    # Gamma' = K Gamma [H_d - N y] Gamma and H' = -K [H_d - N y] give Gamma' = -Gamma H' Gamma,
    # the derivative of Gamma = H^{-1}
    n, K = 2, 0.4
    H = np.array([[-2.0, -0.5], [-0.5, -3.0]])
    G = np.linalg.inv(H)
    Hd, Ny = rng.normal(size=(n, n)), rng.normal(size=(n, n))
    # the Gamma filter's state is [Gamma entries, clamp count]; the count has derivative 0
    dH, dG = np.zeros(n * n), np.full(n * n + 1, np.nan)
    hessian_filter_derivative(0.0, H.ravel(), np.zeros(0), np.array([K]), Hd.ravel(), Ny.ravel(), dH)
    gamma_filter_derivative(0.0, np.append(G.ravel(), 0.0), np.zeros(1), np.array([K]), Hd.ravel(),
                            Ny.ravel(), dG)
    np.testing.assert_allclose(dH.reshape(n, n), -K * (Hd - Ny), rtol=0, atol=1e-15)
    np.testing.assert_allclose(dG[:-1].reshape(n, n), -G @ dH.reshape(n, n) @ G, rtol=0, atol=1e-14)
    assert dG[-1] == 0.0
    # scalar: Gamma' = K Gamma^2 [H_d - N y]
    d1 = np.full(2, np.nan)
    gamma_filter_derivative(0.0, np.array([-0.9, 0.0]), np.zeros(1), np.array([K]), np.array([1.5]),
                            np.array([0.2]), d1)
    assert d1[0] == pytest.approx(K * 0.81 * 1.3, rel=1e-15)
    assert d1[1] == 0.0


def test_filter_validation():
    with pytest.raises(ValueError, match="z0"):
        ZFilter(np.nan)
    with pytest.raises(ValueError, match="H0"):
        HessianFilter(np.inf)
    with pytest.raises(ValueError, match="Gamma0"):
        GammaFilter([[np.nan]])
