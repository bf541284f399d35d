"""The model unit of a standalone C FMU: the fused kernel plus what maps the FMU parameters
onto its state array (no maths here: every value is the Python build's or a translated
function's: the model's ``Values`` (``systems.params.derived``), the delays' history functions,
``blocks.transport_delay.delay_capacity``).

The layout (block order, shapes, offsets of states, signals and parameters) is the one of the
build-time parameter values and is fixed at build time; the parameters that decide it are
refused by the FMU when another value would change it (``probing.analyse``, ``fixed``). What a
parameter set changes is:

* entries of F before the delay buffers: each is an FMU parameter, a derived value or a
  constant, found by probing the Python build (``probing.mapping``);
* the delay buffers: capacities ceil(tau/dt - 1e-9) + 5 from the tau entries of F, allocated
  at fmi2ExitInitializationMode, pre-filled with the history: a constant (probed likewise) or a
  ``HistoryFunction``, translated to C, whose numbers are probed likewise.

The unit defines what ``contract.header`` (``ptes_model.h``) declares and is the same for the
FMI 2.0 and the FMI 3.0 FMU; the String parameters are settled by ``choices`` (through
``probing.analyse``).
"""
from __future__ import annotations

import numpy as np

from blocks.engine.c_codegen import generate_c
from blocks.engine.c_translate import D as DBL
from blocks.engine.c_translate import Arr, Unit
from blocks.engine.cosim_kernel import (C_BASE, C_HELD, C_LAG, C_ORDER, C_SHORT, C_TOL, C_U, C_WIDTH, KEEP, buffer_size,
                                        held_offset)
from blocks.engine.layout import I_KG, I_NEXT, N_IHEAD, T_CARRY_ON, T_DT, T_FRAC, T_NOW, T_REF, T_ZERO
from blocks.engine.messages import C_FORMATTERS
from blocks.transport_delay import delay_capacity

from fmu_build.cgen import contract
from fmu_build.cgen.checks import check_function, comm_function
from fmu_build.cgen.fixed import struct_table
from fmu_build.cgen.probing import CModelError, mapping, real_params, value_args

__all__ = ["CModelError", "generate_model"]

_lit = contract.lit


