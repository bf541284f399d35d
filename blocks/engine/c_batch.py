"""Generate the batched C kernel: N lanes (parameter sets of one layout) advanced in lockstep.

The batch is generated from the same description as the single kernel (c_codegen): the
stage functions of stages.stage_functions, the step loop step_loop.run_steps and its
helpers, every block function translated by c_translate. What differs is where the
numbers live: structure of arrays. Entry j of lane l of F, I and REC is at [j * NL + l]
(``PTES_NL`` = NL, a constant of the unit), so a lane's column is the single run's array
with stride NL, and a translated function given the pointer F + l with the type
``Arr(lanes=True)`` indexes it as [(j) * PTES_NL]. Every call that writes F, I or REC (a
block function, a delay's read or commit, a loop helper, the recorder) runs in a loop over
the lanes, innermost, for the compiler to vectorize; the loop's own reads (time, grid
index, commits) see lane 0's, equal in every lane.

Parameters that are the same in every lane (``uniform``: (offset, length) of a view in F
-> its values, None where they differ) are compiled in as constants, so that work that
depends only on them and on time (the oscillators of a shared omega) is the same in every
lane and the C compiler computes it once per call instead of once per lane.

A lane whose state goes non-finite is stopped as the single run stops (step_loop's
_lane_stopped writes its time, the entry and its value after the lane's column,
F[OLANE:OLANE + 3]); the other lanes go on. It keeps being advanced (on NaN), and its
records after that time are dropped by the caller (blocks.engine.batch). The check after
each step is a branch-free pass over the lanes (step_loop._lane_fault), and _lane_stopped
runs only when it finds a fault; the recorders run over the lanes only when lane 0's are
due (runtime.records_due: their counters advance in lockstep).

    int ptes_batch_kernel(double *F, int64_t *I, double *REC, double t_end)
    int ptes_batch_outputs(double t, double *F, int64_t *I)
    int ptes_batch_columns(double *out, const double *const *cols, int64_t n)
"""
from __future__ import annotations

import re

from . import step_loop
from .c_codegen import _head, helper_types
from .c_translate import CTYPE, D, I64, OPAQUE, Arr, Extern, Unit
from .c_types import c_double
from .layout import N_IHEAD, N_TF, Layout
from .runtime import record_row, records_due
from .stages import Code, Slope, View, stage_functions

BATCH_KERNEL = "int ptes_batch_kernel(double *F, int64_t *I, double *REC, double t_end)"
BATCH_OUTPUTS = "int ptes_batch_outputs(double t, double *F, int64_t *I)"
BATCH_COLUMNS = "int ptes_batch_columns(double *out, const double *const *cols, int64_t n)"
#: out[i * NL + lane] = cols[lane][i]: the lanes' arrays into the batch's columns, a block of
#: rows at a time (one pass over memory; numpy's strided copies take several)
COLUMNS = BATCH_COLUMNS + r"""
{
    int64_t i0, i, end, lane;
    for (i0 = 0; i0 < n; i0 += 64) {
        end = i0 + 64 < n ? i0 + 64 : n;
        for (lane = 0; lane < PTES_NL; lane++) {
            const double *c = cols[lane];
            for (i = i0; i < end; i++) out[i * PTES_NL + lane] = c[i];
        }
    }
    return 0;
}
"""
N_LANE_STATUS = 3            # time stopped (NaN: running), index of the entry, its value
LANES = r"""
/* the lane loops: no lane reads another's entries */
#if defined(__clang__)
#define PTES_LANES _Pragma("clang loop vectorize(assume_safety)")
#elif defined(__GNUC__)
#define PTES_LANES _Pragma("GCC ivdep")
#else
#define PTES_LANES
#endif
"""
#: a row of F: lane 0's entry into every lane (a block computed once for every lane)
SPREAD = r"""
static inline void ptes_spread(double *row)
{
    int64_t lane;
    const double v = row[0];
    PTES_LANES
    for (lane = 0; lane < PTES_NL; lane++) row[lane] = v;      /* from 0: whole aligned vectors */
}
"""
FL, IL = Arr(D, None, None, True), Arr(I64, None, None, True)
_ELEMENT = re.compile(r"\b([FI])\[([^\[\]]+)\]")
_BARE = re.compile(r"\bF\b(?!\s*\[)")


