"""Parameter declarations: each parameter is declared once, on its dataclass field.

    T_star: float = param(40.0, unit="s", doc="prescribed convergence time T*",
                          bounds="> (2 - delta_zeta + c) D", fmu="controller")

The declaration carries the unit, the description, the bounds (as text; the
class's ``__post_init__`` enforces them and names the parameter in its error),
the kind of value, the FMUs that expose it and whether it is *structural* (a value other
than the default adds or removes blocks: the C FMUs, whose diagram is fixed when they are
built, take only the built value). ``declared(cls)`` reads them
back; the FMU variable tables (fmu_build.runtime.models), ``ptes scenarios``, the
``--set`` help and the tables in docs/parameters.md are all made from it.

Kinds: ``real`` (a number), ``phase`` (a point (s1, s2) on the unit circle, FMI
names NAME_1, NAME_2), ``vector`` (n numbers, FMI names NAME[i]), ``matrix``
(n x n, FMI names NAME[i,j], row-major), ``choice`` (a string out of
``choices``). ``optional`` says that None is accepted (the value is then
derived, as ``default_doc`` explains).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

KINDS = ("real", "phase", "vector", "matrix", "choice")
ROLES = ("controller", "plant", "fmu")


def param(default=None, *, unit: str = "1", doc: str, bounds: str = "", kind: str = "real",
          fmu=(), choices: tuple = (), optional: bool = False, default_doc: str | None = None,
          structural: bool = False, appended: bool = False):
    """A dataclass field declaring one parameter (see the module docstring). appended: its FMU
    variable comes after every variable of the FMUs built before it was added (ports and
    ControllerOptions included), so that their value references stay."""
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r} must be one of {KINDS}")
    roles = (fmu,) if isinstance(fmu, str) else tuple(fmu)
    for r in roles:
        if r not in ROLES:
            raise ValueError(f"fmu role {r!r} must be one of {ROLES}")
    meta = {"unit": unit, "doc": doc, "bounds": bounds, "kind": kind, "fmu": roles,
            "choices": tuple(choices), "optional": optional, "default_doc": default_doc,
            "structural": bool(structural), "appended": bool(appended)}
    if isinstance(default, (list, dict, set)):
        return field(default_factory=lambda: type(default)(default), metadata={"ptes": meta})
    return field(default=default, metadata={"ptes": meta})


@dataclass(frozen=True)
class Declared:
    """One declared parameter, as read back from its field."""
    name: str
    default: object
    unit: str
    doc: str
    bounds: str
    kind: str
    fmu: tuple
    choices: tuple
    optional: bool
    default_doc: str | None
    structural: bool = False
    appended: bool = False

    def default_text(self) -> str:
        """The default as the docs and ``ptes scenarios`` show it."""
        if self.default_doc is not None:
            return self.default_doc
        d = self.default
        if isinstance(d, tuple) and d and isinstance(d[0], tuple):
            return "; ".join(",".join(f"{v:g}" for v in row) for row in d)
        if isinstance(d, tuple):
            return ",".join(f"{v:g}" for v in d)
        if isinstance(d, str):
            return d
        return "derived" if d is None else f"{d:g}"


def declared(cls, role: str | None = None) -> list[Declared]:
    """The declared parameters of a dataclass (those with an FMU ``role`` when given)."""
    out = []
    for f in dataclasses.fields(cls):
        meta = f.metadata.get("ptes")
        if meta is None or not f.init:
            continue
        if role is not None and role not in meta["fmu"]:
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        out.append(Declared(f.name, default, **meta))
    return out


def choice_message(name: str, shown: str, choices: tuple) -> str:
    """The refusal of a choice: ``shown`` is the value as written (its repr)."""
    return f"{name} = {shown} must be one of {list(choices)}"


def choice(name: str, value, choices: tuple) -> str:
    """A string parameter out of ``choices`` (ValueError naming it otherwise)."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(choice_message(name, repr(value), choices))
    return value
