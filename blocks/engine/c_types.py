"""Types, tables and the C prelude shared by the translator (c_translate, c_expr)."""
from __future__ import annotations

import ast
import math
from dataclasses import dataclass

import numpy as np


class CTranslationError(Exception):
    """A construct outside the C subset; the message names function and source line."""


D, I64, BOOL = "d", "i", "b"
STR = "s"       # a string: literals, a local or an argument bound to one (const char *)
CHECK = "k"     # what a check returns (a function that calls fail(): 0 passed, 1 failed)
CTYPE = {D: "double", I64: "int64_t", BOOL: "int", STR: "const char *", CHECK: "int", None: "void"}


@dataclass(frozen=True)
class Arr:
    elem: str                 # D or I64
    n: int | None = None      # known length
    cols: str | None = None   # C name of the column count of a 2-D alias
    lanes: bool = False       # one column of a batch (c_batch): entry i is at [i * PTES_NL]
    uniform: tuple | None = None   # per entry: its value where it is the same in every lane, else None

    def like(self, n=None, cols=None):
        """The same kind of pointer (lanes, uniform entries) with another length / column count."""
        return Arr(self.elem, n, cols, self.lanes, self.uniform if n == self.n else None)


@dataclass(frozen=True)
class Func:
    fn: object


@dataclass(frozen=True)
class Extern:
    """A C function of the unit called by name (a generated stage function); ``ret``: its
    return type as the translated code sees it."""
    name: str
    ret: str | None = None


#: an argument that exists only in Python (the numba kernel's tuple of views): no C
#: parameter, and dropped from the calls that pass it on
OPAQUE = "opaque"


_UNSUPPORTED = {
    ast.ListComp: "list comprehension", ast.DictComp: "dict comprehension",
    ast.SetComp: "set comprehension", ast.GeneratorExp: "generator expression",
    ast.Lambda: "lambda", ast.List: "list", ast.Dict: "dict", ast.Set: "set",
    ast.JoinedStr: "f-string (use fail(template, *values) for a message)", ast.Starred: "starred expression",
    ast.Try: "try", ast.With: "with", ast.Raise: "raise (use fail(template, *values))", ast.Yield: "yield", ast.Assert: "assert",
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
    {c for c, _ in _MATH.values()} | {"round", "nearbyint", "floor", "ceil", "fmin", "fmax", "snprintf"}

PRELUDE = r"""#include <math.h>
#include <stdint.h>
/* unused helpers and translated functions are fine (clang warns on unused static inline
   functions, gcc does not) */
#if defined(__clang__)
#pragma clang diagnostic ignored "-Wunused-function"
#endif
/* Python semantics for the operators whose C versions differ */
static inline int64_t ptes_imod(int64_t a, int64_t b) { int64_t r = a % b; return r + b * (int64_t)((r != 0) & ((r < 0) != (b < 0))); }   /* branch-free: a batch's lane loops vectorize */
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
static inline int64_t ptes_isqrt(int64_t a) { int64_t r = (int64_t)sqrt((double)a); while (r > 0 && r * r > a) r--; while ((r + 1) * (r + 1) <= a) r++; return r; }
"""


def _join(a, b):
    if a is None or a == b:
        return b
    if b is None:
        return a
    if isinstance(a, (Arr, Func)) or isinstance(b, (Arr, Func)) or STR in (a, b) or CHECK in (a, b):
        raise TypeError(f"{a} / {b}")
    return D if D in (a, b) else I64


def c_string(s: str) -> str:
    """A C string literal of s."""
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def c_double(x) -> str:
    """A C double literal of x (NAN, INFINITY, (-INFINITY) or the repr)."""
    return _lit(float(x))[0]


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
