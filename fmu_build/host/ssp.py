"""SSP 1.0 archives of FMUs, connections and parameter values (KHVClosedLoop.ssp, ``ptes ssp``)
and a small reader.

The archive is a plain SSP 1.0 zip: ``SystemStructure.ssd`` at the root and the
FMUs under ``resources/``, FMI 2.0 or FMI 3.0 ones (an FMI 3.0 Float64 connector is an
``ssc:Real``, the SSP 1.0 type of a 64-bit float; SSP 1.0 connectors are scalars, so an FMI 3.0
array variable cannot be one). The SSD's DefaultExperiment gives startTime and
stopTime (SSP 1.0 has no step size attribute); the communication step is in the
Open Simulation Platform annotation ``osp:FixedStepAlgorithm baseStepSize``,
which libcosim reads. Parameter values are each component's ParameterBinding with an inline
ssv:ParameterSet (libcosim applies them). fmpy's ``simulate_ssp`` reads none of these: pass
start_time/stop_time/step_size to it (``read_ssp(...)["experiment"]``) and the values as its
``parameter_set`` (``fmpy_parameter_set``). fmpy
steps the components in a fixed Jacobi order (every component steps with the
inputs of the previous communication point; the connector values start at 0.0,
so the very first step sees y = 0 and theta = 0, which the KHV loop ignores
because its pulse gains are zero for t < T).
"""
from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, ParseError, SubElement, fromstring, tostring

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def write_ssp(path, fmus: dict, connections, parameters: dict | None = None, experiment=(0.0, 100.0, 1e-4),
              name: str | None = None) -> Path:
    """SSP of the FMUs {instance: file} with the connections [("a.out", "b.in"), ...] and the
    parameter values {"a.name": value} (a ParameterBinding of each component, its values inline);
    name: the system's (default the file's stem). The FMUs go in as resources/<file name>, once
    each; two different files of one name are refused."""
    from fmpy import read_model_description
    from xml.etree import ElementTree

    for prefix, uri in NS.items():
        ElementTree.register_namespace(prefix, uri)
    path = Path(path)
    name = name or path.stem
    comps = [(inst, Path(fmu)) for inst, fmu in fmus.items()]
    sources = {}
    for inst, fmu in comps:
        other = sources.setdefault(fmu.name, fmu)
        if other.resolve() != fmu.resolve():
            raise ValueError(f"{inst}: {fmu} and {other} have the same file name; an SSP keeps one "
                             f"resources/{fmu.name}: rename one")
    root = Element(_q("ssd", "SystemStructureDescription"),
                   {"version": "1.0", "name": name, "generationTool": "khv-ptes fmu_build"})
    mds = {inst: read_model_description(str(fmu)) for inst, fmu in comps}
    described = " + ".join(f"{inst} {md.modelName}" for inst, md in mds.items())
    system = SubElement(root, _q("ssd", "System"), {"name": name, "description": f"{described}: " + ", ".join(
        f"{a} -> {b}" for a, b in connections)})
    elements = SubElement(system, _q("ssd", "Elements"))
    values = {}
    for ref, value in (parameters or {}).items():
        inst, _, var = ref.partition(".")
        values.setdefault(inst, {})[var] = value
    for inst, fmu in comps:
        md = mds[inst]
        comp = SubElement(elements, _q("ssd", "Component"),
                          {"name": inst, "type": "application/x-fmu-sharedlibrary",
                           "source": f"resources/{fmu.name}"})
        conns = SubElement(comp, _q("ssd", "Connectors"))
        for v in md.modelVariables:
            if v.causality in ("input", "output") and getattr(v, "dimensions", None):
                raise ValueError(f"{fmu.name}: {v.name} is an FMI 3.0 array; SSP 1.0 connectors are scalars")
            kind = _KIND.get(v.type)
            if v.causality in ("input", "output") and kind:
                c = SubElement(conns, _q("ssd", "Connector"), {"name": v.name, "kind": v.causality})
                unit = {"unit": v.unit} if kind == "Real" and v.unit and v.unit != "1" else {}
                SubElement(c, _q("ssc", kind), unit)
        if values.get(inst):
            _bind(comp, inst, md, values[inst])
    links = SubElement(system, _q("ssd", "Connections"))
    for src, dst in connections:
        (si, _, sv), (di, _, dv) = src.partition("."), dst.partition(".")
        SubElement(links, _q("ssd", "Connection"), {"startElement": si, "startConnector": sv,
                                                    "endElement": di, "endConnector": dv})
    t0, t1, h = experiment
    ex = SubElement(root, _q("ssd", "DefaultExperiment"), {"startTime": repr(float(t0)),
                                                          "stopTime": repr(float(t1))})
    ann = SubElement(SubElement(ex, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                     {"type": "com.opensimulationplatform"})
    SubElement(SubElement(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"),
               {"baseStepSize": repr(float(h))})
    xml = parseString(tostring(root, "utf-8")).toprettyxml(indent="  ", encoding="UTF-8")
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", xml)
        for fmu in sources.values():
            z.write(fmu, f"resources/{fmu.name}")
    return path


_KIND = {"Real": "Real", "Float64": "Real", "Integer": "Integer", "Int32": "Integer", "Int64": "Integer",
         "Boolean": "Boolean", "String": "String"}


def _bind(comp, inst: str, md, values: dict):
    """A component's ParameterBinding: an inline ssv:ParameterSet of its values (libcosim applies it;
    fmpy's simulate_ssp takes its own parameter_set)."""
    types = {v.name: _KIND.get(v.type) for v in md.modelVariables}
    pset = SubElement(SubElement(SubElement(SubElement(comp, _q("ssd", "ParameterBindings")),
                                            _q("ssd", "ParameterBinding")), _q("ssd", "ParameterValues")),
                      _q("ssv", "ParameterSet"), {"version": "1.0", "name": f"{inst} parameters"})
    params = SubElement(pset, _q("ssv", "Parameters"))
    for var, value in values.items():
        kind = types.get(var)
        if kind is None:
            raise ValueError(f"{inst}.{var}: not a Real, Integer, Boolean or String variable of {md.modelName}")
        text = (repr(float(value)) if kind == "Real" else str(int(value)) if kind == "Integer" else
                ("true" if _truth(value) else "false") if kind == "Boolean" else str(value))
        SubElement(SubElement(params, _q("ssv", "Parameter"), {"name": var}), _q("ssv", kind), {"value": text})


def _truth(value) -> bool:
    return value if isinstance(value, bool) else str(value).strip().lower() in ("1", "true", "1.0")


def _values(comp, inst: str) -> dict:
    """{"inst.name": value} of a component's inline parameter sets."""
    out = {}
    for p in comp.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet/"
                          "ssv:Parameters/ssv:Parameter", NS):
        for kind, conv in (("Real", float), ("Integer", int), ("Boolean", _truth), ("String", str)):
            e = p.find(f"ssv:{kind}", NS)
            if e is not None and e.get("value") is not None:
                out[f"{inst}.{p.get('name')}"] = conv(e.get("value"))
    return out


def read_ssp(path, label: str = "SSP") -> dict:
    """fmus {inst: extracted path}, connections, parameters {}, experiment (t0, t1, step), tmp dir.

    The archive is checked and unpacked by fmu_build.host.archive; a component's source must
    name a file inside it. Errors (ArchiveError, a ValueError) start with ``label`` and the path."""
    from fmu_build.host.archive import ArchiveError, extract, inside

    path = Path(path)
    tmp = tempfile.TemporaryDirectory(prefix="ptes_ssp_")
    extract(path, tmp.name, label)
    ssd = Path(tmp.name) / "SystemStructure.ssd"
    if not ssd.is_file():
        raise ArchiveError(f"{label} {path}: has no SystemStructure.ssd")
    try:
        root = fromstring(ssd.read_bytes())
    except ParseError as exc:
        raise ArchiveError(f"{label} {path}: SystemStructure.ssd is not XML ({exc})") from None
    system = root.find("ssd:System", NS)
    if system is None:
        raise ArchiveError(f"{label} {path}: SystemStructure.ssd has no ssd:System")
    fmus, parameters = {}, {}
    for comp in system.findall("ssd:Elements/ssd:Component", NS):
        name, source = comp.get("name"), comp.get("source") or ""
        target = inside(tmp.name, source) if source and not source.startswith("/") else None
        if target is None or not target.is_file():
            raise ArchiveError(f"{label} {path}: component {name!r} has source {source!r}, which "
                               "is not a file inside the archive")
        fmus[name] = str(target)
        try:
            parameters.update(_values(comp, name))
        except ValueError as exc:
            raise ArchiveError(f"{label} {path}: component {name!r}: a parameter value ({exc})") from None
    conns = []
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        if c.get("startElement") is None or c.get("endElement") is None:
            raise ValueError(f"{path}: only component-to-component connections are supported")
        conns.append((f"{c.get('startElement')}.{c.get('startConnector')}",
                      f"{c.get('endElement')}.{c.get('endConnector')}"))
    t0, t1, h = 0.0, None, None
    ex = root.find("ssd:DefaultExperiment", NS)
    if ex is not None:
        t0 = float(ex.get("startTime", 0.0))
        t1 = float(ex.get("stopTime")) if ex.get("stopTime") is not None else None
        fs = ex.find(".//osp:FixedStepAlgorithm", NS)
        if fs is not None and fs.get("baseStepSize"):
            h = float(fs.get("baseStepSize"))
    return {"fmus": fmus, "connections": conns, "parameters": parameters, "experiment": (t0, t1, h), "tmp": tmp}


def fmpy_parameter_set(parameters: dict):
    """fmpy's ParameterSet of {"inst.name": value} (its simulate_ssp ignores the SSD's bindings)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet

    pset = ParameterSet(name="parameters")
    for ref, value in parameters.items():
        p = Parameter(name=ref)
        p.value = value
        pset.parameters.append(p)
    return pset
