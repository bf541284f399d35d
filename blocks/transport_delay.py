"""TransportDelay: y(t) = u(t - tau), with an initial-history function on [-tau, 0].

No direct feedthrough. The scheduler keeps, per delay, a ring buffer of the
input committed once per accepted step on the fixed grid t_k = t0 + k dt, with
a derivative for each sample, and reads it by cubic Hermite interpolation at
the RK stage times:

    y(q) = h00(s) u_j + h10(s) dt u'_j + h01(s) u_{j+1} + h11(s) dt u'_{j+1},
    q = t - tau = t_j + s dt,  0 <= s <= 1.

The sample derivative is the four-point backward difference
u'_k = (11 u_k - 18 u_{k-1} + 9 u_{k-2} - 2 u_{k-3}) / (6 dt), exact for cubics,
so interpolation is exact for cubic inputs and O(dt^4) otherwise, matching RK4.
Capacity is ceil(tau/dt) + 5 samples: memory is bounded by tau/dt, not by the
run's length. Samples before t0 come from the history function (values and a
fourth-order central-difference derivative unless ``history_derivative`` is
given); at t0 the actual input is committed, so an inconsistent history shows
up as a jump spread over [t0 - dt, t0]. tau >= dt is required, which keeps
every query at or before the newest committed sample.
"""
from __future__ import annotations

import math

import numpy as np

from .base import Block, DelayLine, check_positive


def delay_capacity(tau: float, dt: float) -> int:
    return int(math.ceil(tau / dt - 1e-9)) + 5


def delay_read(DB, off, cap, width, newest, q, t0, dt, y):
    """Hermite interpolation of the committed samples at time q (into y)."""
    # branch-free (conditional expressions, % of Python: >= 0 for cap > 0), so that a batched
    # kernel computes these once for all lanes (c_batch)
    s = (q - t0) / dt
    jf = math.floor(s)
    late = jf >= newest
    th = 1.0 if late else s - jf
    j = jf + late * (newest - 1 - jf)
    a = j % cap
    b = a + 1 if a + 1 < cap else 0          # (j + 1) % cap, without a second division
    om = 1.0 - th
    h00 = (1.0 + 2.0 * th) * om * om
    h10 = th * om * om * dt
    h01 = th * th * (3.0 - 2.0 * th)
    h11 = -th * th * om * dt
    dv = off + cap * width
    for i in range(width):
        y[i] = (h00 * DB[off + a * width + i] + h10 * DB[dv + a * width + i]
                + h01 * DB[off + b * width + i] + h11 * DB[dv + b * width + i])


def delay_commit(DB, off, cap, width, k, dt, u):
    """Store sample k (value u and its backward-difference derivative)."""
    a = k % cap                      # % of Python: >= 0 for cap > 0
    a1 = a - 1 if a > 0 else cap - 1     # (k - 1) % cap ... (k - 3) % cap, without divisions
    a2 = a1 - 1 if a1 > 0 else cap - 1
    a3 = a2 - 1 if a2 > 0 else cap - 1
    dv = off + cap * width
    for i in range(width):
        v = u[i]
        d = (11.0 * v - 18.0 * DB[off + a1 * width + i] + 9.0 * DB[off + a2 * width + i]
             - 2.0 * DB[off + a3 * width + i]) / (6.0 * dt)
        DB[off + a * width + i] = v
        DB[dv + a * width + i] = d


class HistoryFunction:
    """A delay's history given by a function in the C subset, one element at a time.

    ``fn(s, *numbers)`` gives element i of the history at time s from the numbers
    ``args[i]``; written with plain arithmetic and ``np.*``/``math.*`` calls, it works on
    one time and on an array of times. The engine calls it on arrays; the C FMUs translate
    it (blocks.engine.c_translate) and fill their delay buffers with its C version, so the
    history is written once for both.
    """

    def __init__(self, fn, args):
        self.fn = fn
        self.args = [tuple(float(x) for x in row) for row in args]
        if not self.args:
            raise ValueError("HistoryFunction needs the numbers of at least one element")

    def __call__(self, s):
        cols = [self.fn(s, *row) for row in self.args]
        return cols[0] if len(cols) == 1 else np.stack(np.broadcast_arrays(*cols), axis=-1)


class TransportDelay(Block):
    """y(t) = u(t - tau); u(s) = history(s) for s < 0.

    Used for every delay of the paper: the map delay D in y(t) = Q(theta(t - D))
    [outputmap], and the feedback delays z(t - T), theta_hat(t - T) and
    H_hat(t - 2T) of [eq:Newton_ES_static_maps2_prescribed-pointwise] and
    [eq:Newton_ES_static_maps3_prescribed-pointwise_Hessian].

    history: a constant (scalar or array of the port's shape) or a callable
    history(t) -> value, vectorised over an array of times where possible (a
    ``HistoryFunction`` is both, and has a C translation).
    """

    def __init__(self, tau: float, shape=(), history=0.0, history_derivative=None):
        super().__init__()
        check_positive("tau", tau)
        self.add_input("u", shape)
        self.add_output("y", shape)
        self.add_param("tau", tau)
        self.history = history
        self.history_derivative = history_derivative
        if not callable(history):
            h = np.broadcast_to(np.asarray(history, dtype=float), self.inputs["u"] or ())
            if not np.all(np.isfinite(h)):
                raise ValueError(f"TransportDelay history = {history!r} must be finite")

    @property
    def width(self) -> int:
        return int(np.prod(self.inputs["u"])) if self.inputs["u"] else 1

    def delay_line(self) -> DelayLine:
        tau = float(self.params["tau"])
        return DelayLine(self.width, "tau", delay_read, delay_commit, self.history_samples,
                         lambda dt: delay_capacity(tau, dt))

    def history_samples(self, times: np.ndarray, dt: float):
        """Values and derivatives of the history at ``times``, shape (N, width) (of a constant
        history: read-only views of one row, which take no memory)."""
        w = self.width
        if not callable(self.history):
            val = np.broadcast_to(np.ravel(np.asarray(self.history, dtype=float)), (len(times), w))
            return val, np.broadcast_to(0.0, (len(times), w))
        f = self._vectorised(self.history, w)
        vals = f(times)
        if self.history_derivative is not None:
            ders = self._vectorised(self.history_derivative, w)(times)
        else:
            e = 0.5 * dt
            ders = (-f(times + 2 * e) + 8 * f(times + e) - 8 * f(times - e) + f(times - 2 * e)) / (12 * e)
        if not (np.all(np.isfinite(vals)) and np.all(np.isfinite(ders))):
            raise ValueError("TransportDelay history function returned a non-finite value")
        return vals, ders

    @staticmethod
    def _vectorised(fn, w):
        def call(times):
            try:
                out = np.asarray(fn(times), dtype=float)
                n = len(times)
                if n > 1 and (out.shape == (n, w) or (w == 1 and out.shape == (n,))):
                    return out.reshape(n, w)
            except Exception:
                pass
            return np.array([np.ravel(np.asarray(fn(float(s)), dtype=float)) for s in times]).reshape(len(times), w)
        return call
