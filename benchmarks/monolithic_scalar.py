"""A hand-fused numba kernel of the scalar KHV PT-ES closed loop (reference for bench_engine).

The same equations and the same numerics as the block diagram (RK4, oscillator
states renormalised each step, Hermite ring-buffer delays with backward-difference
derivatives), written as one function with scalar locals: the speed to match.
"""
from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always", error_model="numpy")
def _read(buf, der, cap, newest, q, dt):
    s = q / dt
    j = math.floor(s)
    th = s - j
    if j >= newest:
        j = newest - 1
        th = 1.0
    a = j % cap
    b = (j + 1) % cap
    om = 1.0 - th
    return ((1.0 + 2.0 * th) * om * om * buf[a] + th * om * om * dt * der[a]
            + th * th * (3.0 - 2.0 * th) * buf[b] - th * th * om * dt * der[b])


@numba.njit(cache=True, inline="always", error_model="numpy")
def _commit(buf, der, cap, k, dt, v):
    a = k % cap
    der[a] = (11.0 * v - 18.0 * buf[(k - 1) % cap] + 9.0 * buf[(k - 2) % cap]
              - 2.0 * buf[(k - 3) % cap]) / (6.0 * dt)
    buf[a] = v


@numba.njit(cache=True, error_model="numpy")
def run(n_steps, dt, T, D, a, omega, y_star, theta_star, H_star, x0, bufs, ders, caps, every, out):
    # x = [theta_hat, z, Gamma, H, zeta1, zeta2, xi1, xi2]
    x = x0.copy()
    xs = np.empty(8)
    k = np.empty((4, 8))
    rec = 0
    for n in range(n_steps):
        t = n * dt
        newest = n - 1
        for st in range(4):
            if st == 0:
                ts = t
                xs[:] = x
            else:
                c = 0.5 if st < 3 else 1.0
                ts = t + c * dt
                for i in range(8):
                    xs[i] = x[i] + c * dt * k[st - 1, i]
            th, z, G, H, z1, z2, x1 = xs[0], xs[1], xs[2], xs[3], xs[4], xs[5], xs[6]
            zT = _read(bufs[0], ders[0], caps[0], newest, ts - T, dt)
            thT = _read(bufs[1], ders[1], caps[1], newest, ts - T, dt)
            thD = _read(bufs[2], ders[2], caps[2], newest, ts - D, dt)
            H2T = _read(bufs[3], ders[3], caps[3], newest, ts - 2 * T, dt)
            thp = _read(bufs[4], ders[4], caps[4], newest, ts - D, dt)
            y = y_star + 0.5 * H_star * (thp - theta_star) ** 2
            s = math.sin(omega * ts)
            M = 2.0 / a * s
            N = 16.0 / (a * a) * (s * s - 0.5)
            KT = 2.0 / T * max(0.0, -z1 * abs(z1))
            LT = -(4.0 * math.pi / (T * T)) * max(0.0, -z1) * z2
            K2T = 1.0 / T * max(0.0, -x1 * abs(x1))
            if st == 0:
                if n % every == 0:
                    out[rec, 0] = t
                    out[rec, 1] = th
                    out[rec, 2] = G
                    rec += 1
                _commit(bufs[0], ders[0], caps[0], n, dt, z)
                _commit(bufs[1], ders[1], caps[1], n, dt, th)
                _commit(bufs[2], ders[2], caps[2], n, dt, th)
                _commit(bufs[3], ders[3], caps[3], n, dt, H)
                _commit(bufs[4], ders[4], caps[4], n, dt, th + a * math.sin(omega * (ts + D)))
            e = H2T - N * y
            k[st, 0] = z
            k[st, 1] = -2.0 * KT * zT + LT * (thD - thT - G * M * y)
            k[st, 2] = K2T * G * G * e
            k[st, 3] = -K2T * e
            k[st, 4] = math.pi / T * z2
            k[st, 5] = -math.pi / T * z1
            k[st, 6] = math.pi / (2 * T) * xs[7]
            k[st, 7] = -math.pi / (2 * T) * x1
        for i in range(8):
            x[i] += dt / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
        r = math.sqrt(x[4] ** 2 + x[5] ** 2)
        x[4] /= r
        x[5] /= r
        r = math.sqrt(x[6] ** 2 + x[7] ** 2)
        x[6] /= r
        x[7] /= r
    return rec


def simulate(t_end=100.0, dt=1e-4, every=100):
    T, D, a, omega = 6.25, 5.0, 0.5, 1000.0
    theta0, z0, Gamma0 = -5.0, 0.1, -0.9
    H0 = 1.0 / Gamma0
    caps = np.array([int(math.ceil(tau / dt - 1e-9)) + 5 for tau in (T, T, D, 2 * T, D)])
    cmax = caps.max()
    bufs = np.zeros((5, cmax))
    ders = np.zeros((5, cmax))
    for i, v in enumerate((z0, theta0, theta0, H0, theta0)):
        bufs[i, :] = v
    x0 = np.array([theta0, z0, Gamma0, H0, 0.0, 1.0, 0.0, 1.0])
    n = int(round(t_end / dt))
    out = np.zeros((n // every + 2, 3))
    rec = run(n, dt, T, D, a, omega, 5.0, 2.0, -0.8, x0, bufs, ders, caps, every, out)
    return out[:rec]
