"""Translate block and engine functions from their Python source into C99 (the C backend).

The Python functions stay the single source of truth: ``Unit.function(fn,
argtypes)`` reads ``fn``'s source (inspect + ast) and emits a ``static inline``
C function specialised to the argument types, as numba specialises on them:

    D / I64 / BOOL           double / int64_t / int scalars
    Arr("d" | "i", n)        double* / int64_t* of known length n (or None)
    Func(f)                  a Python function passed in (``extra_funcs``), inlined by name

Supported subset: assignments (also tuple = tuple and ``a = arr.reshape((r, c))``
for 2-D indexing ``a[i, j]``), augmented assignment, ``for .. in range(..)``
(hidden counter, the range is evaluated once), while, if/elif/else, break,
continue, return, arithmetic with Python semantics (``/`` true division, ``//``
and ``%`` floored, ``**`` as numba: integer exponents by squaring), comparisons
(also chained), and/or/not, ``a if c else b``, indexing with integer
expressions (negative constants wrap), ``arr.shape[0]`` / ``len(arr)`` /
``arr.size`` (the known length), abs/min/max/int/float/round/bool, math.* and
np.* scalar functions and constants, module-level numeric constants, and calls
of module-level functions and of functions passed in. Locals are int64 when
every assignment is integer (range indices and integer arithmetic on them),
bool when every one is a bool, double otherwise. Anything else raises
``CTranslationError`` naming the block, the function and the source line.
"""
from __future__ import annotations

import ast
import builtins
import inspect
import math
import os
import textwrap
import types
from dataclasses import dataclass

import numpy as np


class CTranslationError(Exception):
    """A construct outside the C subset; the message names function and source line."""


D, I64, BOOL = "d", "i", "b"
CTYPE = {D: "double", I64: "int64_t", BOOL: "int", None: "void"}


@dataclass(frozen=True)
class Arr:
    elem: str                 # D or I64
    n: int | None = None      # known length
    cols: str | None = None   # C name of the column count of a 2-D alias


@dataclass(frozen=True)
class Func:
    fn: object


_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_UNSUPPORTED = {
    ast.ListComp: "list comprehension", ast.DictComp: "dict comprehension",
    ast.SetComp: "set comprehension", ast.GeneratorExp: "generator expression",
    ast.Lambda: "lambda", ast.List: "list", ast.Dict: "dict", ast.Set: "set",
    ast.JoinedStr: "f-string", ast.Starred: "starred expression", ast.Try: "try",
    ast.With: "with", ast.Raise: "raise", ast.Yield: "yield", ast.Assert: "assert",
    ast.FunctionDef: "nested function", ast.ClassDef: "class", ast.Global: "global",
    ast.Nonlocal: "nonlocal", ast.Delete: "del", ast.Import: "import", ast.ImportFrom: "import",
}
# Python math / numpy name -> (C function, result type or None for double, argument count)
_MATH = {n: (n, None) for n in (
    "sqrt", "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
    "asinh", "acosh", "atanh", "exp", "expm1", "log1p", "log10", "log2", "fabs", "hypot",
    "copysign", "fmod", "pow", "erf", "erfc", "lgamma", "cbrt", "trunc")}
_MATH.update({"gamma": ("tgamma", None), "log": ("log", None), "isnan": ("isnan", BOOL),
              "isinf": ("isinf", BOOL), "isfinite": ("isfinite", BOOL), "arcsin": ("asin", None),
              "arccos": ("acos", None), "arctan": ("atan", None), "arctan2": ("atan2", None),
              "abs": ("fabs", None), "absolute": ("fabs", None), "power": ("pow", None),
              "sign": ("ptes_sign", None), "floor": ("floor", None), "ceil": ("ceil", None)})
_CONST = {"pi": math.pi, "e": math.e, "tau": math.tau, "inf": math.inf, "nan": math.nan}
_RESERVED = set("""auto break case char const continue default do double else enum extern float for
goto if inline int long register restrict return short signed sizeof static struct switch typedef
union unsigned void volatile while I NAN INFINITY NULL errno y0 y1 yn j0 j1 jn""".split()) | \
    {c for c, _ in _MATH.values()} | {"round", "nearbyint", "floor", "ceil", "fmin", "fmax"}

