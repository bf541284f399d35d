"""Refuse to run any code in an FMU but the code it was built with.

The bundled packages live under a name unique to the FMU and its code
(``ptes_<model>_<hash>``, see ``fmu_build.python_build``); ``check_bundle`` verifies at
instantiation that the files still have the hashes recorded at build time and
that nothing imported under that name in this process differs from them. A check that
passed is redone in the same process only when what it read changed (``_passed``).
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path
from stat import S_ISREG


class BundleError(RuntimeError):
    """The code that would run is not the code this FMU was built with."""


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


#: files of this bundle verified so far in this process: real path -> sha256. A module
#: stays in sys.modules after the folder it was loaded from is deleted (masters remove
#: their extracted FMUs), so its content is vouched for by the check made at load time.
_verified: dict = {}


def _vouch(path, digest) -> bool:
    """Is the file at ``path`` (as loaded) this digest, now or when it was checked?"""
    key = os.path.realpath(path)
    if os.path.isfile(key):
        data = Path(key).read_bytes()
        ok = hashlib.sha256(data).hexdigest() == digest
        if ok:
            _verified[key] = digest
            _keep_source(str(path), data)
        return ok
    return _verified.get(key) == digest


def _keep_source(path: str, data: bytes) -> None:
    """Put a verified bundled file into linecache for good (mtime None: never invalidated).

    The engine names compiled kernels by the source of the block functions
    (inspect.getsource). A master deletes an FMU's extracted folder when it is
    done with it while the bundled modules stay imported; without the cached
    source the next instance of the same FMU in this process would get no
    source, hence an uncacheable kernel, hence a fresh compile.
    """
    import linecache

    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return
    lines = text.splitlines(keepends=True)
    for key in {path, os.path.normpath(path), os.path.realpath(path)}:
        linecache.cache[key] = (len(data), None, lines, key)


#: checks passed in this process: (resources, package, manifest text) -> the modules then (_modules)
_passed: dict = {}


def _stat_key(path):
    """A file's identity and change times (ctime moves on every write, even when the mtime is
    put back); None when it is no file (a master deleted the extracted FMU)."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns) if S_ISREG(st.st_mode) else None


def _modules(package: str, script: dict | None) -> tuple:
    """Every module imported under the bundle's name (and the entry script): name, file, its stat."""
    out = []
    for name, mod in list(sys.modules.items()):
        if name == package or name.startswith(package + ".") or (script and name == script["module"]):
            f = getattr(mod, "__file__", None)
            out.append((name, f, f and _stat_key(f)))
    return tuple(out)


def _unchanged(resources: str, package: str, manifest: dict) -> bool:
    """Every bundled file and the entry script still have their recorded hashes (read, no more)."""
    items = [(os.path.join(resources, package, *rel.split("/")), digest)
             for rel, digest in manifest["files"].items()]
    script = manifest.get("script")
    if script:
        items.append((os.path.join(resources, script["file"]), script["sha256"]))
    try:
        return all(_sha256(f) == digest for f, digest in items)
    except OSError:
        return False


def check_bundle(resources: str, package: str) -> dict:
    """Refuse to run anything but this FMU's own bundled code; return the manifest.

    The bundled packages live under a name unique to the FMU and its code
    (``ptes_<model>_<hash>``), so a host's own ``blocks``/``systems`` never
    shadow them. Two further checks: every bundled file still has the hash
    recorded at build time, and every module already imported under the
    bundle's name (say from another copy of the same FMU) has that content too.
    """
    root = Path(resources) / package
    try:
        text = (root / "MANIFEST.json").read_text()
        manifest = json.loads(text)
    except (OSError, ValueError) as e:
        raise BundleError(f"cannot read the bundle manifest {root / 'MANIFEST.json'}: {e}") from None
    # a check that passed in this process is made in full again only when a module was imported
    # (or replaced) under the bundle's name since, or a bundled file's content changed
    key, script = (str(resources), package, text), manifest.get("script")
    if key in _passed and _passed[key] == _modules(package, script) and _unchanged(resources, package, manifest):
        _follow(resources, package)
        return manifest
    files = manifest["files"]
    for rel, digest in files.items():
        f = os.path.join(resources, package, *rel.split("/"))
        if not os.path.isfile(f):
            raise BundleError(f"bundled file {package}/{rel} is missing from {root}")
        if not _vouch(f, digest):
            raise BundleError(f"bundled file {package}/{rel} differs from the one this FMU was built "
                              f"with (sha256 {_sha256(f)[:12]} != {digest[:12]}); rebuild the FMU")
    if script:
        mod = sys.modules.get(script["module"])
        paths = [os.path.join(resources, script["file"])]
        if mod is not None and getattr(mod, "__file__", None):
            paths.append(Path(mod.__file__))
        for path in paths:
            if not _vouch(path, script["sha256"]):
                raise BundleError(f"FMU entry script {path} differs from the one this FMU was "
                                  "built with; rebuild the FMU")
    here = os.path.realpath(root)
    for name, mod in list(sys.modules.items()):
        if name != package and not name.startswith(package + "."):
            continue
        f = getattr(mod, "__file__", None)
        if f is None:
            continue
        path = os.path.realpath(f)
        if path.startswith(here + os.sep):
            continue
        parts = name.split(".")[1:]
        rel = "/".join(parts + (["__init__.py"] if os.path.basename(path) == "__init__.py" else []))
        rel = rel or "__init__.py"
        if not rel.endswith(".py"):
            rel += ".py"
        if rel not in files or not _vouch(path, files[rel]):
            raise BundleError(f"module {name} is already imported in this process from {path}, "
                              f"which is not this FMU's bundled {package}/{rel}; refusing to run "
                              "other code (use a fresh process or rebuild the FMU)")
    _passed[key] = _modules(package, script)
    _follow(resources, package)
    return manifest


def _follow(resources: str, package: str) -> None:
    """The bundle's packages imported from a folder that is gone (a master deleted the
    extraction of an earlier instance, as fmpy does) import their remaining modules from this
    instance's folder: the same files, as the check has just shown."""
    for name, mod in list(sys.modules.items()):
        if name != package and not name.startswith(package + "."):
            continue
        paths = getattr(mod, "__path__", None)
        here = os.path.join(resources, *name.split("."))
        if paths is not None and not any(os.path.isdir(p) for p in paths) and os.path.isdir(here):
            mod.__path__ = [here]


_cache_set = False


def use_bundle_cache(manifest: dict):
    """Compiled kernels go to a cache folder keyed by the hash of the bundled blocks/ code.

    The engine names a kernel by its generated source and its block functions,
    not by the helpers those call; a folder per blocks/ version means machine
    code compiled from other code (the host's, another build's) is never
    loaded, while FMUs built from the same blocks/ share their kernels.
    """
    global _cache_set
    if _cache_set:
        return
    from blocks.engine import compiler

    base = compiler.cache_dir
    folder = f"fmu-blocks-{manifest['blocks_hash'][:16]}"
    compiler.cache_dir = lambda: base() / folder
    _cache_set = True
