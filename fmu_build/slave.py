"""The pythonfmu slave shared by every FMU of this project: a thin adapter, no maths.

One instance owns one ``Simulator`` of the diagram that ``models.get_spec(MODEL)``
builds from the FMU parameters. Per doStep it records the input sample, gives
the simulator the input polynomial for the step and advances it once
(``blocks.engine.input_hold.CoSimPort.step``: what ``Simulator.set_inputs`` +
``Simulator.advance`` do, minus their per-call Python cost). Everything the future depends on (the
simulator's two state arrays with all delay buffers and the time, the input
sample history, the held input, the parameters) is in the FMU state.

Failure policy (pythonfmu 0.7.0 turns any Python exception into fmi2Fatal and
drops the instance, so exceptions are caught here):
  * doStep: errors are logged (fmi2Error category) and the step returns
    fmi2Discard; a non-finite input or a wrong start time rejects the step
    before anything changes, so the master may fix the input and retry.
  * exitInitializationMode: an invalid parameter is logged with the
    validator's message (it names the parameter) and the call fails. Raising
    is the only way a Python callback can fail there, so the status is fmi2Fatal.
  * instantiation fails (logged, fmi2Instantiate returns NULL) when the bundled
    code is not the code this FMU was built with (see ``check_bundle``).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import traceback
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from . import models

#: the package this module was imported under ("ptes_<model>_<hash>" inside an FMU)
PACKAGE = __name__.rsplit(".", 2)[0] if __name__.count(".") >= 2 else None
STATE_MAGIC = b"PTES-FMU-STATE\x01"
UNITS = {"s": {"s": 1}, "rad/s": {"rad": 1, "s": -1}, "1/s": {"s": -1}, "1": {}}


class BundleError(RuntimeError):
    """The code that would run is not the code this FMU was built with."""


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


#: files of this bundle verified so far in this process: real path -> sha256. A module
#: stays in sys.modules after the folder it was loaded from is deleted (masters remove
#: their extracted FMUs), so its content is vouched for by the check made at load time.
_verified: dict = {}


def _vouch(path, digest) -> bool:
    """Is the file at ``path`` (as loaded) this digest, now or when it was checked?"""
    key = os.path.realpath(path)
    if os.path.isfile(key):
        data = Path(key).read_bytes()
        ok = hashlib.sha256(data).hexdigest() == digest
        if ok:
            _verified[key] = digest
            _keep_source(str(path), data)
        return ok
    return _verified.get(key) == digest


def _keep_source(path: str, data: bytes) -> None:
    """Put a verified bundled file into linecache for good (mtime None: never invalidated).

    The engine names compiled kernels by the source of the block functions
    (inspect.getsource). A master deletes an FMU's extracted folder when it is
    done with it while the bundled modules stay imported; without the cached
    source the next instance of the same FMU in this process would get no
    source, hence an uncacheable kernel, hence a fresh compile.
    """
    import linecache

    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return
    lines = text.splitlines(keepends=True)
    for key in {path, os.path.normpath(path), os.path.realpath(path)}:
        linecache.cache[key] = (len(data), None, lines, key)


def check_bundle(resources: str, package: str) -> dict:
    """Refuse to run anything but this FMU's own bundled code; return the manifest.

    The bundled packages live under a name unique to the FMU and its code
    (``ptes_<model>_<hash>``), so a host's own ``blocks``/``systems`` never
    shadow them. Two further checks: every bundled file still has the hash
    recorded at build time, and every module already imported under the
    bundle's name (say from another copy of the same FMU) has that content too.
    """
    root = Path(resources) / package
    try:
        manifest = json.loads((root / "MANIFEST.json").read_text())
    except (OSError, ValueError) as e:
        raise BundleError(f"cannot read the bundle manifest {root / 'MANIFEST.json'}: {e}") from None
    files = manifest["files"]
    for rel, digest in files.items():
        f = os.path.join(resources, package, *rel.split("/"))
        if not os.path.isfile(f):
            raise BundleError(f"bundled file {package}/{rel} is missing from {root}")
        if not _vouch(f, digest):
            raise BundleError(f"bundled file {package}/{rel} differs from the one this FMU was built "
                              f"with (sha256 {_sha256(f)[:12]} != {digest[:12]}); rebuild the FMU")
    script = manifest.get("script")
    if script:
        mod = sys.modules.get(script["module"])
        paths = [os.path.join(resources, script["file"])]
        if mod is not None and getattr(mod, "__file__", None):
            paths.append(Path(mod.__file__))
        for path in paths:
            if not _vouch(path, script["sha256"]):
                raise BundleError(f"FMU entry script {path} differs from the one this FMU was "
                                  "built with; rebuild the FMU")
    here = os.path.realpath(root)
    for name, mod in list(sys.modules.items()):
        if name != package and not name.startswith(package + "."):
            continue
        f = getattr(mod, "__file__", None)
        if f is None:
            continue
        path = os.path.realpath(f)
        if path.startswith(here + os.sep):
            continue
        parts = name.split(".")[1:]
        rel = "/".join(parts + (["__init__.py"] if os.path.basename(path) == "__init__.py" else []))
        rel = rel or "__init__.py"
        if not rel.endswith(".py"):
            rel += ".py"
        if rel not in files or not _vouch(path, files[rel]):
            raise BundleError(f"module {name} is already imported in this process from {path}, "
                              f"which is not this FMU's bundled {package}/{rel}; refusing to run "
                              "other code (use a fresh process or rebuild the FMU)")
    return manifest


def state_to_bytes(state: dict) -> bytes:
    """Serialise an FMU state: a JSON header, then the raw array bytes (no pickle)."""
    arrays = [(k, np.ascontiguousarray(v)) for k, v in state.items() if isinstance(v, np.ndarray)]
    meta = {k: v for k, v in state.items() if not isinstance(v, np.ndarray)}
    header = json.dumps({"meta": meta,
                         "arrays": [[k, a.dtype.str, list(a.shape)] for k, a in arrays]}).encode()
    return b"".join([STATE_MAGIC, len(header).to_bytes(8, "little"), header]
                    + [a.tobytes() for _, a in arrays])


def state_from_bytes(data: bytes) -> dict:
    data = bytes(data)
    if not data.startswith(STATE_MAGIC):
        raise ValueError("not a serialized state of this project's FMUs")
    pos = len(STATE_MAGIC)
    n = int.from_bytes(data[pos:pos + 8], "little")
    header = json.loads(data[pos + 8:pos + 8 + n].decode())
    pos += 8 + n
    state = dict(header["meta"])
    for key, dtype, shape in header["arrays"]:
        if dtype not in ("<f8", "<i8"):
            raise ValueError(f"serialized state array {key!r} has unsupported dtype {dtype}")
        count = int(np.prod(shape)) if shape else 1
        nbytes = count * 8
        if pos + nbytes > len(data):
            raise ValueError("serialized state is truncated")
        state[key] = np.frombuffer(data, dtype=dtype, count=count, offset=pos).reshape(shape).copy()
        pos += nbytes
    if pos != len(data):
        raise ValueError("serialized state has trailing bytes")
    return state


class PTESSlave(Fmi2Slave):
    """Base of the generated FMU classes; a subclass sets MODEL (and BUNDLE)."""

    MODEL: str = ""
    BUNDLE: str = ""        # build hash; "" when run unbundled from the source tree
    author = "khv-ptes"
    version = "0.1.0"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._manifest = None
        if PACKAGE is not None and kwargs.get("resources"):
            self._manifest = check_bundle(kwargs["resources"], PACKAGE)
            _use_bundle_cache(self._manifest)
        spec = self.spec = models.get_spec(self.MODEL)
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
        self._in_pos = {vr: i for i, vr in enumerate(self._in_vr)}
        self._in0 = self._in_vr[0]
        self._u = [self._vals[vr] for vr in self._in_vr]
        self._width = len(self._in_vr)
        self._t_start = t0
        self._initialized = False
        self._in_init = False
        self._bad = None                       # (name, value) of a non-finite input
        self._failed = None                    # reason after an unexpected error in a step
        self._drop_sim()

    def _drop_sim(self):
        self._sim = self._built = self._hist = self._port = self._sim_params = None
        self._guard = None
        self._src = [-1] * len(self._vals)     # per vr: index of an output in the state array
        self._F = np.zeros(1)
        self._item = self._F.item
        self._ft = False                       # output depends on the input at the same instant
        self._dirty = False                    # ... and the input changed since it was computed
        self._update_ready()

    def _update_ready(self):
        self._ready = self._sim is not None and self._bad is None and self._failed is None

    # --- variables ------------------------------------------------------------------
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
        if v.vtype == "String":
            var = String(v.name, causality=caus, description=v.description or None,
                         getter=lambda vr=vr: self._vals[vr],
                         setter=lambda x, vr=vr: self.set_value(vr, x), **var_kw)
        else:
            var = Real(v.name, causality=caus, description=v.description or None,
                       getter=lambda vr=vr: self.get_real([vr])[0],
                       setter=lambda x, vr=vr: self.set_value(vr, x), **var_kw)
        self.register_variable(var, nested=False)

    def set_value(self, vr: int, x):
        kind = self._kind[vr]
        if kind == "input":
            x = float(x)
            self._vals[vr] = x
            self._u[self._in_pos[vr]] = x
            if not math.isfinite(x):
                self._bad = (self.vars[vr].name, x)
                self.log(f"input {self.vars[vr].name} = {x!r} is not finite: the next doStep is "
                         "rejected and the state is left unchanged", Fmi2Status.error)
            elif self._bad is not None and all(math.isfinite(u) for u in self._u):
                self._bad = None
            self._dirty = self._ft
            self._update_ready()
        elif kind == "parameter":
            if self._initialized:
                self.log(f"parameter {self.vars[vr].name} is fixed after initialization; "
                         f"ignoring the new value {x!r}", Fmi2Status.error)
                return
            self._vals[vr] = x if isinstance(self.vars[vr], String) else float(x)
            if self._sim is not None:
                self._drop_sim()               # rebuilt with the new value when needed
        else:
            self.log(f"cannot set output {self.vars[vr].name}", Fmi2Status.error)

    def get_real(self, vrs):
        if self._dirty:
            self._refresh_feedthrough()
        src, item, vals = self._src, self._item, self._vals
        out = []
        for r in vrs:
            i = src[r]
            if i >= 0:
                out.append(item(i))
            elif self._kind[r] == "output" and self._in_init:
                self._ensure_sim()             # outputs asked in initialization mode
                return self.get_real(vrs)
            else:
                x = vals[r]
                if x.__class__ is not float:
                    return super().get_real(vrs)   # raises the TypeError naming the variable
                out.append(x)
        return out

    def set_real(self, vrs, values):
        if self._bad is None and vrs == self._in_vr:
            ok = True
            for x in values:
                ok = ok and math.isfinite(x)
            if ok:                             # the hot path: all inputs at once, finite
                vals = self._vals
                for vr, x in zip(vrs, values):
                    vals[vr] = x
                self._u[:] = values
                self._dirty = self._ft
                return
        for vr, x in zip(vrs, values):
            self.set_value(vr, x)

    # --- the model description (adds what pythonfmu 0.7.0 leaves out) ---------------
    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        names = [v.name for v in self.vars.values()]
        used = set()
        for elem, v in zip(root.find("ModelVariables"), self.spec.variables):
            if v.unit is not None and v.vtype == "Real":
                elem.find("Real").set("unit", v.unit)
                used.add(v.unit)
        if used:
            units = Element("UnitDefinitions")
            for name in sorted(used):
                u = SubElement(units, "Unit", name=name)
                if UNITS[name]:
                    SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
            root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = SubElement(structure, "Outputs")
        plant = self.spec.role == "plant"
        deps = " ".join(str(names.index(v.name) + 1) for v in self.spec.inputs) if plant else ""
        for v in self.spec.outputs:
            # a plant's output depends on its input when D = 0 (declared for every D, which is
            # conservative); a controller's outputs are states or functions of time only
            SubElement(outputs, "Unknown", index=str(names.index(v.name) + 1), dependencies=deps)
        initial = SubElement(structure, "InitialUnknowns")
        for v in self.spec.outputs:
            SubElement(initial, "Unknown", index=str(names.index(v.name) + 1))
        return root

    # --- life cycle -------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t_start = float(start_time)

    def enter_initialization_mode(self):
        self._in_init = True

    def _param_values(self) -> dict:
        return {name: self._vals[vr] for name, vr in self._param_vr.items()}

    def _build(self, params: dict):
        """Validate the parameters and build the simulator (raises ValueError naming one)."""
        from blocks.engine.input_hold import CoSimPort
        from blocks.engine.simulator import Simulator
        from systems.guards import GuardMonitor

        built = self.spec.build(models.collect(self.spec, params))
        sim = Simulator(built.diagram, built.dt, t0=self._t_start)
        port = CoSimPort(sim, self.spec.input_port, built.input_mode, built.delay_only)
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
        self._port, self._hist = port, port.history
        monitor = GuardMonitor(sim)
        self._guard = monitor if monitor.watches else None   # controllers with a Gamma filter
        self._src, self._F, self._item = src, sim.F, sim.F.item
        self._ft = bool(built.feedthrough)
        self._update_ready()
        self._refresh_feedthrough()

    def _ensure_sim(self):
        params = self._param_values()
        if self._sim is None or params != self._sim_params:
            self._build(params)

    def _refresh_feedthrough(self):
        """Outputs at the current time for the input now set (set_inputs re-evaluates them)."""
        if self._sim is not None and all(math.isfinite(u) for u in self._u):
            self._port.hold(self._u)
        self._dirty = False

    def exit_initialization_mode(self):
        try:
            self._ensure_sim()
        except ValueError as e:
            self.log(f"invalid parameter: {e}", Fmi2Status.error)
            raise
        except Exception as e:
            self.log(f"initialization failed: {type(e).__name__}: {e}\n{traceback.format_exc()}",
                     Fmi2Status.error)
            raise
        self._initialized = True
        self._in_init = False

    def do_step(self, current_time, step_size):
        if self._ready:
            try:
                if self._port.step(current_time, step_size, self._u):
                    self._dirty = self._ft
                    if self._guard is not None:
                        for msg in self._guard.poll(check_finite=False):
                            self.log(msg, Fmi2Status.warning)
                    return True
            except Exception as e:
                self._failed = f"{type(e).__name__}: {e}"
                self._update_ready()
                self.log(f"doStep(t = {current_time!r}, h = {step_size!r}) failed: {self._failed}\n"
                         f"{traceback.format_exc()}", Fmi2Status.error)
                return False
        return self._reject(current_time, step_size)

    def _reject(self, t, h) -> bool:
        if self._sim is None:
            why = "doStep before exitInitializationMode"
        elif self._bad is not None:
            why = f"input {self._bad[0]} = {self._bad[1]!r} is not finite (state left unchanged)"
        elif self._failed is not None:
            why = (f"an earlier step failed ({self._failed}); restore a state with "
                   "fmi2SetFMUstate or reset the FMU")
        elif not (0.0 < h < math.inf):
            why = f"communication step h = {h!r} must be a finite number > 0"
        else:
            why = (f"the step starts at t = {t!r} but the FMU is at t = {self._sim.t!r} "
                   "(doStep must start at the last communication point)")
        self.log(f"doStep(t = {t!r}, h = {h!r}) rejected: {why}", Fmi2Status.error)
        return False

    # --- FMU state ----------------------------------------------------------------------
    def _get_fmu_state(self):
        try:
            state = {"model": self.MODEL, "bundle": self.BUNDLE, "t_start": self._t_start,
                     "params": self._param_values(), "u": list(self._u), "vals": list(self._vals),
                     "initialized": self._initialized, "in_init": self._in_init,
                     "failed": self._failed, "bad": list(self._bad) if self._bad else None}
            if self._sim is not None:
                F, I = self._sim.get_state()
                state.update(F=F, I=I, sim_params=self._sim_params, hist=self._hist.get_state(),
                             dirty=self._dirty)
            return state
        except Exception as e:
            self.log(f"fmi2GetFMUstate failed: {type(e).__name__}: {e}", Fmi2Status.error)
            raise

    def _set_fmu_state(self, state):
        try:
            if state.get("model") != self.MODEL or state.get("bundle") != self.BUNDLE:
                raise ValueError(f"the state belongs to {state.get('model')!r} (build "
                                 f"{state.get('bundle')!r}), not to this {self.MODEL!r} "
                                 f"(build {self.BUNDLE!r})")
            vals = list(state["vals"])
            if len(vals) != len(self._vals):
                raise ValueError("the state has the wrong number of variables")
            self._t_start = float(state["t_start"])
            self._bad = tuple(state["bad"]) if state["bad"] else None
            self._failed = state["failed"]
            if "F" in state:
                if self._sim is None or state["sim_params"] != self._sim_params \
                        or self._sim.t0 != self._t_start:
                    self._build(dict(state["sim_params"]))
                self._sim.set_state((state["F"], state["I"]))
                self._hist.set_state(state["hist"])
                if self._guard is not None:
                    self._guard.reset()
                self._dirty = bool(state["dirty"])
            else:
                self._drop_sim()
            self._vals = vals
            self._u = [float(x) for x in state["u"]]
            self._initialized = bool(state["initialized"])
            self._in_init = bool(state["in_init"])
            self._update_ready()
        except Exception as e:
            self.log(f"fmi2SetFMUstate failed: {type(e).__name__}: {e}", Fmi2Status.error)
            raise

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(data) -> dict:
        return state_from_bytes(data)


_cache_set = False


def _use_bundle_cache(manifest: dict):
    """Compiled kernels go to a cache folder keyed by the hash of the bundled blocks/ code.

    The engine names a kernel by its generated source and its block functions,
    not by the helpers those call; a folder per blocks/ version means machine
    code compiled from other code (the host's, another build's) is never
    loaded, while FMUs built from the same blocks/ share their kernels.
    """
    global _cache_set
    if _cache_set:
        return
    from blocks.engine import compiler

    base = compiler.cache_dir
    folder = f"fmu-blocks-{manifest['blocks_hash'][:16]}"
    compiler.cache_dir = lambda: base() / folder
    _cache_set = True
