"""The packages form layers, and no modules import each other in a cycle.

    blocks < systems.params < systems.plants < systems.algorithms < systems.studies
           < fmu_build.runtime < fmu_build.cgen < fmu_build.python_build < fmu_build.host
           < fmu_build (building) < ptes

A module may import only from its own layer or lower ones (``systems`` and ``fmu_build``
themselves, the packages' ``__init__``, sit with their top-level modules)."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ["blocks", "systems", "fmu_build", "ptes"]
LAYERS = ["blocks", "systems.params", "systems.plants", "systems.algorithms", "systems.studies", "systems",
          "fmu_build.runtime", "fmu_build.cgen", "fmu_build.python_build", "fmu_build.host", "fmu_build", "ptes"]


def _modules() -> dict:
    mods = {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            name = ".".join(f.relative_to(ROOT).with_suffix("").parts)
            mods[name.removesuffix(".__init__")] = f
    return mods


def layer(module: str) -> int:
    """The index in LAYERS of the most specific layer that holds ``module``."""
    best = max((lay for lay in LAYERS if module == lay or module.startswith(lay + ".")), key=len)
    return LAYERS.index(best)


def _imports(name: str, f: Path, mods: dict) -> set:
    out, is_pkg = set(), f.name == "__init__.py"
    for node in ast.walk(ast.parse(f.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out |= {mod} | {f"{mod}.{a.name}" for a in node.names}
    return {m for m in out if m in mods} - {name}


def test_layers_and_no_cycles():
    mods = _modules()
    graph = {m: _imports(m, f, mods) for m, f in mods.items()}
    upward = [f"{m} imports {d}" for m, ds in graph.items() for d in ds if layer(d) > layer(m)]
    assert not upward
    seen, on_path = set(), []

    def visit(m):                      # depth-first search for a cycle
        if m in on_path:
            raise AssertionError("import cycle: " + " -> ".join(on_path[on_path.index(m):] + [m]))
        if m in seen:
            return
        on_path.append(m)
        for d in sorted(graph[m]):
            visit(d)
        on_path.pop()
        seen.add(m)

    for m in sorted(graph):
        visit(m)


def test_every_module_has_a_layer():
    assert {LAYERS[layer(m)] for m in _modules()} <= set(LAYERS)
    assert layer("fmu_build.cgen.model_unit") > layer("fmu_build.runtime.slave")
    assert layer("systems.studies.sweep") > layer("systems.algorithms.wiring") > layer("systems.params.scalar")
