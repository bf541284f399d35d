"""Translate block and engine functions from their Python source into C99 (the C backend).

The Python functions stay the single source of truth: ``Unit.function(fn,
argtypes)`` reads ``fn``'s source (inspect + ast) and emits a ``static inline``
C function specialised to the argument types, as numba specialises on them:

    D / I64 / BOOL           double / int64_t / int scalars
    Arr("d" | "i", n)        double* / int64_t* of known length n (or None)
    Func(f)                  a Python function passed in (``extra_funcs``), inlined by name
    OPAQUE                   a Python-only argument (the numba kernel's views): no C parameter

``Unit.function(fn, argtypes, label, env)`` binds names of fn's globals to ``env``'s values
instead (numbers, tuples of numbers, ``Extern(c_name, type)`` for C functions of the unit):
that is how the shared step loop (step_loop.py) is specialised to a layout.

Supported subset: assignments (also tuple = tuple, ``a = arr.reshape((r, c))``
for 2-D indexing ``a[i, j]`` and ``w = np.zeros(k)`` for a scratch array whose length k is
known at generation time: ``A.size``, ``len(A)`` and constants), augmented assignment, ``for .. in range(..)``
(hidden counter, the range is evaluated once), while, if/elif/else, break,
continue, return, arithmetic with Python semantics (``/`` true division, ``//``
and ``%`` floored, ``**`` as numba: integer exponents by squaring), comparisons
(also chained), and/or/not, ``a if c else b``, indexing with integer
expressions (negative constants wrap), module-level tuples of numbers indexed by an
integer (a static const array), ``arr.shape[0]`` / ``len(arr)`` /
``arr.size`` (the known length), abs/min/max/int/float/round/bool, math.* and
np.* scalar functions and constants, module-level numeric constants, and calls
of module-level functions and of functions passed in. Locals are int64 when
every assignment is integer (range indices and integer arithmetic on them),
bool when every one is a bool, double otherwise. String literals (and locals and
arguments bound to them, ``a if c else b`` of two) are ``const char *``.

Checks: ``fail(template, *values)`` (``blocks.engine.messages``) becomes an snprintf of the
same text into the hidden arguments ``ptes_msg, ptes_msg_n`` and ``return 1``; a function
that calls fail, directly or through another check, returns int (0: passed), takes those
two arguments last, and a call of it is ``if (check(...)) return 1;``.
Anything else raises ``CTranslationError`` naming the block, the function and the source line.
"""
from __future__ import annotations

import ast
import types

import numpy as np

from .c_check import CheckMixin
from .c_source import callees, parse_function
from .c_expr import ExprMixin, _Unknown
from .c_types import (BOOL, CHECK, CTYPE, D, I64, OPAQUE, PRELUDE, STR, _RESERVED, _UNSUPPORTED, Arr,  # noqa: F401
                      CTranslationError, Extern, Func, _join, _lit)
from .messages import C_FORMATTERS, C_INCLUDES, fail



class Unit:
    """The translated functions of one C translation unit, callees before callers."""

    def __init__(self):
        self.done: dict = {}      # (fn, argtypes) -> (C name, return type)
        self.code: list = []
        self._busy: set = set()
        self._named = 0
        self._checks: dict = {}   # fn -> does it call fail (directly or through a callee)?
        self.uses_fail = False    # a fail was translated: the unit needs C_FORMATTERS

    def function(self, fn, argtypes, label: str | None = None, env: dict | None = None):
        """(C name, return type) of fn specialised to argtypes (and to ``env``, names bound
        instead of fn's globals: one binding per function and unit); translated on first use."""
        key = (fn, tuple(argtypes))
        if key not in self.done:
            if key in self._busy:
                raise CTranslationError(f"{label or fn.__name__}: recursion is not supported")
            self._busy.add(key)
            name = f"ptes_{fn.__name__.strip('<>')}_{self._named}"     # unique: callees are named inside
            self._named += 1
            tr = _Fn(self, fn, tuple(argtypes), label or fn.__qualname__, name, env)
            self.done[key] = (name, tr.ret)
            self.code.append(tr.code)
            self._busy.discard(key)
        return self.done[key]

    def is_check(self, fn) -> bool:
        """Does fn call fail(), directly or through the functions it calls (by name)?"""
        if fn not in self._checks:
            self._checks[fn] = False          # a recursive call is not a way to fail
            self._checks[fn] = any(c is fail or (isinstance(c, types.FunctionType) and self.is_check(c))
                                   for c in callees(fn))
        return self._checks[fn]

    def formatters(self) -> str:
        """C_FORMATTERS (repr, lists) when this unit translated a fail, else ''."""
        return C_INCLUDES + C_FORMATTERS if self.uses_fail else ""

    def source(self, declarations: str = "") -> str:
        """The prelude, ``declarations`` (prototypes of the unit's other functions), the code."""
        return PRELUDE + "\n" + self.formatters() + "\n" + declarations + "\n".join(self.code)


