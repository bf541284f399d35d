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

MODES = ("extrapolate", "cubic", "hold")
ORDER = {"extrapolate": 4, "cubic": 3, "hold": 0}
KEEP = 5                                  # samples kept (the most any mode uses)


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


def _fast(ts: list, f: list, t: float, h: float, m: int) -> list:
    """step_coeffs written out for m = 1..4 (newest-first times ts, values f, t = ts[0])."""
    f0 = f[0]
    x1 = ts[1] - t
    f1 = f[1]
    d1 = (f0 - f1) / (0.0 - x1)
    if m == 1:
        return [f0, d1, 0.0, 0.0]
    x2 = ts[2] - t
    f2 = f[2]
    f12 = (f1 - f2) / (x1 - x2)
    d2 = (d1 - f12) / (0.0 - x2)
    if m == 2:
        return [f0, d1 - d2 * x1, d2, 0.0]
    x3 = ts[3] - t
    f23 = (f2 - f[3]) / (x2 - x3)
    f123 = (f12 - f23) / (x1 - x3)
    d3 = (d2 - f123) / (0.0 - x3)
    c1 = d1 - d2 * x1 + d3 * x1 * x2
    c2 = d2 - d3 * (x1 + x2)
    if m == 3:
        return [f0, c1, c2, d3]
    x4 = ts[4] - t
    f34 = (f[3] - f[4]) / (x3 - x4)
    f234 = (f23 - f34) / (x2 - x4)
    f1234 = (f123 - f234) / (x1 - x4)
    d4 = (d3 - f1234) / (0.0 - x4)
    a = 0.5 * h
    # monomials of P4, then C = P4 - d4 tau (tau - a)(tau - h)(tau - x1)
    e1 = c1 - d4 * x1 * x2 * x3
    e2 = c2 + d4 * (x1 * x2 + x1 * x3 + x2 * x3)
    e3 = d3 - d4 * (x1 + x2 + x3)
    return [f0, e1 + d4 * a * h * x1, e2 - d4 * (a * h + (a + h) * x1), e3 + d4 * (a + h + x1)]


