"""Memory layout of a flattened diagram: every number lives in two flat arrays.

F (float64): [ X states | S signals | P params | TF time | EXT input polynomials |
               WORK rk stages | DB delay buffers ]
I (int64):   [ kg grid index, next commit, per-delay (offset, capacity),
               per-recorder (offset, width, rows, every, count, last k) ]

Keeping the whole simulation state in (F, I) makes state save/restore a copy,
and lets one compiled kernel take four arguments, which keeps the per-call
overhead low for co-simulation.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..base import check_signatures, size_of
from ..flat import EXT, DiagramError, Flat
from .ordering import call_schedule

# TF slots (T_CARRY_ON: 0.0 = a step whose state is not finite stops the kernel; 1.0 = carry on)
T_NOW, T_ZERO, T_DT, T_REF, T_FRAC, T_CARRY_ON = range(6)
N_TF = 6
# I slots
I_KG, I_NEXT = 0, 1
N_IHEAD = 2
N_IREC = 7   # rec offset, columns, rows, every, count, last k, first column index


@dataclass
class BlockSlots:
    path: str
    block: object
    x: tuple          # (offset, size) in X
    p: tuple          # (offset, size) in P
    ins: list         # [(offset, size)] in S, declared input order
    outs: list        # [(offset, size)] in S, declared output order


@dataclass
class Recording:
    names: list       # column names (after time)
    slots: list       # [(offset in S, size)]
    every: int
    shapes: list = field(default_factory=list)


@dataclass
class Layout:
    flat: Flat
    slots: dict = field(default_factory=dict)      # path -> BlockSlots
    schedule: list = field(default_factory=list)   # block paths in call order
    nx: int = 0
    ns: int = 0
    np_: int = 0
    ext: dict = field(default_factory=dict)        # input name -> (offset, size)
    ext_order: list = field(default_factory=list)
    out: dict = field(default_factory=dict)        # output name -> (offset, size)
    delays: list = field(default_factory=list)     # block paths with a delay line
    lines: dict = field(default_factory=dict)      # path -> DelayLine
    dynamic: list = field(default_factory=list)    # paths with states
    projected: list = field(default_factory=list)  # paths with project_fn
    recordings: list = field(default_factory=list)

    # offsets in F
    @property
    def ox(self):
        return 0

    @property
    def os(self):
        return self.nx

    @property
    def op(self):
        return self.nx + self.ns

    @property
    def otf(self):
        return self.op + self.np_

    @property
    def oext(self):
        return self.otf + N_TF

    @property
    def n_ext(self):
        return sum(size for _, size in self.ext.values())

    @property
    def owork(self):
        return self.oext + 4 * self.n_ext

    @property
    def odb(self):
        return self.owork + 6 * self.nx

    @property
    def orec(self):
        return N_IHEAD + 2 * len(self.delays)

    def signal(self, ref: str) -> tuple:
        """(offset, size) of 'block/path.port', an exported input or output."""
        if ref in self.out:
            return self.out[ref]
        if ref in self.ext:
            return self.ext[ref]
        path, _, port = ref.rpartition(".")
        if path in self.slots and port in self.slots[path].block.outputs:
            idx = list(self.slots[path].block.outputs).index(port)
            return self.slots[path].outs[idx]
        raise DiagramError(f"unknown signal {ref!r}: use 'block.port' (nested: 'sub/block.port') "
                           f"or one of the diagram's ports {sorted(self.out) + sorted(self.ext)}")

    def state_label(self, index: int) -> tuple:
        """(block path, state name) of element ``index`` of X; 'name[i]' for an entry of a
        vector state (0-based, as ``Simulator.state`` indexes it)."""
        for path, sl in self.slots.items():
            off, n = sl.x
            if off <= index < off + n:
                for name, value in sl.block.states.items():
                    k = index - off - sl.block.state_offset(name)
                    if 0 <= k < np.size(value):
                        return path, name if np.size(value) == 1 else f"{name}[{k}]"
        raise IndexError(f"state index {index} is outside X (nx = {self.nx})")

    def signal_shape(self, ref: str) -> tuple:
        self.signal(ref)  # validates the name
        return _shape_of_signal(self, ref)


def _shape_of_signal(lay: Layout, ref: str) -> tuple:
    flat = lay.flat
    if ref in flat.outputs:
        src = flat.outputs[ref]
    elif ref in flat.inputs:
        return flat.inputs[ref]
    else:
        path, _, port = ref.rpartition(".")
        src = (path, port)
    if src[0] == EXT:
        return flat.inputs[src[1]]
    return flat.blocks[src[0]].outputs[src[1]]


def build_layout(flat: Flat) -> Layout:
    lay = Layout(flat)
    lay.schedule = call_schedule(flat)
    sig: dict = {}
    off = 0
    for name, shape in flat.inputs.items():
        n = size_of(shape)
        lay.ext[name] = (off, n)
        lay.ext_order.append(name)
        sig[(EXT, name)] = (off, n)
        off += n
    for path, blk in flat.blocks.items():
        for port, shape in blk.outputs.items():
            n = size_of(shape)
            sig[(path, port)] = (off, n)
            off += n
    lay.ns = max(off, 1)
    xo = po = 0
    for path, blk in flat.blocks.items():
        nx = blk.n_states
        npar = blk.param_vector().size
        ins = [sig[flat.drives[(path, port)]] for port in blk.inputs]
        outs = [sig[(path, port)] for port in blk.outputs]
        lay.slots[path] = BlockSlots(path, blk, (xo, nx), (po, npar), ins, outs)
        xo += nx
        po += npar
        check_signatures(path, blk)
        line = blk.delay_line()
        if line is not None:
            lay.delays.append(path)
            lay.lines[path] = line
        if nx:
            if blk.derivative_fn is None:
                raise DiagramError(f"block {path!r} has states but no derivative function")
            lay.dynamic.append(path)
        if blk.project_fn is not None:
            lay.projected.append(path)
        rec = blk.recording(path)
        if rec is not None:
            names, every = rec
            lay.recordings.append(Recording(list(names), ins, int(every), list(blk.inputs.values())))
    lay.nx, lay.np_ = xo, po
    for name, src in flat.outputs.items():
        lay.out[name] = sig[src]
    return lay


def _rings(lay: Layout, t0: float, dt: float) -> list:
    """[(capacity, width, its history's (values, derivatives), [delays that read it])] of the
    delay rings: delays of one signal whose histories are the same numbers share one ring of
    the largest capacity (each commits the same samples to it; each reads its own delay)."""
    caps = []
    for path in lay.delays:
        blk, line = lay.slots[path].block, lay.lines[path]
        tau = float(blk.params[line.tau_param])
        if tau < dt * (1 - 1e-12):
            raise ValueError(f"{type(blk).__name__} {path!r}: {line.tau_param} = {tau!r} must be "
                             f">= dt = {dt!r}")
        caps.append(line.capacity(dt))
    groups: dict = {}
    for d, path in enumerate(lay.delays):
        line = lay.lines[path]
        groups.setdefault((tuple(lay.slots[path].ins[0]), line.width, line.read, line.commit), []).append(d)
    rings, grids = [], {}
    for members in groups.values():
        cap = max(caps[d] for d in members)
        times = grids.get(cap)
        if times is None:                 # t0 + k dt, k = 1 - cap .. -1 (in place: no temporaries)
            times = grids[cap] = np.arange(-(cap - 1), 0, dtype=float)
            times *= dt
            times += t0
        mine: list = []
        for d in members:
            line = lay.lines[lay.delays[d]]
            vals, ders = (np.reshape(np.asarray(x, dtype=float), (cap - 1, line.width))
                          for x in line.history(times, dt))
            same = next((r for r in mine if np.array_equal(r[2][0].view(np.int64), vals.view(np.int64))
                         and np.array_equal(r[2][1].view(np.int64), ders.view(np.int64))), None)
            if same is None:
                mine.append((cap, line.width, (vals, ders), [d]))
            else:
                same[3].append(d)
        rings += mine
    return rings


def initial_arrays(lay: Layout, t0: float, dt: float, histories: bool = True):
    """Fresh (F, I) with initial states, parameters and delay histories.

    histories=False: (F, I, entries) with F's delay buffers left at zero and the histories as
    ``entries``, [(offset in F, values (n, width), F[offset:offset + n * width] in order)]
    (``fill_histories`` writes them there, a batch into its lane's column; a constant
    history's values are a broadcast row)."""
    rings = _rings(lay, t0, dt)
    ndb = sum(2 * cap * w for cap, w, _h, _d in rings)
    F = np.zeros(lay.odb + ndb)
    I = np.zeros(lay.orec + 1, dtype=np.int64)   # recorders appended by recording_arrays
    for path, sl in lay.slots.items():
        blk = sl.block
        F[lay.ox + sl.x[0]: lay.ox + sl.x[0] + sl.x[1]] = blk.initial_state()
        F[lay.op + sl.p[0]: lay.op + sl.p[0] + sl.p[1]] = blk.param_vector()
    F[lay.otf + T_NOW] = t0
    F[lay.otf + T_ZERO] = t0
    F[lay.otf + T_DT] = dt
    F[lay.otf + T_REF] = t0
    entries, off = [], 0
    for cap, w, (vals, ders), readers in rings:
        for d in readers:
            I[N_IHEAD + 2 * d] = off
            I[N_IHEAD + 2 * d + 1] = cap
        base = lay.odb + off          # sample k < 0 in ring slot k % cap = k + cap: slots 1..cap-1
        entries += [(base + w, vals), (base + cap * w + w, ders)]
        off += 2 * cap * w
    if not histories:
        return F, I, entries
    fill_histories(F, entries)
    return F, I


def fill_histories(F: np.ndarray, entries: list) -> None:
    """Write the delay histories (initial_arrays' entries) into F."""
    for start, values in entries:
        F[start: start + values.size].reshape(values.shape)[...] = values


def recording_arrays(lay: Layout, I: np.ndarray, recordings: list, rows: list):
    """Append recorder headers to I; return (I, REC buffer).

    Each row of a recorder holds the time and then its signals' flat values.
    """
    head = lay.orec
    I = np.array(I[:head + 1])
    nrec = len(recordings)
    I[head] = nrec
    hdr = np.zeros(N_IREC * nrec, dtype=np.int64)
    cols: list = []
    off = 0
    for r, rec in enumerate(recordings):
        idx = [o + i for o, n in rec.slots for i in range(n)]
        width = 1 + len(idx)
        first = head + 1 + N_IREC * nrec + len(cols)
        hdr[N_IREC * r: N_IREC * (r + 1)] = (off, width, rows[r], max(int(rec.every), 1), 0, -1, first)
        cols.extend(idx)
        off += width * rows[r]
    I = np.concatenate([I, hdr, np.array(cols, dtype=np.int64)])
    return I, np.zeros(max(off, 1))
