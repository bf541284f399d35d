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

Errors: unknown instances or variables, connections that are not output -> input
or whose types or sizes differ, inputs connected twice and inputs left unconnected
(a parameter value for an input makes it a constant) raise ``CoSimError`` before
anything is instantiated; a failing FMI call raises ``CoSimError`` with the FMU's log.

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

from fmu_build.runtime import hostfix
from fmu_build.host.master_instance import (REAL, CoSimDiverged, CoSimError, _Fmu, _Log, _split,
                                            step_sequence, type_kind)
from fmu_build.host.master_loop import step_loop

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
            types = (self.fmus[si].vars[sv].type, self.fmus[di].vars[dv].type)
            if type_kind(types[0]) != type_kind(types[1]):
                raise CoSimError(f"type mismatch: {src} is {types[0]} but {dst} is {types[1]}")
            if types[0] not in REAL:
                raise CoSimError(f"{src} -> {dst} is of type {types[0]}; only Real connections are supported")
            if self.fmus[si].size(sv) != self.fmus[di].size(dv):
                raise CoSimError(f"{src} has {self.fmus[si].size(sv)} values but {dst} has {self.fmus[di].size(dv)}")
            fed[(di, dv)] = src
            self.connections.append((si, sv, di, dv))
        for ref in [r for r in self.parameters if self._is_input(r)]:     # a value for an input: a constant
            self.inputs[ref] = self.parameters.pop(ref)
        for ref in self.inputs:
            di, dv = self._resolve(ref, "input")
            if (di, dv) in fed:
                raise CoSimError(f"input {ref} is both connected (from {fed[(di, dv)]}) and given a value")
            fed[(di, dv)] = "a constant"
        missing = [f"{n}.{v.name}" + (f" (start {v.start})" if v.start is not None else "")
                   for n, f in self.fmus.items() for v in f.md.modelVariables
                   if v.causality == "input" and (n, v.name) not in fed]
        if missing:
            raise CoSimError(f"unconnected input(s): {', '.join(missing)}: connect each (--connect FROM=TO) "
                             "or give it a constant value (--set INST.INPUT=VALUE; inputs={...})")
        for ref in self.parameters:
            inst, var = _split(ref)
            if inst not in self.fmus:
                raise CoSimError(f"unknown instance {inst!r} in parameter {ref}"
                                 f"{did_you_mean(inst, self.order)}; instances: {self.order}")
            v = self.fmus[inst].variable(var, "parameter")
            if v.causality not in ("parameter", "input") or v.variability == "constant":
                raise CoSimError(f"{ref} is a {v.causality} ({v.variability}), not a settable parameter")
        self._plan()

    def _is_input(self, ref: str) -> bool:
        inst, var = _split(ref)
        f = self.fmus.get(inst)
        return f is not None and var in f.vars and f.vars[var].causality == "input"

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
            res = step_loop(self, t_start, t_end, step, n_steps, rec, every, progress)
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