class InputHistory:
    """The last samples of one input (``width`` numbers) and the step polynomial.

    ``push(t, row)`` records the sample of communication point t (row: a list of
    ``width`` floats); a sample at (numerically) the time of the newest one
    replaces it (a repeated or retried step). ``coeffs(h)`` gives, per element,
    (c0, c1, c2, c3) for the step [t_newest, t_newest + h]; ``sample(t, h, row)``
    is push + coeffs, flat. The whole state is ``times``, ``values`` and
    ``count`` (``get_state`` / ``set_state``).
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

    def sample(self, t: float, h: float, row: list) -> list:
        """push(t, row), then coeffs(h) flat: [c0, c1, c2, c3] per element.

        The co-simulation hot path (once per communication step), written out
        for speed; it equals push + step_coeffs term by term (tested).
        """
        if self.count == KEEP and self.order == 4 and self.width == 1:
            # the steady state of the default mode, scalar: everything written out
            f0 = row[0]
            t1, t2, t3, t4, _ = self.times
            if (f0 - f0 == 0.0 and t - t == 0.0 and len(row) == 1
                    and t - t1 > 1e-12 * (t if t > 1.0 else (-t if t < -1.0 else 1.0))):
                r1, r2, r3, r4, _ = self.values
                self.times = [t, t1, t2, t3, t4]
                self.values = [[f0], r1, r2, r3, r4]
                f1, f2, f3 = r1[0], r2[0], r3[0]
                x1, x2, x3, x4 = t1 - t, t2 - t, t3 - t, t4 - t
                d1 = (f0 - f1) / (0.0 - x1)
                f12 = (f1 - f2) / (x1 - x2)
                f23 = (f2 - f3) / (x2 - x3)
                f123 = (f12 - f23) / (x1 - x3)
                d2 = (d1 - f12) / (0.0 - x2)
                d3 = (d2 - f123) / (0.0 - x3)
                d4 = (d3 - (f123 - (f23 - (f3 - r4[0]) / (x3 - x4)) / (x2 - x4)) / (x1 - x4)) / (0.0 - x4)
                a = 0.5 * h
                x12 = x1 * x2
                e1 = d1 - d2 * x1 + d3 * x12 - d4 * x12 * x3
                e2 = d2 - d3 * (x1 + x2) + d4 * (x12 + x1 * x3 + x2 * x3)
                e3 = d3 - d4 * (x1 + x2 + x3)
                return [f0, e1 + d4 * a * h * x1, e2 - d4 * (a * h + (a + h) * x1), e3 + d4 * (a + h + x1)]
        ts, vs = self.times, self.values
        n = self.count
        if self.width == 1 and len(row) == 1:
            f0 = row[0]
            ok = math.isfinite(f0) and math.isfinite(t)
        else:
            ok = len(row) == self.width and math.isfinite(t)
            for v in row:
                ok = ok and math.isfinite(v)
        if not ok or (n and t - ts[0] <= 1e-12 * (t if t > 1.0 else (-t if t < -1.0 else 1.0))):
            self.push(t, row)                      # replaces the newest sample, or raises
            n = self.count
        else:
            ts.insert(0, t)
            vs.insert(0, list(row))
            ts.pop()
            vs.pop()
            if n < KEEP:
                n = self.count = n + 1
        m = n - 1 if n - 1 < self.order else self.order
        if self.width != 1:
            if m == 0:
                out = []
                for v in vs[0]:
                    out += (v, 0.0, 0.0, 0.0)
                return out
            out = []
            for i in range(self.width):
                out += _fast(ts, [r[i] for r in vs[:m + 1]], t, h, m)
            return out
        f0 = vs[0][0]
        if m < 4:
            if m == 0:
                return [f0, 0.0, 0.0, 0.0]
            return _fast(ts, [r[0] for r in vs[:m + 1]], t, h, m)
        # m == 4, scalar: _fast written out once more (the common case)
        x1 = ts[1] - t
        x2 = ts[2] - t
        x3 = ts[3] - t
        x4 = ts[4] - t
        f1 = vs[1][0]
        f2 = vs[2][0]
        f3 = vs[3][0]
        d1 = (f0 - f1) / (0.0 - x1)
        f12 = (f1 - f2) / (x1 - x2)
        f23 = (f2 - f3) / (x2 - x3)
        f34 = (f3 - vs[4][0]) / (x3 - x4)
        d2 = (d1 - f12) / (0.0 - x2)
        f123 = (f12 - f23) / (x1 - x3)
        f234 = (f23 - f34) / (x2 - x4)
        d3 = (d2 - f123) / (0.0 - x3)
        f1234 = (f123 - f234) / (x1 - x4)
        d4 = (d3 - f1234) / (0.0 - x4)
        a = 0.5 * h
        e1 = d1 - d2 * x1 + d3 * x1 * x2 - d4 * x1 * x2 * x3
        e2 = d2 - d3 * (x1 + x2) + d4 * (x1 * x2 + x1 * x3 + x2 * x3)
        e3 = d3 - d4 * (x1 + x2 + x3)
        return [f0, e1 + d4 * a * h * x1, e2 - d4 * (a * h + (a + h) * x1), e3 + d4 * (a + h + x1)]

    # --- state -----------------------------------------------------------------
    def get_state(self) -> dict:
        return {"times": list(self.times), "values": [list(r) for r in self.values],
                "count": int(self.count)}

    def set_state(self, state: dict) -> None:
        times, values, count = state["times"], state["values"], int(state["count"])
        if len(times) != KEEP or len(values) != KEEP or not 0 <= count <= KEEP:
            raise ValueError("input history state has the wrong size")
        if any(len(r) != self.width for r in values):
            raise ValueError(f"input history state has rows of the wrong width (expected {self.width})")
        self.times = [float(t) for t in times]
        self.values = [[float(v) for v in r] for r in values]
        self.count = count


class SimulatorInput:
    """Writes the step polynomial of one external input of a ``Simulator``.

    ``write(coeffs)`` leaves the simulator exactly as
    ``sim.set_inputs(coeffs={name: coeffs})`` does (reference time = the
    simulator's current time, four coefficients per element), minus the output
    re-evaluation, which the next step does at its start anyway. The layout is
    looked up once here, so a co-simulation step stays cheap.
    """

    def __init__(self, sim, name: str):
        from .layout import T_NOW, T_REF

        lay = sim.layout
        if name not in lay.ext:
            raise ValueError(f"unknown input {name!r}; inputs: {lay.ext_order}")
        off, n = lay.ext[name]
        self.sim, self.name, self.width = sim, name, n
        self._F = sim.F
        self._base = lay.oext + 4 * off
        self._now = lay.otf + T_NOW
        self._ref = lay.otf + T_REF

    def write(self, coeffs: list) -> None:
        """coeffs: [(c0, c1, c2, c3)] per element, or the same numbers flat."""
        F = self.sim.F
        if F is not self._F:
            raise RuntimeError("the simulator's state array was replaced (reset); rebind the input")
        flat = list(coeffs) if coeffs and not isinstance(coeffs[0], (tuple, list, np.ndarray)) \
            else [float(c) for cs in coeffs for c in cs]
        if len(flat) != 4 * self.width or not all(math.isfinite(c) for c in flat):
            raise ValueError(f"input {self.name!r}: coefficients {coeffs} must be {self.width} finite "
                             "4-tuples")
        F[self._ref] = F[self._now]
        F[self._base:self._base + 4 * self.width] = flat


class CoSimPort:
    """The co-simulation step of a ``Simulator`` with one extrapolated input.

    ``step(t, h, row)`` does exactly what

        history.push(t, row)
        sim.set_inputs(coeffs={name: history.coeffs(h)})
        sim.advance(t, h)

    does (the same numbers reach the same kernel, so the results are
    bit-identical; tested), at a fraction of the Python cost: the input layout
    is looked up once, the polynomial is written straight into the state array
    and the kernel is called once, without building the outputs dict.

    ``delay_only=True`` says that the input feeds nothing but transport delays
    (a delayed map with D >= dt). A delay commits its input only at the internal
    grid points, so a step that starts on the grid and is at most dt long uses
    the input at its start alone; there the polynomial is not computed (the
    sample is still recorded) and held instead, which gives the same numbers.
    """

    def __init__(self, sim, name: str, mode: str = "extrapolate", delay_only: bool = False):
        from .layout import T_FRAC

        self.sim = sim
        self.input = SimulatorInput(sim, name)
        self.history = InputHistory(self.input.width, mode)
        self._kernel = sim._kernel
        self._now = self.input._now
        self._frac = sim.layout.otf + T_FRAC
        self._tol = 1e-3 * sim.dt
        self._short = sim.dt * (1.0 + 1e-9) if delay_only else -1.0

    @property
    def now(self) -> float:
        return float(self.sim.F[self._now])

    def hold(self, row: list) -> None:
        """Set the input to the constant row and re-evaluate the outputs at the current time:
        what ``sim.set_inputs(values={name: row})`` does (for outputs with feedthrough)."""
        for v in row:
            if not math.isfinite(v):
                raise ValueError(f"input {self.input.name!r} = {row} must be finite")
        c = []
        for v in row:
            c += (float(v), 0.0, 0.0, 0.0)
        self.input.write(c)
        sim = self.sim
        sim._outputs(sim.F.item(self._now), sim.F, sim.I)

    def step(self, t: float, h: float, row: list) -> bool:
        """One communication step [t, t + h] with the input sample u(t) = row.

        Returns False, changing nothing, unless t is the simulator's time (within
        1e-3 dt, the tolerance of ``Simulator.advance``) and h is finite and > 0.
        """
        sim = self.sim
        F = sim.F
        now = F.item(self._now)
        if not (abs(t - now) <= self._tol + 1e-12 * abs(now) and 0.0 < h < math.inf):
            return False
        if h <= self._short and F.item(self._frac) == 0.0:
            self.history.push(t, row)
            c = []
            for v in row:
                c += (v, 0.0, 0.0, 0.0)
        else:
            c = self.history.sample(t, h, row)
        inp = self.input
        if F is not inp._F or not math.isfinite(sum(c)):
            inp.write(c)                               # raises the message
        F[inp._ref] = now
        F[inp._base:inp._base + len(c)] = c
        t_end = t + h
        self._kernel(F, sim.I, sim.REC, t_end if t_end > now else now)
        return True
