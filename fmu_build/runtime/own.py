"""A user's own model: ``FILE.py:FUNC`` (a diagram builder) and, optionally, ``FILE.py:CLASS`` (a
dataclass declared with ``systems.params.declare.param``), as ``ptes fmu build --diagram FILE.py:FUNC
--params FILE.py:CLASS`` names them. FUNC() returns a ``blocks.Diagram``, or FUNC(params) does
when there is a parameter class; its declared fields become the FMU parameters (those with an
``fmu=`` role, when it gives any). A class attribute ``fmu_values`` (a
``fmu_build.runtime.models.Values``) gives the derived values a C FMU computes.

On the host the files are imported from where they are, each once, under a private module name
(a file that raises on import is reported with the exception's message and its line). Inside a
pythonfmu FMU the same files are bundled under ``<package>/own/`` with their imports of blocks,
systems and fmu_build rewritten like the project's code, and imported from there. A file may
import the project, numpy, the standard library, installed packages and the modules next to it
(bundled with it, their imports rewritten to ``<package>.own``).
"""
from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
from pathlib import Path

from systems.params.declare import declared

from fmu_build.runtime.models import FMI_NAME, Model, ModelError

OWN_PACKAGE = "own"          # the bundled files' subpackage inside a pythonfmu FMU


# The host's loader is systems.studies.own_files (the one loader of every command), imported
# where it is used: an FMU imports its bundled files (from_source) and bundles no systems.studies.
def split_ref(text: str, option: str) -> tuple:
    """'FILE.py:NAME' -> (Path, NAME)."""
    from systems.studies import own_files
    return own_files.split_ref(text, option, ModelError)


def load_module(path: Path, option: str):
    """Import the file once under a private name; its own exception becomes a ModelError."""
    from systems.studies import own_files
    return own_files.load_module(path, option, ModelError)


def load_attr(text: str, option: str):
    from systems.studies import own_files
    return own_files.load_attr(text, option, ModelError)


def _locate(obj) -> dict | None:
    """Where a function or class defined at the top level of a .py file lives ({"file", "attr"});
    None for anything else (a C FMU needs no file; a pythonfmu FMU bundles it)."""
    name = getattr(obj, "__name__", None)
    try:
        file = inspect.getsourcefile(obj)
    except TypeError:
        file = None
    if not file or not name or getattr(obj, "__qualname__", None) != name or not file.endswith(".py"):
        return None
    return {"file": str(Path(file).resolve()), "attr": name}


def bundled(source: dict) -> None:
    """Refuse a record whose model a pythonfmu FMU could not import (no .py file to bundle)."""
    for key, option in (("diagram", "--diagram"), ("params", "--params")):
        if key in source and source[key] is None:
            raise ModelError(f"{source['own']}: a pythonfmu FMU bundles the file that defines its {key} "
                             f"({option}): define it at the top level of a .py file (a C FMU needs no file)")


def own_model(name: str, diagram, params=None, description: str | None = None, values=None) -> Model:
    """The Model of a user's diagram builder (``'FILE.py:FUNC'`` or the function) and parameter
    class (``'FILE.py:CLASS'``, the class, or None)."""
    if not (isinstance(name, str) and FMI_NAME.fullmatch(name)):
        raise ModelError(f"--name {name!r} must be a valid model identifier (letters, digits and '_', "
                         "not starting with a digit): it names the FMU, its library and its class")
    fn = load_attr(diagram, "--diagram") if isinstance(diagram, str) else diagram
    if not callable(fn):
        raise ModelError(f"--diagram {diagram}: {fn!r} is not a function")
    refs = {"diagram": _locate(fn)}
    cls = None
    if params is not None:
        cls = load_attr(params, "--params") if isinstance(params, str) else params
        if not (isinstance(cls, type) and dataclasses.is_dataclass(cls) and declared(cls)):
            raise ModelError(f"--params {params}: {cls!r} is not a dataclass with fields declared by "
                             "systems.params.declare.param")
        refs["params"] = _locate(cls)
    modules: dict = {}
    for ref in (r for r in refs.values() if r is not None):
        if ref["file"] not in modules:
            stem = re.sub(r"[^0-9A-Za-z_]", "_", Path(ref["file"]).stem)
            stem = stem if re.match(r"[A-Za-z_]", stem) else f"m_{stem}"
            while f"{OWN_PACKAGE}.{stem}" in modules.values():
                stem += "_"
            modules[ref["file"]] = f"{OWN_PACKAGE}.{stem}"
        ref["module"] = modules[ref["file"]]
    doc = (inspect.getdoc(fn) or "").strip().splitlines()
    description = description or (doc[0] if doc else f"{name}: the diagram {fn.__name__}"
                                  + (f" of {Path(refs['diagram']['file']).name}" if refs["diagram"] else ""))
    source = {"own": name, "description": description, **refs}
    near = {}
    for ref in (r for r in refs.values() if r is not None):
        from systems.studies.own_files import neighbours
        near.update({k: str(v) for k, v in neighbours(Path(ref["file"])).items()})
    if near:
        source["neighbours"] = near
    return _model(name, description, fn, cls, source, values if values is not None else
                  getattr(cls, "fmu_values", None))


def _model(name, description, fn, cls, source, values=None) -> Model:
    label = f"{fn.__name__}({'params' if cls is not None else ''})"

    def build(p):
        try:
            return fn(p) if cls is not None else fn()
        except ValueError:
            raise
        except Exception as e:
            raise ModelError(f"{name}: {label} raised {type(e).__name__}: {e}") from None
    return Model(name, description, build, cls, values=values, source=source)


def from_source(source: dict, package: str | None) -> Model:
    """The Model a build record names: from the bundled files inside an FMU (``package``), from
    the original files on the host."""
    def get(ref):
        if package is None:
            return getattr(load_module(Path(ref["file"]), "--diagram"), ref["attr"])
        return getattr(importlib.import_module(f"{package}.{ref['module']}"), ref["attr"])
    cls = get(source["params"]) if source.get("params") else None
    return _model(source["own"], source["description"], get(source["diagram"]), cls, source)


def files(source: dict) -> dict:
    """bundled module path (own/x.py) -> original file, of a build record's own model: the
    files of FUNC and CLASS, and the modules they import from their folders (own/<name>.py,
    own/<package>/..., imported inside the FMU as {package}.own.<name>)."""
    bundled(source)
    refs = [source[k] for k in ("diagram", "params") if source.get(k)]
    out = {ref["module"].replace(".", "/") + ".py": Path(ref["file"]) for ref in refs}
    for name, file in source.get("neighbours", {}).items():
        file = Path(file)
        tail = "/__init__.py" if file.name == "__init__.py" else ".py"
        out.setdefault(f"{OWN_PACKAGE}/" + name.replace(".", "/") + tail, file)
    return out


def local_names(source: dict) -> set:
    """The top-level names of the modules a build record's own files import from their folders."""
    return {name.split(".")[0] for name in source.get("neighbours", {})}
