"""Input extrapolation over a communication step (co-simulation).

A co-simulation master hands a model one sample u_n = u(t_n) of each input at
every communication point t_n and asks it to advance to t_n + h. In between,
the model must assume something about u. The step polynomial is a cubic in
tau = s - t_n, C(tau) = c0 + c1 tau + c2 tau^2 + c3 tau^3 (the form
``Simulator.set_inputs(coeffs=...)`` takes), built from the last samples
(x_j = t_{n-j} - t_n <= 0, newest first; the times may be non-uniform):

* ``hold`` (zero-order hold): C = u_n. A sinusoid of frequency nu lags by h/2
  on average, a phase error nu h / 2.
* ``cubic``: the Lagrange cubic P3 through the last 4 samples. For a smooth u
  the error is u(s) - P3(s) = u''''(xi)/4! prod_{j<4} (tau - x_j), at tau = h
  and uniform steps h^4 u''''. For u = A sin(nu t) that is -(nu h)^4 u: an
  amplitude bias, in phase with u, which a demodulator turns into a bias of
  the estimate (about 0.35 (nu h)^4 relative, weighting the RK4 stages
  0, h/2, h by 1/6, 2/3, 1/6).
* ``extrapolate`` (default): the Lagrange quartic P4 through the last 5 samples,
  reduced to the cubic that equals P4 at tau = 0, h/2, h (the RK4 stage times
  of a step of length h) and at x_1 (the previous sample):

      C = P4 - d4 tau (tau - h/2)(tau - h)(tau - x_1),   d4 = u[x_0, ..., x_4].

  At the stage times the error is that of P4, u^(5)(xi)/5! prod_{j<5} (tau - x_j)
  (h^5 u^(5) at tau = h): for a sinusoid a quadrature (phase) error of order
  (nu h)^5, which shifts a demodulated average only at second order; between
  the stage times C deviates from P4 by at most |d4| h^4 / 16.

With fewer samples than the mode uses (the first steps), the Lagrange
polynomial through all samples so far is used (order 0, 1, 2, 3).

Newton form on the nodes x_0 = 0 > x_1 > ... > x_m with divided differences
d_k = u[x_0, ..., x_k]: P(tau) = sum_k d_k prod_{j<k} (tau - x_j); its monomial
coefficients follow from the elementary symmetric functions of x_1..x_{k-1}.
"""
from __future__ import annotations

import math

import numpy as np

from .cosim_kernel import KEEP             # samples kept (the most any mode uses)

MODES = ("extrapolate", "cubic", "hold")
ORDER = {"extrapolate": 4, "cubic": 3, "hold": 0}


def _newton(x: list, f: list) -> list:
    """Divided differences d_k = f[x_0..x_k] for newest-first nodes x, values f."""
    d = list(f)
    m = len(x)
    for k in range(1, m):
        for i in range(m - 1, k - 1, -1):
            d[i] = (d[i] - d[i - 1]) / (x[i] - x[i - k])
    return d


def _monomial(x: list, d: list) -> list:
    """Monomial coefficients (ascending) of sum_k d_k prod_{j<k} (tau - x_j), x_0 = 0."""
    out = [0.0] * len(d)
    basis = [1.0]                          # prod_{j<k} (tau - x_j), ascending coefficients
    for k, dk in enumerate(d):
        for i, b in enumerate(basis):
            out[i] += dk * b
        nxt = [0.0] * (len(basis) + 1)     # basis * (tau - x_k)
        for i, b in enumerate(basis):
            nxt[i + 1] += b
            nxt[i] -= x[k] * b
        basis = nxt
    return out


def step_coeffs(x: list, f: list, h: float | None, order: int) -> tuple:
    """(c0, c1, c2, c3) for one element: newest-first nodes x (x[0] = 0), values f.

    Uses m + 1 = min(order, len(x) - 1) + 1 samples; m = 4 needs the step h.
    """
    m = min(order, len(x) - 1)
    if m == 0:
        return (f[0], 0.0, 0.0, 0.0)
    xs, fs = x[:m + 1], f[:m + 1]
    e = _monomial(xs, _newton(xs, fs))
    if m < 4:
        return tuple(e + [0.0] * (4 - len(e)))
    if h is None or not h > 0:
        raise ValueError("the quartic reduction needs the step h > 0")
    # C = P4 - d4 q, q = tau (tau - a)(tau - b)(tau - p): cancels tau^4, exact at 0, a, b, p
    a, b, p = 0.5 * h, h, xs[1]
    d4 = e[4]
    return (e[0], e[1] + d4 * a * b * p, e[2] - d4 * (a * b + a * p + b * p), e[3] + d4 * (a + b + p))


