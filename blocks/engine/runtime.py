"""Structure-independent pieces of the step kernel, shared by both execution modes.

Plain functions: the generated kernel calls them compiled, the interpreted
mode calls them as they are.
"""
from __future__ import annotations


def eval_inputs(F, ext_off, n_ext, s_off, t, t_ref):
    """External inputs as cubic polynomials in (t - t_ref); held inputs use c0 only."""
    tau = t - t_ref
    for i in range(n_ext):
        c = ext_off + 4 * i
        F[s_off + i] = F[c] + tau * (F[c + 1] + tau * (F[c + 2] + tau * F[c + 3]))


def record_row(F, I, REC, rec_head, s_off, kg, t):
    """Append a row (t, signals...) to every recorder due at grid index kg."""
    nrec = I[rec_head]
    for r in range(nrec):
        b = rec_head + 1 + 7 * r
        if kg % I[b + 3] == 0 and kg > I[b + 5] and I[b + 4] < I[b + 2]:
            row = I[b] + I[b + 4] * I[b + 1]
            REC[row] = t
            c0 = I[b + 6]
            for c in range(I[b + 1] - 1):
                REC[row + 1 + c] = F[s_off + I[c0 + c]]
            I[b + 4] += 1
            I[b + 5] = kg


def _make_unowned():
    """A compiled f(F) -> view of F's memory without a reference count.

    Slicing an owned array makes numba increment and decrement its reference
    count atomically, once per view per stage; views of an unowned array skip
    that, which is most of the kernel's overhead. The owner (the Simulator's
    F) outlives every kernel call, so the memory stays valid.
    """
    import numba
    import numpy as np
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def _as_pointer(typingctx, addr):
        def codegen(context, builder, sig, args):
            return builder.inttoptr(args[0], cgutils.voidptr_t)
        return types.voidptr(addr), codegen

    @numba.njit(inline="always")
    def unowned(F):
        return numba.carray(_as_pointer(F.ctypes.data), F.shape, np.float64)

    return unowned


def unowned_identity(F):
    return F
