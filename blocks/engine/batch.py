"""Run several Simulators of one structure in the lanes of one batched C kernel (c_batch).

    outcomes = simulate_batch(sims, t_end, record=["ctrl.theta_hat"], every=100)
    for res, err in outcomes:       # per simulator: its Result, and its DivergenceError or None

Each lane's records are those of ``sim.simulate(t_end, record, every)`` bit for bit; a lane
whose state goes non-finite stops as that call stops (its DivergenceError: the same time,
block, state and value, ``.result`` the records up to then) while the other lanes go on.
After the run every simulator holds its lane's final states, signals and time (``sim.F``
before the delay buffers, ``sim.I``), as after its own simulate, except that a stopped lane's
F is its column's at t_end (on NaN). With keep_state=True it gets its delay buffers too and
runs on; otherwise it refuses to run (its buffers stayed in the batch) until reset().
A simulator made with ``batch_lane=True`` (a sweep's points) keeps its delay histories apart
from F, and the batch writes them straight into its column (a constant history as a row).

The simulators must share a batch key (``batch_key``: the layout's key and the sizes of
their arrays); ``group`` sorts a list of them into such groups. Memory: ``lane_bytes``;
``simulate_batch`` refuses, before it allocates, a batch larger than the memory available.
"""
from __future__ import annotations

import hashlib
import math
import os
import platform
import subprocess
import sys
import warnings
from functools import lru_cache

import numpy as np

from .backends import is_zig
from .c_batch import N_LANE_STATUS, generate_batch_c, lane_invariant
from .divergence import DivergenceError, DivergenceWarning
from .layout import N_IHEAD, N_IREC, T_CARRY_ON, T_NOW, Recording, fill_histories, recording_arrays
from .layout_key import layout_key

#: flags of a batched kernel: it runs where it was built (never shipped in an FMU); the
#: source carries the CPU's identity (native_target), so the cache key does too
NATIVE = ["-O3", "-march=native", "-fno-trapping-math"]
if platform.machine() in ("x86_64", "AMD64"):
    # where the CPU has AVX-512, its full width (gcc's default is 256 bits): the lane loops are
    # 4-5 % faster here; elementwise, so the same bits; no effect on a CPU without it
    NATIVE.append("-mprefer-vector-width=512")
#: and with the opt-in vector math (c_batch.VECTOR_MATH), linked with glibc's libmvec
VECTOR_FLAGS, VECTOR_LIBS = ["-fno-builtin-sin", "-fno-builtin-cos"], ["-lmvec"]
_kernels: dict = {}
_sources: dict = {}          # (batch key, lanes, uniform) -> the generated source, this process


class BatchMemoryError(MemoryError):
    """A batch would need more memory than the machine has available."""


def batch_key(sim) -> tuple:
    """What lanes of one batch share: the kernel's structure, F's length, the delay rings."""
    lay = sim.layout
    return (layout_key(lay), sim.method, sim.F.size, sim.I[:lay.orec].tobytes(), sim.dt, sim.t0)


def group(sims) -> list:
    """[[index, ...], ...]: the simulators' indices by batch key, in order of first appearance."""
    out: dict = {}
    for k, sim in enumerate(sims):
        out.setdefault(batch_key(sim), []).append(k)
    return list(out.values())


def _recordings(sim, t_end, record, every):
    names, refs = (list(record), list(record.values())) if isinstance(record, dict) else \
        (list(record or []), list(record or []))
    recs = list(sim.layout.recordings)
    if refs:
        recs.append(Recording(names, [sim.layout.signal(r) for r in refs], every,
                              [sim.layout.signal_shape(r) for r in refs]))
    rows = [int((t_end - sim.t) / sim.dt / r.every) + 3 for r in recs]
    return recs, rows, bool(refs)


def lane_bytes(sim, t_end: float, record=None, every: int = 1) -> int:
    """Bytes one lane of this simulator's batch holds: its F (states, delay buffers, the lane's
    status), I and the records of ``simulate(t_end, record, every)``."""
    recs, rows, _ = _recordings(sim, float(t_end), record, int(every))
    I, REC = recording_arrays(sim.layout, sim.I[:sim.layout.orec + 1], recs, rows)
    return 8 * (sim.F.size + N_LANE_STATUS + I.size + REC.size)


#: the lanes of a batch chosen by default_lanes: at most, and at least
MOST_LANES, FEWEST_LANES = 64, 2