def _lane_text(text: str, shared: dict, rings: dict) -> str:
    """A Code text of the single kernel (F[k], I[k], F) on one lane's column FL. What is the
    same in every lane is read as such: I (the commits: lane 0's; the delay rings' offsets
    and capacities: their values, from ``rings``), the time slots (lane 0's) and a uniform
    parameter F[k] (its value, from ``shared``)."""
    def element(m):
        arr, idx = m.group(1), m.group(2).strip()
        if arr == "I":
            if idx.isdigit() and int(idx) in rings:
                return f"INT64_C({rings[int(idx)]})"
            return f"I[({idx}) * PTES_NL]"
        if idx.isdigit() and int(idx) in shared:
            value = shared[int(idx)]
            return f"F[({idx}) * PTES_NL]" if value is None else f"({c_double(value)})"
        return f"FL[({idx}) * PTES_NL]"
    return _ELEMENT.sub(element, _BARE.sub("FL", text))


def _shared_entries(lay: Layout, uniform: dict) -> dict:
    """Entry of F -> its value where it is a uniform parameter, None for the time slots
    (the same in every lane, read from lane 0)."""
    out = {lay.otf + k: None for k in range(N_TF)}
    for (a, _n), values in uniform.items():
        out.update({a + i: v for i, v in enumerate(values) if v is not None})
    return out


def lane_invariant(lay: Layout, uniform: dict, equal_states) -> frozenset:
    """The blocks computed once for every lane (lane 0's results spread to the others, the same
    bits as each lane's own): not a delay, every parameter uniform, the state the same in
    every lane (``equal_states``: those blocks' paths), and every input from such a block."""
    def params_uniform(sl):
        values = uniform.get((lay.op + sl.p[0], sl.p[1]))
        return sl.p[1] == 0 or (values is not None and None not in values)

    out = {path for path, sl in lay.slots.items()
           if path not in lay.lines and path in equal_states and params_uniform(sl)}
    changed = True
    while changed:
        changed = False
        for path in sorted(out):
            if any(lay.flat.drives[(path, port)][0] not in out for port in lay.slots[path].block.inputs):
                out.discard(path)
                changed = True
    return frozenset(out)


def _spread(call) -> list:
    """Lane 0's rows of what an invariant call writes, into every lane."""
    rows = []
    for k in call.writes:
        a = call.args[k]
        base = f"dxo + {a.a}" if isinstance(a, Slope) else f"{a.a}"
        rows += [f"ptes_spread(F + ({base} + {i}) * PTES_NL);" for i in range(a.n)]
    return rows


def _lane_type(t):
    return Arr(t.elem, t.n, None, True) if isinstance(t, Arr) else t


