"""The one loader of ``FILE.py:NAME`` (``--diagram``, ``--params``, ``--plant`` of every command).

    fn = load_attr("my_plant.py:plant", "--plant")       # the function, or a ValueError naming it
    neighbours(Path("my_plant.py"))                      # {module name: file} it imported next to it

A file is imported once (per content) under a private module name, with its own folder at the
front of the import path while it runs, so it may import the modules and packages next to it
(they keep their plain names; ``neighbours`` lists them, for the pythonfmu FMU to bundle). Its
exception on import is reported with the exception's message and its line.
"""
from __future__ import annotations

import hashlib
import importlib.util
import re
import sys
import traceback
from pathlib import Path

from blocks.suggest import did_you_mean

_NEIGHBOURS: dict = {}        # module key -> {module name: file} imported from the file's folder


def split_ref(text: str, option: str, error: type = ValueError) -> tuple:
    """'FILE.py:NAME' -> (Path, NAME)."""
    file, sep, attr = str(text).rpartition(":")
    if not sep or not file or not attr:
        raise error(f"{option} {text!r} must read FILE.py:NAME (for example {option} my_plant.py:plant)")
    path = Path(file).expanduser()
    if path.suffix != ".py":
        raise error(f"{option} {text!r}: {file} is not a .py file")
    if not path.is_file():
        raise error(f"{option} {text!r}: no such file {file}")
    return path.resolve(), attr


def _key(path: Path, data: bytes) -> str:
    return f"ptes_own_{re.sub(r'[^0-9A-Za-z_]', '_', path.stem)}_{hashlib.sha256(data).hexdigest()[:12]}"


def load_module(path: Path, option: str, error: type = ValueError):
    """Import the file once under a private name; its own exception becomes ``error``."""
    data = path.read_bytes()
    key = _key(path, data)
    if key in sys.modules:
        return sys.modules[key]
    spec = importlib.util.spec_from_file_location(key, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[key] = module
    folder = str(path.parent)
    before = set(sys.modules)
    sys.path.insert(0, folder)
    try:
        spec.loader.exec_module(module)
    except Exception as e:
        del sys.modules[key]
        raise error(f"{option} {path.name}: importing it raised {type(e).__name__}: {e}"
                    f"{_where(e, path)}") from None
    finally:
        sys.path.remove(folder)
    found = {}
    for name in sorted(set(sys.modules) - before - {key}):
        file = getattr(sys.modules[name], "__file__", None)
        if file and Path(file).resolve().is_relative_to(path.parent) and file.endswith(".py"):
            found[name] = Path(file).resolve()
    _NEIGHBOURS[key] = found
    return module


def neighbours(path: Path) -> dict:
    """{module name: file} of the modules the (imported) file at ``path`` imported from its folder."""
    path = Path(path)
    return dict(_NEIGHBOURS.get(_key(path, path.read_bytes()), {}))


def _where(e: BaseException, path: Path) -> str:
    if isinstance(e, SyntaxError) and e.lineno:
        return "" if str(e.lineno) in str(e) else f" ({path.name}, line {e.lineno})"
    lines = [f.lineno for f in traceback.extract_tb(e.__traceback__) if Path(f.filename) == path]
    return f" ({path.name}, line {lines[-1]})" if lines else ""


def load_attr(text: str, option: str, error: type = ValueError):
    """The object NAME of FILE.py (``text`` = 'FILE.py:NAME'); a missing one is ``error``
    naming what the file defines, the closest first."""
    path, attr = split_ref(text, option, error)
    module = load_module(path, option, error)
    if not hasattr(module, attr):
        names = [n for n, v in vars(module).items() if not n.startswith("_") and callable(v)
                 and getattr(v, "__module__", None) == module.__name__]
        raise error(f"{option} {text}: {path.name} has no {attr!r}{did_you_mean(attr, names)} "
                    f"(it defines {', '.join(names) or 'nothing callable'})")
    return getattr(module, attr)
