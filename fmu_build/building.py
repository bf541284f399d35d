"""Building FMUs of either kind, of the project's models and of a user's own diagrams.

    from fmu_build import export
    export("my_plant.py:plant", "MyPlant", params="my_plant.py:PlantParams", target="c",
           settings={"tau": 2.0}, out="dist/fmu")      # -> Path("dist/fmu/MyPlant.fmu")

``ptes fmu build`` calls ``build_all`` (the project's models: ``--model``, ``--dim``) and
``export`` (``--diagram FILE.py:FUNC --name NAME [--params FILE.py:CLASS]``). Both targets
take the same specs (``fmu_build.runtime.models.spec_of``): ``python`` a pythonfmu FMU
(``fmu_build.python_build``), ``c`` a standalone C FMU (``fmu_build.cgen.build``). Every
check (the model, the ``--set`` values, the C subset) runs before anything is written.
Afterwards: the SSP archive of every SSP system all of whose components were built, and with
``with_ref`` the Cross-Check references from the engine (``fmu_build.host.crosscheck``).
"""
from __future__ import annotations

from pathlib import Path

from fmu_build.cgen.build import generate, write_c_fmu
from fmu_build.cgen.toolchain import as_targets, check_toolchains
from fmu_build.cgen.probing import analyse
from fmu_build.python_build import build_many, build_record
from fmu_build.runtime import builtin
from fmu_build.runtime.models import ModelError, spec_of
from fmu_build.runtime.own import own_model

TARGETS = ("python", "c")


def _check_target(target):
    if target not in TARGETS:
        raise ModelError(f"--target {target!r} must be one of {list(TARGETS)}")


def own_spec(diagram, name: str, params=None, settings: dict | None = None, values=None, description=None):
    """The spec of a user's diagram (see ``fmu_build.runtime.own``) with ``settings`` (``--set``)."""
    if builtin.is_builtin(name):
        raise ModelError(f"--name {name!r} is the name of one of the project's models; choose another")
    return spec_of(own_model(name, diagram, params, description, values), settings)


def build(specs: list, target: str = "python", out="dist/fmu", with_ref: bool = False, jobs: int = 2,
          ssp: bool = True, platforms="native", fmi: int = 2, log=print, ref_input=None) -> list:
    """Build the FMUs of ``specs``: every spec is analysed (and, for C, generated, with the
    compilers of ``platforms`` found) before any file is written; then the FMUs, the SSP archives
    and, with ``with_ref``, the references (inputs from the CSV ``ref_input``, else around the
    operating point). ``platforms`` and ``fmi`` (2 or 3) are the C target's."""
    _check_target(target)
    out = Path(out)
    if target == "c":
        targets = as_targets(platforms, fmi)
        check_toolchains(targets)                  # a missing compiler: before any work
    structures = [analyse(s) for s in specs]
    if target == "c":
        units = [generate(s, fmi, st) for s, st in zip(specs, structures)]   # outside the C subset: fails here
        paths = [write_c_fmu(s, token, files, out, targets, fmi=fmi) for s, (token, files, _) in zip(specs, units)]
    else:
        for spec, st in zip(specs, structures):
            build_record(spec, st)
        paths = build_many(specs, out, jobs, structures=structures)
    for spec, st in zip(specs, structures):
        for key, value in (st.fixed.items() if target == "c" else ()):
            log(f"{spec.name}: {key} is fixed at {value!r} in this C FMU ({st.notes.get(key, '')})")
    for p in paths:
        log(f"built {p}")
    fmus = dict(zip((s.name for s in specs), paths))
    if ssp:
        paths += _ssps(specs, fmus, out, log)
    if with_ref:
        refs = _references(specs, fmus, paths, ref_input)
        for f in refs:
            log(f"wrote {f}")
    return paths


def _references(specs, fmus: dict, paths: list, ref_input=None) -> list:
    """The Cross-Check references of every FMU built; a failed reference run removes every file
    of the build and says that it was the reference run (a divergence stays exit 3)."""
    from blocks.engine.divergence import DivergenceError
    from fmu_build.host.crosscheck import write_reference

    written = []
    for spec in specs:
        try:
            written += write_reference(fmus[spec.name], spec, ref_input=ref_input)
        except Exception as e:
            for f in [*paths, *written, *(Path(f"{fmus[spec.name].with_suffix('')}{x}") for x in
                                          ("_in.csv", "_ref.csv", "_ref.opt"))]:
                Path(f).unlink(missing_ok=True)
            inputs = f"the inputs of --ref-input {ref_input}" if ref_input else "inputs around its operating point"
            what = (f"--with-ref: the reference run of {spec.name} (the engine's run of its diagram, "
                    f"{inputs}, docs/fmu.md section 8)")
            if isinstance(e, DivergenceError):
                e.args = (f"{what}: {e}; nothing written",)
                raise
            if isinstance(e, (ValueError, OSError)):
                raise ModelError(f"{what}: {e}; nothing written") from None
            raise ModelError(f"{what} raised {type(e).__name__}: {e}; nothing written") from None
    return written


def _ssps(specs, fmus: dict, out: Path, log) -> list:
    """The SSP archive of each system whose controller and plant were both built."""
    from fmu_build.host.ssp import write_ssp
    from fmu_build.host.wiring import loop_connections

    systems: dict = {}
    for s in specs:
        if s.model.ssp:
            systems.setdefault(s.model.ssp, {})[s.role] = s.name
    paths = []
    for system, roles in systems.items():
        if {"controller", "plant"} <= set(roles):
            ctrl, plant = fmus[roles["controller"]], fmus[roles["plant"]]
            p = write_ssp(out / f"{system}.ssp", {"ctrl": ctrl, "plant": plant}, loop_connections(ctrl), name=system)
            log(f"built {p}")
            paths.append(p)
    return paths


def build_all(out, target: str = "python", dim: int = 2, names=None, settings: dict | None = None,
              with_ref: bool = False, jobs: int = 2, ssp: bool = True, platforms="native", fmi: int = 2,
              log=print) -> list:
    """The project's models (default: the five of ``builtin.model_names(dim)``) built with
    ``settings`` (each must be a parameter of every model built), and their SSP archive."""
    names = list(names) if names else builtin.model_names(dim)
    specs = []
    for n in names:
        try:
            model = builtin.model(n)
        except KeyError as e:
            raise ModelError(f"--model {n}: {e.args[0]}") from None
        specs.append(spec_of(model, settings))
    return build(specs, target, out, with_ref, jobs, ssp, platforms, fmi, log)


def export(diagram, name: str, params=None, target: str = "python", settings: dict | None = None,
           out="dist/fmu", with_ref: bool = False, values=None, description: str | None = None,
           platforms="native", fmi: int = 2, log=print) -> Path:
    """Build the FMU ``out/<name>.fmu`` of a user's diagram; returns its path.

    diagram: ``"FILE.py:FUNC"`` or the function (FUNC() returns a blocks.Diagram, FUNC(params)
    when ``params`` is given); params: ``"FILE.py:CLASS"`` or the class, a dataclass declared with
    ``systems.params.declare.param``; target: "python" (pythonfmu) or "c" (standalone C);
    settings: build-time values of any declared parameter (the start values of the tunable ones);
    values: a ``fmu_build.runtime.models.Values`` (derived values in the translatable subset, for
    a C FMU whose diagram takes numbers computed from the parameters); with_ref: also write
    the Cross-Check reference files from the engine's run.
    """
    _check_target(target)
    spec = own_spec(diagram, name, params, settings, values, description)
    return build([spec], target, out, with_ref, ssp=False, platforms=platforms, fmi=fmi, log=log)[0]