def _render(unit: Unit, fn, uniform: dict, shared: dict, rings: dict, invariant=frozenset()) -> list:
    """One stage function of the batch: each call in a loop over the lanes (a call of an
    ``invariant`` block: in lane 0, its results spread to the others). The locals and
    arguments that are the same in every lane are computed before the loop."""
    names = [n for n, _ in fn.params]
    body = ["    int64_t lane = 0;", "    (void)lane; " + " ".join(f"(void){n};" for n in names)]
    head = ["double *FL = F + lane;", "(void)FL;"]
    for n, t, expr in fn.locals:
        text = _lane_text(expr, shared, rings)
        if "FL" in text:
            head += [f"{CTYPE[t]} {n} = {text};", f"(void){n};"]
        else:
            body += [f"    const {CTYPE[t]} {n} = {text};", f"    (void){n};"]
    for call in fn.calls:
        codes, types, before = [], [], []
        for a in call.args:
            if isinstance(a, Code):
                text = _lane_text(a.text, shared, rings)
                if "FL" not in text and not text.isidentifier():
                    before.append(f"const {CTYPE[a.ctype]} ptes_a{len(before)} = {text};")
                    text = f"ptes_a{len(before) - 1}"
                codes.append(text)
                types.append(_lane_type(a.ctype))
            elif isinstance(a, View):
                codes.append(f"FL + {a.a} * PTES_NL")
                values = uniform.get((a.a, a.n)) if a.typed else None
                types.append(Arr(D, a.n if a.typed else None, None, True, values))
            elif isinstance(a, Slope):
                codes.append(f"FL + (dxo + {a.a}) * PTES_NL")
                types.append(Arr(D, a.n, None, True))
            else:
                types.append(a.ctype)
        name, _ret = unit.function(call.fn, types, call.label)
        if call.comment:
            body.append(f"    /* {call.comment} */")
        body += [f"    {f'if ({call.guard}) ' if call.guard else ''}{{"] + [f"        {line}" for line in before]
        once = call.path in invariant
        body += ["        {", "            const int64_t lane = 0;"] if once else \
            ["        PTES_LANES", "        for (lane = 0; lane < PTES_NL; lane++) {"]
        body += [f"            {line}" for line in head + [f"{name}({', '.join(codes)});"]] + ["        }"]
        body += [f"        {line}" for line in (_spread(call) if once else [])] + ["    }"]
    return [_head(fn), "{"] + body + ["    return 0;", "}", ""]


def _args(types: list) -> tuple:
    """(parameters, arguments of one lane's call) of a helper over the lanes."""
    params, args = [], []
    for k, t in enumerate(types):
        if isinstance(t, Arr):
            params.append(f"{CTYPE[t.elem]} *a{k}")
            args.append(f"a{k} + lane")
        else:
            params.append(f"{CTYPE[t]} a{k}")
            args.append(f"a{k}")
    return params, args


def _wrapper(cname: str, inner: str, types: list) -> list:
    """A helper of the step loop over every lane."""
    params, args = _args(types)
    return [f"static void {cname}({', '.join(params)})", "{", "    int64_t lane;", "    PTES_LANES",
            f"    for (lane = 0; lane < PTES_NL; lane++) (void){inner}({', '.join(args)});", "}", ""]


def _record_wrapper(cname: str, inner: str, due: str, types: list) -> list:
    """The recorders over every lane: whether one is due is the same in every lane (their
    counters advance in lockstep), so lane 0's answer decides whether the lanes' loop runs."""
    params, args = _args(types)
    return [f"static void {cname}({', '.join(params)})", "{", "    int64_t lane;",
            f"    if ({due}(a1, a3, a5) == 0) return;", "    PTES_LANES",
            f"    for (lane = 0; lane < PTES_NL; lane++) (void){inner}({', '.join(args)});", "}", ""]


def _stop_wrapper(cname: str, fault: str, stopped: str, done: str) -> list:
    """The divergence check over every lane, 1 when every lane has stopped: a branch-free pass
    finds whether a running lane has a state that is not finite (the common answer, no),
    and only then does each lane's _lane_stopped look for the entry."""
    loop = "    for (lane = 0; lane < PTES_NL; lane++) "
    return [f"static int {cname}(double *a0, double a1)", "{", "    int64_t lane, n = 0;",
            "    PTES_LANES", loop + f"n += {fault}(a0 + lane);",
            "    if (n != 0) {", "    " + loop + f"(void){stopped}(a0 + lane, a1);", "    }",
            "    n = 0;", "    PTES_LANES", loop + f"n += {done}(a0 + lane);",
            "    return n == PTES_NL;", "}", ""]