@lru_cache(maxsize=None)
def l1_data_bytes() -> int:
    """The size of a core's level-1 data cache (Linux's sysfs; 32 KiB where it cannot be read)."""
    import glob

    for folder in sorted(glob.glob("/sys/devices/system/cpu/cpu0/cache/index*")):
        try:
            with open(f"{folder}/level") as fh, open(f"{folder}/type") as ft, open(f"{folder}/size") as fs:
                if fh.read().strip() == "1" and ft.read().strip() in ("Data", "Unified"):
                    size = fs.read().strip().upper()
                    return int(size[:-1]) * {"K": 1024, "M": 2**20}[size[-1]] if size[-1] in "KM" else int(size)
        except (OSError, ValueError):
            continue
    return 32768


def default_lanes(sim) -> int:
    """The lanes of a batch of this simulator's structure when none are asked for: the most, a
    power of two from FEWEST_LANES to MOST_LANES, whose states, parameters and signals (F before
    the delay buffers, which every step goes through) fit a core's L1 data cache. Measured best
    on the 2-core machine (48 KiB): 32 lanes of the scalar example, 16 of the multivariable one
    (docs/performance.md)."""
    fit = l1_data_bytes() // (8 * max(sim.layout.odb, 1))
    return max(FEWEST_LANES, min(MOST_LANES, 1 << max(0, int(fit).bit_length() - 1)))


def available_bytes() -> int | None:
    """MemAvailable of /proc/meminfo (None where it cannot be read)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _uniform(sims, lay) -> dict:
    """(offset, length) of each block's parameter view -> its values where equal in every lane."""
    out = {}
    for sl in lay.slots.values():
        a, n = lay.op + sl.p[0], sl.p[1]
        if not n:
            continue
        vals = np.array([s.F[a:a + n] for s in sims])
        same = np.all(vals.view(np.int64) == vals[0].view(np.int64), axis=0)
        if same.any():
            out[(a, n)] = tuple(float(v) if ok else None for v, ok in zip(vals[0], same))
    return out


def _equal_states(sims, lay) -> set:
    """Paths of the blocks whose state is the same bits in every lane (no state included)."""
    out = set()
    for path, sl in lay.slots.items():
        a, n = lay.ox + sl.x[0], sl.x[1]
        vals = np.array([s.F[a:a + n] for s in sims]).view(np.int64)
        if np.all(vals == vals[:1]):
            out.add(path)
    return out


@lru_cache(maxsize=None)
def native_target() -> str:
    """sha256 of what ``-march=native`` means here (the compiler's expansion of it: the CPU and
    its features; else /proc/cpuinfo's flags): part of a batched kernel's cache key, so that a
    cache shared between machines never loads a kernel built for another CPU."""
    from .c_compiler import compiler

    cc, _ident = compiler()
    res = subprocess.run([*cc, *NATIVE, "-E", "-v", "-x", "c", "-"], input="", capture_output=True, text=True)
    text = "\n".join(line for line in res.stderr.splitlines() if "march=" in line or "target-cpu" in line)
    if not text:
        try:
            with open("/proc/cpuinfo") as fh:
                text = "".join(line for line in fh if line.startswith(("flags", "model name")))
        except OSError:
            text = platform.processor() or platform.machine()
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@lru_cache(maxsize=None)
def vector_math_unavailable() -> str | None:
    """Why the opt-in vector math cannot be used here (None: it can): it needs glibc's libmvec
    on x86-64 Linux and gcc, which vectorizes calls to functions declared ``simd``."""
    import ctypes.util

    from .c_compiler import compiler

    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        return f"it needs x86-64 Linux (this is {sys.platform} on {platform.machine()})"
    cc, ident = compiler()
    low = ident.lower()
    if is_zig(cc) or "clang" in low or ("gcc" not in low and "free software foundation" not in low):
        return f"it needs gcc (the C compiler found is {' '.join(cc)})"
    if ctypes.util.find_library("mvec") is None:
        return "it needs glibc's libmvec (libmvec.so), which this system lacks"
    return None


def batch_kernel(sims, lanes: int, vector_math: bool = False):
    """The compiled batched kernel for these simulators (one batch key), cached by its source."""
    from .c_compiler import build_library, source_key

    lay = sims[0].layout
    uniform = _uniform(sims, lay)
    invariant = lane_invariant(lay, uniform, _equal_states(sims, lay))
    shape = (batch_key(sims[0]), lanes, tuple(sorted(uniform.items())), bool(vector_math), invariant)
    source = _sources.get(shape)
    if source is None:
        source = _sources[shape] = (f"#define PTES_TARGET_{native_target()} 1\n"
                                    + generate_batch_c(lay, lanes, sims[0].F.size, uniform, sims[0].method,
                                                     sims[0].I[N_IHEAD:lay.orec], vector_math, invariant))
    key = source_key(source)
    if key not in _kernels:
        flags, libs = (NATIVE + VECTOR_FLAGS, VECTOR_LIBS) if vector_math else (NATIVE, [])
        lib = build_library(source, flags, "ptes_batch", libs)
        _kernels[key] = _BatchLib(lib, source)
    return _kernels[key]


