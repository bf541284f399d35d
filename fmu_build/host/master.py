"""A fixed-step co-simulation master over fmpy's FMU2Slave and FMU3Slave (``ptes cosim``): FMI 2.0
and FMI 3.0 co-simulation FMUs, also mixed; an FMI 3.0 array is connected as a whole and
recorded as name[i] / name[i,j].

    from fmu_build.host.master import CoSimulation
    sim = CoSimulation({"ctrl": "PTESController.fmu", "plant": "DelayedQuadraticMap.fmu"},
                       [("ctrl.theta", "plant.theta"), ("plant.y", "ctrl.y")])
    res = sim.run(t_end=100.0, step=1e-4, every=100)       # res.t, res["ctrl.theta_hat"]

Stepping order (Jacobi with feedthrough resolution). The communication points
are t_k = t_start + k h (computed, not accumulated; the last step is shortened
to end at t_end). At each t_k, with every FMU at t_k:

  1. read the outputs of the FMUs whose outputs do not depend on their inputs
     (ModelStructure/Outputs ``dependencies=""``, e.g. the controllers);
  2. for the FMUs with direct feedthrough, in topological order: set their
     inputs, then read their outputs (an algebraic loop is an error);
  3. set the inputs of the remaining FMUs;
  4. record the row for t_k (every ``every``-th point, and the last one);
  5. call doStep(t_k, t_{k+1} - t_k) on every FMU, in the order given.

So every FMU advances over [t_k, t_{k+1}] with inputs sampled at t_k, as in a
Jacobi scheme; how an FMU continues its input over the step is its own business
(this project's FMUs extrapolate, see docs/engine.md section 9 and docs/fmu.md section 4). For the scalar
KHV loop (no feedthrough at all) this is exactly fmpy's ``simulate_ssp`` order.

``order="gauss-seidel"`` (the FMUs in the order given) or a sequence of instance
names steps the FMUs one after the other instead (Gauss-Seidel): after the
exchange at t_start, at each t_k every FMU in turn gets its inputs from the
latest outputs, steps to t_{k+1} and gives its outputs, so an FMU later in the
sequence receives the outputs of the earlier ones at t_{k+1}. Rows record the
outputs at t_k, inputs as received for the step before. The loop delay this adds,
and the controller parameter ``master_order`` that removes it: docs/theory.md section 11.

Errors: unknown instances or variables, connections that are not
output -> input, inputs connected twice and inputs left unconnected raise
``CoSimError`` before anything is instantiated; a failing FMI call raises
``CoSimError`` with the FMU's own log messages.

Divergence: an output read at a communication point that is not finite stops the
run there with ``CoSimDiverged`` (a CoSimError and a blocks DivergenceError), naming
the time, the instance and the variable, its ``result`` the records before that
point. So does a discarded doStep (fmi2Discard, fmi3Discard) after which the FMU's outputs are not finite
(this project's FMUs stop a step at a non-finite state that way); its time is the
FMU's last successful time where it gives one, else the step's end.
"""
from __future__ import annotations

import math
import time as _time
import numpy as np

from blocks.result import Result
from blocks.suggest import did_you_mean
from systems.studies.cli_tools import Progress

from fmu_build.runtime import hostfix
from fmu_build.host.master_instance import (REAL, STATUS, CoSimDiverged, CoSimError, _Fmu, _Log, _split,
                                            step_sequence)

hostfix.install()


