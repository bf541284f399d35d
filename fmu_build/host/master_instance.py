"""One FMU instance of the co-simulation master: model description, raw FMI calls, its log.

FMI 2.0: fmpy's FMU2Slave instantiates the FMU with a logger that routes every message
back to its instance (``componentEnvironment``); the master's hot loop calls the raw
fmi2GetReal/fmi2SetReal/fmi2DoStep pointers kept here. FMI 3.0: fmpy's FMU3Slave, a logger
per instance, and the same three calls over fmi3GetFloat64/fmi3SetFloat64/fmi3DoStep; an
array variable moves as a whole (``size``: its number of values, row-major).
"""
from __future__ import annotations

import shutil
import sys
from ctypes import byref
from pathlib import Path

from blocks.engine.divergence import DivergenceError
from blocks.suggest import did_you_mean

from fmu_build.host.archive import ArchiveError, extract, read_description

STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
REAL = ("Real", "Float64")          # the Real type's name in FMI 2.0 and FMI 3.0


class CoSimError(RuntimeError):
    """A configuration or run-time error of the co-simulation."""


class CoSimDiverged(CoSimError, DivergenceError):
    """An FMU output went non-finite: ``t``, ``block`` (the instance), ``state`` (the
    variable), ``value`` and ``result`` (the records up to t)."""

    words = ("FMU instance", "output")


class _Fmu:
    """One instance: its model description, variables and raw FMI function pointers."""

    def __init__(self, name: str, path, log):
        self.name = name
        self.path = Path(path)
        try:
            self.md = read_description(f"{name}:", self.path)
        except ArchiveError as exc:
            raise CoSimError(str(exc)) from None
        if self.md.fmiVersion not in ("2.0", "3.0") or self.md.coSimulation is None:
            raise CoSimError(f"{name}: {self.path.name} is not an FMI 2.0 or 3.0 co-simulation FMU")
        self.fmi = int(self.md.fmiVersion[0])
        self.call_names = (("fmi2GetReal", "fmi2SetReal", "fmi2DoStep") if self.fmi == 2 else
                           ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep"))
        self.vars = {v.name: v for v in self.md.modelVariables if v.causality != "independent"}
        self.feedthrough = any(u.dependencies is None or len(u.dependencies) > 0
                               for u in self.md.outputs)
        self._log = log
        self.unzip = None
        self.slave = None
        self.c = None
        self.fatal = False        # after fmi2Fatal only the process may still go on; never free it
        self.initialized = False  # fmi2ExitInitializationMode succeeded

    def variable(self, var: str, causality=None):
        v = self.vars.get(var)
        if v is None:
            avail = sorted(n for n, w in self.vars.items() if causality is None or w.causality == causality)
            raise CoSimError(f"{self.name} ({self.path.name}) has no variable {var!r}"
                             f"{did_you_mean(var, avail)}; "
                             f"its {causality or ''} variables: {', '.join(avail)}".replace("  ", " "))
        return v

    def size(self, var: str) -> int:
        """The number of values of a variable (an FMI 3.0 array: the product of its dimensions)."""
        n = 1
        for d in getattr(self.vars[var], "dimensions", None) or []:
            n *= int(d.start)
        return n

    def instantiate(self):
        if self.fmi == 3:
            return self._instantiate3()
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, \
            fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
        from fmpy import calloc, free
        from fmpy.logging import addLoggerProxy

        try:
            self.unzip = str(extract(self.path, label=f"{self.name}:"))
        except ArchiveError as exc:
            raise CoSimError(str(exc)) from None
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=self.name)
        cb = fmi2CallbackFunctions()
        cb.logger = _logger_callback()
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._env = _register_log(self)
        cb.componentEnvironment = self._env
        # fmpy's proxy formats the variadic message; it keeps one Python logger for all
        # FMUs, so the messages are routed back to their instance by componentEnvironment
        addLoggerProxy(byref(cb))
        self._callbacks = cb
        self._instantiate_slave("fmi2Instantiate", callbacks=cb, loggingOn=True)
        f = self.slave._functions
        self.f_get, self.f_set, self.f_step = f["fmi2GetReal"], f["fmi2SetReal"], f["fmi2DoStep"]

    def _instantiate3(self):
        from ctypes import byref

        from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

        try:
            self.unzip = str(extract(self.path, label=f"{self.name}:"))
        except ArchiveError as exc:
            raise CoSimError(str(exc)) from None
        self.slave = FMU3Slave(guid=self.md.instantiationToken, unzipDirectory=self.unzip,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        self._instantiate_slave("fmi3InstantiateCoSimulation", loggingOn=True, logMessage=lambda env, status,
                                category, message: self._on_log(env, self.name.encode(), status, category, message))
        f = self.slave._functions
        get, set_, step = f["fmi3GetFloat64"], f["fmi3SetFloat64"], f["fmi3DoStep"]
        self._last_time = fmi3Float64()          # fmi3DoStep's lastSuccessfulTime
        flags = [byref(fmi3Boolean()) for _ in range(3)] + [byref(self._last_time)]
        self.f_get = lambda c, vr, n, buf: get(c, vr, n, buf, len(buf))
        self.f_set = lambda c, vr, n, buf: set_(c, vr, n, buf, len(buf))
        self.f_step = lambda c, t, h, no_prior: step(c, t, h, bool(no_prior), *flags)

    def _instantiate_slave(self, call: str, **kw):
        try:
            self.slave.instantiate(**kw)
        except Exception as e:
            msg = self._messages()
            self.c = None
            self.close()
            raise CoSimError(f"{self.name}: {call} failed{msg}") from e
        self.c = self.slave.component

    def start(self, t_start: float):
        """Set the start time and enter initialization mode."""
        if self.fmi == 2:
            self.call("fmi2SetupExperiment", self.slave.setupExperiment, None, t_start)
            self.call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)
        else:
            self.call("fmi3EnterInitializationMode", self.slave.enterInitializationMode, None, t_start)

    def exit_initialization(self):
        self.call(f"fmi{self.fmi}ExitInitializationMode", self.slave.exitInitializationMode)
        self.initialized = True

    def setter(self, var: str):
        """(set function, conversion) of a variable's type."""
        s = self.slave
        if self.fmi == 2:
            return {"Real": (s.setReal, float), "Integer": (s.setInteger, int), "Enumeration": (s.setInteger, int),
                    "Boolean": (s.setBoolean, bool), "String": (s.setString, str)}[self.vars[var].type]
        return {"Float64": (s.setFloat64, float), "Int32": (s.setInt32, int), "Int64": (s.setInt64, int),
                "Enumeration": (s.setInt64, int), "Boolean": (s.setBoolean, bool),
                "String": (s.setString, str)}[self.vars[var].type]

    def last_successful_time(self, default: float) -> float:
        """After a discarded doStep: fmi3DoStep's lastSuccessfulTime, or fmi2GetRealStatus(
        fmi2LastSuccessfulTime); ``default`` when an FMI 2.0 FMU does not give it."""
        if self.fmi == 3:
            return float(self._last_time.value)
        from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Real

        value = fmi2Real(default)
        try:
            status = self.slave._functions["fmi2GetRealStatus"](self.c, fmi2LastSuccessfulTime, byref(value))
        except Exception:
            return default
        return float(value.value) if status == 0 else default

    def _on_log(self, env, instance, status, category, message):
        self._log(self.name, int(status), (category or b"").decode(errors="replace"),
                  (message or b"").decode(errors="replace"))

    def _messages(self):
        msgs = [m for m in self._log.messages if m[0] == self.name and m[1] >= 1]
        return (":\n  " + "\n  ".join(f"[{STATUS[s]}] {m}" for _, s, _, m in msgs[-8:])) if msgs else ""

    def call(self, what: str, fn, *args):
        try:
            fn(*args)
        except Exception as e:
            status = getattr(e, "status", None)
            self.fatal = self.fatal or status == 4
            label = f" with status {STATUS[status]}" if status is not None and status < len(STATUS) else ""
            raise CoSimError(f"{self.name}: {what} failed{label}{self._messages()}") from None

    def close(self):
        # pythonfmu 0.7.0 drops its Python objects on fmi2Fatal; terminating or freeing such an
        # instance would touch freed memory, so it is left alone (a small leak)
        if self.slave is not None and self.c is not None and not self.fatal:
            if self.initialized:
                try:
                    self.slave.terminate()
                except Exception:
                    pass
            try:
                self.slave.freeInstance()
            except Exception:
                pass
        self.c = None
        _LOGS.pop(getattr(self, "_env", None), None)
        if self.unzip:
            shutil.rmtree(self.unzip, ignore_errors=True)
            self.unzip = None


