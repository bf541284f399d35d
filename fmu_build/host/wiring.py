"""The wiring of a co-simulation from the command line (``ptes cosim``, ``ptes ssp``): FMU
instances, connections, and the parameters on which two FMUs disagree.

    fmus, conns = system(fmus=parse_fmus(["plant=P.fmu", "ctrl=C.fmu"]),
                         connections=parse_connections(["ctrl.theta=plant.lambda_cmd", "plant.P=ctrl.y"]))

``--controller C.fmu --plant P.fmu`` are the instances ``ctrl`` and ``plant``; without
``--connect`` they get the project's loop ctrl.theta -> plant.theta, plant.y -> ctrl.y
(``loop_connections``). The wiring itself (unknown instances and variables, directions, types,
sizes, inputs driven twice or by nothing) is checked by ``CoSimulation`` before anything is
instantiated.
"""
from __future__ import annotations

import math
import re
from dataclasses import fields

from fmu_build.host.master_instance import CoSimError, type_kind

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def parse_fmus(items, option: str = "--fmu") -> dict:
    """["NAME=FILE.fmu", ...] -> {NAME: FILE.fmu}, each NAME once."""
    out = {}
    for item in items or []:
        name, eq, path = item.partition("=")
        name, path = name.strip(), path.strip()
        if not eq or not path or not _NAME.match(name):
            raise CoSimError(f"{option} {item!r} must read NAME=FILE.fmu, NAME a letter, digits and "
                             "underscores (for example --fmu plant=PowerPlant.fmu)")
        if name in out:
            raise CoSimError(f"{option} {name} is given twice")
        out[name] = path
    return out


def parse_connections(items, option: str = "--connect") -> list:
    """["FROM=TO", ...] -> [(FROM, TO), ...], each side INSTANCE.VARIABLE."""
    out = []
    for item in items or []:
        src, eq, dst = (s.strip() for s in item.partition("="))
        if not eq or not all(_qualified(s) for s in (src, dst)):
            raise CoSimError(f"{option} {item!r} must read INSTANCE.OUTPUT=INSTANCE.INPUT (for example "
                             f"{option} ctrl.theta=plant.lambda_cmd)")
        out.append((src, dst))
    return out


def _qualified(ref: str) -> bool:
    inst, dot, var = ref.partition(".")
    return bool(dot and _NAME.match(inst) and var)


def loop_connections(controller) -> list:
    """The project's loop: ctrl.theta (or each ctrl.theta[i]) -> plant.theta, plant.y -> ctrl.y."""
    from fmu_build.host.archive import ArchiveError, read_description

    try:
        md = read_description("--controller", controller)
    except ArchiveError as exc:
        raise CoSimError(str(exc)) from None
    thetas = [v.name for v in md.modelVariables if v.causality == "output"
              and (v.name == "theta" or v.name.startswith("theta["))]
    if not thetas:
        raise CoSimError(f"{controller}: the controller has no output 'theta' or 'theta[i]'; name the "
                         "connections with --connect FROM=TO")
    return [(f"ctrl.{n}", f"plant.{n}") for n in thetas] + [("plant.y", "ctrl.y")]


def system(controller=None, plant=None, fmus=None, connections=None) -> tuple:
    """({instance: FMU file}, [(FROM, TO), ...]) of the command line's FMUs and connections."""
    from fmu_build.host.archive import read_description

    named = {}
    for inst, path, option in (("ctrl", controller, "--controller"), ("plant", plant, "--plant")):
        if path:
            read_description(option, path)               # exit 2 naming the option
            named[inst] = path
    for inst, path in (fmus or {}).items():
        if inst in named:
            raise CoSimError(f"--fmu {inst}={path}: the instance {inst!r} is already the "
                             f"{'--controller' if inst == 'ctrl' else '--plant'}")
        read_description(f"--fmu {inst}", path)
        named[inst] = path
    if not named:
        raise CoSimError("give the FMUs: --controller F.fmu --plant F.fmu, or --fmu NAME=F.fmu (repeatable), "
                         "or --ssp FILE.ssp")
    if connections:
        return named, list(connections)
    if set(named) != {"ctrl", "plant"} or fmus:
        raise CoSimError(f"give --controller F.fmu and --plant F.fmu (they have default connections), or "
                         f"connect the instances {sorted(named)} with --connect FROM=TO (repeatable, e.g. "
                         "--connect ctrl.theta=plant.lambda_cmd)")
    md = read_description("--plant", plant)
    ins = [v.name for v in md.modelVariables if v.causality == "input"]
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    if not (("theta" in ins or any(n.startswith("theta[") for n in ins)) and "y" in outs):
        raise CoSimError(f"--plant {plant}: the default connections need its input theta and output y, but "
                         f"its inputs are {', '.join(ins) or 'none'} and its outputs {', '.join(outs) or 'none'}: "
                         f"name the connections, e.g. --connect ctrl.theta=plant.{ins[0] if ins else 'INPUT'} "
                         f"--connect plant.{outs[0] if outs else 'OUTPUT'}=ctrl.y")
    return named, loop_connections(controller)


def _settings() -> set:
    """The per-FMU settings every project FMU has (dt, input_mode): no two FMUs need to agree on them."""
    from fmu_build.runtime.models import FMUOptions

    return {f.name for f in fields(FMUOptions)}


def _same(a, b) -> bool:
    try:
        x, y = float(a), float(b)
    except (TypeError, ValueError):
        return str(a) == str(b)
    return x == y or (math.isnan(x) and math.isnan(y))


def disagreements(sim) -> list:
    """Parameters of the same name, unit and type kind in two or more FMUs of ``sim`` whose values
    (start values, then the values set) differ, e.g. a controller's D = 5 against a plant's D = 2:
    one line per parameter naming every instance's value (the FMUs' own settings excepted)."""
    skip = _settings()
    seen: dict = {}
    for inst, f in sim.fmus.items():
        for v in f.md.modelVariables:
            if v.causality != "parameter" or v.name in skip:
                continue
            value = sim.parameters.get(f"{inst}.{v.name}", v.start)
            if value is not None:
                key = (v.name, v.unit or "", type_kind(v.type))
                seen.setdefault(key, []).append((inst, value))
    lines = []
    for (name, unit, _), values in seen.items():
        if len(values) > 1 and not all(_same(values[0][1], x) for _, x in values[1:]):
            shown = f" {unit}" if unit and unit != "1" else ""
            listed = ", ".join(f"{inst}.{name} = {_show(x)}{shown}" for inst, x in values)
            lines.append(f"{listed}: the FMUs disagree on {name} "
                         f"(set them equal, e.g. --set {values[0][0]}.{name}=..., unless that is meant)")
    return lines


def _show(x) -> str:
    try:
        return repr(float(x)) if not isinstance(x, bool) else repr(x)
    except (TypeError, ValueError):
        return repr(x)
