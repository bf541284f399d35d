"""The parameter checks of a C FMU, translated from the checks its parameter class names.

``check_function`` emits ``int ptes_model_check(double *P, double *V, char *msg, size_t n)``
(called by the glue at fmi*ExitInitializationMode): 0, or 1 with the message
of the first refusal in ``msg``. ``comm_function`` emits ``ptes_model_comm_check(P, V, h, msg, n)``
from the class's ``comm_checks`` (the communication step h; the glue's warning). Nothing here states a check: they are the check functions of
``systems.params.checking``, found through the spec's parameter set (``spec.params``, never the
model's name), translated by ``blocks.engine.c_translate``, so the C messages are the Python
ones. In order:

1. the class's ``checks``: the FMU parameters are their arguments (P), the other fields and
   the structure attributes take the values of the built parameter set (constants);
2. ``FMUOptions``' checks (dt; the String parameters such as input_mode are checked against
   their choices by the glue's state machine, before these);
3. the class's ``dt_checks`` with the FMU's dt (dither = 1);
4. for a class without ``checks`` (an own model's, which validates in Python code that cannot be
   translated), the declared ``bounds`` of its Real parameters where they compare the parameter
   with numbers ("> 0", ">= 0", "0 < a < 1"): the C FMU refuses a value out of them;
5. a parameter the build fixed (``probing.analyse``: its value decides the diagram's blocks, or
   it is declared ``structural=True``) at another value than the built one is refused, and one
   that must stay > 0 at another value (``fixed.refusals``; in the C FMUs only: the pythonfmu
   FMUs rebuild their diagram).
"""
from __future__ import annotations

import re

import numpy as np

from blocks.engine.c_translate import D as DBL
from blocks.engine.c_translate import I64, Arr
from blocks.engine.c_types import c_double as _lit
from systems.params.checking import arg_names, field_kinds, snapshot
from systems.params.declare import declared

from fmu_build.cgen.fixed import refusals
from fmu_build.runtime import models


def _classes(spec) -> tuple:
    """The parameter classes of a spec: its set's (none for a diagram without one) and FMUOptions."""
    return ((type(spec.params),) if spec.params is not None else ()) + (models.FMUOptions,)


def pinned_keys(spec) -> set:
    """The FMU parameters that are structural: a C FMU takes them at their built value only."""
    return {d.name for cls in _classes(spec) for d in declared(cls) if d.structural}


class _Calls:
    """Translated calls of check functions with their arguments resolved for one spec."""

    def __init__(self, spec, reals, unit, prefix="ptes_check_const"):
        self.unit, self.consts, self.lines, self.prefix = unit, [], [], prefix
        self.idx: dict = {}
        for i, v in enumerate(reals):
            self.idx.setdefault(v.key, []).append(i)

    def const_array(self, values) -> tuple:
        name = f"{self.prefix}{len(self.consts)}"
        vals = np.ravel(np.asarray(values, dtype=float))
        self.consts.append(f"static double {name}[{vals.size}] = {{{', '.join(_lit(x) for x in vals)}}};")
        return Arr(DBL, vals.size), name

    def value(self, v) -> tuple:
        """(type, C) of a constant argument."""
        if isinstance(v, (bool, np.bool_)):
            return DBL, "1.0" if v else "0.0"
        if isinstance(v, (int, np.integer)):
            return I64, str(int(v))
        if np.ndim(v) == 0:
            return DBL, _lit(float(v))
        return self.const_array(v)

    def argument(self, p, name, values, kinds, extra) -> tuple:
        if name in extra:
            return extra[name]
        if name.endswith("_given") and name[:-len("_given")] in kinds:
            base = name[:-len("_given")]
            return DBL, "1.0" if base in self.idx else self.value(values[name])[1]
        if name in kinds and name in self.idx:
            ix = self.idx[name]
            if kinds[name] in ("phase", "vector", "matrix"):
                return Arr(DBL, len(ix)), f"P + {ix[0]}"
            return DBL, f"P[{ix[0]}]"
        if name in values:
            return self.value(values[name])
        return self.value(getattr(p, name))

    def call(self, p, fn, extra=None) -> None:
        """``if (check(args, msg, n)) return 1;`` for the check fn of the set p."""
        values, kinds = getattr(p, "_checked", None) or snapshot(p), field_kinds(type(p))
        types, codes = [], []
        for name in arg_names(fn):
            t, c = self.argument(p, name, values, kinds, extra or {})
            types.append(t)
            codes.append(c)
        cname, _ = self.unit.function(fn, types, f"{type(p).__name__}: {fn.__name__}")
        self.lines.append(f"    if ({cname}({', '.join(codes + ['msg', 'n'])})) return 1;")


