"""Load a generated kernel: compiled with numba (cached on disk) or interpreted.

The disk cache lives in $PTES_CACHE_DIR (default ~/.cache/ptes/kernels). A
kernel file is named by a hash of its generated source, of the source of every
block function it calls, and of the numba and Python versions, so a changed
block can never run stale machine code. Within a process, kernels are also
memoised by that hash, so rebuilding a diagram of the same structure (new
parameter values) costs no compilation.
"""
from __future__ import annotations

import hashlib
import importlib.util
import inspect
import marshal
import os
import sys
import tempfile
import types
from pathlib import Path

_loaded: dict[str, types.ModuleType] = {}
#: bump when the jit options or the kernel conventions change (part of the cache key)
KERNEL_ABI = "6:inline-stages:nrt-off:numpy-errors:cosim-step"


def cache_dir() -> Path:
    root = os.environ.get("PTES_CACHE_DIR") or os.path.join(Path.home(), ".cache", "ptes", "kernels")
    return Path(root)


def _fingerprint(fn) -> tuple[bytes, bool]:
    """Bytes identifying a function's code; False when it cannot be cached safely.

    Closures include what they close over, so two closures made by one factory
    never share a cache entry.
    """
    try:
        # the whole module: a changed helper or constant next to the function counts too
        parts, ok = [inspect.getsource(fn).encode(), inspect.getsource(inspect.getmodule(fn)).encode()], True
    except (OSError, TypeError):
        code = getattr(fn, "__code__", None)
        parts, ok = [marshal.dumps(code) if code else repr(fn).encode()], False
    for cell in getattr(fn, "__closure__", None) or ():
        val = cell.cell_contents
        if callable(val):
            fp, sub_ok = _fingerprint(val)
            parts.append(fp)
            ok &= sub_ok
        else:
            parts.append(repr(val).encode())
    return b"\0".join(parts), ok


def kernel_key(source: str, funcs: dict, compiled: bool) -> tuple[str, bool]:
    import numba

    h = hashlib.sha256(source.encode())
    cacheable = True
    for name in sorted(funcs):
        fp, ok = _fingerprint(funcs[name])
        cacheable &= ok
        h.update(name.encode() + b"\0" + fp)
    h.update(f"{numba.__version__}|{sys.version}|{compiled}|{KERNEL_ABI}".encode())
    return h.hexdigest()[:24], cacheable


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
        path = _write_source(key, source) if cacheable else None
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


def _write_source(key: str, source: str) -> Path:
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"ptes_kernel_{key}.py"
    if not path.exists() or path.read_text() != source:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(source)
        os.replace(tmp, path)
    return path
