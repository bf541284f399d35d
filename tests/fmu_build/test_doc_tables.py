"""docs/parameters.md is generated from the parameter declarations and matches them."""
from __future__ import annotations

import importlib.util
from pathlib import Path

from fmu_build.runtime import builtin
from systems.params.declare import declared
from systems.params.loops import ScalarKHVLoop
from systems.params.scalar import MapPlant, ScalarKHV

TOOL = Path(__file__).resolve().parents[2] / "tools" / "doc_tables.py"
_spec = importlib.util.spec_from_file_location("doc_tables", TOOL)
doc_tables = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(doc_tables)


def test_parameter_page_is_current():
    page = doc_tables.PAGE.read_text()
    assert doc_tables.splice(page) == page, "docs/parameters.md is stale: python tools/doc_tables.py --write"


def test_fmu_variables_come_from_the_declarations():
    spec = builtin.get_spec("PTESController")
    params = [v for v in spec.parameters if v.key not in ("dt", "input_mode", "master_order")]
    keys = list(dict.fromkeys(v.key for v in params))
    assert keys == [d.name for d in declared(ScalarKHV, "controller")]
    unit = {d.name: d.unit for d in declared(ScalarKHV)}
    assert all(v.unit == unit[v.key] for v in params)
    plant = builtin.get_spec("DelayedQuadraticMap")
    names = [d.name for d in declared(MapPlant, "plant")]
    assert list(dict.fromkeys(v.key for v in plant.parameters))[:len(names)] == names


def test_every_scenario_parameter_is_documented():
    text = doc_tables.render()
    for d in declared(ScalarKHVLoop):                   # the controller's and the map's
        assert f"| `{d.name}` |" in text
