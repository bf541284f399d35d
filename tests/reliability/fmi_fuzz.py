"""FMI call-sequence fuzzing with hypothesis' stateful testing (run in a child process): FMI 2.0
FMUs through fmi_harness, FMI 3.0 ones (``fmi`` 3) through fmi_harness3, which gives them the
same scalar interface (the rules and labels speak FMI 2.0; the model knows what FMI 3.0 allows
besides: reading start values when instantiated, the start time given at initialization).

Every example is one FMU instance's life: instantiate, then up to ``steps`` random calls
among setupExperiment, enter/exitInitializationMode, set/get of every variable (and of
unknown or wrongly typed value references), doStep with odd step sizes and start
times, get/set/free/serialize/deserialize (also corrupted) FMU state, reset,
terminate, free, and a second instance living next to it; the teardown frees what is left.

A reference model of the FMI 2.0 co-simulation state machine and of the FMU's
documented behaviour predicts the allowed statuses:
  * a legal call with valid arguments must return fmi2OK (doStep too, or fmi2Warning for a
    step longer than the dither tolerates);
  * exitInitializationMode must fail exactly when the parameters are invalid (ground
    truth: the same ``fmu_build.runtime.models`` spec builder the FMU runs);
  * a bad input, a bad step size or a wrong start time: doStep fmi2Discard/fmi2Error,
    nothing changes, and the master can go on;
  * an unknown or wrongly typed value reference, corrupt serialized state, a state of
    another model: fmi2Error/fmi2Fatal (never fmi2OK);
  * set_state restores the outputs bit for bit; reset restores the defaults.
  * a corrupt serialized state may deserialize (fmi2DeSerializeFMUstate is called on
    the class and cannot name an instance) but fmi2SetFMUstate must refuse it.
Calls the standard forbids in the current state are made too; they must not crash or
hang and must not return fmi2OK (counted in ``illegal``). The exception is
fmi2SetFMUstate with a state the model lost track of (not a standard violation).
After fmi2Fatal nothing but fmi2FreeInstance is called, and that must free cleanly
(pythonfmu 0.7.0 drops the instance's references twice after a fatal; the slave
gives them back, see fmu_build/runtime/slave.py).
"""
from __future__ import annotations

import gc
import math
import random
import time
import traceback
from collections import Counter

import numpy as np
from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, rule, run_state_machine_as_test

from fmi_fuzz_state import StateRules
from fmi_harness import DISCARD, ERROR, FATAL, OK, STATUS, WARNING, FMULib

NAN, INF = float("nan"), float("inf")

#: value choices per parameter key (valid and invalid mixed; validity is decided by the builder)
CHOICES = {
    "T_star": [40.0, 45.0, 4.0, 1.0, NAN],
    "D": [5.0, 0.0, 0.5, -1.0, 5e-5],
    "a": [0.5, 0.3, 0.0, 2.0],
    "omega": [1000.0, 1500.0, 10.0],
    "theta0": [-5.0, 0.0, 3.0],
    "z0": [0.1, 0.0],
    "Gamma0": [-0.9, -2.0, 0.0],
    "dt": [1e-4, 2.5e-4, 0.0, 1e-3, NAN],
    "y_star": [5.0, -1.0],
    "theta_star": [2.0, 0.0],
    "H_star": [-0.8, 0.8, 0.0],
    "theta_history": [-5.0, 1.0],
}
CIRCLE = [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (0.5, 0.5)]
MODES = ["extrapolate", "hold", "cubic", "quintic"]
INPUTS = [1.0, -3.5, 4.2, 20.0, NAN, INF, -INF]
STEPS = [1e-3, 1e-4, 3.7e-4, 2.5e-3, 1e-7, 1e-2, 0.0, -1e-3, NAN, INF]
STARTS = ["now", "now", "now", "now", "ahead", "behind", "rounding"]

