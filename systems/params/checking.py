"""The check protocol: a parameter class's value checks, written once, run by Python and by C.

A class follows it by naming its checks as class attributes

    checks      check functions of its parameters, run in order;
    dt_checks   check functions of the step size: argument ``dt``, and ``dither`` (true when dt
                must resolve a dither, false for a system without one)
    comm_checks check functions of an FMU's communication step: argument ``h``; a failing one
                is the FMU's warning (logged once, the step goes on), not a refusal

and by calling ``check_values(self)`` in its ``__post_init__`` once types and shapes are
coerced (``Checked`` does: ``_coerce``, ``check_values``, ``_derive``). A check function is
written in the translatable subset of ``blocks.engine.c_translate`` and reports a bad value
with ``blocks.engine.messages.fail(template, *values)``; ``systems.params.rules`` has the
common ones. Each argument is found by its name:

    a field            its value as checked: a float, a flat float array (phase, vector,
                       matrix: row-major), NaN (NaN entries) for None
    NAME_given         whether the field NAME was given (not None)
    dt, dither         the step and whether it must resolve a dither (the dt checks)
    anything else      an attribute of the set that depends only on its structure (n, the
                       dither multipliers), set by ``_coerce``

Python raises the ValueError of the first failing check. ``fmu_build.cgen.checks`` finds the
same functions through the class (never through a model name) and translates them into the C
FMU's ``ptes_model_check``: the FMU parameters become the arguments, the other fields take the
values of the build, and the messages are the same text.
"""
from __future__ import annotations

import dataclasses
import inspect
import math
from functools import lru_cache

import numpy as np

from systems.params.validate import Rebuildable

ARRAY_KINDS = ("phase", "vector", "matrix")


@lru_cache(maxsize=None)
def arg_names(fn) -> tuple:
    """The argument names of a check function."""
    return tuple(inspect.signature(fn).parameters)


def field_kinds(cls) -> dict:
    """name -> kind of the init fields of a parameter class ('real' for undeclared ones)."""
    return {f.name: f.metadata.get("ptes", {}).get("kind", "real") for f in dataclasses.fields(cls) if f.init}


def field_size(kind: str, n: int) -> int:
    return {"phase": 2, "vector": n, "matrix": n * n}.get(kind, 1)


def field_value(p, name: str, kind: str):
    """A field as the checks see it (float, flat float array, NaN for None)."""
    v = getattr(p, name)
    if kind in ARRAY_KINDS:
        if v is None:
            return np.full(field_size(kind, int(getattr(p, "n", 1))), math.nan)
        return np.ravel(np.asarray(v, dtype=float)).copy()
    if kind == "choice":
        return v
    return math.nan if v is None else float(v)


def snapshot(p) -> dict:
    """The arguments a set's checks can take: its fields as checked and the NAME_given flags."""
    given = getattr(p, "_given", None)
    out = {}
    for name, kind in field_kinds(type(p)).items():
        out[name] = field_value(p, name, kind)
        out[f"{name}_given"] = (given[name] if given is not None else getattr(p, name)) is not None
    return out


def check_args(p, fn, values: dict, **extra) -> list:
    """The arguments of check ``fn`` for the set p (see the module docstring)."""
    args = []
    for name in arg_names(fn):
        if name in extra:
            args.append(extra[name])
        elif name in values:
            args.append(values[name])
        elif hasattr(p, name):
            args.append(getattr(p, name))
        else:
            raise TypeError(f"{type(p).__name__}: the check {fn.__name__} takes {name!r}, which is no field, "
                            f"NAME_given flag or attribute of the set")
    return args


def check_values(p) -> None:
    """Run the class's ``checks`` on p (ValueError of the first failing one); keeps the values
    checked for the dt checks."""
    values = p._checked = snapshot(p)
    for fn in type(p).checks:
        fn(*check_args(p, fn, values))


def comm_warning(p, h) -> str | None:
    """The message of the first of the class's ``comm_checks`` that the communication step h
    fails, or None."""
    values = getattr(p, "_checked", None) or snapshot(p)
    for fn in getattr(type(p), "comm_checks", ()):
        try:
            fn(*check_args(p, fn, values, h=float(h)))
        except ValueError as e:
            return str(e)
    return None


def check_step(p, dt, dither: bool = True) -> float:
    """Run the class's ``dt_checks`` for the step dt; returns dt as a float."""
    dt = float(dt)
    values = getattr(p, "_checked", None) or snapshot(p)
    for fn in type(p).dt_checks:
        fn(*check_args(p, fn, values, dt=dt, dither=bool(dither)))
    return dt


class Checked(Rebuildable):
    """A parameter set that follows the check protocol: ``__post_init__`` keeps the given
    values, coerces types and shapes (``_coerce``, Python only), runs ``checks`` and derives the
    values that follow (``_derive``); ``check_dt`` runs ``dt_checks``."""

    checks: tuple = ()
    dt_checks: tuple = ()
    comm_checks: tuple = ()

    def __post_init__(self):
        self._capture()
        self._coerce()
        check_values(self)
        self._derive()

    def _coerce(self):
        """Types and shapes (a number, two numbers, n numbers): Python-only, before the checks."""

    def _derive(self):
        """The values that follow from the checked ones (T, Gamma0 from H_hat0, ...)."""

    def check_dt(self, dt, dither: bool = True) -> float:
        """dt as a float, or the ValueError of the first failing dt check."""
        return check_step(self, dt, dither)
