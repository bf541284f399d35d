"""A cheaper copy of the callee's IR in numba's inline="always" (same IR, same machine code).

numba's ``InlineWorker.inline_ir`` copies the callee's IR (twice) block by block, one
``copy.deepcopy`` per block with a memo of its own, so each block gets its own copy of the
function's whole scope (every variable): the cost is blocks x variables. Inlining a stage
function, whose blocks' functions are already inlined into it (hundreds of blocks, thousands
of variables), spent a third of a kernel's compile in these copies under cProfile; without
the profiler, the paper scenarios' kernels compile 13-21 % sooner in all (docs/performance.md).
``install`` makes the blocks copied within one ``inline_ir`` call that share a scope share one
memo: the copy is then one deepcopy of the IR, each variable and the scope copied once, with
the objects shared as in the IR copied (where all blocks share one scope). Where numba's
internals are not as expected, nothing is changed (the compile stays as slow as it was).
"""
from __future__ import annotations

import copy
import functools
import types

_memos: list[dict] = []      # one dict (scope id -> memo) per inline_ir call in progress


class _Copy:
    """The copy module as inline_closurecall sees it: deepcopy with the shared memo."""

    def __getattr__(self, name):
        return getattr(copy, name)


def _deepcopy(x, memo=None):
    from numba.core import ir

    if memo is None and _memos and isinstance(x, ir.Block):
        memo = _memos[-1].setdefault(id(x.scope), {})
    return copy.deepcopy(x, memo)


def _shared_memo(inline_ir):
    @functools.wraps(inline_ir)
    def wrapper(*args, **kwargs):
        _memos.append({})
        try:
            return inline_ir(*args, **kwargs)
        finally:
            _memos.pop()
    wrapper.ptes_shared_memo = True
    return wrapper


def install() -> bool:
    """Idempotent; False where numba's inliner is not the one this was written for."""
    try:
        from numba.core import inline_closurecall as icc
    except ImportError:
        return False
    worker = getattr(icc, "InlineWorker", None)
    inline_ir = getattr(worker, "inline_ir", None)
    if inline_ir is None:
        return False
    if getattr(inline_ir, "ptes_shared_memo", False):
        return True
    nested = {c.co_name for c in inline_ir.__code__.co_consts if isinstance(c, types.CodeType)}
    if getattr(icc, "copy", None) is not copy or nested != {"copy_ir"}:
        return False
    shim = _Copy()
    shim.deepcopy = _deepcopy
    icc.copy = shim
    worker.inline_ir = _shared_memo(inline_ir)
    return True
