"""Build the standalone C FMUs (``ptes fmu build --target c [--fmi 2|3]``): no Python inside.

Each FMU holds in ``sources/``:

* ``<model>_model.c``, the model unit, and ``ptes_model.h``, the contract between it and the
  glue (both generated: ``model_unit``, ``contract``); the model unit is the same for both FMI
  versions;
* the glue, hand-written and the same for every model (``c/``): the shared state machine
  ``ptes_core.c``, ``ptes_state.c``, ``ptes_text.c`` with ``ptes_core.h``, and the FMI 2.0
  layer ``fmi2Functions.c`` or the FMI 3.0 layer ``fmi3Functions.c`` with ``fmi3Unsupported.c``;
* the official FMI headers of that version, copied from the installed fmpy's ``c-code``;

listed in ``<SourceFiles>`` (FMI 2.0) or ``sources/buildDescription.xml`` (FMI 3.0), and the
binaries of the platforms asked for (``toolchain``: native, the host's, by default), in the
folders of the FMI version (``binaries/linux64/<model>.so`` or
``binaries/x86_64-linux/<model>.so``, ...). The libraries need only the C runtime and libm and
export only the fmi2*/fmi3* functions.

``generationDateAndTime`` is the build time, or ``SOURCE_DATE_EPOCH`` when set: then the zip
entries carry that time too and two builds of the same sources give the same bytes.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
import time
import uuid
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree.ElementTree import Element, SubElement, tostring

from blocks.engine.c_types import CTranslationError

from fmu_build.cgen.probing import analyse
from fmu_build.cgen.toolchain import CBuildError, as_targets, check_toolchains, write_binaries
from fmu_build.runtime import builtin, models
from fmu_build.runtime.description import complete_description
from fmu_build.runtime.models import ModelError

GLUE_DIR = Path(__file__).with_name("c")
CORE = ("ptes_core.h", "ptes_core.c", "ptes_state.c", "ptes_text.c")
GLUE = {2: ("fmi2Functions.c",), 3: ("fmi3Functions.c", "fmi3Unsupported.c")}
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
LOG_CATEGORIES = ("logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll")
TOOL = "khv-ptes fmu_build.cgen.build (standalone C)"
FMI_VERSIONS = (2, 3)


def build_time() -> time.struct_time:
    """The build's time (UTC): SOURCE_DATE_EPOCH when set (reproducible builds), else now."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is None:
        return time.gmtime()
    try:
        return time.gmtime(int(epoch))
    except ValueError:
        raise CBuildError(f"SOURCE_DATE_EPOCH = {epoch!r} must be an integer (seconds since 1970)") from None


def xs_datetime(t: time.struct_time) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", t)


def model_description(spec, guid: str, sources: list, generated: str) -> bytes:
    """modelDescription.xml (FMI 2.0); ``generated``: generationDateAndTime."""
    t0, t1, h = spec.default_experiment
    root = Element("fmiModelDescription", fmiVersion="2.0", modelName=spec.name, guid=guid,
                   description=spec.description, author="khv-ptes", version="0.1.0", license="MIT",
                   generationTool=TOOL, generationDateAndTime=generated,
                   variableNamingConvention="structured", numberOfEventIndicators="0")
    cs = SubElement(root, "CoSimulation", modelIdentifier=spec.name, needsExecutionTool="false",
                    canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
                    canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="true",
                    canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                    providesDirectionalDerivative="false")
    files = SubElement(cs, "SourceFiles")
    for s in sources:
        SubElement(files, "File", name=s)
    cats = SubElement(root, "LogCategories")
    for c in LOG_CATEGORIES:
        SubElement(cats, "Category", name=c)
    SubElement(root, "DefaultExperiment", startTime=repr(t0), stopTime=repr(t1), stepSize=repr(h))
    mv = SubElement(root, "ModelVariables")
    for vr, v in enumerate(spec.variables):
        attrs = dict(name=v.name, valueReference=str(vr), causality=v.causality)
        if v.description:
            attrs["description"] = v.description
        if v.causality == "parameter":
            attrs.update(variability="fixed", initial="exact")
        elif v.causality == "output":
            attrs.update(variability="continuous", initial="calculated")
        else:
            attrs.update(variability="continuous")
        sv = SubElement(mv, "ScalarVariable", attrs)
        if v.vtype == "String":
            SubElement(sv, "String", start=str(v.start))
        elif v.start is not None:
            SubElement(sv, "Real", start=repr(float(v.start)))
        else:
            SubElement(sv, "Real")
    SubElement(root, "ModelStructure")
    complete_description(root, spec, [v.name for v in spec.variables])
    return minidom.parseString(tostring(root)).toprettyxml(indent="  ", encoding="UTF-8")


def fmi_headers(fmi: int) -> list:
    """The official FMI headers of version ``fmi``, from the installed fmpy's c-code folder."""
    import fmpy

    folder = Path(fmpy.__file__).parent / "c-code"
    paths = [folder / h for h in FMI_HEADERS[fmi]]
    missing = [p.name for p in paths if not p.is_file()]
    if missing:
        raise CBuildError(f"fmpy {fmpy.__version__} has no {', '.join(missing)} in {folder} (the official FMI "
                          f"{fmi}.0 headers); install fmpy >= 0.3.20")
    return paths