class _BatchLib:
    def __init__(self, path, source):
        import ctypes

        self.path, self.source = path, source
        lib = self.lib = ctypes.CDLL(str(path))
        vp, dbl = ctypes.c_void_p, ctypes.c_double
        lib.ptes_batch_kernel.argtypes = [vp, vp, vp, dbl]
        lib.ptes_batch_outputs.argtypes = [dbl, vp, vp]
        lib.ptes_batch_columns.argtypes = [vp, vp, ctypes.c_int64]
        lib.ptes_batch_kernel.restype = lib.ptes_batch_outputs.restype = ctypes.c_int
        lib.ptes_batch_columns.restype = ctypes.c_int

    def run(self, F, I, REC, t_end):
        return self.lib.ptes_batch_kernel(F.ctypes.data, I.ctypes.data, REC.ctypes.data, float(t_end))

    def columns(self, out, arrays) -> None:
        """out[:n, k] = arrays[k] (float64, each of length n; one per lane, as many as out's columns)."""
        n = arrays[0].size
        if out.shape[1] != len(arrays) or out.shape[0] < n or not out.flags.c_contiguous or \
                any(a.dtype != np.float64 or a.size != n or not a.flags.c_contiguous for a in arrays):
            raise ValueError("columns: one contiguous float64 array of one length a lane")
        ptrs = np.array([a.ctypes.data for a in arrays], dtype=np.uintp)
        self.lib.ptes_batch_columns(out.ctypes.data, ptrs.ctypes.data, n)


def simulate_batch(sims, t_end: float, record=None, every: int = 1, lanes: int | None = None,
                   on_nonfinite: str = "raise", keep_state: bool = False, buffers: dict | None = None,
                   vector_math: bool = False) -> list:
    """Run every simulator to t_end in one batched kernel; [(Result, DivergenceError or None)].

    lanes: the kernel's lane count (default len(sims); more pads with copies of the first);
    on_nonfinite: 'raise' or 'warn' (a stopped lane's error is returned, never raised: the
    other lanes' results are kept; 'warn' also warns it); 'ignore' is not offered in a batch.
    keep_state: copy each lane's delay buffers back into its simulator too (by default only
    the part of F before them: states, signals, parameters, time; a sweep needs no more).
    buffers: a dict that keeps the batch's arrays for the next batch of the same shape (a
    sweep's batches reuse them instead of allocating and zeroing their pages again).
    vector_math: opt-in, glibc's vector sin and cos in the lane loops (``vector_math_unavailable``
    says where not): faster where a lane's dither frequency is its own, and the records differ
    from the single run's in the last bits (within 1e-12 over the scalar example, tested)."""
    sims = list(sims)
    if not sims:
        return []
    if on_nonfinite not in ("raise", "warn"):
        raise ValueError(f"on_nonfinite = {on_nonfinite!r}: a batch stops its lanes, 'raise' or 'warn'")
    lanes = len(sims) if lanes is None else int(lanes)
    if lanes < len(sims):
        raise ValueError(f"lanes = {lanes} must be >= the {len(sims)} simulators")
    keys = {batch_key(s) for s in sims}
    if len(keys) != 1:
        raise ValueError(f"simulate_batch: the simulators have {len(keys)} structures; group them (batch.group)")
    for k, s in enumerate(sims):
        if s.not_runnable is not None and s.lane_histories is None:
            raise ValueError(f"simulator {k} cannot run: {s.not_runnable}")
    t_end, every = float(t_end), int(every)
    if every < 1:
        raise ValueError(f"every = {every!r} must be an integer >= 1")
    for s in sims:
        if not math.isfinite(t_end) or t_end < s.t:
            raise ValueError(f"t_end = {t_end!r} must be finite and >= the current time {s.t!r}")
    need = lanes * lane_bytes(sims[0], t_end, record, every)
    have = available_bytes()
    if have is not None and need > 0.8 * have:
        raise BatchMemoryError(f"a batch of {lanes} lanes needs {need / 2**20:.0f} MiB "
                               f"({need / lanes / 2**20:.1f} MiB a lane); {have / 2**20:.0f} MiB are "
                               "available: use fewer lanes (--batch)")
    if vector_math:
        why = vector_math_unavailable()
        if why is not None:
            raise ValueError(f"vector_math = True: {why}; leave it off (libm's scalar sin and cos)")
    kern = batch_kernel(sims, lanes, vector_math)
    plans = []
    for s in sims:
        recs, rows, explicit = _recordings(s, t_end, record, every)
        I, REC = recording_arrays(s.layout, s.I[:s.layout.orec + 1], recs, rows)
        plans.append((recs, rows, explicit, I, REC))
    pad = lanes - len(sims)
    nF = sims[0].F.size
    buffers = {} if buffers is None else buffers
    F = _buffer(buffers, "F", (nF + N_LANE_STATUS, lanes), np.float64)
    _lane_columns(kern, F, sims + [sims[0]] * pad)
    F[nF] = np.nan
    F[nF + 1:] = 0.0
    F[sims[0].layout.otf + T_CARRY_ON] = 0.0     # every lane stops at a non-finite state
    I = _buffer(buffers, "I", (plans[0][3].size, lanes), np.int64)
    np.stack([p[3] for p in plans] + [plans[0][3]] * pad, axis=1, out=I)
    REC = _buffer(buffers, "REC", (plans[0][4].size, lanes), np.float64)
    REC[:] = 0.0                                 # recording_arrays' REC: zeros
    if any(s.lane_histories is not None for s in sims):   # the lanes' signals, from their histories
        kern.lib.ptes_batch_outputs(sims[0].t, F.ctypes.data, I.ctypes.data)
    kern.run(F, I, REC, t_end)
    out = []
    head = s.layout.odb if not keep_state else nF
    for k, s in enumerate(sims):
        recs, rows, explicit = plans[k][:3]
        s.F[:head] = F[:head, k]
        s.lane_histories = None
        s.not_runnable = None if keep_state else \
            "its delay buffers stayed in the batch (simulate_batch with keep_state=False); reset() it"
        s.I, s.REC = I[:, k].copy(), REC[:, k].copy()       # copies: the buffers are reused
        t_stop = F[nF, k]
        if t_stop == t_stop:                 # stopped: its rows before t_stop, as its own run
            _drop_rows_from(s, recs, t_stop)
            s.F[s.layout.otf + T_NOW] = t_stop
        res = s._collect(recs, rows, explicit=explicit)
        err = None
        if t_stop == t_stop:
            path, name = s.layout.state_label(int(F[nF + 1, k]))
            err = DivergenceError(t_stop, path, name, float(F[nF + 2, k]), res)
            res.meta["diverged"] = err
            if on_nonfinite == "warn":
                warnings.warn(str(err), DivergenceWarning, stacklevel=2)
        out.append((res, err))
    return out


