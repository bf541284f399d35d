"""Compile generated C with the system compiler into a cached shared library; load it with ctypes.

A library is named by a hash of what its C source means: the source without
its comments (those name each block function's Python file and line, so a
comment, a blank line or a moved function in a user's map changes nothing) and
without indentation or blank lines, of the compiler's identity (its command,
path and ``--version``) and of the flags. The compiler is the first found of
$CC, cc, gcc, clang and ziglang (``backends.c_compiler_command``). Libraries
live in $PTES_CACHE_DIR (default ~/.cache/ptes/kernels) next to the numba
kernels; each is written to a temporary file and renamed, so parallel processes
never load a half-written library. Flags: -O2 -fno-fast-math -ffp-contract=off
(no fused multiply-add: the same roundings as numba, measured bit-identical on
every scenario) and -fno-math-errno (libm results unchanged, only errno is not
set, as in numba; sqrt becomes one instruction, and sin, cos and sqrt are pure functions that
the compiler may hoist out of a loop or compute once for one argument: it must follow
-fno-fast-math, which turns errno back on); -g0 (zig cc's default has debug
information) and, for zig, -mcpu=baseline (its default is this machine's CPU: a
pythonfmu FMU ships the library, ``fmu_build.runtime.kernel_ship``).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import re
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from .backends import GET_C, BackendUnavailable, c_compiler_command, is_zig
from .compiler import cache_dir

#: bump when the flags or the kernel's C conventions change (part of the cache key)
C_ABI = "2:no-errno-after-no-fast-math"
CFLAGS = ["-std=c99", "-O2", "-g0", "-fno-fast-math", "-fno-math-errno", "-ffp-contract=off", "-fPIC", "-shared"]
# unused static helpers are by design (the prelude, a helper of a diagram without inputs):
# clang warns about them, gcc does not
WARN = ["-pedantic", "-Wall", "-Wextra", "-Werror", "-Wno-unused-function"]
_loaded: dict = {}
#: sha256 of a generated source -> a library already built from it (an FMU's shipped kernel)
_shipped: dict = {}
_source_keys: dict = {}  # a generated source -> its source_key, this process


class CCompilerError(RuntimeError):
    """The C compiler is missing or rejected the generated source."""


class NoCCompiler(CCompilerError, BackendUnavailable):
    """No C compiler was found for backend='c'."""


@lru_cache(maxsize=None)
def compiler() -> tuple[tuple[str, ...], str]:
    """(command, identity) of the first C compiler found ($CC, cc, gcc, clang, ziglang)."""
    cmd = c_compiler_command()
    if cmd is None:
        raise NoCCompiler(f"backend='c' needs a C compiler ($CC, cc, gcc, clang or ziglang); install {GET_C}")
    ver = subprocess.run([*cmd, "--version"], capture_output=True, text=True).stdout
    return cmd, f"{' '.join(cmd)}|{os.path.realpath(cmd[0])}|{ver.strip()}"


_COMMENT = re.compile(r"/\*.*?\*/", re.S)


def source_key(source: str) -> str:
    """sha256 of what a generated C source means: no comments, indentation or blank lines.

    (The generated C has no string literals, so ``/*`` always opens a comment.)"""
    lines = (line.strip() for line in _COMMENT.sub("", source).splitlines())
    return hashlib.sha256("\n".join(line for line in lines if line).encode()).hexdigest()


def build_library(source: str, extra_flags=(), name: str = "ptes_c", libs=()) -> Path:
    """Compile (or find in the cache) the shared library of ``source``, linked with ``libs``
    (before libm) too; return its path."""
    cc, ident = compiler()
    flags = CFLAGS + (["-mcpu=baseline"] if is_zig(cc) else []) + WARN + list(extra_flags)
    key = hashlib.sha256("\0".join([source_key(source), ident, " ".join(flags + list(libs)), C_ABI]).encode()
                         ).hexdigest()[:24]
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    lib = folder / f"{name}_{key}.so"
    if lib.exists():
        return lib
    fd, src = tempfile.mkstemp(dir=folder, suffix=".c", prefix=f"{name}_{key}_")
    with os.fdopen(fd, "w") as fh:
        fh.write(source)
    tmp = src[:-2] + ".so.tmp"
    try:
        res = subprocess.run([*cc, *flags, "-o", tmp, src, *libs, "-lm"], capture_output=True, text=True)
        if res.returncode != 0:
            raise CCompilerError(f"{' '.join(cc)} failed on the generated source {src}:\n{res.stderr[-4000:]}")
        os.replace(tmp, lib)
        os.replace(src, folder / f"{name}_{key}.c")   # kept next to it, for reading
    finally:
        for leftover in (tmp, src):
            if os.path.exists(leftover):
                os.unlink(leftover)
    return lib


def _ptr(a, dtype):
    if a.dtype != dtype or not a.flags.c_contiguous or not a.flags.writeable:
        raise TypeError(f"the C kernel needs a writeable C-contiguous {np.dtype(dtype).name} array, "
                        f"got {a.dtype} {a.shape}")
    return a.ctypes.data


class CKernel:
    """The numba kernel module's entries (kernel, evaluate_outputs, cosim_step) on a C library."""

    def __init__(self, path: Path, source: str):
        self.path, self.source = path, source
        lib = self.lib = ctypes.CDLL(str(path))
        vp, dbl = ctypes.c_void_p, ctypes.c_double
        for fn, args in (("ptes_kernel", [vp, vp, vp, dbl]), ("ptes_evaluate_outputs", [dbl, vp, vp]),
                         ("ptes_cosim_step", [vp, vp, vp, vp, dbl, dbl])):
            getattr(lib, fn).argtypes = args
            getattr(lib, fn).restype = ctypes.c_int
        self._k, self._o, self._c = lib.ptes_kernel, lib.ptes_evaluate_outputs, lib.ptes_cosim_step

        self._last = [None] * 4           # (array, pointer) per argument slot: checked once
        self._dtype = (np.float64, np.int64, np.float64, np.float64)

    def _p(self, slot, a):
        last = self._last[slot]
        if last is not None and last[0] is a:
            return last[1]
        ptr = _ptr(a, self._dtype[slot])
        self._last[slot] = (a, ptr)
        return ptr

    def kernel(self, F, I, REC, t_end):
        return self._k(self._p(0, F), self._p(1, I), self._p(2, REC), t_end)

    def evaluate_outputs(self, t, F, I):
        return self._o(t, self._p(0, F), self._p(1, I))

    def cosim_step(self, F, I, REC, C, t, h):
        return self._c(self._p(0, F), self._p(1, I), self._p(2, REC), self._p(3, C), t, h)


def load_c_kernel(layout, method: str = "rk4") -> CKernel:
    """Generate (memoized per process: c_codegen.generate_c), compile (cached on disk and per
    process) and load the C kernel of a layout."""
    from .c_codegen import generate_c

    source = generate_c(layout, method)
    key = _source_keys.get(source)
    if key is None:
        key = _source_keys[source] = source_key(source)
    if key not in _loaded:
        lib = _shipped.get(hashlib.sha256(source.encode()).hexdigest())
        _loaded[key] = CKernel(lib if lib is not None else build_library(source), source)
    return _loaded[key]


def use_library(source_sha256: str, path) -> None:
    """Load ``path`` (built from the generated source of this sha256) instead of compiling that source."""
    _shipped[str(source_sha256)] = Path(path)


def compile_functions(items, extra_flags=()):
    """Translate and compile single functions (a test harness): callables taking numpy arrays.

    items: [(fn, argtypes, label)] with c_translate types; each result takes the
    arguments that are not ``Func`` (a str for STR) and returns the C function's value; a
    check (a function that calls fail) returns its message, or None when it passes.
    """
    from .c_translate import BOOL, CHECK, D, I64, STR, Arr, Func, Unit

    unit, wrappers, sigs = Unit(), [], []
    cty = {D: ("double", ctypes.c_double), I64: ("int64_t", ctypes.c_int64), BOOL: ("int", ctypes.c_int),
           STR: ("const char *", ctypes.c_char_p), CHECK: ("int", ctypes.c_int)}
    for k, (fn, argtypes, label) in enumerate(items):
        name, ret = unit.function(fn, argtypes, label)
        real = [t for t in argtypes if not isinstance(t, Func)]
        params = [f"{'double' if t.elem == D else 'int64_t'} *a{i}" if isinstance(t, Arr) else
                  f"{cty[t][0]} a{i}" for i, t in enumerate(real)]
        args = [f"a{i}" for i in range(len(real))]
        if ret == CHECK:
            params, args = params + ["char *msg", "size_t n"], args + ["msg", "n"]
        call = f"{name}({', '.join(args)})"
        rtype = cty[ret][0] if ret else "void"
        wrappers.append(f"{rtype} ptes_export_{k}({', '.join(params) or 'void'});\n"
                        f"{rtype} ptes_export_{k}({', '.join(params) or 'void'}) "
                        f"{{ {'return ' if ret else ''}{call}; }}\n")
        sigs.append((real, ret))
    lib = ctypes.CDLL(str(build_library(unit.source() + "\n" + "".join(wrappers), extra_flags, "ptes_fn")))
    out = []
    for k, (real, ret) in enumerate(sigs):
        cfn = getattr(lib, f"ptes_export_{k}")
        cfn.argtypes = [ctypes.c_void_p if isinstance(t, Arr) else cty[t][1] for t in real] + \
            ([ctypes.c_char_p, ctypes.c_size_t] if ret == CHECK else [])
        cfn.restype = cty[ret][1] if ret else None

        def call(*args, _cfn=cfn, _real=real, _check=ret == CHECK):
            conv = [_ptr(a, np.float64 if t.elem == D else np.int64) if isinstance(t, Arr) else
                    a.encode() if t == STR else a for a, t in zip(args, _real)]
            if not _check:
                return _cfn(*conv)
            buf = ctypes.create_string_buffer(4096)
            return buf.value.decode() if _cfn(*conv, buf, len(buf)) else None
        out.append(call)
    return out