def generate_model(spec, structure) -> tuple:
    """(C source of the model unit: kernel, tables, parameter mapping, checks; the sizes of its
    ``ptes_model.h``, see ``contract.header``) of ``spec`` built for ``structure``
    (``probing.analyse``; parameters it finds untranslatable get fixed)."""
    lay, built, entries, hist, F0 = mapping(spec, structure)
    kernel = generate_c(lay, "rk4")
    reals = real_params(spec)
    pidx = {v.name: i for i, v in enumerate(reals)}
    dt_i = pidx["dt"]
    vals = spec.model.values
    nv = vals.size if vals is not None else 0
    unit = Unit()
    cap_fn = unit.function(delay_capacity, [DBL, DBL], "delay_capacity")[0]
    vcall = ""
    if vals is not None:
        types, codes = [], []
        for a, val, idx in value_args(spec, np.zeros(len(reals))):
            if idx is None:
                types.append(Arr(DBL, len(val)))
                codes.append(f"ptes_const_{a}")
            elif len(idx) == 1:
                types.append(DBL)
                codes.append(f"P[{idx[0]}]")
            else:
                types.append(Arr(DBL, len(idx)))
                codes.append(f"P + {idx[0]}")
        types.append(Arr(DBL, nv))
        vname = unit.function(vals.fn, types, vals.fn.__name__)[0]
        vcall = f"    {vname}({', '.join(codes)}, V);\n"
    consts = "".join(f"static double ptes_const_{k}[{len(a)}] = {{{', '.join(_lit(x) for x in a)}}};\n"
                     for k, a in (vals.consts.items() if vals is not None else ()))

    def val(e):
        return f"P[{e[1]}]" if e[0] == "p" else f"V[{e[1]}]" if e[0] == "v" else _lit(e[1])

    fill = [f"    F[{j}] = {val(e)};" for j, e in enumerate(entries) if not (e[0] == "c" and e[1] == 0.0)]
    caps, bufs = [], []
    for d, path in enumerate(lay.delays):
        sl, line = lay.slots[path], lay.lines[path]
        tau = lay.op + sl.p[0] + sl.block.param_offset(line.tau_param)
        caps.append(f"    caps[{d}] = {cap_fn}(F[{tau}], P[{dt_i}]);")
        w = line.width
        bufs.append(f"    I[{N_IHEAD + 2 * d}] = off; I[{N_IHEAD + 2 * d + 1}] = caps[{d}];")
        bufs.append(f"    for (k = 1; k < caps[{d}]; k++) {{")
        blk = sl.block
        if callable(blk.history):             # a HistoryFunction: values and exact derivatives
            bufs.append(f"        double s = t0 + (double)(k - caps[{d}]) * P[{dt_i}];")
            nums = [val(e) for e in hist[d]]
            for fn, rows, base in ((blk.history, blk.history.args, f"off + k * {w}"),
                                   (blk.history_derivative, blk.history_derivative.args,
                                    f"off + caps[{d}] * {w} + k * {w}")):
                na = len(rows[0])
                name = unit.function(fn.fn, [DBL] * (1 + na), f"history of delay {path}")[0]
                for c in range(w):
                    args = ", ".join(nums[:na])
                    nums = nums[na:]
                    bufs.append(f"        F[{lay.odb} + {base} + {c}] = {name}(s, {args});")
        else:
            bufs += [f"        F[{lay.odb} + off + k * {w} + {c}] = {val(hist[d][c])};" for c in range(w)]
        bufs.append(f"    }}\n    off += 2 * caps[{d}] * {w};")
    # variables
    vars_ = spec.variables
    strings = structure.strings
    src = []
    out_k, in_k = 0, 0
    outs = {}
    for port, width in spec.output_ports:
        off, n = lay.out[port]
        if n != width:
            raise CModelError(f"{spec.name}: output {port} has {n} values, expected {width}")
        for j in range(n):
            outs.setdefault("list", []).append(lay.os + off + j)
    for k, v in enumerate(vars_):
        if v.causality == "output":
            src.append(outs["list"][out_k])
            out_k += 1
        elif v.causality == "input":
            src.append(in_k)
            in_k += 1
        elif v.vtype == "Real":
            src.append(pidx[v.name])
        else:
            src.append(strings.src[k])
    ext_off, width = lay.ext[spec.input_names[0]][0], sum(n for _, n in spec.input_ports)
    size_terms = " + ".join(f"2 * caps[{d}] * {lay.lines[p].width}" for d, p in enumerate(lay.delays)) or "0"
    delay_only = built.delay_only
    structural = struct_table(reals, structure)
    sizes = {"nvr": len(vars_), "np": len(reals), "nv": max(nv, 1), "nin": width, "ndelay": len(lay.delays),
             "feedthrough": int(bool(built.feedthrough)), "ni": lay.orec + 1, "f_now": lay.otf + T_NOW,
             "c_len": buffer_size(width), "c_u": C_U, "nchoice": len(strings.settable),
             "nstruct": len(structural), "nvar3": len(contract.fmi3_variables(spec))}
    order_decl, order = contract.port_setting(strings, "order")
    lag_decl, lag = contract.port_setting(strings, "lag")
    c = []
    c.append("/* generated by fmu_build.cgen.model_unit for %s: the model unit of the C FMU; do not edit */" % spec.name)
    c.append(f"#include <math.h>\n#include <stdio.h>\n#include <stdlib.h>\n#include <string.h>\n\n#include \"{contract.HEADER}\"")
    c.append("#if defined(__GNUC__) && !defined(_WIN32)\n#pragma GCC visibility push(hidden)\n#endif")
    checks = check_function(spec, reals, lay, unit, structure) + comm_function(spec, reals, unit)
    c.append(kernel)
    c.append(C_FORMATTERS)                # ptes_repr, ptes_list: the checks' messages and the glue's
    c.append("\n".join(unit.code))
    c.append(consts)
    c.append(contract.tables(spec, src, strings, structural))
    c.append(f"""
void ptes_model_values(double *P, double *V)
{{
    (void)P; (void)V;
{vcall}}}

int64_t ptes_model_size(double *P, double *V, int64_t *caps)
{{
    double F[{lay.otf}];
    int64_t total = {lay.odb};
    int d;
    (void)F; (void)P; (void)V; (void)caps;
{chr(10).join(fill)}
{chr(10).join(caps)}
    total += {size_terms}; (void)d;
    return total;
}}

void ptes_model_fill(double *P, double *V, const int64_t *caps, double *F, int64_t *I, double t0)
{{
    int64_t off = 0, k;
    (void)P; (void)V; (void)caps; (void)off; (void)k;
{chr(10).join(fill)}
    F[{lay.otf + T_NOW}] = t0;
    F[{lay.otf + T_ZERO}] = t0;
    F[{lay.otf + T_DT}] = P[{dt_i}];
    F[{lay.otf + T_REF}] = t0;
{chr(10).join(bufs)}
    I[{lay.orec}] = 0;
}}

void ptes_model_port(double *C, const int32_t *choice, double dt)
{{
{order_decl}{lag_decl}    (void)choice;
    C[{C_WIDTH}] = {width};
    C[{C_ORDER}] = {order};
    C[{C_LAG}] = {lag};
    C[{C_BASE}] = {lay.oext + 4 * ext_off};
    C[{C_SHORT}] = {"dt * (1.0 + 1e-9)" if delay_only else "-1.0"};
    C[{C_TOL}] = 1e-3 * dt;
}}

void ptes_model_hold(double *F, int64_t *I, const double *u)
{{
    int i;
    F[{lay.otf + T_REF}] = F[{lay.otf + T_NOW}];
    for (i = 0; i < {width}; i++) {{
        F[{lay.oext + 4 * ext_off} + 4 * i] = u[i];
        F[{lay.oext + 4 * ext_off} + 4 * i + 1] = 0.0;
        F[{lay.oext + 4 * ext_off} + 4 * i + 2] = 0.0;
        F[{lay.oext + 4 * ext_off} + 4 * i + 3] = 0.0;
    }}
    ptes_evaluate_outputs(F[{lay.otf + T_NOW}], F, I);
}}
""")
    c.append(checks)
    c.append(_array_check(lay, width, dt_i))
    c.append("#if defined(__GNUC__) && !defined(_WIN32)\n#pragma GCC visibility pop\n#endif\n")
    return "\n".join(c), sizes