class CoSimulation:
    """FMUs by instance name, connections (output -> input) and parameter values.

    fmus: {instance: path}; connections: [("a.out", "b.in"), ...];
    parameters: {"a.name": value}; inputs: {"a.in": constant} for inputs fed by no
    connection; echo: print FMU warnings/errors to stderr as they come; order: "jacobi"
    (default), "gauss-seidel" (the FMUs in the order given) or the instance names in the
    Gauss-Seidel order (a list, or one string "plant,ctrl").
    """

    def __init__(self, fmus: dict, connections, parameters: dict | None = None,
                 inputs: dict | None = None, echo: bool = False, order="jacobi"):
        if not fmus:
            raise CoSimError("no FMUs given")
        self.log = _Log(echo)
        self.fmus = {name: _Fmu(name, path, self.log) for name, path in fmus.items()}
        self.order = list(self.fmus)
        self.sequence = step_sequence(order, self.order)
        self.parameters = dict(parameters or {})
        self.inputs = dict(inputs or {})
        self.connections = []
        fed = {}
        for src, dst in connections:
            si, sv = self._resolve(src, "output")
            di, dv = self._resolve(dst, "input")
            if (di, dv) in fed:
                raise CoSimError(f"input {dst} is connected twice (from {fed[(di, dv)]} and {src})")
            for name, var in ((src, self.fmus[si].vars[sv]), (dst, self.fmus[di].vars[dv])):
                if var.type not in REAL:
                    raise CoSimError(f"{name} is of type {var.type}; only Real connections are supported")
            if self.fmus[si].size(sv) != self.fmus[di].size(dv):
                raise CoSimError(f"{src} has {self.fmus[si].size(sv)} values but {dst} has {self.fmus[di].size(dv)}")
            fed[(di, dv)] = src
            self.connections.append((si, sv, di, dv))
        for ref in self.inputs:
            di, dv = self._resolve(ref, "input")
            if (di, dv) in fed:
                raise CoSimError(f"input {ref} is both connected (from {fed[(di, dv)]}) and given a value")
            fed[(di, dv)] = "a constant"
        missing = [f"{n}.{v.name}" for n, f in self.fmus.items() for v in f.md.modelVariables
                   if v.causality == "input" and (n, v.name) not in fed]
        if missing:
            raise CoSimError(f"unconnected input(s): {', '.join(missing)} (connect them, or give "
                             "them a constant value with inputs={...})")
        for ref in self.parameters:
            inst, var = _split(ref)
            if inst not in self.fmus:
                raise CoSimError(f"unknown instance {inst!r} in parameter {ref}"
                                 f"{did_you_mean(inst, self.order)}; instances: {self.order}")
            v = self.fmus[inst].variable(var, "parameter")
            if v.causality not in ("parameter", "input") or v.variability == "constant":
                raise CoSimError(f"{ref} is a {v.causality} ({v.variability}), not a settable parameter")
        self._plan()

    def _resolve(self, ref: str, causality: str) -> tuple:
        inst, var = _split(ref)
        if inst not in self.fmus:
            raise CoSimError(f"unknown instance {inst!r} in {ref}{did_you_mean(inst, self.order)}; "
                             f"instances: {self.order}")
        v = self.fmus[inst].variable(var, causality)
        if v.causality != causality:
            art = "an" if v.causality[0] in "aeiou" else "a"
            raise CoSimError(f"{ref} is {art} {v.causality}, not an {causality}: a connection goes "
                             "from an output to an input")
        return inst, var

    def _plan(self):
        """Order of output evaluation at a communication point (feedthrough FMUs topologically)."""
        ft = [n for n in self.order if self.fmus[n].feedthrough]
        deps = {n: {si for si, _, di, _ in self.connections if di == n and self.fmus[si].feedthrough}
                for n in ft}
        done, seq = set(), []
        while len(seq) < len(ft):
            ready = [n for n in ft if n not in done and deps[n] <= done]
            if not ready:
                loop = [n for n in ft if n not in done]
                raise CoSimError(f"algebraic loop through the feedthrough FMUs {loop}: their outputs "
                                 "depend on their inputs and on each other")
            for n in ready:
                done.add(n)
                seq.append(n)
        self.free_order = [n for n in self.order if not self.fmus[n].feedthrough]
        self.ft_order = seq

    # --- running -----------------------------------------------------------------------
    def run(self, t_end: float, step: float, t_start: float = 0.0, record=None, every: int = 1,
            progress=False) -> Result:
        """Simulate [t_start, t_end] with communication step ``step``.

        record: list of "inst.var" (default: every output of every FMU);
        every: record every ``every``-th communication point (and the last);
        progress: True for a progress bar on stderr, or a callable progress(t, t_end).
        """
        t_end, step, t_start = float(t_end), float(step), float(t_start)
        if not (math.isfinite(step) and step > 0):
            raise CoSimError(f"step = {step!r} must be a finite number > 0")
        if not (math.isfinite(t_end) and t_end > t_start):
            raise CoSimError(f"t_end = {t_end!r} must be finite and > t_start = {t_start!r}")
        every = int(every)
        if every < 1:
            raise CoSimError(f"every = {every!r} must be an integer >= 1")
        if record is None:
            record = [f"{n}.{v.name}" for n, f in self.fmus.items() for v in f.md.modelVariables
                      if v.causality == "output"]
        rec = []
        for ref in record:
            inst, var = _split(ref)
            if inst not in self.fmus:
                raise CoSimError(f"unknown instance {inst!r} in {ref}{did_you_mean(inst, self.order)}; "
                             f"instances: {self.order}")
            v = self.fmus[inst].variable(var)
            if v.causality not in ("output", "input") or v.type not in REAL:
                raise CoSimError(f"{ref} is not a Real input or output and cannot be recorded")
            rec.append((inst, var))
        n_steps = max(1, int(math.ceil((t_end - t_start) / step - 1e-9)))
        try:
            w0 = _time.perf_counter()
            for f in self.fmus.values():
                f.instantiate()
            self._initialize(t_start)
            w1 = _time.perf_counter()
            res = self._loop(t_start, t_end, step, n_steps, rec, every, progress)
            res.meta.update(setup_s=w1 - w0, loop_s=_time.perf_counter() - w1, steps=n_steps, dt=step)
            return res
        finally:
            for f in self.fmus.values():
                f.close()

    def _initialize(self, t_start):
        sets = []                                  # converted before any FMU starts: a bad value names --set
        for ref, value in list(self.parameters.items()) + list(self.inputs.items()):
            inst, var = _split(ref)
            f = self.fmus[inst]
            setter, conv = f.setter(var)
            try:
                values = [conv(x) for x in np.ravel(value)] if conv is float else [conv(value)]   # arrays: all values
            except (TypeError, ValueError):
                raise CoSimError(f"--set {ref}={value}: {value!r} is not a number ({ref} is a "
                                 f"{f.vars[var].type} variable)") from None
            sets.append((f, ref, value, setter, var, values))
        for f in self.fmus.values():
            f.start(t_start)
        for f, ref, value, setter, var, values in sets:
            f.call(f"setting {ref} = {value!r}", setter, [f.vars[var].valueReference], values)
        for f in self.fmus.values():
            f.exit_initialization()

    def _loop(self, t_start, t_end, step, n_steps, rec, every, progress) -> Result:
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        fmus = self.fmus
        names = list(fmus)
        # value buffers: per FMU, the outputs read (connected or recorded) and the inputs set
        outs = {n: [] for n in names}
        ins = {n: [] for n in names}
        for si, sv, di, dv in self.connections:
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
        for ref, value in self.inputs.items():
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
                rec_src += [(None, float(x)) for x in np.ravel(self.inputs[f"{inst}.{var}"])]
        n_rows = n_steps // every + 2
        data = np.empty((n_rows, len(rec_src)))
        tt = np.empty(n_rows)
        row = 0

        free_seq = [plan[n] for n in self.free_order]
        ft_seq = [plan[n] for n in self.ft_order]
        step_seq = [plan[n] for n in self.order]
        gs_seq = [plan[n] for n in self.sequence] if self.sequence else None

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
            return Result(tt[:row].copy(), cols, {"messages": list(self.log.messages), "units": units})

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