def _parenthesized(code: str) -> str:
    """``(code)``, or code itself when it is one parenthesized expression already: clang
    refuses ``if ((a == b))`` under -Werror (-Wparentheses-equality)."""
    if code.startswith("(") and code.endswith(")"):
        depth = 0
        for i, ch in enumerate(code):
            depth += (ch == "(") - (ch == ")")
            if depth == 0:
                if i == len(code) - 1:
                    return code
                break
    return f"({code})"


class _Fn(ExprMixin, CheckMixin):
    """One function: type inference over its locals, then C emission."""

    def __init__(self, unit, fn, argtypes, label, cname, env=None):
        self.unit, self.fn, self.label = unit, fn, label
        self.node, self.file, self.line0 = parse_function(fn, label)
        args = self.node.args
        if args.vararg or args.kwarg or args.kwonlyargs or args.defaults:
            self.fail(self.node, "only plain positional arguments are supported")
        names = [a.arg for a in args.args]
        if len(names) != len(argtypes):
            self.fail(self.node, f"called with {len(argtypes)} arguments, takes {len(names)}")
        self.env = dict(fn.__globals__)
        if fn.__closure__:
            self.env.update(zip(fn.__code__.co_freevars, (c.cell_contents for c in fn.__closure__)))
        self.env.update(env or {})
        self.consts: dict = {}    # tuple of numbers -> (C name of its static const array, type)
        self.params = dict(zip(names, argtypes))
        self.types = dict(self.params)
        self.tmp = 0
        self.decl: dict = {}      # extra C locals (counters, temporaries) -> C type
        self.scratch: dict = {}   # np.zeros arrays: local name -> (C buffer name, length)
        self.written = set()
        self.check = unit.is_check(fn)
        self._infer()
        self.ret = self._ret_type()
        if self.check:
            if self.ret is not None:
                self.fail(self.node, "a check (it calls fail()) returns no value")
            self.ret = CHECK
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
        if isinstance(tgt, ast.Name) and self._is_zeros(value):
            n = self._known_length(value)
            self.scratch[tgt.id] = (f"ptes_z_{tgt.id}", n)
            self._set(tgt, tgt.id, Arr(D, n))
        elif isinstance(tgt, ast.Name) and isinstance(value, ast.Call) and \
                isinstance(value.func, ast.Attribute) and value.func.attr == "reshape":
            t = self.etype(value.func.value)
            if not isinstance(t, Arr):
                self.fail(value, "only arrays can be reshaped")
            self.decl[f"ptes_{tgt.id}_cols"] = "int64_t"
            self._set(tgt, tgt.id, t.like(t.n, f"ptes_{tgt.id}_cols"))
        elif isinstance(tgt, ast.Name):
            t = self.etype(value, soft=True)
            if t is not None:
                self._set(tgt, tgt.id, t)
        elif isinstance(tgt, ast.Tuple) and isinstance(value, ast.Tuple) and len(tgt.elts) == len(value.elts):
            for a, b in zip(tgt.elts, value.elts):
                self._bind(a, b)
        elif isinstance(tgt, ast.Tuple):
            self.fail(tgt, "tuple assignment needs a tuple of the same length on the right")

    def _is_zeros(self, value):
        if not (isinstance(value, ast.Call) and isinstance(value.func, ast.Attribute)
                and value.func.attr in ("zeros", "empty") and isinstance(value.func.value, ast.Name)):
            return False
        return self.env.get(value.func.value.id) is np

    def _known_length(self, value):
        """The length of np.zeros(k): k must be known now (sizes of arrays, constants)."""
        if len(value.args) != 1 or value.keywords:
            self.fail(value, "only np.zeros(length) of one length is supported")
        code = self.int_expr(value.args[0])
        try:
            n = int(eval(code, {"__builtins__": {}}, {}))
        except Exception:
            self.fail(value, "np.zeros needs a length known at generation time (A.size, len(A), constants)")
        if n < 1:
            self.fail(value, f"np.zeros({n}) must have a length >= 1")
        return n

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
                if self._calls_fail(node.value):
                    return self.fail_stmt(node.value, ind)
                code, t = self.expr(node.value)
                if t == CHECK:
                    return [f"{ind}if ({code}) return 1;"]
                return [f"{ind}{code};"]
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
            out = [f"{ind}if {_parenthesized(self.cond(node.test))} {{"] + self.block(node.body, d + 1)
            if node.orelse:
                out += [f"{ind}}} else {{"] + self.block(node.orelse, d + 1)
            return out + [f"{ind}}}"]
        if isinstance(node, ast.While):
            if node.orelse:
                self.fail(node, "while ... else is not supported")
            return ([f"{ind}while {_parenthesized(self.cond(node.test))} {{"] + self.block(node.body, d + 1)
                    + [f"{ind}}}"])
        if isinstance(node, ast.For):
            return self.for_range(node, d)
        if isinstance(node, ast.Return):
            if node.value is None:
                return [f"{ind}return 0;" if self.check else f"{ind}return;"]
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
            if tgt.id in self.scratch and self._is_zeros(value):
                buf, n = self.scratch[tgt.id]
                k = self.new_tmp("int64_t", "ptes_k")
                self.written.add(tgt.id)
                return [f"{ind}{self.cid(tgt.id)} = {buf};",
                        f"{ind}for ({k} = 0; {k} < {n}; {k}++) {self.cid(tgt.id)}[{k}] = 0.0;"]
            code, t = self.expr(value)
            if isinstance(t, Arr):
                self._mark_written(value)
                return [f"{ind}{self.cid(tgt.id)} = {code};"]
            if t not in (D, I64, BOOL, STR):
                self.fail(value, "only numbers, strings and arrays can be assigned")
            return [f"{ind}{self.cid(tgt.id)} = {code};"]
        if isinstance(tgt, ast.Subscript):
            base = self.etype(tgt.value, soft=True)
            if isinstance(base, Arr) and base.uniform is not None:
                self.fail(tgt, "writes into an array that holds a batch's shared values")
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
            if isinstance(t, Func) or t == OPAQUE:
                continue
            if isinstance(t, Arr):
                const = "const " if name not in self.written else ""
                params.append(f"{const}{CTYPE[t.elem]} *{self.cid(name)}")
            else:
                params.append(f"{CTYPE[t]} {self.cid(name)}")
        if self.check:
            params += ["char *ptes_msg", "size_t ptes_msg_n"]
        head = f"/* {self.label}: {self.file}:{self.line0 + self.node.lineno} */\n" \
               f"static inline {CTYPE[self.ret]} {cname}({', '.join(params) or 'void'})\n{{"
        lines = [f"    static const {CTYPE[t]} {n}[{len(v)}] = {{{', '.join(_lit(x)[0] for x in v)}}};"
                 for (_, _, v), (n, t) in self.consts.items()]
        for name, t in self.types.items():
            if name in self.params:
                continue
            if isinstance(t, Arr):
                lines.append(f"    {CTYPE[t.elem]} *{self.cid(name)} = 0;")
            else:
                lines.append(f"    {CTYPE[t]} {self.cid(name)} = 0;")
        lines += [f"    {ct} {n} = 0;" for n, ct in self.decl.items()]
        lines += [f"    double {buf}[{n}];" for buf, n in self.scratch.values()]
        used = [self.cid(n) for n, t in self.params.items() if not isinstance(t, Func) and t != OPAQUE]
        used += [self.cid(n) for n in self.types if n not in self.params] + list(self.decl)
        used += ["ptes_msg", "ptes_msg_n"] if self.check else []
        if used:
            lines.append("    " + " ".join(f"(void){n};" for n in dict.fromkeys(used)))
        tail = [] if self.ret is None or (self.node.body and isinstance(self.node.body[-1], ast.Return)) \
            else ["    return 0;"]
        return "\n".join([head] + lines + body + tail + ["}", ""])