def _array_check(lay, width, dt_i) -> str:
    """C: ``int ptes_model_arrays_ok(F, nF, I, C, P)``: a restored state cannot index out of bounds, and
    its times (F's time slots, the port's sample times and rows) are finite, with dt that of P."""
    tf = lay.otf
    rows = (C_U, C_U + width + KEEP + KEEP * width)       # the sample, its times and rows
    held = held_offset(width)
    lines = ["int ptes_model_arrays_ok(const double *F, int64_t nF, const int64_t *I, const double *C, const double *P)",
             "{", "    int64_t k;",
             f"    if (nF < {lay.odb} || C[{C_WIDTH}] != {width} || C[{C_BASE}] != {lay.oext + 4 * lay.ext[next(iter(lay.ext))][0]}) return 0;",
             f"    if (!(C[{C_ORDER}] == 0 || C[{C_ORDER}] == 3 || C[{C_ORDER}] == 4) || !(C[2] >= 0 && C[2] <= 5)) return 0;",
             f"    if (!(C[{C_LAG}] == 0 || C[{C_LAG}] == 1) || !(C[{C_HELD}] == 0 || C[{C_HELD}] == 1)) return 0;",
             f"    if (!(isfinite(C[{C_TOL}]) && C[{C_TOL}] >= 0 && isfinite(C[{C_SHORT}])) || C[2] != floor(C[2])) return 0;",
             f"    for (k = {rows[0]}; k < {rows[1]}; k++) if (!isfinite(C[k])) return 0;",
             f"    for (k = {held}; k < {held + width}; k++) if (!isfinite(C[k])) return 0;",
             f"    for (k = {tf + T_NOW}; k <= {tf + T_CARRY_ON}; k++) if (!isfinite(F[k])) return 0;",
             f"    if (F[{tf + T_DT}] != P[{dt_i}] || !(F[{tf + T_DT}] > 0) || F[{tf + T_NOW}] < F[{tf + T_ZERO}]) return 0;",
             f"    if (!(F[{tf + T_FRAC}] >= 0 && F[{tf + T_FRAC}] < F[{tf + T_DT}])) return 0;",
             f"    if (I[{lay.orec}] != 0 || I[{I_KG}] < 0 || I[{I_NEXT}] < I[{I_KG}] || I[{I_NEXT}] > I[{I_KG}] + 1) return 0;"]
    for d, path in enumerate(lay.delays):
        w = lay.lines[path].width
        o, cap = f"I[{N_IHEAD + 2 * d}]", f"I[{N_IHEAD + 2 * d + 1}]"
        lines.append(f"    if ({o} < 0 || {cap} < 5 || {cap} > nF || {o} > nF || {lay.odb} + {o} + 2 * {cap} * {w} > nF) return 0;")
    lines += ["    return 1;", "}", ""]
    return "\n".join(lines)