#: deviations of the FMU found by this fuzzer and reported; counted instead of failing, so
#: that the fuzzing goes on to find others. (label prefix, status) -> description
KNOWN: dict = {}


class Ctx:
    lib: FMULib = None
    spec = None
    collect = None
    count = 0
    steps_done = 0
    calls = Counter()
    statuses = Counter()
    illegal = Counter()
    logged = Counter()   # (status returned, status logged, category) of every message of a call
    known = Counter()
    skipped = 0
    kind = "python"      # "c": a standalone C FMU (a refusal is fmi2Error and changes no phase)
    d_default = None     # the C FMU's D at build time (D > 0 or D = 0 is fixed in it)
    fmi = 2              # 3: an FMI 3.0 FMU through fmi_harness3 (start values readable when
                         # instantiated; the start time goes with fmi3EnterInitializationMode)


CTX = Ctx()


def _same(a, b):
    return len(a) == len(b) and all((x == y) or (x != x and y != y) for x, y in zip(a, b))


class FMIMachine(StateRules, RuleBasedStateMachine):

    def __init__(self):
        super().__init__()
        CTX.count += 1
        self.lib = CTX.lib
        self.name = f"fz{CTX.count}"
        self.inst = self.lib.instantiate(self.name)
        assert self.inst is not None, "fmi2Instantiate returned NULL"
        self.live_states = []
        self._fresh()

    # --- the reference model ------------------------------------------------------
    def _fresh(self):
        lib = self.lib
        self.phase = "inst"            # inst | init | step | term | error | fatal | freed
        self.defined = True
        self.t = 0.0
        self.params = {v.name: (v.start if v.type == "String" else float(v.start))
                       for v in lib.md.modelVariables if v.causality == "parameter"}
        self.inputs = {v.name: float(v.start) if v.start is not None else 0.0
                       for v in lib.md.modelVariables if v.causality == "input"}

    def _params_valid(self) -> bool:
        try:
            CTX.spec.build(CTX.collect(CTX.spec, dict(self.params)))
            return True
        except ValueError:
            return False

    def _snapshot(self):
        return dict(phase=self.phase, defined=self.defined, t=self.t, params=dict(self.params),
                    inputs=dict(self.inputs), outputs=self._outputs() if self.phase in ("step", "term")
                    and self.defined else None)

    def _restore(self, snap):
        self.phase, self.defined, self.t = snap["phase"], snap["defined"], snap["t"]
        self.params, self.inputs = dict(snap["params"]), dict(snap["inputs"])

    def _outputs(self):
        st_, vals = self.inst.get_real([self.lib.vr[n] for n in self.lib.names("output")])
        assert st_ == OK, (st_, self.inst.messages()[-3:])
        return vals

    def _tail(self):
        return " | ".join(self.inst.messages()[-3:])

    def _call(self, label, fn, allowed=(OK,), legal=True, side_effect=True, strict=True, gate=0):
        """Make one call unless the instance is gone; check its status against the model.

        An illegal call must not return fmi2OK (unless strict=False: the model cannot tell)."""
        if self.phase in ("fatal", "freed"):
            return None
        if not legal and strict and gate:
            CTX.skipped += 1       # a refusal ends the instance's life (fmi2Fatal): 1 in 4 made
            return None
        phase = self.phase
        n_log = len(self.inst.log)
        out = fn()
        status = out[0] if isinstance(out, tuple) else out
        self._check_logged(label, status, n_log)
        CTX.calls[label] += 1
        CTX.statuses[(label, STATUS.get(status, str(status)))] += 1
        assert status in STATUS, f"{label}: status {status} is not an fmi2Status"
        if not legal:
            CTX.illegal[(label, phase, STATUS[status])] += 1
            assert not (strict and status == OK), \
                f"{label} is not allowed in phase {phase} but returned fmi2OK; log: {self._tail()}"
            if status == OK and side_effect:
                self.defined = False
        elif self.defined and status not in allowed:
            known = KNOWN.get((label, status))
            assert known, (f"{label} in phase {phase}: got {STATUS[status]}, allowed "
                           f"{[STATUS[a] for a in allowed]}; log: {self._tail()}")
            CTX.known[known] += 1
            if side_effect or label.startswith("fmi2setReal"):
                self.defined = False
        if status == FATAL:
            self.phase = "fatal"
        elif status == ERROR and legal and CTX.kind != "c":
            self.phase = "error"
        return out

    def _check_logged(self, label, status, since):
        """Every message of the call is logged with the status it returns, in that status's
        category (logAll for fmi2OK; a pythonfmu FMU's doStep cannot say fmi2Warning: its warnings
        come with fmi2OK in logStatusWarning; after a refusal pythonfmu adds a fatal line of its own,
        without a category)."""
        for st_, cat, msg in self.inst.log[since:]:
            CTX.logged[(STATUS.get(status, str(status)), STATUS.get(st_, str(st_)), cat)] += 1
            assert st_ == status, f"{label} returned {STATUS.get(status)} but logged {STATUS.get(st_)}: {msg[:300]}"
            expected = {"logAll", "logStatusWarning"} if status == OK else {f"logStatus{STATUS[status]}"}
            if status == FATAL and CTX.kind == "python":
                expected.add("")     # pythonfmu's own line after a raise ("Fatal py exception ...")
            assert cat in expected, f"{label}: status {STATUS[status]} logged in category {cat!r}: {msg[:300]}"

    # --- rules ------------------------------------------------------------------------
    @initialize(how=st.sampled_from(["full"] * 2 + ["small"] * 6 + ["none", "setup", "enter"]),
                mode=st.integers(0, 2))
    def start(self, how, mode):
        """Most lives start with the ordinary initialisation (so that stepping gets explored)."""
        if how == "none":
            return
        self.setup_experiment(0.0)
        if how == "setup":
            return
        self.enter_init()
        if how == "enter":
            return
        if how == "small":        # short delays: small states, fast serialisation
            small_d = 0.0 if "T_star" in self.params and CTX.kind != "c" else 0.5   # C: D > 0 is fixed
            for key, value in (("D", small_d), ("T_star", 4.0)):
                if key in self.params:
                    self.inst.set_real([self.lib.vr[key]], [value])
                    self.params[key] = value
        self.set_input_mode(mode % 2)
        self.exit_init()

    @rule(n=st.integers(1, 6), pick=st.integers(0, 3))
    def run_steps(self, n, pick):
        """A few ordinary communication steps with a finite input."""
        if self.phase != "step" or not self.defined:
            return
        for _ in range(n):
            for name in self.lib.names("input"):
                self.set_input(pick, self.lib.names("input").index(name))
            self.do_step("now", (1e-3, 2.5e-3, 1e-2, 3.7e-4)[pick])

    @rule(start=st.sampled_from([0.0, 0.0, 1.0, -2.0]), gate=st.integers(0, 3))
    def setup_experiment(self, start, gate=0):
        if CTX.fmi == 3:            # no such call: the harness keeps it for enter_init
            self.inst.setup(start)
            return
        legal = self.phase == "inst"
        # outside 'inst' the FMU only records the start time for a later build: no effect now
        st_ = self._call("fmi2SetupExperiment", lambda: self.inst.setup(start), legal=legal, gate=gate,
                         side_effect=False)
        if st_ == OK and self.phase in ("inst", "init"):     # in 'init' the FMU still takes it
            self.t = start

    @rule(gate=st.integers(0, 3))
    def enter_init(self, gate=0):
        legal = self.phase == "inst"
        if self._call("fmi2EnterInitializationMode", self.inst.enter_init, legal=legal, gate=gate,
                      side_effect=False) == OK and legal:
            self.phase = "init"
            if CTX.fmi == 3:
                self.t = self.inst.start

    @rule(gate=st.integers(0, 3))
    def exit_init(self, gate=0):
        legal = self.phase == "init"
        valid = self._params_valid() if legal else True
        st_ = self._call("fmi2ExitInitializationMode", self.inst.exit_init,
                         allowed=(OK,) if valid else (ERROR, FATAL), legal=legal, gate=gate,
                         side_effect=self.phase not in ("step", "term"))
        if st_ == OK and legal and self.defined:
            self.phase = "step"

    @rule(key=st.sampled_from(sorted(CHOICES)), pick=st.integers(0, 9), gate=st.integers(0, 3))
    def set_parameter(self, key, pick, gate=0):
        names = [n for n in self.params if n == key]
        if not names:
            return
        value = CHOICES[key][pick % len(CHOICES[key])]
        legal = self.phase in ("inst", "init")
        vr = self.lib.vr[key]
        structural = (CTX.kind == "c" and key == "D" and math.isfinite(value) and value >= 0
                      and (value > 0) != (CTX.d_default > 0))       # refused by the C FMU
        st_ = self._call("fmi2SetReal(parameter)", lambda: self.inst.set_real([vr], [value]),
                         allowed=(ERROR,) if structural else (OK,), legal=legal, gate=gate,
                         side_effect=False)
        if st_ == OK and legal:
            self.params[key] = value

    @rule(which=st.sampled_from(["zeta0", "xi0"]), pick=st.integers(0, 3), gate=st.integers(0, 3))
    def set_circle(self, which, pick, gate=0):
        names = [f"{which}_1", f"{which}_2"]
        if names[0] not in self.params:
            return
        value = CIRCLE[pick]
        legal = self.phase in ("inst", "init")
        vrs = [self.lib.vr[n] for n in names]
        if self._call("fmi2SetReal(parameter)", lambda: self.inst.set_real(vrs, list(value)),
                      legal=legal, gate=gate, side_effect=False) == OK and legal:
            self.params.update(zip(names, value))

    @rule(pick=st.integers(0, len(MODES) - 1), gate=st.integers(0, 3))
    def set_input_mode(self, pick, gate=0):
        legal = self.phase in ("inst", "init")
        vr = self.lib.vr["input_mode"]
        if self._call("fmi2SetString", lambda: self.inst.set_string([vr], [MODES[pick]]),
                      legal=legal, gate=gate, side_effect=False) == OK and legal:
            self.params["input_mode"] = MODES[pick]

    @rule(pick=st.integers(0, len(INPUTS) - 1), which=st.integers(0, 7), gate=st.integers(0, 3))
    def set_input(self, pick, which, gate=0):
        names = self.lib.names("input")
        name = names[which % len(names)]
        legal = self.phase in ("inst", "init", "step")
        # the C FMUs refuse a non-finite input with fmi2Discard (the input keeps its value); the
        # pythonfmu FMUs take it and reject the next doStep
        refused = CTX.kind == "c" and not math.isfinite(INPUTS[pick])
        if self._call("fmi2SetReal(input)", lambda: self.inst.set_real([self.lib.vr[name]], [INPUTS[pick]]),
                      allowed=(DISCARD,) if refused else (OK,), legal=legal, gate=gate,
                      side_effect=False) == OK and legal:
            self.inputs[name] = INPUTS[pick]

    @rule(which=st.integers(0, 99), gate=st.integers(0, 3))
    def set_output(self, which, gate=0):
        outs = self.lib.names("output")
        vr = self.lib.vr[outs[which % len(outs)]]
        # FMI 2.0 forbids setting an output; the FMU logs an error and refuses it
        self._call("fmi2SetReal(output)", lambda: self.inst.set_real([vr], [1.0]), legal=False, gate=gate,
                   side_effect=False)

    @rule(which=st.integers(0, 99), gate=st.integers(0, 3))
    def get_reals(self, which, gate=0):
        reals = self.lib.names(vtype="Real")
        names = [reals[which % len(reals)], reals[(which * 7 + 3) % len(reals)]]
        outs = set(self.lib.names("output"))
        legal = self.phase in ("init", "step", "term", "error") or (
            CTX.fmi == 3 and self.phase == "inst" and not outs & set(names))     # start values
        allowed = (OK,)
        if self.phase == "init" and outs & set(names) and not self._params_valid():
            allowed = (ERROR, FATAL)     # outputs in initialisation mode need valid parameters
        out = self._call("fmi2GetReal", lambda: self.inst.get_real([self.lib.vr[n] for n in names]),
                         allowed=allowed, legal=legal, gate=gate, side_effect=False)
        if out is None or out[0] != OK or not self.defined:
            return
        for n, v in zip(names, out[1]):
            if n in self.params:
                assert _same([v], [self.params[n]]), f"{n} reads {v}, set to {self.params[n]}"

    @rule(gate=st.integers(0, 3))
    def get_string(self, gate=0):
        legal = self.phase in ("init", "step", "term", "error") or (CTX.fmi == 3 and self.phase == "inst")
        out = self._call("fmi2GetString", lambda: self.inst.get_string([self.lib.vr["input_mode"]]),
                         legal=legal, gate=gate, side_effect=False)
        if out is not None and out[0] == OK and self.defined:
            assert out[1] == [self.params["input_mode"]]

    @rule(gate=st.integers(0, 3), vr=st.sampled_from([9999, 2 ** 31 - 1, -1, "type"]),
          op=st.sampled_from(["getReal", "setReal", "getString", "setString"]))
    def bad_reference(self, gate, vr, op):
        """An unknown value reference (9999, 2^31 - 1, 0xFFFFFFFF) or one of the wrong type.
        Gated (1 in 4) because the expected fmi2Fatal ends the instance's life."""
        if gate:
            return
        if vr == "type":
            vr = self.lib.vr["input_mode"] if op in ("getReal", "setReal") else \
                self.lib.vr[self.lib.names(vtype="Real")[0]]
            label = f"fmi2{op}(wrong type)"
        else:
            vr, label = vr % 2 ** 32, f"fmi2{op}(unknown vr {vr % 2 ** 32})"
        fn = {"getReal": lambda: self.inst.get_real([vr]),
              "setReal": lambda: self.inst.set_real([vr], [1.0]),
              "getString": lambda: self.inst.get_string([vr]),
              "setString": lambda: self.inst.set_string([vr], ["hold"])}[op]
        self._call(label, fn, allowed=(ERROR, FATAL), side_effect=False)

    @rule(start=st.sampled_from(STARTS), h=st.sampled_from(STEPS))
    def do_step(self, start, h):
        t = {"now": self.t, "ahead": self.t + 0.5, "behind": self.t - 1e-3,
             "rounding": self.t + 1e-13}[start]
        legal = self.phase == "step"
        good = (start in ("now", "rounding") and 0 < h < INF
                and all(math.isfinite(u) for u in self.inputs.values()))
        # a good step longer than the dither tolerates: fmi2Warning, the first time (the step goes on)
        st_ = self._call("fmi2DoStep", lambda: self.inst.do_step(t, h),
                         allowed=(OK, WARNING) if good else (DISCARD, ERROR), legal=legal)
        if st_ is None or not legal or not self.defined:
            return
        if st_ in (OK, WARNING):
            self.t = t + h
            out = self._outputs()
            assert all(math.isfinite(v) for v in out), f"non-finite outputs {out} after a good step"
            CTX.steps_done += 1

    @rule(start=st.sampled_from(STARTS), h=st.sampled_from(STEPS))
    def do_step_again(self, start, h):
        self.do_step(start, h)

    @rule(n=st.integers(1, 6), pick=st.integers(0, 3))
    def run_steps_again(self, n, pick):
        self.run_steps(n, pick)

    @rule()
    def reset(self):
        legal = self.phase not in ("fatal", "freed")
        if self._call("fmi2Reset", self.inst.reset, legal=legal) == OK:
            self._fresh()

    @rule(gate=st.integers(0, 3))
    def terminate(self, gate=0):
        legal = self.phase == "step"
        if self._call("fmi2Terminate", self.inst.terminate, legal=legal, gate=gate, side_effect=False) == OK \
                and legal:
            self.phase = "term"

    @rule()
    def free_instance(self):
        if self.phase == "freed":
            return
        self._free()

    @rule()
    def second_instance(self):
        """Another instance lives and dies next to this one without disturbing it."""
        if self.phase in ("fatal", "freed"):
            return
        before = self._outputs() if self.phase in ("step", "term") and self.defined else None
        other = self.lib.instantiate(self.name + "_b")
        assert other is not None
        try:
            assert other.init(0.0) == OK, other.messages()
            assert other.do_step(0.0, 1e-3) in (OK, WARNING), other.messages()   # 1e-3: coarse
        finally:
            other.free()
        CTX.calls["second instance"] += 1
        if before is not None:
            assert self._outputs() == before, "a second instance changed this instance's outputs"

    def _free(self):
        if self.phase != "fatal":
            for ptr in self.live_states:
                self.inst.free_state(ptr)
        self.live_states = []
        self.inst.free()
        CTX.calls["fmi2FreeInstance"] += 1
        self.phase = "freed"

    def teardown(self):
        if self.phase != "freed":
            self._free()
        if CTX.count % 25 == 0:
            gc.collect()


