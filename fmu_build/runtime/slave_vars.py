"""The FMU variables of the slave: registration, fmi2Get/Set of every type, the refusals.

A mixin of ``PTESSlave`` (``fmu_build.runtime.slave``). Every parameter and input value is
in ``_vals`` by value reference; an output is read from the simulator's state array
(``_src``: its index, -1 for none). The hot paths (all inputs set at once, finite; outputs
read in stepping mode) skip the checks; everything else goes through them and is refused
with a message naming the variable (``_refuse``: fmi2Fatal under pythonfmu 0.7.0).
"""
from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from fmu_build.runtime import models
from fmu_build.runtime.fmi_guard import fmi_callback, hold_refs, vr_text


class SlaveVariables:
    """Mixin of ``PTESSlave``: the variables and their fmi2Get/Set calls."""

    def _register(self, v: models.Var):
        vr = len(self._vals)
        caus = {"parameter": Fmi2Causality.parameter, "input": Fmi2Causality.input,
                "output": Fmi2Causality.output}[v.causality]
        if v.causality == "parameter":
            var_kw = dict(variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact)
            self._param_vr[v.name] = vr
        elif v.causality == "input":
            var_kw = dict(variability=Fmi2Variability.continuous)
            self._in_vr.append(vr)
        else:
            var_kw = dict(variability=Fmi2Variability.continuous, initial=Fmi2Initial.calculated)
            self._out_vr.append(vr)
        self._vals.append(v.start if v.start is not None else 0.0)
        self._kind.append(v.causality)
        cls = String if v.vtype == "String" else Real
        # pythonfmu reads the getters for the start values of the model description
        var = cls(v.name, causality=caus, description=v.description or None,
                  getter=lambda vr=vr: self._vals[vr],
                  setter=lambda x, vr=vr, vtype=v.vtype: self._set_one(vr, x, vtype),
                  **var_kw)
        self.register_variable(var, nested=False)

    def _var(self, vr, vtype: str):
        """The variable of a value reference of this type, or a refusal naming it."""
        if not (isinstance(vr, int) and 0 <= vr < self._nvr):
            self._refuse(f"unknown value reference {vr_text(vr)} (this FMU has 0..{self._nvr - 1})")
        var = self.vars[vr]
        is_string = isinstance(var, String)
        if is_string != (vtype == "String"):
            self._refuse(f"{var.name} (value reference {vr}) is a {'String' if is_string else 'Real'} "
                         f"variable, not a {vtype} one: use fmi2{'Get/SetString' if is_string else 'Get/SetReal'}")
        return var

    def _set_one(self, vr: int, x, vtype: str = "Real"):
        name = self._var(vr, vtype).name
        kind = self._kind[vr]
        if kind == "input":
            if not self._can_set_input:
                self._refuse(f"input {name} cannot be set after fmi2Terminate")
            x = float(x)
            self._vals[vr] = x
            self._u[self._in_pos[vr]] = x
            if not math.isfinite(x):
                self._bad = (name, x)
                self.log(f"input {name} = {x!r} is not finite: the next doStep is "
                         "rejected and the state is left unchanged", Fmi2Status.ok, "logStatusWarning")
            elif self._bad is not None and all(math.isfinite(u) for u in self._u):
                self._bad = None
            self._dirty = self._ft
            self._update_ready()
        elif kind == "parameter":
            if self._phase not in ("instantiated", "initialization"):
                self._refuse(f"parameter {name} is fixed: it can be set only before "
                             f"fmi2ExitInitializationMode (refused {x!r}; it stays {self._vals[vr]!r})")
            self._vals[vr] = str(x) if vtype == "String" else float(x)
            if self._sim is not None:
                self._drop_sim()               # rebuilt with the new value when needed
        else:
            self._refuse(f"output {name} cannot be set")

    def _check_get(self, what: str):
        if not self._can_get:
            self._refuse(f"{what} before fmi2EnterInitializationMode: the FMI 2.0 standard allows "
                         "reading values only from initialization mode on")

    def get_real(self, vrs):
        try:
            if self._dirty:
                self._refresh_feedthrough()
            src, item, n = self._src, self._item, self._nvr
            out = []
            for r in vrs:
                i = src[r] if 0 <= r < n else -2
                if i < 0:
                    return self._get_real_slow(vrs)
                out.append(item(i))
            return out
        except BaseException:
            hold_refs(self)
            raise

    def _get_real_slow(self, vrs):
        """get_real with every check: phase, value references, types, outputs in initialization."""
        self._check_get("fmi2GetReal")
        for r in vrs:
            self._var(r, "Real")
            if self._kind[r] == "output" and self._src[r] < 0 and self._phase == "initialization":
                self._ensure_sim_or_refuse("fmi2GetReal of an output")
        src, vals = self._src, self._vals
        item = self._item
        return [item(src[r]) if src[r] >= 0 else vals[r] for r in vrs]

    def set_real(self, vrs, values):
        try:
            if vrs == self._in_vr and self._bad is None and self._can_set_input:
                ok = True
                for x in values:
                    ok = ok and x - x == 0.0       # finite
                if ok:                             # the hot path: all inputs at once, finite
                    vals, u = self._vals, self._u
                    for k, vr in enumerate(vrs):
                        vals[vr] = u[k] = values[k]
                    self._dirty = self._ft
                    return
            for vr, x in zip(vrs, values):
                self._set_one(vr, x)
        except BaseException:
            hold_refs(self)
            raise

    @fmi_callback
    def get_string(self, vrs):
        self._check_get("fmi2GetString")
        for vr in vrs:
            self._var(vr, "String")
        return [self._vals[vr] for vr in vrs]

    @fmi_callback
    def set_string(self, vrs, values):
        for vr, x in zip(vrs, values):
            self._set_one(vr, x, "String")

    def _no_such_type(self, vtype: str, vrs):
        if vrs:
            self._refuse(f"this FMU has no {vtype} variables (value references "
                         f"{', '.join(vr_text(v) for v in vrs)} asked)")
        return []

    @fmi_callback
    def get_integer(self, vrs):
        return self._no_such_type("Integer", vrs)

    @fmi_callback
    def get_boolean(self, vrs):
        return self._no_such_type("Boolean", vrs)

    @fmi_callback
    def set_integer(self, vrs, values):
        self._no_such_type("Integer", vrs)

    @fmi_callback
    def set_boolean(self, vrs, values):
        self._no_such_type("Boolean", vrs)

