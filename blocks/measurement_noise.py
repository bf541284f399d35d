"""MeasurementNoise: band-limited white noise, deterministic for a seed, independent of dt.

A fixed-rate Gaussian sequence g_k, k = 0, 1, ..., at the noise sample times
t_k = k h (h = ``noise_dt``), interpolated linearly:

    n(t) = sigma [(1 - f) g_k + f g_(k+1)],   k = floor(t/h), f = t/h - k

g_k ~ N(0, 1) comes from a counter-based generator, so n(t) is a fixed function
of t and the seed, whatever the step dt or the order of evaluation: two 32-bit
uniforms u_r = (hash(seed, k, r) + 1/2) / 2^32, r = 0, 1, where hash absorbs
the words seed, k, r in turn, each by h <- mix(h XOR word), with

    mix(h) = h3,  h1 = ((h >> 16) XOR h) 0x45d9f3b mod 2^32,  h2 = the same of h1,
                  h3 = (h2 >> 16) XOR h2

(products below 2^59: int64 arithmetic never overflows, so Python, numba and C
agree bit for bit), then Box-Muller, g_k = sqrt(-2 ln u_0) cos(2 pi u_1).
sigma is the standard deviation at the noise sample times (an ADC sampling at
1/h with per-sample noise sigma); between them the variance is
sigma^2 ((1 - f)^2 + f^2), 2/3 sigma^2 on average over time. The spectrum is
that of the interpolation, sigma^2 h sinc^4(f h): band-limited to about 1/(2h),
and independent of the integration step.
Not one of the paper's blocks: the paper's map is noise-free.
"""
from __future__ import annotations

import math

from .base import Block, check_positive

MASK32 = 4294967295          # 2^32 - 1
MIX = 73244475               # 0x45d9f3b
IV = 2654435769              # the hash's initial value (2^32 / golden ratio)
INV2_32 = 2.3283064365386963e-10
TWO_PI = 6.283185307179586
SEED_MAX = 4294967295


def measurement_noise_output(t, x, p, n):
    # p = [sigma, seed, noise_dt]
    s = t / p[2]
    k = math.floor(s)
    f = s - k
    seed = int(p[1])
    acc = 0.0
    for e in range(2):
        u0 = 0.5
        u1 = 0.5
        for r in range(2):
            h = IV
            for q in range(3):
                w = seed if q == 0 else ((k + e) & MASK32 if q == 1 else r)
                h = (h ^ w) & MASK32
                h = (((h >> 16) ^ h) * MIX) & MASK32
                h = (((h >> 16) ^ h) * MIX) & MASK32
                h = (h >> 16) ^ h
            if r == 0:
                u0 = (h + 0.5) * INV2_32
            else:
                u1 = (h + 0.5) * INV2_32
        g = math.sqrt(-2.0 * math.log(u0)) * math.cos(TWO_PI * u1)
        acc += (1.0 - f) * g if e == 0 else f * g
    n[0] = p[0] * acc


def check_seed(seed) -> int:
    """An integer seed in [0, 2^32 - 1], or a ValueError naming it."""
    try:
        s = float(seed)
    except (TypeError, ValueError):
        raise ValueError(f"seed = {seed!r} must be an integer") from None
    if not (math.isfinite(s) and s == int(s) and 0 <= s <= SEED_MAX):
        raise ValueError(f"seed = {seed!r} must be an integer in [0, {SEED_MAX}]")
    return int(s)


class MeasurementNoise(Block):
    """Output n(t) (scalar): the noise of the module docstring. No inputs, no states."""

    output_fn = staticmethod(measurement_noise_output)

    def __init__(self, sigma: float, seed: int = 0, noise_dt: float = 1e-3):
        super().__init__()
        sigma = check_positive("noise", sigma, strict=False)
        noise_dt = check_positive("noise_dt", noise_dt)
        self.add_param("sigma", sigma)
        self.add_param("seed", float(check_seed(seed)))
        self.add_param("noise_dt", noise_dt)
        self.add_output("n", ())