PRELUDE = r"""#include <math.h>
#include <stdint.h>
/* Python semantics for the operators whose C versions differ */
static inline int64_t ptes_imod(int64_t a, int64_t b) { int64_t r = a % b; return (r != 0 && ((r < 0) != (b < 0))) ? r + b : r; }
static inline int64_t ptes_ifloordiv(int64_t a, int64_t b) { int64_t q = a / b; return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q; }
static inline double ptes_fmod(double a, double b) { double m = fmod(a, b); if (m != 0.0) { if ((b < 0) != (m < 0)) m += b; } else { m = copysign(0.0, b); } return m; }
static inline double ptes_ffloordiv(double a, double b) {
    double m = fmod(a, b), d = (a - m) / b, f;
    if (m != 0.0) { if ((b < 0) != (m < 0)) d -= 1.0; }
    if (d != 0.0) { f = floor(d); if (d - f > 0.5) f += 1.0; } else { f = copysign(0.0, a / b); }
    return f;
}
static inline double ptes_powi(double a, int64_t b) {   /* numba's int_power */
    double r = 1.0; int64_t e = b < 0 ? -b : b;
    if (e > 0x10000) return pow(a, (double)b);
    while (e != 0) { if (e & 1) r *= a; e >>= 1; a *= a; }
    return b < 0 ? 1.0 / r : r;
}
static inline int64_t ptes_ipow(int64_t a, int64_t e) { int64_t r = 1; while (e > 0) { if (e & 1) r *= a; e >>= 1; a *= a; } return r; }
static inline double ptes_fmin(double a, double b) { return b < a ? b : a; }
static inline double ptes_fmax(double a, double b) { return b > a ? b : a; }
static inline int64_t ptes_imin(int64_t a, int64_t b) { return b < a ? b : a; }
static inline int64_t ptes_imax(int64_t a, int64_t b) { return b > a ? b : a; }
static inline int64_t ptes_iabs(int64_t a) { return a < 0 ? -a : a; }
static inline double ptes_sign(double a) { return a > 0 ? 1.0 : (a < 0 ? -1.0 : a); }
"""


def _join(a, b):
    if a is None or a == b:
        return b
    if b is None:
        return a
    if isinstance(a, (Arr, Func)) or isinstance(b, (Arr, Func)):
        raise TypeError(f"{a} / {b}")
    return D if D in (a, b) else I64


def _lit(v):
    if isinstance(v, (bool, np.bool_)):
        return ("1" if v else "0"), BOOL
    if isinstance(v, (int, np.integer)):
        v = int(v)
        return (str(v) if abs(v) < 2 ** 31 else f"INT64_C({v})"), I64
    v = float(v)
    if math.isnan(v):
        return "NAN", D
    if math.isinf(v):
        return ("INFINITY" if v > 0 else "(-INFINITY)"), D
    return repr(v), D


class Unit:
    """The translated functions of one C translation unit, callees before callers."""

    def __init__(self):
        self.done: dict = {}      # (fn, argtypes) -> (C name, return type)
        self.code: list = []
        self._busy: set = set()

    def function(self, fn, argtypes, label: str | None = None):
        """(C name, return type) of fn specialised to argtypes; translated on first use."""
        key = (fn, tuple(argtypes))
        if key not in self.done:
            if key in self._busy:
                raise CTranslationError(f"{label or fn.__name__}: recursion is not supported")
            self._busy.add(key)
            name = f"ptes_{fn.__name__.strip('<>')}_{len(self.done)}"
            tr = _Fn(self, fn, tuple(argtypes), label or fn.__qualname__, name)
            self.done[key] = (name, tr.ret)
            self.code.append(tr.code)
            self._busy.discard(key)
        return self.done[key]

    def source(self) -> str:
        return PRELUDE + "\n" + "\n".join(self.code)


