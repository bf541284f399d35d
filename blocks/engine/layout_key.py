"""What a generated kernel depends on besides the numbers in its state array: a layout's key.

Two layouts with the same ``layout_key`` generate the same kernel source (numba and C): the
blocks in call order, the sizes and offsets of their views, their functions and what those
close over, the delay lines and the delays' histories. The C backend memoizes the generated
source by it (a pythonfmu FMU rebuilds its diagram at every initialization);
``fmu_build.cgen.probing`` compares the structure of parameter variations with it.
"""
from __future__ import annotations

import inspect

import numpy as np

from blocks.transport_delay import HistoryFunction


def value_key(v, depth: int = 0):
    """A comparable key of a value a kernel function may close over: a function by its code, its
    closure cells and the globals it names (constants and the helpers it calls)."""
    if depth > 8:
        return repr(v)
    if inspect.isfunction(v):
        code = v.__code__
        cells = tuple(value_key(c.cell_contents, depth + 1) for c in v.__closure__ or ())
        names = tuple((n, value_key(v.__globals__[n], depth + 1)) for n in code.co_names if n in v.__globals__)
        return ("fn", v.__module__, v.__qualname__, code.co_code, repr(code.co_consts), cells, names)
    if inspect.ismodule(v):
        return ("module", v.__name__)
    if isinstance(v, np.ndarray):
        return ("array", v.shape, v.dtype.str, v.tobytes())
    if isinstance(v, float):
        return ("float", v.hex())
    if isinstance(v, (tuple, list)):
        return tuple(value_key(x, depth + 1) for x in v)
    return repr(v)


def history_key(h):
    if isinstance(h, HistoryFunction):
        return ("history function", value_key(h.fn), len(h.args))
    return ("callable", value_key(h)) if callable(h) else ("constant", np.shape(h))


def layout_key(lay) -> tuple:
    """The key of everything a generated kernel depends on besides the numbers in F (computed
    once a layout: what it depends on is fixed when the layout is built)."""
    key = lay.__dict__.get("_layout_key")
    if key is None:
        key = lay.__dict__["_layout_key"] = _key(lay)
    return key


def _key(lay) -> tuple:
    out = [tuple(lay.schedule), lay.nx, lay.ns, lay.np_, lay.odb, tuple(lay.delays), tuple(lay.dynamic),
           tuple(lay.projected), tuple(lay.ext.items()), tuple(lay.ext_order), tuple(lay.out.items())]
    for path, sl in lay.slots.items():
        blk = sl.block
        fns = [blk.output_fn, blk.derivative_fn, blk.project_fn, *blk.extra_funcs]
        out.append((path, type(blk).__qualname__, sl.x, sl.p, tuple(sl.ins), tuple(sl.outs), value_key(fns)))
    for path in lay.delays:
        blk, line = lay.slots[path].block, lay.lines[path]
        out.append((path, line.width, line.tau_param, value_key([line.read, line.commit]),
                    history_key(blk.history), history_key(blk.history_derivative)))
    return tuple(out)