def fuzz(spec: dict) -> dict:
    """spec: fmu, unzip, model, examples, steps, seed, foreign (a serialized state of another
    model or '')."""
    from fmu_build.runtime import builtin, models

    CTX.spec = builtin.get_spec(spec["model"])
    CTX.fmi = spec.get("fmi", 2)
    if CTX.fmi == 3:             # the scalars named as in FMI 2.0, grouped into the FMI 3.0 arrays
        from fmi_harness3 import FMULib3
        from fmu_build.cgen.contract import fmi3_variables
        scalars = [(m.name, v.vr, e) for v in fmi3_variables(CTX.spec)[1:] for e, m in enumerate(v.members)]
        CTX.lib = FMULib3(spec["fmu"], spec.get("unzip"), scalars)
    else:
        CTX.lib = FMULib(spec["fmu"], spec.get("unzip"))
    CTX.collect = models.collect
    CTX.kind = spec.get("kind", "python")
    if CTX.kind == "c":          # the C FMU recognises another model's state when deserializing
        StateRules.foreign_allowed = (OK, ERROR)
    CTX.d_default = float(CTX.lib.vars["D"].start) if "D" in CTX.lib.vars else 0.0
    if spec.get("foreign"):
        with open(spec["foreign"], "rb") as fh:
            StateRules.foreign_blob = fh.read()
    random.seed(spec["seed"])
    np.random.seed(spec["seed"] % 2 ** 32)
    t0 = time.perf_counter()
    failure = None
    try:
        run_state_machine_as_test(FMIMachine, settings=settings(
            max_examples=spec["examples"], stateful_step_count=spec["steps"], deadline=None,
            database=None, derandomize=False, phases=[Phase.generate, Phase.shrink],
            suppress_health_check=list(HealthCheck), print_blob=False))
    except Exception:
        failure = traceback.format_exc()[-6000:]
    gc.collect()
    return {"sequences": CTX.count, "calls": sum(CTX.calls.values()), "good_steps": CTX.steps_done,
            "seconds": time.perf_counter() - t0, "failure": failure,
            "statuses": {f"{k[0]} -> {k[1]}": v for k, v in sorted(CTX.statuses.items())},
            "illegal": {f"{k[0]} in {k[1]} -> {k[2]}": v for k, v in sorted(CTX.illegal.items())},
            "illegal_skipped": CTX.skipped,
            "logged": {f"{k[0]} | {k[1]} | {k[2]}": v for k, v in sorted(CTX.logged.items())},
            "known": dict(CTX.known)}