#: the lanes' rows start on a cache line: an unaligned vector load that crosses two lines
#: costs the batched kernel about a fifth of its time (numpy's large arrays are 16-byte aligned)
ALIGN = 64


def _buffer(buffers: dict, name: str, shape: tuple, dtype) -> np.ndarray:
    """buffers[name] if it has this shape and type (a previous batch's), else a new one there,
    aligned to ALIGN bytes."""
    got = buffers.get(name)
    if got is None or got.shape != shape or got.dtype != dtype:
        size = int(np.prod(shape))
        raw = np.empty(size + ALIGN // np.dtype(dtype).itemsize, dtype=dtype)
        skip = (-raw.ctypes.data % ALIGN) // raw.itemsize
        got = buffers[name] = raw[skip:skip + size].reshape(shape)
    return got


def _lane_columns(kern, F, sims) -> None:
    """F[:n, k] = the F of sims[k] (n: its size). The batch lanes' delay buffers are their
    histories, zeros between them (each ring's slot 0, which the first step commits)."""
    lay, nF = sims[0].layout, sims[0].F.size
    lanes = [s.lane_histories for s in sims]
    if any(h is None for h in lanes):         # not all lanes: each simulator's whole F
        for s, h in zip(sims, lanes):
            if h is not None:
                fill_histories(s.F, h)
        kern.columns(F[:nF], [s.F for s in sims])
        return
    kern.columns(F[:lay.odb], [s.F[:lay.odb] for s in sims])
    at = lay.odb
    for j, (start, values) in enumerate(lanes[0]):
        F[at:start] = 0.0
        mine = [h[j][1] for h in lanes]
        end = start + values.size
        if all(v.strides[0] == 0 for v in mine):       # constant histories: one row a lane
            F[start:end].reshape(values.shape + (F.shape[1],))[...] = np.stack([v[0] for v in mine], axis=1)
        else:
            kern.columns(F[start:end], [np.ascontiguousarray(v).ravel() for v in mine])
        at = end
    F[at:nF] = 0.0


def _drop_rows_from(sim, recs, t_stop):
    """Keep a stopped lane's rows recorded before t_stop (the rows of its own run)."""
    base = sim.layout.orec + 1
    for r in range(len(recs)):
        b = base + N_IREC * r
        off, width, count = sim.I[b], sim.I[b + 1], sim.I[b + 4]
        times = sim.REC[off: off + width * count: width]
        sim.I[b + 4] = int(np.count_nonzero(times < t_stop))
