"""A thin FMI 2.0 co-simulation harness over fmpy's raw fmi2 functions.

Unlike ``fmpy.fmi2.FMU2Slave``'s convenience methods it never raises on a
status: every call returns the fmi2Status the FMU gave, and each instance
keeps its own log of (status, category, message) from the logger callback.
The shared library is loaded once per FMU and kept loaded (several instances
may live side by side); nothing here knows the project's code.

    lib = FMULib("PTESController.fmu")
    inst = lib.instantiate("c1")
    inst.setup(0.0); inst.enter_init(); inst.exit_init()
    st = inst.set_real([lib.vr["y"]], [4.0]); st = inst.do_step(0.0, 1e-3)
    st, vals = inst.get_real([lib.vr["theta"]])
    inst.free()
"""
from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path
from ctypes import byref, c_size_t, create_string_buffer

import fmpy.fmi2 as f2
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS = {OK: "OK", WARNING: "Warning", DISCARD: "Discard", ERROR: "Error", FATAL: "Fatal",
          PENDING: "Pending"}


class FMULib:
    """One extracted FMU with its library loaded; instantiate() makes instances."""

    def __init__(self, fmu_path, unzip_dir=None):
        self.path = str(fmu_path)
        self.md = read_model_description(self.path)
        self.unzip_dir = unzip_dir or extract(self.path, tempfile.mkdtemp(prefix="ptes_rel_fmu_"))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.by_vr = {v.valueReference: v for v in self.md.modelVariables}
        self._loader = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                                 modelIdentifier=self.md.coSimulation.modelIdentifier,
                                 instanceName="loader")
        self.fn = self._loader._functions

    def names(self, causality=None, vtype=None):
        return [v.name for v in self.md.modelVariables
                if (causality is None or v.causality == causality)
                and (vtype is None or v.type == vtype)]

    def instantiate(self, name="inst", logging=True):
        inst = Instance(self, name, logging)
        return inst if inst.component else None


class Instance:
    def __init__(self, lib: FMULib, name: str, logging: bool = True):
        self.lib, self.name = lib, name
        self.log: list = []

        def logger(env, inst, status, category, message):
            self.log.append((int(status), (category or b"").decode(errors="replace"),
                             (message or b"").decode(errors="replace")))

        cb = f2.fmi2CallbackFunctions()
        cb.logger = f2.fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = f2.fmi2CallbackAllocateMemoryTYPE(f2.calloc)
        cb.freeMemory = f2.fmi2CallbackFreeMemoryTYPE(f2.free)
        self._cb = cb                       # keep the callbacks alive as long as the instance
        resources = (__import__("pathlib").Path(lib.unzip_dir) / "resources").as_uri()
        self.component = lib.fn["fmi2Instantiate"](name.encode(), f2.fmi2CoSimulation,
                                                   lib.md.guid.encode(), resources.encode(),
                                                   byref(cb), f2.fmi2False,
                                                   f2.fmi2True if logging else f2.fmi2False)
        self.freed = False

    # --- the raw calls: each returns the status (and values where there are some) -------
    def _c(self, fname, *args) -> int:
        return int(self.lib.fn[fname](self.component, *args))

    def setup(self, start=0.0, stop=None, tolerance=None):
        return self._c("fmi2SetupExperiment", f2.fmi2True if tolerance is not None else f2.fmi2False,
                       tolerance or 0.0, float(start),
                       f2.fmi2True if stop is not None else f2.fmi2False, stop or 0.0)

    def enter_init(self):
        return self._c("fmi2EnterInitializationMode")

    def exit_init(self):
        return self._c("fmi2ExitInitializationMode")

    def init(self, start=0.0, reals=None, strings=None):
        """setup + enter + set + exit; returns the status of the first failing call (or OK)."""
        for st in (self.setup(start), self.enter_init()):
            if st != OK:
                return st
        if reals:
            st = self.set_real([self.lib.vr[k] for k in reals], list(reals.values()))
            if st != OK:
                return st
        if strings:
            st = self.set_string([self.lib.vr[k] for k in strings], list(strings.values()))
            if st != OK:
                return st
        return self.exit_init()

    def terminate(self):
        return self._c("fmi2Terminate")

    def reset(self):
        return self._c("fmi2Reset")

    def free(self):
        if not self.freed:
            self.lib.fn["fmi2FreeInstance"](self.component)
            self.freed = True

    def get_real(self, vrs):
        n = len(vrs)
        v = (f2.fmi2ValueReference * n)(*vrs)
        out = (f2.fmi2Real * n)()
        st = self._c("fmi2GetReal", v, n, out)
        return st, list(out)

    def set_real(self, vrs, values):
        n = len(vrs)
        return self._c("fmi2SetReal", (f2.fmi2ValueReference * n)(*vrs), n,
                       (f2.fmi2Real * n)(*[float(x) for x in values]))

    def get_string(self, vrs):
        n = len(vrs)
        out = (f2.fmi2String * n)()
        st = self._c("fmi2GetString", (f2.fmi2ValueReference * n)(*vrs), n, out)
        return st, [None if s is None else s.decode(errors="replace") for s in out]

    def set_string(self, vrs, values):
        n = len(vrs)
        return self._c("fmi2SetString", (f2.fmi2ValueReference * n)(*vrs), n,
                       (f2.fmi2String * n)(*[s.encode() for s in values]))

    def do_step(self, t, h, no_prior=False):
        return self._c("fmi2DoStep", float(t), float(h), f2.fmi2True if no_prior else f2.fmi2False)

    def get_state(self):
        s = f2.fmi2FMUstate()
        st = self._c("fmi2GetFMUstate", byref(s))
        return st, s

    def set_state(self, s):
        return self._c("fmi2SetFMUstate", s)

    def free_state(self, s):
        return self._c("fmi2FreeFMUstate", byref(s))

    def serialize(self, s):
        size = c_size_t()
        st = self._c("fmi2SerializedFMUstateSize", s, byref(size))
        if st != OK:
            return st, b""
        buf = create_string_buffer(size.value)
        st = self._c("fmi2SerializeFMUstate", s, buf, size)
        return st, buf.raw

    def deserialize(self, data: bytes):
        s = f2.fmi2FMUstate()
        buf = create_string_buffer(data, len(data)) if data else create_string_buffer(1)
        st = self._c("fmi2DeSerializeFMUstate", buf, len(data), byref(s))
        return st, s

    # --- conveniences -------------------------------------------------------------
    def reals(self, *names):
        st, vals = self.get_real([self.lib.vr[n] for n in names])
        assert st == OK, (st, self.log[-3:])
        return vals

    def messages(self, since=0):
        return [m for _, _, m in self.log[since:]]


def state_pointer_is_null(s) -> bool:
    return not ctypes.cast(s, ctypes.c_void_p).value


def small_state_blob(lib, path) -> str:
    """A serialized state of one model, fed to the other model's fuzzer as a foreign state."""
    inst = lib.instantiate("foreign")
    reals = {"D": 0.5} if "T_star" not in lib.vr else {"D": 0.0, "T_star": 4.0}
    assert inst.init(0.0, reals=reals) == OK, inst.messages()
    assert inst.do_step(0.0, 1e-3) == OK
    st, s = inst.get_state()
    st2, data = inst.serialize(s)
    assert st == st2 == OK
    inst.free_state(s)
    inst.free()
    Path(path).write_bytes(data)
    return str(path)
