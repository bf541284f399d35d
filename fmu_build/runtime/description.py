"""What the model description needs beyond pythonfmu 0.7.0's: units, output dependencies,
InitialUnknowns (without them ``fmpy validate`` fails), start values that round-trip."""
from __future__ import annotations

import math
from xml.etree.ElementTree import Element, SubElement

UNITS = {"s": {"s": 1}, "rad/s": {"rad": 1, "s": -1}, "rad": {"rad": 1}, "1/s": {"s": -1}, "1": {}}


def _double(x: float) -> str:
    """xs:double text that reads back to the same float64 (pythonfmu writes 16 digits)."""
    return {math.inf: "INF", -math.inf: "-INF"}.get(x, "NaN" if math.isnan(x) else repr(x))


def complete_description(root, spec, names: list):
    """Add to pythonfmu's modelDescription ``root`` for the model ``spec`` (variables ``names``
    in value-reference order): UnitDefinitions and units, ModelStructure with output
    dependencies and InitialUnknowns."""
    used = set()
    for elem, v in zip(root.find("ModelVariables"), spec.variables):
        real = elem.find("Real")
        if real is not None and real.get("start") is not None:
            real.set("start", _double(float(real.get("start")) if v.start is None else float(v.start)))
        if v.unit is not None and v.vtype == "Real":
            elem.find("Real").set("unit", v.unit)
            used.add(v.unit)
    if used:
        units = Element("UnitDefinitions")
        for name in sorted(used):
            u = SubElement(units, "Unit", name=name)
            if UNITS[name]:
                SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = SubElement(structure, "Outputs")
    deps = " ".join(str(names.index(v.name) + 1) for v in spec.inputs) if spec.feedthrough else ""
    for v in spec.outputs:
        # spec.feedthrough: some configuration the FMU accepts passes an input straight to an
        # output (e.g. a map plant with D = 0); declared for every output and input (conservative)
        SubElement(outputs, "Unknown", index=str(names.index(v.name) + 1), dependencies=deps)
    initial = SubElement(structure, "InitialUnknowns")
    for v in spec.outputs:
        SubElement(initial, "Unknown", index=str(names.index(v.name) + 1))
    return root