#: the opt-in vector math (batch.simulate_batch(vector_math=True)): glibc's libmvec versions of
#: sin and cos, called by the compiler for several lanes at a time in the lane loops (with
#: -fno-builtin-sin -fno-builtin-cos, which keep it from merging them into a scalar sincos)
VECTOR_MATH = """/* opt-in vector math: libmvec's sin and cos in the lane loops */
__attribute__((__simd__("notinbranch"), const)) double sin(double);
__attribute__((__simd__("notinbranch"), const)) double cos(double);
"""


def generate_batch_c(lay: Layout, lanes: int, olane: int, uniform: dict | None = None,
                     method: str = "rk4", rings=None, vector_math: bool = False,
                     invariant=frozenset()) -> str:
    """The C source of the batched kernel of ``lanes`` lanes of this layout, whose single-run F
    has ``olane`` entries (the lane's status follows them); ``uniform`` as the module says;
    ``rings``: I[N_IHEAD:orec] of the lanes (the delay rings' offsets and capacities, part of
    the batch key), compiled in as constants so that the ring arithmetic of a delay's read and
    commit is the same in every lane (none: read from I); ``vector_math``: VECTOR_MATH;
    ``invariant``: the blocks computed once for every lane (``lane_invariant``)."""
    if int(lanes) != lanes or lanes < 1:
        raise ValueError(f"lanes = {lanes!r} must be an integer >= 1")
    consts = dict(step_loop.bindings(lay, method), OLANE=int(olane))
    unit = Unit()
    fns = stage_functions(lay)
    uniform = uniform or {}
    shared = _shared_entries(lay, uniform)
    rings = {N_IHEAD + k: int(v) for k, v in enumerate(rings if rings is not None else ())}
    stages = [line for fn in fns for line in _render(unit, fn, uniform, shared, rings, invariant)]
    types = helper_types(FL, IL)
    wrappers, env = [], dict(consts, _evaluate_outputs=Extern("ptes_batch_outputs", I64),
                             **{fn.name: Extern(f"ptes{fn.name}", I64) for fn in fns})
    lane_fns = {}
    for name in [*step_loop.HELPERS, "_lane_stopped", "_lane_fault", "_lane_done"]:
        lane_fns[name] = unit.function(getattr(step_loop, name), types[name], f"step_loop.{name}", consts)[0]
    for name in step_loop.HELPERS:
        if name == "_stopped":
            wrappers += _stop_wrapper("ptes_b_stopped", lane_fns["_lane_fault"], lane_fns["_lane_stopped"],
                                      lane_fns["_lane_done"])
        else:
            wrappers += _wrapper(f"ptes_b{name}", lane_fns[name], types[name])
        env[name] = Extern(f"ptes_b{name}", I64 if name == "_stopped" else None)
    rec_types = [FL, IL, FL, I64, I64, I64, D]
    rec = unit.function(record_row, rec_types, "record_row")[0]
    due = unit.function(records_due, [IL, I64, I64], "records_due")[0]
    wrappers += _record_wrapper("ptes_b_record_row", rec, due, rec_types)
    env["_record_row"] = Extern("ptes_b_record_row", None)
    run = unit.function(step_loop.run_steps, [FL, IL, FL, D, OPAQUE], "step_loop.run_steps", env)[0]
    protos = [_head(fn) + ";" for fn in fns] + [line for line in wrappers if line.startswith("static ")]
    protos = [p if p.endswith(";") else p + ";" for p in protos] + [f"{BATCH_KERNEL};", f"{BATCH_OUTPUTS};",
                                                                     f"{BATCH_COLUMNS};"]
    entries = [COLUMNS, BATCH_OUTPUTS, "{", "    return ptes_outputs(t, F, I, 1, 1);", "}", "",
               BATCH_KERNEL, "{", f"    return (int){run}(F, I, REC, t_end);", "}", ""]
    return ("/* generated by blocks.engine.c_batch: the batched step kernel; do not edit */\n"
            f"#define PTES_NL {int(lanes)}\n" + LANES
            + unit.source((VECTOR_MATH if vector_math else "") + "\n".join(protos) + "\n") + "\n"
            + SPREAD + "\n".join(stages + wrappers + entries))
