"""Build the project's FMUs with pythonfmu 0.7.0 (``ptes fmu build``).

Each FMU carries its own copy of the project code under a package name unique to
the FMU and to the code (``ptes_<model>_<hash>``): what runs inside it, ``blocks/``, the
parts of ``systems/`` that build diagrams (``BUNDLED``) and ``fmu_build/runtime/``, plus, for
a user's own diagram, its files under ``own/``, with every absolute
``blocks``/``systems``/``fmu_build`` import rewritten to that package. The generated entry
script carries the build record (``fmu_build.runtime.record``): the model, its ``--set``
settings and what the build found, from which the FMU makes its spec again.
A MANIFEST.json with the sha256 of every bundled file lets the FMU refuse to run
code it was not built with (``fmu_build.runtime.bundle_check.check_bundle``).

pythonfmu imports the script while building, so every FMU is built in a child
process: the caller's ``sys.modules`` never sees the staged copies.
"""
from __future__ import annotations

import ast
import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from fmu_build.cgen.probing import analyse
from fmu_build.runtime import builtin, own
from fmu_build.runtime.record import record_of

#: bump when the bundle layout or the generated script changes (part of the hash)
BUNDLE_FORMAT = "4"
TOP_PACKAGES = ("blocks", "systems", "fmu_build")
#: the packages an FMU runs (whole subpackages: no file list to keep), each with its parents' __init__.py
BUNDLED = ("blocks", "systems/params", "systems/plants", "systems/algorithms", "fmu_build/runtime")


class BuildError(RuntimeError):
    pass


#: staging parses every source with ``ast``, which CPython 3.11 does not make thread-safe
#: ("AST constructor recursion depth mismatch"); the pythonfmu builds still run in parallel
_STAGE_LOCK = threading.Lock()


def source_root() -> Path:
    """The folder holding the blocks/, systems/ and fmu_build/ packages in use."""
    import blocks

    return Path(blocks.__file__).resolve().parent.parent


def bundle_sources(root: Path, record: dict | None = None) -> dict:
    """relative path -> source bytes of everything an FMU bundles (the project's packages, and
    the files of the record's own model)."""
    root = Path(root)
    out = {}
    for pkg in BUNDLED:
        parts = pkg.split("/")
        for k in range(1, len(parts) + 1):
            init = root.joinpath(*parts[:k], "__init__.py")
            if not init.is_file():
                raise BuildError(f"{init.parent} is not a package (no __init__.py)")
            out[init.relative_to(root).as_posix()] = init.read_bytes()
        for f in sorted((root / pkg).rglob("*.py")):
            if "__pycache__" in f.parts:
                continue
            out[f.relative_to(root).as_posix()] = f.read_bytes()
    mine = own.files(record["model"]) if record and "own" in record["model"] else {}
    if mine:
        out[f"{own.OWN_PACKAGE}/__init__.py"] = b'"""The files of the FMU\'s own model."""\n'
    for rel, path in mine.items():
        out[rel] = path.read_bytes()
    return out


def bundle_hash(sources: dict) -> str:
    h = hashlib.sha256(f"ptes-fmu-bundle|{BUNDLE_FORMAT}".encode())
    for rel in sorted(sources):
        h.update(b"\0" + rel.encode() + b"\0" + hashlib.sha256(sources[rel]).digest())
    return h.hexdigest()


def package_name(model: str, digest: str) -> str:
    return f"ptes_{model.lower()}_{digest[:12]}"


