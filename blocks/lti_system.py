"""LTISystem: a continuous-time linear time-invariant system from python-control.

    x'(t) = A x(t) + B u(t),    y(t) = C x(t) + D u(t),    x(0) = x0

with x in R^n, u in R^m, y in R^q. ``sys`` is a ``control.StateSpace`` or a
``control.TransferFunction`` (converted with ``control.ss``, i.e. tf2ss; the
state, and so ``x0``, is then that realisation's state), or a tuple
(A, B, C, D). A port of dimension 1 is a scalar port (a SISO system has
scalar ``u`` and ``y``), otherwise a vector port of shape (m,) or (q,).
Direct feedthrough u -> y is declared only when D != 0, so an LTISystem with
a strictly proper transfer function breaks algebraic loops like an
Integrator. A static gain (n = 0) has no state: y = D u.

Not one of the paper's blocks: it lets a user put linear plant dynamics or
actuator / sensor filters around the KHV PT-ES loop.
"""
from __future__ import annotations

import numpy as np

from .base import Block


def lti_output_feedthrough(t, x, p, u, y):
    # p = [A (n x n), B (n x m), C (q x n), D (q x m)], row-major
    n = x.shape[0]
    m = u.shape[0]
    q = y.shape[0]
    oc = n * n + n * m
    od = oc + q * n
    for i in range(q):
        acc = 0.0
        for j in range(n):
            acc += p[oc + i * n + j] * x[j]
        for j in range(m):
            acc += p[od + i * m + j] * u[j]
        y[i] = acc


def lti_output_strict(t, x, p, u, y):
    # D = 0: y = C x, u is not read (no feedthrough declared)
    n = x.shape[0]
    m = u.shape[0]
    q = y.shape[0]
    oc = n * n + n * m
    for i in range(q):
        acc = 0.0
        for j in range(n):
            acc += p[oc + i * n + j] * x[j]
        y[i] = acc


def lti_derivative(t, x, p, u, dx):
    n = x.shape[0]
    m = u.shape[0]
    ob = n * n
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += p[i * n + j] * x[j]
        for j in range(m):
            acc += p[ob + i * m + j] * u[j]
        dx[i] = acc


def _check_matrix(name: str, value, shape: tuple) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(shape)
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"{name} = {arr.tolist()} must be finite (entry {bad} is {arr[bad]!r})")
    return arr


def _as_state_space(sys):
    import control

    if isinstance(sys, tuple) and len(sys) == 4:
        for name, M in zip("ABCD", sys):
            M = np.array(M, dtype=float)
            _check_matrix(name, M, M.shape)
        return control.ss(*sys)
    if isinstance(sys, control.TransferFunction):
        for name, polys in (("num", sys.num), ("den", sys.den)):
            for row in polys:
                for poly in row:
                    poly = np.asarray(poly, dtype=float)
                    if not np.all(np.isfinite(poly)):
                        raise ValueError(f"transfer function {name} = {poly.tolist()} must be finite")
        dt = sys.dt
        _check_continuous(dt)
        try:
            return control.ss(sys)
        except ValueError as exc:
            raise ValueError(f"sys = {sys!r} cannot be converted to state space: {exc}") from None
    if isinstance(sys, control.StateSpace):
        return sys
    raise TypeError(f"sys = {sys!r} must be a control.StateSpace, a control.TransferFunction "
                    "or a tuple (A, B, C, D)")


def _check_continuous(dt):
    # python-control: dt = 0 continuous, None unspecified, True or > 0 discrete
    if dt is None or (dt is not True and float(dt) == 0.0):
        return
    raise ValueError(f"sys.dt = {dt!r}: LTISystem needs a continuous-time system (dt must be 0); "
                     "discrete-time systems are not supported")


class LTISystem(Block):
    """x' = A x + B u, y = C x + D u, x(0) = x0; input ``u``, output ``y``.

    Feedthrough u -> y only when D != 0. ``x0`` defaults to zeros(n).
    """

    derivative_fn = staticmethod(lti_derivative)

    def __init__(self, sys, x0=None):
        super().__init__()
        ss = _as_state_space(sys)
        _check_continuous(ss.dt)
        n, m, q = int(ss.nstates), int(ss.ninputs), int(ss.noutputs)
        if m < 1 or q < 1:
            raise ValueError(f"sys has {m} input(s) and {q} output(s); at least one of each is needed")
        A = _check_matrix("A", ss.A, (n, n))
        B = _check_matrix("B", ss.B, (n, m))
        C = _check_matrix("C", ss.C, (q, n))
        D = _check_matrix("D", ss.D, (q, m))
        self.sys = ss
        self.add_param("A", A)
        self.add_param("B", B)
        self.add_param("C", C)
        self.add_param("D", D)
        if n:
            x0 = np.zeros(n) if x0 is None else np.array(x0, dtype=float)
            if x0.size != n:
                raise ValueError(f"x0 = {x0.tolist()} has {x0.size} entries, expected n = {n} "
                                 "(the number of states)")
            x0 = _check_matrix("x0", x0, (n,))
            self.add_state("x", x0)
        else:
            if x0 is not None and np.size(x0):
                raise ValueError(f"x0 = {np.asarray(x0).tolist()} given, but sys has no states (n = 0)")
            self.derivative_fn = None
        self.add_input("u", () if m == 1 else (m,))
        self.add_output("y", () if q == 1 else (q,))
        if np.any(D != 0):
            self.output_fn = lti_output_feedthrough
            self.direct("u", "y")
        else:
            self.output_fn = lti_output_strict

    @property
    def order(self) -> int:
        return int(self.sys.nstates)
