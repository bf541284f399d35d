"""The stepping loop of the co-simulation master (``fmu_build.host.master.CoSimulation.run``).

The order of the calls at each communication point, Jacobi or Gauss-Seidel, is stated in
``fmu_build.host.master``. The loop works on ctypes buffers of the values exchanged: one per
FMU for the outputs it gives (connected or recorded), one for the inputs it gets.
"""
from __future__ import annotations

import math

import numpy as np

from blocks.result import Result
from systems.studies.cli_tools import Progress

from fmu_build.host.master_instance import STATUS, CoSimDiverged, CoSimError, _split


def step_loop(sim, t_start, t_end, step, n_steps, rec, every, progress) -> Result:
    """Step the instantiated, initialized FMUs of ``sim`` (a CoSimulation) from t_start to t_end
    in ``n_steps`` communication steps, recording ``rec`` every ``every`` points."""
    from fmpy.fmi2 import fmi2Real, fmi2ValueReference

    fmus = sim.fmus
    names = list(fmus)
    # value buffers: per FMU, the outputs read (connected or recorded) and the inputs set
    outs = {n: [] for n in names}
    ins = {n: [] for n in names}
    for si, sv, di, dv in sim.connections:
        if sv not in outs[si]:
            outs[si].append(sv)
        ins[di].append((dv, si, sv))
    for inst, var in rec:
        if fmus[inst].vars[var].causality == "output" and var not in outs[inst]:
            outs[inst].append(var)
    plan, opos, ipos = {}, {}, {}       # opos/ipos[inst][var]: where its values start in the buffer
    for n in names:
        f = fmus[n]
        ov = outs[n]
        opos[n] = _positions(f, ov)
        obuf = (fmi2Real * max(1, sum(f.size(v) for v in ov)))()
        ovr = (fmi2ValueReference * max(1, len(ov)))(*[f.vars[v].valueReference for v in ov])
        iv = ins[n]
        ipos[n] = _positions(f, [v for v, _, _ in iv])
        ibuf = (fmi2Real * max(1, sum(f.size(v) for v, _, _ in iv)))()
        ivr = (fmi2ValueReference * max(1, len(iv)))(*[f.vars[v].valueReference for v, _, _ in iv])
        plan[n] = (f, ovr, obuf, len(ov), ivr, ibuf, len(iv), [])
    for n in names:
        links = plan[n][7]
        for dv, si, sv in ins[n]:
            links += [(ipos[n][dv] + e, plan[si][2], opos[si][sv] + e) for e in range(fmus[n].size(dv))]
    # constant inputs are set once (after initialization) and never change
    for ref, value in sim.inputs.items():
        inst, var = _split(ref)
        f = fmus[inst]
        set_value, _ = f.setter(var)           # setReal (FMI 2.0) or setFloat64 (FMI 3.0)
        f.call(f"setting {ref}", set_value, [f.vars[var].valueReference], [float(value)])

    # recording layout: columns read from the output buffers (or input buffers)
    rec_src, rec_names = [], []
    for inst, var in rec:
        p = plan[inst]
        names_e = _element_names(fmus[inst], var)
        rec_names += [f"{inst}.{x}" for x in names_e]
        if var in outs[inst]:
            rec_src += [(p[2], opos[inst][var] + e) for e in range(len(names_e))]
        elif var in ipos[inst]:
            rec_src += [(p[5], ipos[inst][var] + e) for e in range(len(names_e))]
        else:                                  # a constant input
            rec_src += [(None, float(x)) for x in np.ravel(sim.inputs[f"{inst}.{var}"])]
    n_rows = n_steps // every + 2
    data = np.empty((n_rows, len(rec_src)))
    tt = np.empty(n_rows)
    row = 0

    free_seq = [plan[n] for n in sim.free_order]
    ft_seq = [plan[n] for n in sim.ft_order]
    step_seq = [plan[n] for n in sim.order]
    gs_seq = [plan[n] for n in sim.sequence] if sim.sequence else None

    def fail(f, what, status):
        f.fatal = f.fatal or status == 4
        raise CoSimError(f"{f.name}: {what} failed with status {STATUS[status] if status < 6 else status}"
                         f"{f._messages()}")

    def pull(f, ovr, obuf, no):
        if no:
            s = f.f_get(f.c, ovr, no, obuf)
            if s > 1:
                fail(f, f.call_names[0], s)

    def push(f, ivr, ibuf, ni, links):
        if ni:
            for k, src, j in links:
                ibuf[k] = src[j]
            s = f.f_set(f.c, ivr, ni, ibuf)
            if s > 1:
                fail(f, f.call_names[1], s)

    def exchange():
        for f, ovr, obuf, no, ivr, ibuf, ni, links in free_seq:
            pull(f, ovr, obuf, no)
        for f, ovr, obuf, no, ivr, ibuf, ni, links in ft_seq:
            push(f, ivr, ibuf, ni, links)
            pull(f, ovr, obuf, no)
        for f, ovr, obuf, no, ivr, ibuf, ni, links in free_seq:
            push(f, ivr, ibuf, ni, links)

    def record(t):
        nonlocal row
        tt[row] = t
        r = data[row]
        for c, (buf, j) in enumerate(rec_src):
            r[c] = j if buf is None else buf[j]
        row += 1

    def result():
        cols = {name: data[:row, c].copy() for c, name in enumerate(rec_names)}
        units = {name: fmus[inst].vars[var].unit for inst, var in rec if fmus[inst].vars[var].unit
                 for name in [f"{inst}.{x}" for x in _element_names(fmus[inst], var)]}
        return Result(tt[:row].copy(), cols, {"messages": list(sim.log.messages), "units": units})

    # each instance's outputs: (position in its buffer, column name) of every value
    read = [(plan[n][0], plan[n][2], [(opos[n][v] + e, x) for v in outs[n]
                                      for e, x in enumerate(_element_names(fmus[n], v))])
            for n in names if outs[n]]
    named = {f.name: values for f, _, values in read}

    def diverged(t, f, obuf, values):
        """The CoSimDiverged of the first output of f that is not finite (None: all are)."""
        for j, name in values:
            if not math.isfinite(obuf[j]):
                return CoSimDiverged(t, f.name, name, obuf[j], result())
        return None

    def check_outputs(t):
        for f, obuf, values in read:
            x = sum(obuf)                      # NaN or inf when one is (or on an overflow)
            if x - x != 0.0:
                err = diverged(t, f, obuf, values)
                if err is not None:
                    raise err

    def step_failed(f, t, h, status):
        if status == 2 and outs[f.name]:      # discarded: did the FMU stop at a divergence?
            p = plan[f.name]
            pull(f, p[1], p[2], p[3])
            err = diverged(f.last_successful_time(t + h), f, p[2], named[f.name])
            if err is not None:
                raise err
        fail(f, f"{f.call_names[2]}(t = {t!r}, h = {h!r})", status)

    bar = progress if callable(progress) else Progress("cosim", t0=t_start) if progress else None
    check = max(1, n_steps // 200)
    t = t_start
    try:
        exchange()
        for k in range(n_steps):
            check_outputs(t)
            if k % every == 0:
                record(t)
            t_next = t_start + (k + 1) * step if k + 1 < n_steps else t_end
            h = t_next - t
            if gs_seq is None:             # Jacobi: all step from the exchange at t
                for f, *_ in step_seq:
                    s = f.f_step(f.c, t, h, 1)
                    if s > 1:
                        step_failed(f, t, h, s)
            else:                          # Gauss-Seidel: inputs from the latest outputs
                for f, ovr, obuf, no, ivr, ibuf, ni, links in gs_seq:
                    push(f, ivr, ibuf, ni, links)
                    s = f.f_step(f.c, t, h, 1)
                    if s > 1:
                        step_failed(f, t, h, s)
                    pull(f, ovr, obuf, no)
            t = t_next
            if gs_seq is None:
                exchange()
            if bar is not None and k % check == 0:
                bar(t, t_end)
        check_outputs(t)
        record(t)
        if bar is not None:
            bar(t_end, t_end)
    finally:
        if bar is not None and not callable(progress):
            bar.close()
    return result()


def _positions(f, variables) -> dict:
    """Where each variable's values start in a buffer of them all (an FMI 3.0 array: all its values)."""
    out, k = {}, 0
    for v in variables:
        out[v] = k
        k += f.size(v)
    return out


def _element_names(f, var) -> list:
    """The recorded columns of a variable: its name, or name[i] / name[i,j] for an FMI 3.0 array."""
    dims = [int(d.start) for d in getattr(f.vars[var], "dimensions", None) or []]
    if not dims:
        return [var]
    if len(dims) == 1:
        return [f"{var}[{i + 1}]" for i in range(dims[0])]
    return [f"{var}[{i + 1},{j + 1}]" for i in range(dims[0]) for j in range(dims[1])]