def rewrite_imports(src: str, pkg: str, where: str = "<source>", local=()) -> str:
    """Point absolute imports of the project's packages at ``pkg`` and those of the ``local``
    modules (an own model's neighbours) at ``pkg.own``; relative ones stay."""
    local = set(local) - set(TOP_PACKAGES)
    tops = (*TOP_PACKAGES, *sorted(local))
    prefix = {t: f"{pkg}.{own.OWN_PACKAGE}" if t in local else pkg for t in tops}
    from_re = re.compile(r"from(\s+)(" + "|".join(map(re.escape, tops)) + r")\b")
    tree = ast.parse(src, where)
    lines = src.splitlines(keepends=True)
    edits = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                and node.module.split(".")[0] in tops:
            edits.append((node.lineno - 1, node.col_offset, "from"))
        elif isinstance(node, ast.Import) and any(a.name.split(".")[0] in tops for a in node.names):
            if node.lineno != node.end_lineno:
                raise BuildError(f"{where}:{node.lineno}: multi-line 'import' of a project package")
            edits.append((node.lineno - 1, node.col_offset, node))
    for line_no, col, what in sorted(edits, key=lambda e: (e[0], e[1]), reverse=True):
        line = lines[line_no]
        if what == "from":
            new, count = from_re.subn(lambda m: f"from{m.group(1)}{prefix[m.group(2)]}.{m.group(2)}",
                                      line[col:], count=1)
            if not count:
                raise BuildError(f"{where}:{line_no + 1}: cannot rewrite {line.strip()!r}")
            lines[line_no] = line[:col] + new
        else:
            end = what.end_col_offset
            stmts = []
            for a in what.names:
                top = a.name.split(".")[0]
                if top not in tops:
                    stmts.append(f"import {a.name}" + (f" as {a.asname}" if a.asname else ""))
                elif a.asname:
                    stmts.append(f"import {prefix[top]}.{a.name} as {a.asname}")
                else:
                    if "." in a.name:
                        stmts.append(f"import {prefix[top]}.{a.name}")
                    stmts.append(f"from {prefix[top]} import {top}")
            lines[line_no] = line[:col] + "; ".join(stmts) + line[end:]
    out = "".join(lines)
    for node in ast.walk(ast.parse(out, where)):
        names = ([node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module
                 else [a.name for a in node.names] if isinstance(node, ast.Import) else [])
        for n in names:
            if n.split(".")[0] in tops:
                raise BuildError(f"{where}: import of {n!r} left unrewritten")
    return out


SCRIPT = '''"""pythonfmu entry point of {model} (generated by fmu_build.python_build; do not edit).

The project code is bundled as the package {pkg} (build {digest}).
"""
import ctypes as _ctypes
import json as _json

from {pkg}.fmu_build.runtime.slave import PTESSlave as _PTESSlave

# pythonfmu 0.7.0 re-executes this file at every instantiation and then drops one
# reference to this module's namespace that it does not own (Py_DECREF on the
# borrowed PyModule_GetDict result); taking one here keeps the count balanced.
_ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class {cls}(_PTESSlave):
    MODEL = "{model}"
    RECORD = _json.loads({record})
    BUNDLE = "{digest}"
'''


def stage(record: dict, folder: Path, root: Path | None = None) -> tuple[Path, Path, str]:
    """Write the script and the bundled package of the FMU of ``record`` into ``folder``;
    return (script, package dir, hash)."""
    model = record["model"].get("builtin") or record["model"]["own"]
    root = Path(root) if root is not None else source_root()
    sources = bundle_sources(root, record)
    text = json.dumps(record, sort_keys=True)
    sources["RECORD.json"] = text.encode()              # part of the hash: settings change the FMU
    digest = bundle_hash(sources)
    del sources["RECORD.json"]
    pkg = package_name(model, digest)
    pkg_dir = folder / pkg
    files = {}
    local = own.local_names(record["model"]) if "own" in record["model"] else set()
    for rel, data in sources.items():
        text_ = rewrite_imports(data.decode("utf-8"), pkg, rel, local if rel.startswith(f"{own.OWN_PACKAGE}/") else ())
        out = pkg_dir / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text_, encoding="utf-8")
        files[rel] = hashlib.sha256(out.read_bytes()).hexdigest()
    init = pkg_dir / "__init__.py"
    init.write_text(f'"""Project code bundled into the FMU {model} (build {digest[:12]})."""\n'
                    f'BUNDLE_HASH = "{digest}"\nMODEL = "{model}"\n', encoding="utf-8")
    files["__init__.py"] = hashlib.sha256(init.read_bytes()).hexdigest()
    script = folder / f"{pkg}_fmu.py"
    script.write_text(SCRIPT.format(model=model, pkg=pkg, digest=digest, cls=model,
                                     record=repr(text)),
                      encoding="utf-8")
    blocks_hash = bundle_hash({k: v for k, v in sources.items() if k.startswith("blocks/")})
    manifest = {"model": model, "hash": digest, "blocks_hash": blocks_hash, "package": pkg, "files": files,
                "record": record, "script": {"module": script.stem, "file": script.name,
                                             "sha256": hashlib.sha256(script.read_bytes()).hexdigest()}}
    (pkg_dir / "MANIFEST.json").write_text(json.dumps(manifest, indent=1, sort_keys=True))
    return script, pkg_dir, digest


_CHILD = r"""
import importlib, os, sys
sys.path.insert(0, os.path.dirname(sys.argv[3]))
ship = importlib.import_module(os.path.basename(sys.argv[3]) + ".fmu_build.runtime.kernel_ship")
ship.ship(sys.argv[3])                      # the C kernel of the default parameters, in resources/
from pythonfmu.builder import FmuBuilder
FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2], project_files=[sys.argv[3]],
                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)
"""


def build_record(spec, structure=None) -> dict:
    """The record of a pythonfmu FMU of ``spec``: outputs declared dependent on inputs when any
    configuration the FMU accepts feeds one through (``structure``: a probing.analyse result)."""
    record = record_of(spec, feedthrough=(structure or analyse(spec)).feedthrough_possible)
    if "own" in record["model"]:
        own.bundled(record["model"])           # its files must exist to be bundled
    return record


def build_fmu(model, out_dir, root=None, structure=None) -> Path:
    """Build ``out_dir/<name>.fmu`` of ``model`` (a ModelSpec or a project model's name); returns its path."""
    spec = builtin.get_spec(model) if isinstance(model, str) else model
    record = build_record(spec, structure)
    name = spec.name
    out_dir = Path(out_dir).resolve()     # the builder runs in a temporary folder
    out_dir.mkdir(parents=True, exist_ok=True)
    dest = out_dir / f"{name}.fmu"
    with tempfile.TemporaryDirectory(prefix=f"ptes_fmu_{name}_") as tmp:
        with _STAGE_LOCK:
            script, pkg_dir, _ = stage(record, Path(tmp), root)
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
        proc = subprocess.run([sys.executable, "-c", _CHILD, str(script), str(dest), str(pkg_dir)],
                              capture_output=True, text=True, env=env, cwd=tmp)
        if proc.returncode != 0 or not dest.is_file():
            raise BuildError(f"pythonfmu failed to build {name}:\n{proc.stdout}\n{proc.stderr}")
    return dest


def build_many(specs: list, out_dir, jobs: int = 2, root=None, structures=None) -> list:
    """Build the pythonfmu FMUs of several specs, ``jobs`` at a time; returns their paths
    (structures: their ``probing.analyse`` results, when known)."""
    structures = structures or [None] * len(specs)
    with ThreadPoolExecutor(max_workers=max(1, int(jobs))) as pool:
        return list(pool.map(lambda a: build_fmu(a[0], out_dir, root, a[1]), zip(specs, structures)))
