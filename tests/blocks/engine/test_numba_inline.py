"""blocks/engine/numba_inline.py: numba's inline="always" copies the callee's scope once per copy."""
from __future__ import annotations

import copy

import pytest

numba = pytest.importorskip("numba")
from numba.core import inline_closurecall, ir  # noqa: E402

from blocks.engine import numba_inline  # noqa: E402


def _nest():
    """A caller and an inline="always" callee of many blocks (branches, a loop)."""
    @numba.njit(inline="always")
    def callee(x, n):
        acc = 0.0
        for i in range(n):
            if i % 3 == 0:
                acc += x * i
            elif i % 3 == 1:
                acc -= x
            else:
                acc *= 0.5
        return acc if acc > 0 else -acc

    @numba.njit
    def caller(x, n):
        return callee(x, n) + callee(x + 1.0, n)

    return callee, caller


def _scope_copies(monkeypatch) -> list:
    """Count the deep copies of a numba Scope (each copies every variable of the function)."""
    counted = []

    def deepcopy_scope(self, memo):
        counted.append(id(self))
        new = memo[id(self)] = object.__new__(type(self))
        new.__dict__.update(copy.deepcopy(self.__dict__, memo))
        return new

    monkeypatch.setattr(ir.Scope, "__deepcopy__", deepcopy_scope, raising=False)
    return counted


def test_the_callee_scope_is_copied_once_per_copy_not_once_per_block(monkeypatch):
    assert numba_inline.install() and numba_inline.install()           # idempotent
    counted = _scope_copies(monkeypatch)
    callee, caller = _nest()
    assert caller(2.0, 10) == callee.py_func(2.0, 10) + callee.py_func(3.0, 10)
    # two inlines of callee, each copying its IR twice (numba's copy_ir), each copy its scope
    # and the scope's parent once
    assert len(counted) == 2 * 2 * 2
    assert numba_inline._memos == []


def test_without_it_numba_copies_the_scope_once_per_block(monkeypatch):
    assert numba_inline.install()
    monkeypatch.setattr(inline_closurecall.InlineWorker, "inline_ir",
                        inline_closurecall.InlineWorker.inline_ir.__wrapped__)
    monkeypatch.setattr(inline_closurecall, "copy", copy)
    counted = _scope_copies(monkeypatch)
    callee, caller = _nest()
    assert caller(2.0, 10) == callee.py_func(2.0, 10) + callee.py_func(3.0, 10)
    assert len(counted) > 4 * 2 * 2 * 2          # once per block: the callee has more than four


def test_other_numba_internals_are_left_alone(monkeypatch):
    assert numba_inline.install()
    monkeypatch.setattr(inline_closurecall.InlineWorker, "inline_ir",
                        inline_closurecall.InlineWorker.inline_ir.__wrapped__)
    monkeypatch.setattr(inline_closurecall, "copy", object())           # not the copy module
    assert not numba_inline.install()
    assert not hasattr(inline_closurecall.InlineWorker.inline_ir, "ptes_shared_memo")