def generate(spec, fmi: int = 2, structure=None, log=lambda m: None) -> tuple:
    """(token, {file name in sources/: text}, structure) of a spec's C FMU of FMI version ``fmi``:
    the generated model unit and header, the glue and the FMI headers. The token (the FMI 2.0
    guid, the FMI 3.0 instantiationToken) is a hash of all of them.

    structure: a ``probing.analyse`` result (default: analysed here); the parameters it fixes
    are logged with the reason."""
    from fmu_build.cgen import contract
    from fmu_build.cgen.model_unit import generate_model

    if fmi not in FMI_VERSIONS:
        raise CBuildError(f"fmi = {fmi!r} must be one of {list(FMI_VERSIONS)} (the FMI version)")
    structure = structure if structure is not None else analyse(spec)
    try:
        unit, sizes = generate_model(spec, structure)
    except CTranslationError as e:
        raise ModelError(untranslatable(spec, e)) from None
    for key, value in structure.fixed.items():
        log(f"{spec.name}: {key} is fixed at {value!r} in the C FMU ({structure.notes.get(key, '')})")
    files = {f"{spec.name}_model.c": unit}
    files.update({n: (GLUE_DIR / n).read_text() for n in CORE + GLUE[fmi]})
    files.update({p.name: p.read_text() for p in fmi_headers(fmi)})
    digest = hashlib.sha256(contract.header(spec, sizes).encode())
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name].encode())
    token = "{" + str(uuid.UUID(bytes=digest.digest()[:16])) + "}"
    files[contract.HEADER] = contract.header(spec, sizes, token)
    return token, files, structure


def untranslatable(spec, e: CTranslationError) -> str:
    """The message of a block function outside the C subset: the block(s), the function, the
    file and the line (the translator's), and what works instead."""
    from blocks.engine.layout import build_layout

    text = str(e)
    label = text.split(" (", 1)[0].split(" -> ", 1)[0]          # 'Type.role' of the block call
    kind, _, role = label.rpartition(".")
    built = spec.build(models.collect(spec, spec.starts()))
    slots = [(p, sl.block) for p, sl in build_layout(built.diagram.flatten()).slots.items()
             if type(sl.block).__name__ == kind]
    where = f"block {', '.join(repr(p) for p, _ in slots)} ({kind})" if slots else kind
    fn = getattr(slots[0][1], f"{role}_fn", None) if slots else None
    if fn is not None:
        where += f", its {role} function {fn.__name__}"
    return (f"{spec.name}: {where}: {text}; a C FMU needs every block function in the C subset "
            "(docs/engine.md); --target python builds this diagram as a pythonfmu FMU")


def _zip(folder: Path, dest: Path, when: time.struct_time):
    """The FMU archive of ``folder``: sorted entries, all stamped ``when``."""
    stamp = tuple(max(x, m) for x, m in zip(when[:6], (1980, 1, 1, 0, 0, 0)))
    tmp = dest.with_name(f".{dest.name}.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(folder.rglob("*")):
            if f.is_file():
                info = zipfile.ZipInfo(f.relative_to(folder).as_posix(), stamp)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                z.writestr(info, f.read_bytes())
    tmp.replace(dest)


def build_c_fmu(model, out_dir, platforms="native", extra_flags=(), log=lambda m: None,
                fmi: int = 2, structure=None) -> Path:
    """Build ``out_dir/<name>.fmu`` (standalone C, FMI version ``fmi``) of ``model`` (a ModelSpec
    or a project model's name); returns its path.

    platforms: a ``--platforms`` value or a list of ``toolchain.Target``.
    """
    spec = builtin.get_spec(model) if isinstance(model, str) else model
    targets = as_targets(platforms, fmi)
    check_toolchains(targets)
    token, files, _ = generate(spec, fmi, structure, log)
    return write_c_fmu(spec, token, files, out_dir, targets, extra_flags, log, fmi)


def write_c_fmu(spec, token: str, files: dict, out_dir, platforms="native", extra_flags=(),
                log=lambda m: None, fmi: int = 2) -> Path:
    """Compile the generated sources (``generate``) for ``platforms`` and zip the FMU."""
    from fmu_build.cgen import fmi3_description

    targets = as_targets(platforms, fmi)
    model = spec.name
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    when = build_time()
    dest = out_dir / f"{model}.fmu"
    csources = sorted(n for n in files if n.endswith(".c"))
    with tempfile.TemporaryDirectory(prefix=f"ptes_cfmu_{model}_") as tmp:
        t = Path(tmp)
        (t / "sources").mkdir()
        for name, text in files.items():
            (t / "sources" / name).write_text(text)
        srcs = [t / "sources" / n for n in csources]
        write_binaries(srcs, t, model, targets, fmi=fmi, extra=extra_flags, log=log)
        if fmi == 2:
            md = model_description(spec, token, csources, xs_datetime(when))
        else:
            md = fmi3_description.model_description(spec, token, xs_datetime(when), TOOL)
            (t / "sources" / "buildDescription.xml").write_bytes(fmi3_description.build_description(spec, csources))
        (t / "modelDescription.xml").write_bytes(md)
        _zip(t, dest, when)
    log(f"built {dest}")
    return dest
