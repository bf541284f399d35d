"""The pythonfmu slave shared by every FMU of this project: a thin adapter, no maths.

One instance owns one ``Simulator`` of the diagram that the FMU's model (its build
record ``RECORD``, ``fmu_build.runtime.record``) builds from the FMU parameters, and its ``CoSimPort``: a doStep copies the held
input sample into the port and makes one compiled call (sample history, step
polynomial, integration). Everything the future depends on (the simulator's two
state arrays with every delay buffer and the time, the input samples, the held
input, the parameters, the FMI state) is in the FMU state.

FMI statuses. pythonfmu 0.7.0 maps a Python callback that raises to fmi2Fatal
(there is no path to fmi2Error) and, in doing so, drops one reference to the
instance, its class and its log queue more than it owns (the destructor drops
them again); its doStep says fmi2OK (True) or fmi2Discard (False), nothing else.
Every message is logged with the status its call returns. So:
  * a refused call (a call the FMI 2.0 state machine forbids in the current
    state, an unknown value reference, a variable of another type, setting an
    output, a fixed parameter after initialisation, invalid parameters at
    exitInitializationMode, a stop time before the start) logs a fatal message
    naming what was wrong and raises: fmi2Fatal, with the references given back
    first (``fmi_guard``), so the instance stays intact and fmi2FreeInstance
    frees it cleanly;
  * doStep never raises: a non-finite input, a wrong start time, a bad step, a
    step past the stop time or of more than ``step_rules.MAX_STEPS`` internal
    steps (the C FMUs: fmi2Error) or doStep outside stepping mode is logged and
    gives fmi2Discard with nothing changed, so a master may fix the cause and
    retry; a step whose state goes non-finite stops at that time
    (blocks.engine.divergence), logs the time, the block and the state, and gives
    fmi2Discard too (the outputs are those of that time);
  * what the C FMUs say with fmi2Warning (the first step longer than the
    model's ``comm_checks`` allow, a Gamma guard acting; a non-finite input set,
    which the C FMUs discard) is logged with fmi2OK, the status of the call, in
    the category logStatusWarning;
  * a corrupt serialized state (its checksum, ``state_codec``) is found by
    fmi2DeSerializeFMUstate (called on the class, so no instance could be named)
    and reported, and refused, by the fmi2SetFMUstate that tries to use it.
"""
from __future__ import annotations

import math
import traceback

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from fmu_build.runtime import hostfix, models
from fmu_build.runtime.bundle_check import check_bundle, use_bundle_cache
from fmu_build.runtime.description import complete_description
from fmu_build.runtime.fmi_guard import FMUCallRefused, fmi_callback
from fmu_build.runtime.record import spec_from_record
from fmu_build.runtime.slave_state import SlaveState
from fmu_build.runtime.slave_vars import SlaveVariables
from fmu_build.runtime.step_rules import coarse_warning, step_refusal

#: the package this module was imported under ("ptes_<model>_<hash>" inside an FMU)
PACKAGE = __name__.rsplit(".", 3)[0] if __name__.count(".") >= 3 else None

if PACKAGE is not None:
    hostfix.install_in_python_host()      # the FMU protects a Python host's exit itself

_RUNTIME: tuple = ()


def _runtime() -> tuple:
    """(CoSimPort, GuardMonitor, kernel_ship): what a build needs, imported at the first
    instantiation, after the bundle check. A master may delete the extracted FMU (the
    package's folder) while the package stays imported, so a later lazy import would fail."""
    global _RUNTIME
    if not _RUNTIME:
        from blocks.engine.cosim_port import CoSimPort
        from blocks.engine.guards import GuardMonitor

        from fmu_build.runtime import kernel_ship
        _RUNTIME = (CoSimPort, GuardMonitor, kernel_ship)
    return _RUNTIME


def _diverged_code() -> int:
    from blocks.engine.cosim_kernel import DIVERGED    # loaded with CoSimPort (_runtime)

    return DIVERGED