def check_function(spec, reals, lay, unit, structure=None) -> str:
    """C: ``int ptes_model_check(P, V, msg, n)`` (see the module docstring); ``structure``: the
    build's ``probing.Structure`` (None: the declared structural parameters at their start)."""
    calls = _Calls(spec, reals, unit)
    params, options = spec.params, models.FMUOptions()
    for fn in getattr(type(params), "checks", ()) if params is not None else ():
        calls.call(params, fn)
    dt = {"dt": (DBL, f"P[{calls.idx['dt'][0]}]"), "dither": (DBL, "1.0")}
    for fn in type(options).checks:
        calls.call(options, fn, dt)
    for fn in getattr(type(params), "dt_checks", ()) if params is not None else ():
        calls.call(params, fn, dt)
    if params is not None and not getattr(type(params), "checks", ()):
        calls.lines += declared_bounds(type(params), calls.idx)
    if structure is not None:
        calls.lines += refusals(reals, structure.fixed, structure.positive, structure.notes)
    else:
        calls.lines += refusals(reals, {k: getattr(spec.params, k) for k in pinned_keys(spec)})
    head = ["int ptes_model_check(double *P, double *V, char *msg, size_t n)", "{",
            "    (void)P; (void)V;"]
    return "\n".join(calls.consts + head + calls.lines + ["    msg[0] = 0;", "    return 0;", "}", ""])


_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_FLIP = {"<": ">", "<=": ">="}


def bound_tests(name: str, bounds: str) -> list:
    """[(C operator, number)] that the declared bounds text states for ``name``: "> 0", ">= 0",
    "< 1", "0 < name < 1", "0 <= name"; [] for text that names other parameters."""
    n, op = re.escape(name), r"(<=|<|>=|>)"
    text = (bounds or "").strip()
    m = re.fullmatch(rf"{op}\s*({_NUM})", text)
    if m:
        return [(m.group(1), float(m.group(2)))]
    m = re.fullmatch(rf"({_NUM})\s*(<=|<)\s*{n}(?:\s*(<=|<)\s*({_NUM}))?", text)
    if not m:
        return []
    tests = [(_FLIP[m.group(2)], float(m.group(1)))]
    return tests + ([(m.group(3), float(m.group(4)))] if m.group(3) else [])


def declared_bounds(cls, idx: dict) -> list:
    """C lines refusing a Real parameter out of its declared bounds (see the module docstring):
    "invalid parameter: D = 0.0 must be > 0 (its declared bounds)"."""
    lines = []
    for d in declared(cls):
        if d.kind != "real" or d.name not in idx or not d.bounds:
            continue
        tests = bound_tests(d.name, d.bounds)
        if not tests:
            continue
        x = f"P[{idx[d.name][0]}]"
        cond = " && ".join(f"{x} {op} {_lit(v)}" for op, v in tests)
        text = d.bounds.strip().replace('"', '\\"')
        lines.append(f"    if (!({cond})) {{ char r[40]; snprintf(msg, n, \"{d.name} = %s must be {text} (its declared "
                     f"bounds)\", ptes_repr({x}, r)); return 1; }}")
    return lines


def comm_function(spec, reals, unit) -> str:
    """C: ``int ptes_model_comm_check(P, V, h, msg, n)``: 0, or 1 with the message of the first of the
    class's ``comm_checks`` that the communication step h fails (the glue warns with it)."""
    calls = _Calls(spec, reals, unit, "ptes_comm_const")
    params = spec.params
    for fn in getattr(type(params), "comm_checks", ()) if params is not None else ():
        calls.call(params, fn, {"h": (DBL, "h")})
    head = ["int ptes_model_comm_check(double *P, double *V, double h, char *msg, size_t n)", "{",
            "    (void)P; (void)V; (void)h; (void)n;"]
    return "\n".join(calls.consts + head + calls.lines + ["    msg[0] = 0;", "    return 0;", "}", ""])