def _parse(fn, label):
    try:
        src = textwrap.dedent(inspect.getsource(fn))
        first = inspect.getsourcelines(fn)[1]
        path = inspect.getsourcefile(fn) or "?"
    except (OSError, TypeError):
        raise CTranslationError(f"{label}: the source of {fn!r} is not available") from None
    rel = os.path.relpath(path, _ROOT) if path.startswith(_ROOT) else path
    if fn.__name__ == "<lambda>":
        lam = _find_lambda(src, fn.__code__)
        if lam is None:
            raise CTranslationError(f"{label} ({rel}:{first}): cannot find the lambda in its source line")
        node = ast.FunctionDef(name="lambda", args=lam.args, body=[ast.Return(lam.body, lineno=1)],
                               decorator_list=[], lineno=1)
    else:
        try:
            node = next(n for n in ast.parse(src).body if isinstance(n, ast.FunctionDef))
        except (SyntaxError, StopIteration):
            raise CTranslationError(f"{label} ({rel}:{first}): cannot parse the source") from None
    return node, rel, first - 1


def _find_lambda(src, code):
    """The longest parseable 'lambda ...' in src whose arguments are those of code."""
    want = list(code.co_varnames[:code.co_argcount])
    start = src.find("lambda")
    while start >= 0:
        for end in range(len(src), start + 6, -1):
            try:
                expr = ast.parse(src[start:end].replace("\n", " "), mode="eval").body
            except SyntaxError:
                continue
            if isinstance(expr, ast.Lambda):
                if [a.arg for a in expr.args.args] == want:
                    return expr
                break
        start = src.find("lambda", start + 6)
    return None


