"""Expressions of the C translator: (C code, type) of a Python expression node (see c_translate)."""
from __future__ import annotations

import ast
import builtins
import math
import types

import numpy as np

from .c_types import (_CONST, _MATH, _UNSUPPORTED, BOOL, CHECK, D, I64, OPAQUE, STR, Arr, Extern, Func,
                      _join, _lit, c_string)
from .messages import fail


class ExprMixin:
    """Expression methods of ``c_translate._Fn`` (needs fail, types, params, env, unit, label)."""

    def expr(self, node):
        m = getattr(self, "e_" + type(node).__name__, None)
        if m is None:
            self.fail(node, f"{_UNSUPPORTED.get(type(node), type(node).__name__)} is not supported")
        return m(node)

    def e_Constant(self, node):
        if isinstance(node.value, (bool, int, float)):
            return _lit(node.value)
        if isinstance(node.value, str):
            return c_string(node.value), STR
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
        if isinstance(val, str):
            return c_string(val), STR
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
        if t == "py" and _numbers(code):
            return self._const_array(code, idx)
        if not isinstance(t, Arr):
            self.fail(node, "only arrays can be indexed")
        if isinstance(idx, ast.Slice):
            return self._slice(node)
        if isinstance(idx, ast.Tuple):
            if t.cols is None or len(idx.elts) != 2:
                self.fail(node, "a[i, j] needs a = arr.reshape((rows, cols))")
            i, j = (self.int_expr(e) for e in idx.elts)
            return self._element(code, t, f"({i}) * {t.cols} + ({j})"), t.elem
        if isinstance(idx, ast.UnaryOp) and isinstance(idx.op, ast.USub) and isinstance(idx.operand, ast.Constant):
            return self._element(code, t, f"{self._length(node, t)} - {idx.operand.value}"), t.elem
        return self._element(code, t, self.int_expr(idx)), t.elem

    def _element(self, code, t, i):
        """code[i]; in a lane's column code[(i) * PTES_NL], and an entry that is the same in
        every lane its value (a static const table the C compiler folds at a constant index)."""
        if not t.lanes:
            return f"{code}[{i}]"
        if t.uniform is None:
            return f"{code}[({i}) * PTES_NL]"
        mask = self._const_array(tuple(int(v is not None) for v in t.uniform), None, "mask")
        vals = self._const_array(tuple(0.0 if v is None else float(v) for v in t.uniform), None, "values")
        return f"({mask}[{i}] ? {vals}[{i}] : {code}[({i}) * PTES_NL])"

    def _const_array(self, values, idx, kind=None):
        """TUPLE[i] of a module-level tuple of numbers: a static const array of the function
        (kind: the name alone of the table of a lane's uniform entries, 'mask' or 'values')."""
        elem = D if any(isinstance(x, float) for x in values) or kind == "values" else I64
        values = tuple(float(x) if elem == D else int(x) for x in values)
        key = (kind, elem, values)
        if key not in self.consts:
            self.consts[key] = (f"ptes_c{len(self.consts)}", elem)
        if kind is not None:
            return self.consts[key][0]
        return f"{self.consts[key][0]}[{self.int_expr(idx)}]", elem

    def int_expr(self, node):
        code, t = self.expr(node)
        if t not in (I64, BOOL):
            self.fail(node, "an index must be an integer expression")
        return code

    def num(self, node):
        code, t = self.expr(node)
        if t == CHECK:
            self.fail(node, "a check (a function that calls fail()) can be called only as a statement")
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
        (a, ta), (b, tb) = self.expr(node.body), self.expr(node.orelse)
        if ta == STR and tb == STR:
            return f"({self.cond(node.test)} ? {a} : {b})", STR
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
        if fn is fail:
            self.fail(node, "fail(...) is a statement (it ends the check)")
        args = node.args
        if isinstance(fn, Extern):
            codes = []
            for a in args:
                c, t = self.expr(a)
                if isinstance(t, Arr):
                    self._mark_written(a)
                if t != OPAQUE:
                    codes.append(c)
            return f"{fn.name}({', '.join(codes)})", fn.ret
        attr = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(fn, "__name__", "")
        if any(getattr(mod, attr, None) is fn for mod in (math, np)):     # math.sin, np.sqrt, from math import exp
            return self._math(node, attr, fn, args)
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
                t = t.like(t.n)
            argt.append(t)
            if not isinstance(t, Func) and t != OPAQUE:
                codes.append(c)
        cname, ret = self.unit.function(fn, argt, f"{self.label} -> {fn.__name__}")
        if ret == CHECK:
            codes += ["ptes_msg", "ptes_msg_n"]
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
        if t.lanes:
            return f"({code} + ({lo}) * PTES_NL)", Arr(t.elem, n, None, True)
        return f"({code} + ({lo}))", Arr(t.elem, n)

    def _mark_written(self, node):
        base = node.value if isinstance(node, ast.Subscript) else node
        if isinstance(base, ast.Name):
            self.written.add(base.id)

    def _math(self, node, attr, fn, args):
        if attr == "isqrt" and fn is math.isqrt:
            return f"ptes_isqrt({self.int_expr(args[0])})", I64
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


class _Unknown(Exception):
    pass


def _numbers(v) -> bool:
    return isinstance(v, tuple) and bool(v) and all(
        isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_)) for x in v)


def _local_names(fdef):
    names = getattr(fdef, "_ptes_locals", None)
    if names is None:
        names = {n.id for n in ast.walk(fdef) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
        fdef._ptes_locals = names
    return names