_LOGS: dict = {}          # componentEnvironment -> the _Fmu whose messages these are
_CALLBACK = None


def _register_log(fmu) -> int:
    env = id(fmu)
    _LOGS[env] = fmu
    return env


def _dispatch(env, instance, status, category, message):
    fmu = _LOGS.get(env)
    if fmu is not None:
        fmu._on_log(env, instance, status, category, message)
    else:
        print(f"[{STATUS[status] if 0 <= status < len(STATUS) else status}] "
              f"{(instance or b'?').decode(errors='replace')}: "
              f"{(message or b'').decode(errors='replace')}", file=sys.stderr)


def _logger_callback():
    global _CALLBACK
    if _CALLBACK is None:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        _CALLBACK = fmi2CallbackLoggerTYPE(_dispatch)
    return _CALLBACK


class _Log:
    def __init__(self, echo):
        self.messages: list = []
        self.echo = echo

    def __call__(self, inst, status, category, msg):
        self.messages.append((inst, status, category, msg))
        if self.echo and status >= 1:
            print(f"[{STATUS[status] if status < len(STATUS) else status}] {inst}: {msg}", file=sys.stderr)


def _split(ref: str) -> tuple:
    inst, dot, var = ref.partition(".")
    if not dot or not inst or not var:
        raise CoSimError(f"{ref!r} must be written INSTANCE.VARIABLE, e.g. ctrl.theta")
    return inst, var


def type_kind(fmi_type: str) -> str:
    """Real, Integer, Boolean, String or Enumeration: an FMI 2.0 or FMI 3.0 type's kind."""
    return {"Float64": "Real", "Float32": "Real", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer",
            "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer",
            "UInt64": "Integer"}.get(fmi_type, fmi_type)


def step_sequence(order, names: list):
    """None for Jacobi, else the instance names in Gauss-Seidel order (CoSimError otherwise)."""
    if isinstance(order, str) and order == "jacobi":
        return None
    if isinstance(order, str) and order == "gauss-seidel":
        return list(names)
    seq = [s.strip() for s in order.split(",")] if isinstance(order, str) else list(order)
    if sorted(seq) != sorted(names):
        raise CoSimError(f"order = {order!r} must be 'jacobi', 'gauss-seidel' or the instances "
                         f"{names} each once, in the Gauss-Seidel order (e.g. {','.join(names[::-1])!r})")
    return seq
