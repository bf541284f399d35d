"""The stage functions of one layout, described once for both code generators.

``stage_functions(layout)`` says which function is called on which part of F in each of
the four stage functions the step loop (step_loop.py) calls: ``_outputs`` (external input
polynomials, then every block's output function or delay read, in the sorted order),
``_derivs``, ``_commit`` and ``_project``. ``_outputs(t, F, I, full, fresh)`` skips the calls
of blocks that only the step start needs unless ``full``, and those of blocks without states
or inputs (a dither, a noise source: functions of t) unless ``fresh`` (t differs from the
time of the last ``_outputs`` call in this kernel call). codegen renders it as numba/Python (views
F[a:b] made once per kernel call), c_codegen as C (pointers F + a, every function
translated by c_translate). An argument is

    Code(text, ctype)    an expression, the same text in Python and in C
    View(a, n, typed)    F[a:a + n]; ``typed`` False gives the C function an unknown length
    Slope(a, n)          the derivative slice F[dxo + a:dxo + a + n]
    Passed(fn)           a function a block passes in (``extra_funcs``)
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..flat import EXT
from .c_types import BOOL, D, I64, Arr, Func
from .layout import I_NEXT, N_IHEAD, T_DT, T_REF, T_ZERO, Layout
from .runtime import eval_inputs

F_ = Arr(D)                         # the whole state array (length not needed)


@dataclass(frozen=True)
class Code:
    text: str
    ctype: object


@dataclass(frozen=True)
class View:
    a: int
    n: int
    typed: bool = True

    @property
    def ctype(self):
        return Arr(D, self.n if self.typed else None)


@dataclass(frozen=True)
class Slope:
    a: int
    n: int

    @property
    def ctype(self):
        return Arr(D, self.n)


@dataclass(frozen=True)
class Passed:
    fn: object

    @property
    def ctype(self):
        return Func(self.fn)


@dataclass
class Call:
    fn: object                      # the Python function called
    args: list
    label: str                      # for the C translator's messages: 'Block.role', 'delay_read', ...
    start_only: bool = False        # _outputs: only when full (the step start)
    comment: str = ""               # the block path and type, above the call
    time_only: bool = False         # _outputs: only when fresh (a time not seen before)
    path: str = ""                  # the block's, for a block function
    writes: tuple = ()              # the indices of the arguments it writes (its outputs, slope, state)

    @property
    def guard(self):
        """The flag of _outputs under which the call runs (None: always)."""
        return "full" if self.start_only else ("fresh" if self.time_only else None)


@dataclass
class StageFunction:
    name: str
    params: list                    # [(name, C type)] of the generated function, VV excluded
    locals: list = field(default_factory=list)   # [(name, C type, expression)]
    calls: list = field(default_factory=list)


def needed_by_derivatives(lay: Layout) -> set:
    """Blocks whose outputs reach a derivative function within a stage.

    The others (for example the actuation sum feeding only a plant delay, or
    signals that are only recorded) matter only at the step start, where
    delays commit and recorders sample, so inner RK stages skip them.
    """
    flat = lay.flat
    need, todo = set(), []

    def add_source(path, port):
        src = flat.drives[(path, port)]
        if src[0] != EXT and src not in need:
            need.add(src)
            todo.append(src)

    for path in lay.dynamic:
        for port in lay.slots[path].block.inputs:
            add_source(path, port)
    while todo:
        path, out = todo.pop()
        blk = flat.blocks[path]
        for inp in blk.feeds(out):
            add_source(path, inp)
    return {path for path, _ in need}


def _delay_args(lay, d, width, head):
    """F, the ring's offset in F and its capacity, then the line's width."""
    return [Code("F", F_), Code(f"{lay.odb} + I[{N_IHEAD + 2 * d}]", I64), Code(f"I[{N_IHEAD + 2 * d + 1}]", I64),
            Code(str(width), I64)] + head


def stage_functions(lay: Layout) -> list:
    """[_outputs, _derivs, _commit, _project] of this layout."""
    ox, op, os_, otf = lay.ox, lay.op, lay.os, lay.otf
    outputs = StageFunction("_outputs", [("t", D), ("F", F_), ("I", Arr(I64)), ("full", BOOL), ("fresh", BOOL)],
                            [("newest", I64, f"I[{I_NEXT}] - 1"), ("t0", D, f"F[{otf + T_ZERO}]"),
                             ("dt", D, f"F[{otf + T_DT}]")])
    if lay.n_ext:
        outputs.calls.append(Call(eval_inputs, [Code("F", F_), Code(str(lay.oext), I64), Code(str(lay.n_ext), I64),
                                                Code(str(os_), I64), Code("t", D), Code(f"F[{otf + T_REF}]", D)],
                                  "eval_inputs"))
    delay_index = {p: d for d, p in enumerate(lay.delays)}
    inner = needed_by_derivatives(lay)
    for path in lay.schedule:
        sl, blk = lay.slots[path], lay.slots[path].block
        comment = f"{path}: {type(blk).__name__}" + ("" if path in inner else " (step start only)")
        if path in lay.lines:
            d, line = delay_index[path], lay.lines[path]
            tau = op + sl.p[0] + blk.param_offset(line.tau_param)
            o, n = sl.outs[0]
            args = _delay_args(lay, d, n, [Code("newest", I64), Code(f"t - F[{tau}]", D), Code("t0", D),
                                           Code("dt", D), View(os_ + o, n, typed=False)])
            outputs.calls.append(Call(line.read, args, "delay_read", path not in inner, comment))
            continue
        args = [Code("t", D), View(ox + sl.x[0], sl.x[1]), View(op + sl.p[0], sl.p[1])]
        args += [View(os_ + o, n) for o, n in sl.ins] + [View(os_ + o, n) for o, n in sl.outs]
        writes = tuple(range(3 + len(sl.ins), len(args)))
        args += [Passed(f) for f in blk.extra_funcs]
        start_only = path not in inner
        # no state and no inputs: its outputs are a function of t (its parameters are fixed
        # within a kernel call), still in F from the last stage at the same time
        time_only = not start_only and sl.x[1] == 0 and not sl.ins
        outputs.calls.append(Call(blk.output_fn, args, f"{type(blk).__name__}.output", start_only,
                                  comment + (" (a new time only)" if time_only else ""), time_only,
                                  path, writes))

    derivs = StageFunction("_derivs", [("t", D), ("F", F_), ("dxo", I64)])
    for path in lay.dynamic:
        sl = lay.slots[path]
        args = [Code("t", D), View(ox + sl.x[0], sl.x[1]), View(op + sl.p[0], sl.p[1])]
        args += [View(os_ + o, n) for o, n in sl.ins] + [Slope(sl.x[0], sl.x[1])]
        derivs.calls.append(Call(sl.block.derivative_fn, args, f"{type(sl.block).__name__}.derivative",
                                 path=path, writes=(len(args) - 1,)))

    commit = StageFunction("_commit", [("F", F_), ("I", Arr(I64)), ("k", I64), ("dt", D)])
    for d, path in enumerate(lay.delays):
        o, n = lay.slots[path].ins[0]
        args = _delay_args(lay, d, n, [Code("k", I64), Code("dt", D), View(os_ + o, n, typed=False)])
        commit.calls.append(Call(lay.lines[path].commit, args, "delay_commit"))

    project = StageFunction("_project", [("F", F_)])
    for path in lay.projected:
        sl = lay.slots[path]
        project.calls.append(Call(sl.block.project_fn, [View(ox + sl.x[0], sl.x[1]), View(op + sl.p[0], sl.p[1])],
                                  f"{type(sl.block).__name__}.project", path=path, writes=(0,)))
    return [outputs, derivs, commit, project]