def extrapolation_coeffs(times, values, mode: str = "extrapolate", h: float | None = None) -> np.ndarray:
    """(n, 4) step coefficients at times[-1] from samples (times oldest first, one row each)."""
    if mode not in MODES:
        raise ValueError(f"mode = {mode!r} must be one of {MODES}")
    t = np.asarray(times, dtype=float).ravel()
    if t.size == 0:
        raise ValueError("extrapolation needs at least one sample")
    u = np.asarray(values, dtype=float).reshape(t.size, -1)
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ValueError(f"sample times {t.tolist()} must be strictly increasing")
    x = list(t[::-1] - t[-1])
    return np.array([step_coeffs(x, list(u[::-1, i]), h, ORDER[mode]) for i in range(u.shape[1])])


class InputHistory:
    """The last samples of one input (``width`` numbers) and the step polynomial.

    ``push(t, row)`` records the sample of communication point t (row: a list of
    ``width`` floats); a sample at (numerically) the time of the newest one
    replaces it (a repeated or retried step). ``coeffs(h)`` gives, per element,
    (c0, c1, c2, c3) for the step [t_newest, t_newest + h]. The whole state is ``times``, ``values`` and
    ``count`` (``get_state`` / ``set_state``). This is the reference; the
    co-simulation hot path runs ``blocks.engine.cosim_kernel``, which gives the
    same numbers (tested bitwise).
    """

    def __init__(self, width: int, mode: str = "extrapolate"):
        if mode not in MODES:
            raise ValueError(f"input_mode = {mode!r} must be one of {list(MODES)}")
        self.width = int(width)
        self.mode = mode
        self.order = ORDER[mode]
        self.times = [0.0] * KEEP                  # newest first
        self.values = [[0.0] * self.width for _ in range(KEEP)]
        self.count = 0

    def push(self, t: float, row: list) -> None:
        """Record u(t) = row (a list of width finite floats)."""
        if len(row) != self.width:
            raise ValueError(f"input sample has {len(row)} values, expected {self.width}")
        for v in row:
            if not math.isfinite(v):
                raise ValueError(f"input sample u({t!r}) = {row} must be finite")
        if not math.isfinite(t):
            raise ValueError(f"sample time {t!r} must be finite")
        ts, vs = self.times, self.values
        if self.count:
            gap = t - ts[0]
            tol = 1e-12 * max(1.0, abs(t))
            if gap <= tol:
                if gap < -tol:
                    raise ValueError(f"sample time {t!r} is before the newest sample at {ts[0]!r}")
                vs[0] = [float(v) for v in row]
                return
        ts.insert(0, float(t))
        vs.insert(0, [float(v) for v in row])
        ts.pop()
        vs.pop()
        if self.count < KEEP:
            self.count += 1

    def coeffs(self, h: float | None = None) -> list:
        """[(c0, c1, c2, c3)] per element for the step of length h from the newest sample."""
        if not self.count:
            raise ValueError("no input sample yet")
        n = min(self.count, self.order + 1)
        t0 = self.times[0]
        x = [t - t0 for t in self.times[:n]]
        rows = self.values[:n]
        return [step_coeffs(x, [r[i] for r in rows], h, self.order) for i in range(self.width)]

    # --- state -----------------------------------------------------------------
    def get_state(self) -> dict:
        return {"times": list(self.times), "values": [list(r) for r in self.values],
                "count": int(self.count)}

    def set_state(self, state: dict) -> None:
        self.times, self.values, self.count = checked_history_state(state, self.width)


def checked_history_state(state: dict, width: int) -> tuple:
    """(times, rows, count) of a history state of this width, or a ValueError saying what is wrong."""
    times, values, count = state["times"], state["values"], int(state["count"])
    if len(times) != KEEP or len(values) != KEEP or not 0 <= count <= KEEP:
        raise ValueError("input history state has the wrong size")
    if any(len(r) != width for r in values):
        raise ValueError(f"input history state has rows of the wrong width (expected {width})")
    times = [float(t) for t in times]
    values = [[float(v) for v in r] for r in values]
    if not all(math.isfinite(v) for v in times + [v for r in values for v in r]):
        raise ValueError("input history state is not finite")
    return times, values, count
