"""Structure-independent pieces of the step kernel, shared by both execution modes.

Plain functions: the generated kernel calls them compiled, the interpreted
mode calls them as they are.
"""
from __future__ import annotations

import math


def eval_inputs(F, ext_off, n_ext, s_off, t, t_ref):
    """External inputs as cubic polynomials in (t - t_ref); held inputs use c0 only."""
    tau = t - t_ref
    for i in range(n_ext):
        c = ext_off + 4 * i
        F[s_off + i] = F[c] + tau * (F[c + 1] + tau * (F[c + 2] + tau * F[c + 3]))


def records_due(I, rec_head, kg):
    """1 when a recorder is due at grid index kg (record_row would append a row), else 0."""
    for r in range(I[rec_head]):
        b = rec_head + 1 + 7 * r
        if kg % I[b + 3] == 0 and kg > I[b + 5] and I[b + 4] < I[b + 2]:   # as in record_row
            return 1
    return 0


def record_row(F, I, REC, rec_head, s_off, kg, t):
    """Append a row (t, signals...) to every recorder due at grid index kg."""
    nrec = I[rec_head]
    for r in range(nrec):
        b = rec_head + 1 + 7 * r
        if kg % I[b + 3] == 0 and kg > I[b + 5] and I[b + 4] < I[b + 2]:   # as in records_due
            row = I[b] + I[b + 4] * I[b + 1]
            REC[row] = t
            c0 = I[b + 6]
            for c in range(I[b + 1] - 1):
                REC[row + 1 + c] = F[s_off + I[c0 + c]]
            I[b + 4] += 1
            I[b + 5] = kg


def first_nonfinite(F, start, n):
    """The index (from start) of the first entry of F[start:start + n] that is NaN or
    infinite; n when every one is finite (the step loop's divergence check)."""
    i = 0
    while i < n and math.isfinite(F[start + i]):
        i += 1
    return i