class PTESSlave(SlaveState, SlaveVariables, Fmi2Slave):
    """Base of the generated FMU classes; a subclass sets MODEL, RECORD (and BUNDLE)."""

    MODEL: str = ""
    RECORD: dict = {}       # the build record (model, --set settings, feedthrough); {}: the project's MODEL
    BUNDLE: str = ""        # build hash; "" when run unbundled from the source tree

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author, self.version, self.license = "khv-ptes", "0.1.0", "MIT"
        self._shipped = None                   # path of the shipped C kernel (kernel_ship)
        if PACKAGE is not None and kwargs.get("resources"):
            manifest = check_bundle(kwargs["resources"], PACKAGE)
            use_bundle_cache(manifest)
            self._shipped = _runtime()[2].register(kwargs["resources"], PACKAGE, manifest)
        _runtime()
        spec = self.spec = spec_from_record(self.RECORD or {"model": {"builtin": self.MODEL}}, PACKAGE)
        self.modelName = spec.name
        self.description = spec.description
        t0, t1, h = spec.default_experiment
        self.default_experiment = DefaultExperiment(start_time=t0, stop_time=t1, step_size=h)
        self._vals: list = []                  # value of every parameter/input, by value reference
        self._kind: list = []                  # "parameter" | "input" | "output" per reference
        self._param_vr: dict = {}              # FMI name -> vr (parameters)
        self._in_vr: list = []
        self._out_vr: list = []
        for v in spec.variables:
            self._register(v)
        self._nvr = len(self._vals)
        self._in_pos = {vr: i for i, vr in enumerate(self._in_vr)}
        self._u = [self._vals[vr] for vr in self._in_vr]
        self._width = len(self._in_vr)
        self._t_start = t0
        self._t_stop = None                    # the stop time of fmi2SetupExperiment, if defined
        self._warned = False                   # the coarse-step warning was given
        self._bad = None                       # (name, value) of a non-finite input
        self._failed = None                    # reason after an unexpected error in a step
        self._set_phase("instantiated")
        self._drop_sim()

    def _set_phase(self, phase: str):
        self._phase = phase
        self._can_get = phase != "instantiated"
        self._can_set_input = phase != "terminated"
        self._update_ready()

    def _drop_sim(self):
        self._sim = self._built = self._port = self._C = self._cosim = self._sim_params = None
        self._guard, self._watch, self._watch_seen = None, (), []
        self._src = [-1] * len(self._vals)     # per vr: index of an output in the state array
        self._item = None
        self._ft = False                       # output depends on the input at the same instant
        self._dirty = False                    # ... and the input changed since it was computed
        self._update_ready()

    def _update_ready(self):
        self._ready = (getattr(self, "_sim", None) is not None and self._phase == "stepping"
                       and self._bad is None and self._failed is None)

    def _refuse(self, msg: str):
        self.log(msg, Fmi2Status.fatal)      # logged with the status the call returns (pythonfmu: fatal)
        raise FMUCallRefused(msg)

    # --- the model description (adds what pythonfmu 0.7.0 leaves out) ---------------
    def to_xml(self, model_options=dict()):
        can_get, self._can_get = self._can_get, True      # pythonfmu reads the start values
        try:
            root = super().to_xml(model_options)
        finally:
            self._can_get = can_get
        return complete_description(root, self.spec, [v.name for v in self.vars.values()])

    # --- life cycle -------------------------------------------------------------------
    def _expect(self, call: str, *phases):
        if self._phase not in phases:
            self._refuse(f"{call} is not allowed in {self._phase} mode (only in "
                         f"{' or '.join(phases)} mode)")

    @fmi_callback
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._expect("fmi2SetupExperiment", "instantiated")
        if not math.isfinite(start_time):
            self._refuse(f"fmi2SetupExperiment: start time {start_time!r} must be finite")
        if stop_time is not None and not (math.isfinite(stop_time) and stop_time >= start_time):
            self._refuse(f"fmi2SetupExperiment: stop time {stop_time!r} must be finite and >= the start time "
                         f"{float(start_time)!r}")
        self._t_start = float(start_time)
        self._t_stop = None if stop_time is None else float(stop_time)

    @fmi_callback
    def enter_initialization_mode(self):
        self._expect("fmi2EnterInitializationMode", "instantiated")
        self._set_phase("initialization")

    @fmi_callback
    def exit_initialization_mode(self):
        self._expect("fmi2ExitInitializationMode", "initialization")
        self._ensure_sim_or_refuse("fmi2ExitInitializationMode")
        self._set_phase("stepping")

    @fmi_callback
    def terminate(self):
        self._expect("fmi2Terminate", "stepping")
        self._set_phase("terminated")

    def _param_values(self) -> dict:
        return {name: self._vals[vr] for name, vr in self._param_vr.items()}

    def _build(self, params: dict):
        """Validate the parameters and build the simulator (raises ValueError naming one)."""
        CoSimPort, GuardMonitor, kernel_ship = _runtime()
        built = self.spec.build(models.collect(self.spec, params))
        sim = kernel_ship.choose_simulator(built.diagram, built.dt, self._t_start, self._shipped,
                                           lambda m: self.log(m, Fmi2Status.ok))
        port = CoSimPort(sim, self.spec.input_names, built.input_mode, built.delay_only, built.sample_lag)
        lay = sim.layout
        src = [-1] * len(self._vals)
        k = 0
        for port_name, width in self.spec.output_ports:
            off, n = lay.out[port_name]
            if n != width:
                raise RuntimeError(f"output {port_name} has {n} values, expected {width}")
            for j in range(n):
                src[self._out_vr[k]] = lay.os + off + j
                k += 1
        self._sim, self._built, self._sim_params = sim, built, dict(params)
        self._port, self._C, self._cosim = port, port.buffer, sim.module.cosim_step
        self._sample = port.sample
        monitor = GuardMonitor(sim)
        self._guard = monitor if monitor.watches else None   # controllers with a Gamma filter
        self._watch = tuple(monitor.offsets)
        self._src, self._item = src, sim.F.item
        self._watch_seen = [self._item(o) for o in self._watch]
        self._ft = bool(built.feedthrough)
        self._pset, self._dt = built.params, float(built.dt)
        self._h_quiet = 0.0                    # the longest step known to pass the comm_checks
        self._update_ready()
        self._refresh_feedthrough()

    def _ensure_sim_or_refuse(self, what: str):
        params = self._param_values()
        if self._sim is not None and params == self._sim_params:
            return
        try:
            self._build(params)
        except ValueError as e:
            self._refuse(f"invalid parameter: {e} ({what})")
        except Exception as e:
            self._refuse(f"{what}: building the model failed: {type(e).__name__}: {e}\n"
                         f"{traceback.format_exc()}")

    def _refresh_feedthrough(self):
        """Outputs at the current time for the input now set (set_inputs re-evaluates them)."""
        if self._sim is not None and all(math.isfinite(u) for u in self._u):
            self._port.hold(self._u)
        self._dirty = False

    def do_step(self, current_time, step_size):
        try:
            coarse = None
            if self._ready and 0.0 < step_size < math.inf and (
                    step_size > self._h_quiet or self._t_stop is not None):
                why = step_refusal(current_time, step_size, self._dt, self._t_stop)
                if why is not None:
                    self.log(f"doStep(t = {current_time!r}, h = {step_size!r}) rejected: {why}", Fmi2Status.discard)
                    return False
                if not self._warned and step_size > self._h_quiet:
                    coarse = coarse_warning(self._pset, current_time, step_size)
                    if coarse is None:
                        self._h_quiet = step_size
            if self._ready:
                sim, C = self._sim, self._C
                if self._width == 1:
                    self._sample[0] = self._u[0]
                else:
                    self._sample[:] = self._u
                r = self._cosim(sim.F, sim.I, sim.REC, C, current_time, step_size)
                if r == 0:
                    if coarse is not None:     # told once, when the step went on; pythonfmu's doStep
                        self._warned = True    # cannot say fmi2Warning: OK, category warning
                        self.log(coarse, Fmi2Status.ok, "logStatusWarning")
                    self._dirty = self._ft
                    w = self._watch
                    for k in range(len(w)):
                        if self._item(w[k]) != self._watch_seen[k]:
                            self._report_guard()
                            break
                    return True
                return self._reject(current_time, step_size, r)
            return self._reject(current_time, step_size, None)
        except Exception as e:
            self._failed = f"{type(e).__name__}: {e}"
            self._update_ready()
            self.log(f"doStep(t = {current_time!r}, h = {step_size!r}) failed: {self._failed}\n"
                     f"{traceback.format_exc()}", Fmi2Status.discard)
            return False

    def _report_guard(self):
        for msg in self._guard.poll(check_finite=False):
            self.log(msg, Fmi2Status.ok, "logStatusWarning")     # the step returns fmi2OK
        self._watch_seen = [self._item(o) for o in self._watch]

    def _reject(self, t, h, code) -> bool:
        if self._phase != "stepping":
            why = {"instantiated": "doStep before fmi2ExitInitializationMode",
                   "initialization": "doStep before fmi2ExitInitializationMode",
                   "terminated": "doStep after fmi2Terminate"}[self._phase]
        elif self._bad is not None:
            why = f"input {self._bad[0]} = {self._bad[1]!r} is not finite (state left unchanged)"
        elif self._failed is not None:
            why = (f"an earlier step failed ({self._failed}); restore a state with "
                   "fmi2SetFMUstate or reset the FMU")
        elif not (0.0 < h < math.inf):
            why = f"communication step h = {h!r} must be a finite number > 0"
        elif code == _diverged_code():
            self.log(f"doStep(t = {t!r}, h = {h!r}) stopped: {self._port.explain(code, t)}",
                     Fmi2Status.discard)
            return False
        elif code not in (None, 1):
            why = self._port.explain(code, t) + " (state left unchanged)"
        else:
            why = (f"the step starts at t = {t!r} but the FMU is at t = {self._sim.t!r} "
                   "(doStep must start at the last communication point)")
        self.log(f"doStep(t = {t!r}, h = {h!r}) rejected: {why}", Fmi2Status.discard)
        return False
