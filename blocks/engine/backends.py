"""Which kernel runs a diagram: generated C where a C compiler is found, else numba.

    backend  what runs the step kernel                        needs
    "c"      the generated C unit (c_codegen), a shared library  a C compiler (below)
    "numba"  the generated Python kernel, compiled by numba      ``pip install 'khv-ptes[numba]'``
    "python" the same Python kernel, interpreted (slow)          nothing

The default (``backend=None``) is "c" when a compiler is found, else "numba"
when numba is installed; with neither, ``BackendUnavailable`` says how to get
each. The C compiler is the first found of: $CC (a command, e.g. ``ccache gcc``),
cc, gcc, clang, and ``python -m ziglang cc`` when the ziglang package is installed. This is
the one compiler search of the project: the C FMUs' native builds use it too
(``fmu_build.cgen.toolchain``), and their cross builds use ``zig_command``.
"""
from __future__ import annotations

import importlib.util
import os
import shlex
import shutil
import sys
from functools import lru_cache

BACKENDS = ("c", "numba", "python")
#: how to get each backend (the wording of the errors)
GET_C = ("a C compiler: Debian/Ubuntu `apt-get install gcc`, macOS `xcode-select --install`, "
         "or on any platform zig, the `cross` extra: `pip install 'khv-ptes[cross]'` (or `pip install ziglang`)")
GET_NUMBA = "numba: `pip install 'khv-ptes[numba]'`"


class BackendUnavailable(RuntimeError):
    """The chosen (or every compiled) backend cannot run here; the message says what to install."""


@lru_cache(maxsize=None)
def c_compiler_command() -> tuple[str, ...] | None:
    """The command of the first C compiler found ($CC, cc, gcc, clang, ziglang), or None.

    Cached per process; ``c_compiler_command.cache_clear()`` looks again."""
    candidates = []
    if os.environ.get("CC", "").strip():
        candidates.append(shlex.split(os.environ["CC"]))
    candidates += [["cc"], ["gcc"], ["clang"]]
    for cmd in candidates:
        path = shutil.which(cmd[0])
        if path:
            return (path, *cmd[1:])
    return zig_command()


def zig_command() -> tuple[str, ...] | None:
    """``zig cc`` of the ziglang package (the `cross` extra), or None when it is not installed."""
    return (sys.executable, "-m", "ziglang", "cc") if _importable("ziglang") else None


def is_zig(cmd) -> bool:
    """Whether a compiler command is zig's (``zig cc``, ``python -m ziglang cc``): its default
    target is this machine's CPU (``-mcpu=native``) and its default has debug information."""
    return "ziglang" in cmd or os.path.basename(cmd[0]).split(".")[0] == "zig"


def _importable(name: str) -> bool:
    """Looked up without importing it (importing numba costs half a second)."""
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):       # a finder refused it; sys.modules[name] = None
        return False


def numba_available() -> bool:
    return _importable("numba")


def default_backend() -> str:
    """"c" when a C compiler is found, else "numba" when installed; else BackendUnavailable."""
    if c_compiler_command() is not None:
        return "c"
    if numba_available():
        return "numba"
    raise BackendUnavailable(
        "no compiled backend: no C compiler was found ($CC, cc, gcc, clang or the ziglang package) "
        f"and numba is not installed. Install either {GET_C}; or {GET_NUMBA}. "
        "(backend='python', `--backend python`, runs without either, interpreted and slow)")


def resolve(backend: str | None, compiled: bool = True) -> str:
    """The backend to use: ``backend`` checked, or the default (None; "python" if not compiled)."""
    if backend is None:
        return default_backend() if compiled else "python"
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r} must be one of {BACKENDS}")
    return backend
