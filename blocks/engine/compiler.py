"""Load a generated kernel: compiled with numba (cached on disk) or interpreted.

The disk cache lives in $PTES_CACHE_DIR (default ~/.cache/ptes/kernels). A
kernel file is named by a hash of what the kernel means, not of how its source
is laid out: the generated source's syntax tree (no comments), and for every
block function it calls, the function's bytecode, constants and names (no line
numbers, no file name, no docstring) with, recursively, the values of the
globals it reads (constants, arrays, the helpers it calls) and of its closure;
then the numba and Python versions. A changed block can never run stale machine
code, while a comment, a blank line or a moved function costs no compilation.
Within a process, kernels are also memoised by that hash, so rebuilding a
diagram of the same structure (new parameter values) costs no compilation.
"""
from __future__ import annotations

import ast
import hashlib
import importlib.util
import linecache
import os
import sys
import tempfile
import types
from functools import lru_cache
from pathlib import Path

import numpy as np

from .backends import GET_NUMBA, BackendUnavailable

_loaded: dict[str, types.ModuleType] = {}
#: bump when the jit options or the kernel conventions change (part of the cache key)
KERNEL_ABI = "6:inline-stages:nrt-off:numpy-errors:cosim-step"
_PLAIN = (int, float, complex, bool, str, bytes, type(None), np.generic)


def cache_dir() -> Path:
    root = os.environ.get("PTES_CACHE_DIR") or os.path.join(Path.home(), ".cache", "ptes", "kernels")
    return Path(root)


def _code_meaning(code: types.CodeType, doc=None) -> list:
    """A code object without its positions: bytecode, constants (nested code too), names."""
    consts = list(code.co_consts)
    if doc is not None and consts and consts[0] == doc:
        consts[0] = None                       # the docstring
    parts = [code.co_code, code.co_exceptiontable if hasattr(code, "co_exceptiontable") else b"",
             repr((code.co_argcount, code.co_posonlyargcount, code.co_kwonlyargcount, code.co_flags,
                   code.co_names, code.co_varnames, code.co_freevars, code.co_cellvars)).encode()]
    for c in consts:
        if isinstance(c, types.CodeType):
            parts += _code_meaning(c)
        else:                                  # a frozenset's order follows the string hash seed
            text = repr(sorted(c, key=repr)) if isinstance(c, frozenset) else repr(c)
            parts.append(f"{type(c).__name__}:{text}".encode())
    return parts


def _names(code: types.CodeType) -> set:
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= _names(c)
    return names


def _value(val, seen: set) -> tuple[bytes, bool]:
    """Bytes of a global, closure or default value as numba would freeze it; False: not cacheable."""
    func = getattr(val, "py_func", val)            # a numba dispatcher: its Python function
    if isinstance(func, types.FunctionType):
        return _fingerprint(func, seen)
    if isinstance(val, types.ModuleType):
        return f"module:{val.__name__}".encode(), True
    if isinstance(val, np.ndarray):
        return f"array:{val.dtype.str}{val.shape}".encode() + np.ascontiguousarray(val).tobytes(), True
    if isinstance(val, _PLAIN):
        return f"{type(val).__name__}:{val!r}".encode(), True
    if isinstance(val, tuple):
        parts = [_value(v, seen) for v in val]
        return b"(" + b",".join(p for p, _ in parts) + b")", all(ok for _, ok in parts)
    if callable(val):                                # a builtin, a ufunc, a class: by name
        name = getattr(val, "__qualname__", None) or getattr(val, "__name__", repr(val))
        return f"callable:{getattr(val, '__module__', None)}.{name}".encode(), True
    return f"{type(val).__module__}.{type(val).__qualname__}:{val!r}".encode(), True