class _Fn:
    """One function: type inference over its locals, then C emission."""

    def __init__(self, unit, fn, argtypes, label, cname):
        self.unit, self.fn, self.label = unit, fn, label
        self.node, self.file, self.line0 = _parse(fn, label)
        args = self.node.args
        if args.vararg or args.kwarg or args.kwonlyargs or args.defaults:
            self.fail(self.node, "only plain positional arguments are supported")
        names = [a.arg for a in args.args]
        if len(names) != len(argtypes):
            self.fail(self.node, f"called with {len(argtypes)} arguments, takes {len(names)}")
        self.env = dict(fn.__globals__)
        if fn.__closure__:
            self.env.update(zip(fn.__code__.co_freevars, (c.cell_contents for c in fn.__closure__)))
        self.params = dict(zip(names, argtypes))
        self.types = dict(self.params)
        self.tmp = 0
        self.decl: dict = {}      # extra C locals (counters, temporaries) -> C type
        self.written = set()
        self._infer()
        self.ret = self._ret_type()
        body = self.block(self.node.body, 1)
        self.code = self._assemble(cname, body)

    # --- errors and names -----------------------------------------------------
    def fail(self, node, msg):
        line = self.line0 + getattr(node, "lineno", 1)
        raise CTranslationError(f"{self.label} ({self.file}:{line}): {msg}")

    @staticmethod
    def cid(name):
        return name + "_" if name in _RESERVED or name.startswith("ptes_") else name

    def new_tmp(self, ctype, prefix="ptes_t"):
        self.tmp += 1
        name = f"{prefix}{self.tmp}"
        self.decl[name] = ctype
        return name

    # --- type inference ----------------------------------------------------------
    def _infer(self):
        for _ in range(20):
            before = dict(self.types)
            for node in ast.walk(self.node):
                if isinstance(node, ast.Assign):
                    for tgt in node.targets:
                        self._bind(tgt, node.value)
                elif isinstance(node, ast.AnnAssign) and node.value is not None:
                    self._bind(node.target, node.value)
                elif isinstance(node, ast.AugAssign) and isinstance(node.target, ast.Name):
                    self._bind(node.target, ast.BinOp(node.target, node.op, node.value, lineno=node.lineno))
                elif isinstance(node, ast.For) and isinstance(node.target, ast.Name):
                    self._set(node.target, node.target.id, I64)
            if self.types == before:
                return
        self.fail(self.node, "local types do not settle")

    def _bind(self, tgt, value):
        if isinstance(tgt, ast.Name) and isinstance(value, ast.Call) and \
                isinstance(value.func, ast.Attribute) and value.func.attr == "reshape":
            t = self.etype(value.func.value)
            if not isinstance(t, Arr):
                self.fail(value, "only arrays can be reshaped")
            self.decl[f"ptes_{tgt.id}_cols"] = "int64_t"
            self._set(tgt, tgt.id, Arr(t.elem, t.n, f"ptes_{tgt.id}_cols"))
        elif isinstance(tgt, ast.Name):
            t = self.etype(value, soft=True)
            if t is not None:
                self._set(tgt, tgt.id, t)
        elif isinstance(tgt, ast.Tuple) and isinstance(value, ast.Tuple) and len(tgt.elts) == len(value.elts):
            for a, b in zip(tgt.elts, value.elts):
                self._bind(a, b)
        elif isinstance(tgt, ast.Tuple):
            self.fail(tgt, "tuple assignment needs a tuple of the same length on the right")

    def _set(self, node, name, t):
        if name in self.params:
            if self.params[name] != t and not (isinstance(t, str) and isinstance(self.params[name], str)):
                self.fail(node, f"argument {name!r} is reassigned with another type")
            if isinstance(t, str):
                self.params[name] = self.types[name] = _join(self.params[name], t)
            return
        try:
            self.types[name] = _join(self.types.get(name), t)
        except TypeError:
            self.fail(node, f"local {name!r} is used both as an array and as a number")

    def _ret_type(self):
        rets = [n for n in ast.walk(self.node) if isinstance(n, ast.Return)]
        vals = [r for r in rets if r.value is not None]
        if vals and len(vals) != len(rets):
            self.fail(rets[0], "mixes 'return' and 'return value'")
        t = None
        for r in vals:
            rt = self.etype(r.value)
            if not isinstance(rt, str):
                self.fail(r, "only numbers can be returned")
            t = _join(t, rt)
        return t

    def etype(self, node, soft=False):
        try:
            return self.expr(node)[1]
        except _Unknown:
            if soft:
                return None
            self.fail(node, "cannot infer a type")

    # --- expressions: (C code, type) -------------------------------------------------
    def expr(self, node):
        m = getattr(self, "e_" + type(node).__name__, None)
        if m is None:
            self.fail(node, f"{_UNSUPPORTED.get(type(node), type(node).__name__)} is not supported")
        return m(node)

    def e_Constant(self, node):
        if isinstance(node.value, (bool, int, float)):
            return _lit(node.value)
        self.fail(node, f"constant {node.value!r} is not supported")

    def e_Name(self, node):
        name = node.id
        if name in self.types:
            return self.cid(name), self.types[name]
        if name in _local_names(self.node):
            raise _Unknown(name)
        if name in ("True", "False"):
            return _lit(name == "True")
        val = self.env.get(name, getattr(builtins, name, None))
        if isinstance(val, (bool, int, float, np.integer, np.floating, np.bool_)):
            return _lit(val)
        if val is None:
            self.fail(node, f"unknown name {name!r}")
        return val, "py"          # a module or function, resolved by Attribute / Call

    def e_Attribute(self, node):
        if node.attr in ("size",):
            code, t = self.expr(node.value)
            return self._length(node, t), I64
        base = self.expr(node.value)
        if base[1] == "py" and isinstance(base[0], types.ModuleType):
            val = getattr(base[0], node.attr, None)
            if base[0] in (math, np) and node.attr in _CONST:
                return _lit(_CONST[node.attr])
            if isinstance(val, (int, float)) and not isinstance(val, bool):
                return _lit(val)
            if val is not None:
                return val, "py"
        self.fail(node, f"attribute .{node.attr} is not supported")

    def _length(self, node, t):
        if not isinstance(t, Arr) or t.n is None:
            self.fail(node, "the length of this array is not known at generation time")
        return str(t.n)

    def e_Subscript(self, node):
        v, idx = node.value, node.slice
        if isinstance(v, ast.Attribute) and v.attr == "shape":
            code, t = self.expr(v.value)
            if isinstance(idx, ast.Constant) and idx.value == 0:
                return self._length(v, t), I64
            self.fail(node, "only .shape[0] of a flat view is supported")
        code, t = self.expr(v)
        if not isinstance(t, Arr):
            self.fail(node, "only arrays can be indexed")
        if isinstance(idx, ast.Slice):
            return self._slice(node)
        if isinstance(idx, ast.Tuple):
            if t.cols is None or len(idx.elts) != 2:
                self.fail(node, "a[i, j] needs a = arr.reshape((rows, cols))")
            i, j = (self.int_expr(e) for e in idx.elts)
            return f"{code}[({i}) * {t.cols} + ({j})]", t.elem
        if isinstance(idx, ast.UnaryOp) and isinstance(idx.op, ast.USub) and isinstance(idx.operand, ast.Constant):
            return f"{code}[{self._length(node, t)} - {idx.operand.value}]", t.elem
        return f"{code}[{self.int_expr(idx)}]", t.elem

    def int_expr(self, node):
        code, t = self.expr(node)
        if t not in (I64, BOOL):
            self.fail(node, "an index must be an integer expression")
        return code

    def num(self, node):
        code, t = self.expr(node)
        if t not in (D, I64, BOOL):
            self.fail(node, "a number is expected here")
        return code, t

    def e_BinOp(self, node):
        (a, ta), (b, tb) = self.num(node.left), self.num(node.right)
        op = type(node.op)
        both_int = ta != D and tb != D
        if op in (ast.Add, ast.Sub, ast.Mult):
            s = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*"}[op]
            return f"({a} {s} {b})", (I64 if both_int else D)
        if op is ast.Div:
            return f"((double)({a}) / (double)({b}))", D
        if op is ast.FloorDiv:
            return (f"ptes_ifloordiv({a}, {b})", I64) if both_int else (f"ptes_ffloordiv({a}, {b})", D)
        if op is ast.Mod:
            return (f"ptes_imod({a}, {b})", I64) if both_int else (f"ptes_fmod({a}, {b})", D)
        if op is ast.Pow:
            if tb != D:
                nonneg = isinstance(node.right, ast.Constant) and node.right.value >= 0
                if ta != D and nonneg:
                    return f"ptes_ipow({a}, {b})", I64
                return f"ptes_powi({a}, {b})", D
            return f"pow({a}, {b})", D
        ops = {ast.BitAnd: "&", ast.BitOr: "|", ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>"}
        if op in ops and both_int:
            return f"({a} {ops[op]} {b})", I64
        self.fail(node, f"operator {op.__name__} is not supported here")

    def e_UnaryOp(self, node):
        if isinstance(node.op, ast.Not):
            return f"(!{self.cond(node.operand)})", BOOL
        a, t = self.num(node.operand)
        if isinstance(node.op, ast.USub):
            return f"(-{a})", (I64 if t == BOOL else t)
        if isinstance(node.op, ast.UAdd):
            return a, t
        if t != D:
            return f"(~{a})", I64
        self.fail(node, "~ of a float is not supported")

    def cond(self, node):
        """C truth value of a Python condition."""
        if isinstance(node, ast.BoolOp):
            s = " && " if isinstance(node.op, ast.And) else " || "
            return "(" + s.join(self.cond(v) for v in node.values) + ")"
        code, t = self.num(node)
        return code if t == BOOL else f"(({code}) != 0)"

    def e_BoolOp(self, node):
        for v in node.values:
            if self.num(v)[1] != BOOL:
                self.fail(node, "and/or on numbers is supported only in conditions")
        return self.cond(node), BOOL

    def e_Compare(self, node):
        ops = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
        parts, left = [], node.left
        for op, right in zip(node.ops, node.comparators):
            if type(op) not in ops:
                self.fail(node, f"comparison {type(op).__name__} is not supported")
            if len(node.ops) > 1 and right is not node.comparators[-1] and any(
                    isinstance(n, ast.Call) for n in ast.walk(right)):
                self.fail(node, "a chained comparison may not call functions in the middle")
            parts.append(f"({self.num(left)[0]} {ops[type(op)]} {self.num(right)[0]})")
            left = right
        return ("(" + " && ".join(parts) + ")" if len(parts) > 1 else parts[0]), BOOL

    def e_IfExp(self, node):
        (a, ta), (b, tb) = self.num(node.body), self.num(node.orelse)
        return f"({self.cond(node.test)} ? {a} : {b})", _join(ta, tb)

    def e_Call(self, node):
        if node.keywords:
            self.fail(node, "keyword arguments are not supported")
        fn, kind = self.expr(node.func)
        if isinstance(kind, Func):
            fn, kind = kind.fn, "py"
        if kind != "py":
            self.fail(node, "only functions can be called")
        args = node.args
        if isinstance(node.func, ast.Attribute) and getattr(np, node.func.attr, None) is fn \
                or isinstance(node.func, ast.Attribute) and getattr(math, node.func.attr, None) is fn:
            return self._math(node, node.func.attr, fn, args)
        if fn in (abs, min, max, int, float, round, bool, len):
            return self._builtin(node, fn, args)
        if fn is range:
            self.fail(node, "range() is supported only as a for loop's iterable")
        if not isinstance(fn, types.FunctionType):
            self.fail(node, f"calling {getattr(fn, '__name__', fn)!r} is not supported")
        argt, codes = [], []
        for a in args:
            c, t = self.expr(a)
            if t == "py":
                if not isinstance(c, types.FunctionType):
                    self.fail(a, "only functions can be passed")
                t = Func(c)
            if isinstance(t, Arr):
                self._mark_written(a)
                t = Arr(t.elem, t.n)
            argt.append(t)
            if not isinstance(t, Func):
                codes.append(c)
        cname, ret = self.unit.function(fn, argt, f"{self.label} -> {fn.__name__}")
        return f"{cname}({', '.join(codes)})", ret

    def _slice(self, node):
        code, t = self.expr(node.value)
        sl = node.slice
        if not isinstance(t, Arr) or sl.step is not None:
            self.fail(node, "only arr[a:b] slices of arrays are supported")
        lo = self.int_expr(sl.lower) if sl.lower is not None else "0"
        n = None
        if sl.upper is not None:
            try:
                n = int(eval(f"({self.int_expr(sl.upper)}) - ({lo})", {}))
            except Exception:
                n = None
        return f"({code} + ({lo}))", Arr(t.elem, n)

    def _mark_written(self, node):
        base = node.value if isinstance(node, ast.Subscript) else node
        if isinstance(base, ast.Name):
            self.written.add(base.id)

    def _math(self, node, attr, fn, args):
        if attr not in _MATH:
            self.fail(node, f"{'math' if getattr(math, attr, None) is fn else 'numpy'}.{attr} is not supported")
        vals = [self.num(a) for a in args]
        if attr in ("floor", "ceil") and fn in (math.floor, math.ceil):      # math.floor -> int
            return f"((int64_t){attr}({vals[0][0]}))", I64
        if attr == "log" and len(vals) == 2:
            return f"(log({vals[0][0]}) / log({vals[1][0]}))", D
        if attr in ("abs", "absolute", "fabs") and vals[0][1] != D and fn is not math.fabs:
            return f"ptes_iabs({vals[0][0]})", I64
        cfn, rt = _MATH[attr]
        code = f"{cfn}({', '.join(f'(double)({c})' if t != D else c for c, t in vals)})"
        return (f"({code} != 0)", BOOL) if rt == BOOL else (code, D)

    def _builtin(self, node, fn, args):
        if fn is len:
            return self._length(node, self.expr(args[0])[1]), I64
        vals = [self.num(a) for a in args]
        if fn is abs:
            return (f"fabs({vals[0][0]})", D) if vals[0][1] == D else (f"ptes_iabs({vals[0][0]})", I64)
        if fn in (min, max):
            if len(vals) < 2:
                self.fail(node, f"{fn.__name__}() of an iterable is not supported")
            code, t = vals[0]
            for c, tc in vals[1:]:
                t = _join(t, tc) if t != BOOL else _join(I64, tc)
                code = f"ptes_{'f' if t == D else 'i'}{fn.__name__}({code}, {c})"
            return code, t
        if fn is int:
            return f"((int64_t)({vals[0][0]}))", I64
        if fn is float:
            return f"((double)({vals[0][0]}))", D
        if fn is bool:
            return f"(({vals[0][0]}) != 0)", BOOL
        if len(vals) != 1:
            self.fail(node, "round() with ndigits is not supported")
        return f"((int64_t)nearbyint({vals[0][0]}))", I64      # round half to even, as Python

    # --- statements ----------------------------------------------------------------------
    def block(self, stmts, depth):
        out = []
        for s in stmts:
            out += self.stmt(s, depth)
        return out

    def stmt(self, node, d):
        ind = "    " * d
        if isinstance(node, ast.Expr):
            if isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
                return []      # docstring
            if isinstance(node.value, ast.Call):
                return [f"{ind}{self.expr(node.value)[0]};"]
            self.fail(node, "an expression statement must be a call")
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            out = []
            for tgt in targets:
                out += self.assign(tgt, node.value, ind)
            return out
        if isinstance(node, ast.AugAssign):
            value = ast.BinOp(node.target, node.op, node.value, lineno=node.lineno)
            return self.assign(node.target, value, ind, aug=True)
        if isinstance(node, ast.If):
            out = [f"{ind}if ({self.cond(node.test)}) {{"] + self.block(node.body, d + 1)
            if node.orelse:
                out += [f"{ind}}} else {{"] + self.block(node.orelse, d + 1)
            return out + [f"{ind}}}"]
        if isinstance(node, ast.While):
            if node.orelse:
                self.fail(node, "while ... else is not supported")
            return [f"{ind}while ({self.cond(node.test)}) {{"] + self.block(node.body, d + 1) + [f"{ind}}}"]
        if isinstance(node, ast.For):
            return self.for_range(node, d)
        if isinstance(node, ast.Return):
            if node.value is None:
                return [f"{ind}return;"]
            return [f"{ind}return {self.num(node.value)[0]};"]
        simple = {ast.Break: "break;", ast.Continue: "continue;", ast.Pass: ";"}
        if type(node) in simple:
            return [f"{ind}{simple[type(node)]}"]
        self.fail(node, f"{_UNSUPPORTED.get(type(node), type(node).__name__)} is not supported")

    def assign(self, tgt, value, ind, aug=False):
        if isinstance(tgt, ast.Tuple):
            if not isinstance(value, ast.Tuple) or len(value.elts) != len(tgt.elts):
                self.fail(tgt, "tuple assignment needs a tuple of the same length on the right")
            tmps, out = [], []
            for v in value.elts:        # all right-hand sides first, as Python does
                c, t = self.num(v)
                tmps.append(self.new_tmp(CTYPE[t]))
                out.append(f"{ind}{tmps[-1]} = {c};")
            for tt, tm in zip(tgt.elts, tmps):
                if isinstance(tt, ast.Name):
                    out.append(f"{ind}{self.cid(tt.id)} = {tm};")
                elif isinstance(tt, ast.Subscript):
                    self._mark_written(tt)
                    out.append(f"{ind}{self.expr(tt)[0]} = {tm};")
                else:
                    self.fail(tt, "unsupported assignment target")
            return out
        if isinstance(tgt, ast.Name):
            if isinstance(value, ast.Call) and isinstance(value.func, ast.Attribute) \
                    and value.func.attr == "reshape":
                return self.reshape(tgt, value, ind)
            code, t = self.expr(value)
            if isinstance(t, Arr):
                self._mark_written(value)
                return [f"{ind}{self.cid(tgt.id)} = {code};"]
            if t not in (D, I64, BOOL):
                self.fail(value, "only numbers and arrays can be assigned")
            return [f"{ind}{self.cid(tgt.id)} = {code};"]
        if isinstance(tgt, ast.Subscript):
            lhs, elem = self.expr(tgt)
            self._mark_written(tgt)
            code, t = self.num(value)
            if elem == I64 and t == D:
                code = f"(int64_t)({code})"
            return [f"{ind}{lhs} = {code};"]
        self.fail(tgt, "unsupported assignment target")

    def reshape(self, tgt, value, ind):
        base, t = self.expr(value.func.value)
        shape = value.args[0] if len(value.args) == 1 else None
        if not isinstance(t, Arr) or not isinstance(shape, ast.Tuple) or len(shape.elts) != 2:
            self.fail(value, "only arr.reshape((rows, cols)) of a flat array is supported")
        self._mark_written(value.func.value)
        cols = self.types[tgt.id].cols
        return [f"{ind}{self.cid(tgt.id)} = {base};", f"{ind}{cols} = {self.int_expr(shape.elts[1])};"]

    def for_range(self, node, d):
        ind = "    " * d
        it = node.iter
        if node.orelse or not isinstance(node.target, ast.Name) or not (
                isinstance(it, ast.Call) and isinstance(it.func, ast.Name) and it.func.id == "range"
                and self.env.get("range", range) is range and 1 <= len(it.args) <= 3):
            self.fail(node, "only 'for name in range(...)' loops are supported")
        a = [self.int_expr(x) for x in it.args]
        start, stop, step = (["0"] + a + ["1"])[:3] if len(a) == 1 else (a + ["1"])[:3]
        k, e = self.new_tmp("int64_t", "ptes_k"), self.new_tmp("int64_t", "ptes_e")
        sconst = it.args[2] if len(it.args) == 3 else ast.Constant(1)
        if isinstance(sconst, ast.UnaryOp) and isinstance(sconst.op, ast.USub) and isinstance(sconst.operand, ast.Constant):
            test = f"{k} > {e}"
        elif isinstance(sconst, ast.Constant):
            if sconst.value == 0:
                self.fail(node, "range() step must not be zero")
            test = f"{k} < {e}" if sconst.value > 0 else f"{k} > {e}"
        else:
            s = self.new_tmp("int64_t", "ptes_s")
            return ([f"{ind}{s} = {step};", f"{ind}for ({k} = {start}, {e} = {stop}; ({s} > 0) ? ({k} < {e}) : "
                     f"({k} > {e}); {k} += {s}) {{", f"{ind}    {self.cid(node.target.id)} = {k};"]
                    + self.block(node.body, d + 1) + [f"{ind}}}"])
        return ([f"{ind}for ({k} = {start}, {e} = {stop}; {test}; {k} += {step}) {{",
                 f"{ind}    {self.cid(node.target.id)} = {k};"] + self.block(node.body, d + 1) + [f"{ind}}}"])

    # --- the C function ------------------------------------------------------------------
    def _assemble(self, cname, body):
        params = []
        for name, t in self.params.items():
            if isinstance(t, Func):
                continue
            if isinstance(t, Arr):
                const = "const " if name not in self.written else ""
                params.append(f"{const}{CTYPE[t.elem]} *{self.cid(name)}")
            else:
                params.append(f"{CTYPE[t]} {self.cid(name)}")
        head = f"/* {self.label}: {self.file}:{self.line0 + self.node.lineno} */\n" \
               f"static inline {CTYPE[self.ret]} {cname}({', '.join(params) or 'void'})\n{{"
        lines = []
        for name, t in self.types.items():
            if name in self.params:
                continue
            if isinstance(t, Arr):
                lines.append(f"    {CTYPE[t.elem]} *{self.cid(name)} = 0;")
            else:
                lines.append(f"    {CTYPE[t]} {self.cid(name)} = 0;")
        lines += [f"    {ct} {n} = 0;" for n, ct in self.decl.items()]
        used = [self.cid(n) for n, t in self.params.items() if not isinstance(t, Func)]
        used += [self.cid(n) for n in self.types if n not in self.params] + list(self.decl)
        if used:
            lines.append("    " + " ".join(f"(void){n};" for n in dict.fromkeys(used)))
        tail = [] if self.ret is None or (self.node.body and isinstance(self.node.body[-1], ast.Return)) \
            else ["    return 0;"]
        return "\n".join([head] + lines + body + tail + ["}", ""])


class _Unknown(Exception):
    pass


def _local_names(fdef):
    names = getattr(fdef, "_ptes_locals", None)
    if names is None:
        names = {n.id for n in ast.walk(fdef) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
        fdef._ptes_locals = names
    return names
