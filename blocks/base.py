"""The Block contract: ports, parameters, continuous states, per-port feedthrough.

A primitive block supplies its maths as plain module-level functions that numba
can compile and that plain Python can call with numpy views:

    output(t, x, p, u_1, ..., u_k, y_1, ..., y_m)   writes every output y_j in place
    derivative(t, x, p, u_1, ..., u_k, dx)          writes dx in place (blocks with states)
    project(x, p)                                   optional, after each accepted step

``x`` is the block's flat state, ``p`` its flat float64 parameter vector (layout
given by ``param_names`` / ``param_shapes``), ``u_i`` and ``y_j`` flat float64
views in declared port order (matrices are row-major). An output function may
read only the inputs that the block declares as feedthrough to some output;
the scheduler may call it more than once per stage (once per output that is
needed early), so it must be free of side effects. The argument names are the
port names: the engine binds views by position and checks, when it lays a
diagram out, that the names match (``check_signatures``), so a renamed or
reordered port cannot silently feed the wrong argument.

Blocks that need more than states and signals say so through hooks the engine
calls, so the engine knows no particular block:

    delay_line()        a DelayLine: the block reads its input's past (a ring buffer)
    recording(path)     (column names, decimation): the block records its inputs
    guards()            [Guard]: safeguards whose events the block counts in a state
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class DelayLine:
    """What the engine needs to keep a block's input history (see TransportDelay).

    read(DB, off, cap, width, newest, q, t0, dt, y) writes the input at time q
    into the output view; commit(DB, off, cap, width, k, dt, u) stores grid
    sample k. history(times, dt) gives values and derivatives (N, width) before
    t0; capacity(dt) the number of samples kept; tau_param the parameter that
    holds the delay (read at run time, so a new value needs no recompilation).
    """
    width: int
    tau_param: str
    read: Callable
    commit: Callable
    history: Callable
    capacity: Callable


@dataclass(frozen=True)
class Guard:
    """A numerical safeguard of a block: ``counter`` is the state that counts its events,
    ``bound`` the parameter holding the bound, ``message(path, count, bound, t)`` the text
    that reports them (it names the block, the bound and what the events mean)."""
    counter: str
    bound: str
    message: Callable


def as_shape(spec) -> tuple:
    """Normalise a port shape: () scalar, n or (n,) vector, (n, n) matrix."""
    if spec is None or spec == ():
        return ()
    if isinstance(spec, (int, np.integer)):
        return (int(spec),)
    shape = tuple(int(s) for s in spec)
    if len(shape) > 2 or any(s < 1 for s in shape):
        raise ValueError(f"port shape {spec!r} must be (), (n,) or (n, m) with positive sizes")
    return shape


def size_of(shape: tuple) -> int:
    return int(np.prod(shape)) if shape else 1


class Block:
    """Base of every block; a Diagram is a Block too.

    Subclasses set, in ``__init__``:
      inputs / outputs : dict port name -> shape
      feedthrough      : set of (input port, output port) pairs
      params           : dict name -> numpy array (packed in insertion order)
      states           : dict name -> initial value (array-like); packed in order
    and, for primitive blocks, class attributes ``output_fn``, ``derivative_fn``
    and optionally ``project_fn`` (plain functions, see the module docstring).
    """

    output_fn = None
    derivative_fn = None
    project_fn = None
    extra_funcs: tuple = ()     # functions passed after the outputs (e.g. a StaticMap's Q)

    def __init__(self):
        self.inputs: dict[str, tuple] = {}
        self.outputs: dict[str, tuple] = {}
        self.feedthrough: set[tuple[str, str]] = set()
        self.params: dict[str, np.ndarray] = {}
        self.states: dict[str, np.ndarray] = {}

    # --- declaration helpers -------------------------------------------------
    def add_input(self, name: str, shape=()):
        self.inputs[name] = as_shape(shape)

    def add_output(self, name: str, shape=()):
        self.outputs[name] = as_shape(shape)

    def add_param(self, name: str, value):
        self.params[name] = np.array(value, dtype=float)

    def add_state(self, name: str, initial):
        self.states[name] = np.array(initial, dtype=float)

    def direct(self, inp: str, out: str):
        """Declare that output ``out`` depends directly on input ``inp``."""
        self.feedthrough.add((inp, out))

    # --- packed layouts used by the scheduler ---------------------------------
    @property
    def n_states(self) -> int:
        return sum(v.size for v in self.states.values())

    def initial_state(self) -> np.ndarray:
        if not self.states:
            return np.zeros(0)
        return np.concatenate([np.ravel(v) for v in self.states.values()])

    def param_vector(self) -> np.ndarray:
        if not self.params:
            return np.zeros(0)
        return np.concatenate([np.ravel(v) for v in self.params.values()])

    def param_offset(self, name: str) -> int:
        off = 0
        for key, val in self.params.items():
            if key == name:
                return off
            off += val.size
        raise KeyError(f"{type(self).__name__} has no parameter {name!r}")

    def state_offset(self, name: str) -> int:
        off = 0
        for key, val in self.states.items():
            if key == name:
                return off
            off += val.size
        raise KeyError(f"{type(self).__name__} has no state {name!r}")

    def feeds(self, out: str) -> list[str]:
        """Inputs that output ``out`` depends on directly."""
        return [i for (i, o) in self.feedthrough if o == out]

    # --- engine hooks (an ordinary block: none) ----------------------------------
    def delay_line(self) -> DelayLine | None:
        return None

    def recording(self, path: str) -> tuple[list, int] | None:
        return None

    def guards(self) -> list:
        return []

    def describe(self) -> str:
        ins = ", ".join(f"{k}{list(v)}" for k, v in self.inputs.items())
        outs = ", ".join(f"{k}{list(v)}" for k, v in self.outputs.items())
        return f"{type(self).__name__}({ins}) -> ({outs})"


def check_positive(name: str, value, strict: bool = True) -> float:
    """Validate a positive finite scalar parameter with a message naming it."""
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} = {value!r} must be finite")
    if strict and v <= 0:
        raise ValueError(f"{name} = {value!r} must be > 0")
    if not strict and v < 0:
        raise ValueError(f"{name} = {value!r} must be >= 0")
    return v


def check_finite(name: str, value) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} = {value!r} must be finite")
    return arr


def _arg_names(fn) -> list:
    return [p.name for p in inspect.signature(fn).parameters.values()]


def check_signatures(path: str, blk: Block) -> None:
    """The block's functions take exactly the arguments the engine passes, named as its ports.

    output(t, x, p, <inputs>, <outputs>, <extra_funcs>), derivative(t, x, p, <inputs>, dx),
    project(x, p). Raises ValueError naming the block, the function and the port.
    """
    ins, outs = list(blk.inputs), list(blk.outputs)
    try:        # a sweep builds the same diagram per point: blocks already checked pass at once
        key = (type(blk), blk.output_fn, blk.derivative_fn, blk.project_fn, len(blk.extra_funcs),
               tuple(ins), tuple(outs))
        hash(key)
    except TypeError:
        key = None
    if key is not None and key in _signatures_ok:
        return
    _check_signatures(path, blk, ins, outs)
    if key is not None and len(_signatures_ok) < 4096:
        _signatures_ok.add(key)


_signatures_ok: set = set()


def _check_signatures(path: str, blk: Block, ins: list, outs: list) -> None:
    from .flat import DiagramError

    name = f"{type(blk).__name__} {path!r}"
    expected = []
    if blk.output_fn is not None:
        extras = [f"<function {i + 1}>" for i in range(len(blk.extra_funcs))]
        expected.append((blk.output_fn, ["t", "x", "p"] + ins + outs, len(extras)))
    elif outs and blk.delay_line() is None:
        raise DiagramError(f"block {name} has outputs {outs} but no output function")
    if blk.derivative_fn is not None:
        expected.append((blk.derivative_fn, ["t", "x", "p"] + ins + ["dx"], 0))
    if blk.project_fn is not None:
        expected.append((blk.project_fn, ["x", "p"], 0))
    for fn, want, n_extra in expected:
        got = _arg_names(fn)
        fname = getattr(fn, "__qualname__", repr(fn))
        if len(got) != len(want) + n_extra:
            raise DiagramError(
                f"block {name}: {fname}({', '.join(got)}) takes {len(got)} arguments, but the "
                f"engine passes {len(want) + n_extra}: ({', '.join(want)}"
                + (f", {n_extra} function(s)" if n_extra else "") + ")")
        for k, (g, w) in enumerate(zip(got, want)):
            if g != w:
                role = ("input port" if w in ins and k >= 3 else "output port" if w in outs and k >= 3
                        else "argument")
                raise DiagramError(f"block {name}: argument {k + 1} of {fname} is named {g!r}, but the "
                                   f"engine passes the {role} {w!r} there (declared inputs {ins}, "
                                   f"outputs {outs})")