def _fingerprint(fn, seen: set | None = None) -> tuple[bytes, bool]:
    """Bytes identifying what a function computes; False when it cannot be cached safely
    (its source file is unknown, e.g. typed at a prompt).

    Closures include what they close over, so two closures made by one factory
    never share a cache entry."""
    seen = set() if seen is None else seen
    code = getattr(fn, "__code__", None)
    if code is None:
        return repr(fn).encode(), False
    if id(fn) in seen:                  # met before in this walk (recursion, a second call): named
        return f"seen:{fn.__module__}.{fn.__qualname__}".encode(), True
    seen.add(id(fn))
    parts = _code_meaning(code, fn.__doc__ if isinstance(fn.__doc__, str) else None)
    defaults, ok = _value((fn.__defaults__ or ()) + tuple(sorted((fn.__kwdefaults__ or {}).items())), seen)
    parts.append(defaults)
    ok &= bool(linecache.getlines(code.co_filename, fn.__globals__))
    for name in sorted(_names(code)):
        if name in fn.__globals__:
            fp, sub_ok = _value(fn.__globals__[name], seen)
            parts.append(name.encode() + b"=" + fp)
            ok &= sub_ok
    for name, cell in zip(code.co_freevars, getattr(fn, "__closure__", None) or ()):
        fp, sub_ok = _value(cell.cell_contents, seen)
        parts.append(name.encode() + b":=" + fp)
        ok &= sub_ok
    return b"\0".join(parts), ok


@lru_cache(maxsize=64)
def _source_meaning(source: str) -> str:
    """The generated source's syntax tree (comments and layout dropped)."""
    return ast.dump(ast.parse(source))


def kernel_key(source: str, funcs: dict, compiled: bool) -> tuple[str, bool]:
    h = hashlib.sha256(_source_meaning(source).encode())
    cacheable = True
    for name in sorted(funcs):
        fp, ok = _fingerprint(funcs[name])
        cacheable &= ok
        h.update(name.encode() + b"\0" + fp)
    version = _numba_version() if compiled else "-"
    h.update(f"{version}|{sys.version}|{compiled}|{KERNEL_ABI}".encode())
    return h.hexdigest()[:24], cacheable


def _numba_version() -> str:
    try:
        import numba
    except ImportError:
        raise BackendUnavailable(f"backend='numba' needs {GET_NUMBA} (it is not installed)") from None
    return numba.__version__


def _identity(fn=None, **_):
    return fn


def load_kernel(source: str, funcs: dict, compiled: bool = True) -> types.ModuleType:
    key, cacheable = kernel_key(source, funcs, compiled)
    if key in _loaded:
        return _loaded[key]
    if compiled:
        import numba

        # NRT off: the kernel allocates nothing, and array views then carry no
        # reference counting, which would otherwise dominate the step cost.
        # error_model="numpy": a division by zero gives inf/nan (caught by the
        # finiteness checks) instead of a branch to raise on every division.
        opts = dict(_nrt=False, error_model="numpy")
        jit = numba.njit(inline="always", **opts)   # block and stage functions: inlined
        jit_helper = numba.njit(**opts)
        jit_cached = numba.njit(cache=cacheable, **opts)
        path, new = _write_source(key, source) if cacheable else (None, True)
        if new or not _numba_cached(path):
            _compile_notice(path)
    else:
        jit = jit_cached = jit_helper = _identity
        path = None
    name = f"_ptes_kernel_{key}"
    if path is not None:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
    else:
        module = types.ModuleType(name)
    sys.modules[name] = module   # numba's disk cache re-imports the module by name
    module.__dict__.update(funcs)
    module._jit = jit
    module._jit_helper = jit_helper
    module._jit_stage = jit      # stage functions: inlined into the kernel's stage loop
    module._jit_cached = jit_cached
    if path is not None:
        spec.loader.exec_module(module)
    else:
        exec(compile(source, f"<ptes kernel {key}>", "exec"), module.__dict__)
    module.source = source
    _loaded[key] = module
    return module


def _numba_cached(path: Path) -> bool:
    """Whether numba's disk cache has indexed an existing kernel file (in its own folder under
    $NUMBA_CACHE_DIR: assumed so)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return True
    return any((path.parent / "__pycache__").glob(f"{path.stem}.*.nbi"))


def _compile_notice(path: Path | None) -> None:
    """One line on stderr before numba's long first compile, terminal or not (a log or CI)."""
    where = f"then cached in {path.parent}" if path is not None else "not cacheable: every process"
    sys.stderr.write(f"ptes: numba is compiling a kernel for this diagram (10-60 s once per diagram "
                     f"shape, {where}; the C backend, with a C compiler, takes about a second)\n")
    sys.stderr.flush()


def _write_source(key: str, source: str) -> tuple[Path, bool]:
    """The kernel's file, and whether it is new: written once per key (a rewrite would make
    numba recompile it)."""
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"ptes_kernel_{key}.py"
    if path.exists():
        return path, False
    fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(source)
    os.replace(tmp, path)
    return path, True
