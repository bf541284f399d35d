"""The FMI 3.0 twin of fmi_harness: a thin co-simulation harness over fmpy's raw fmi3 functions,
with the same interface, so that the call-sequence fuzzer drives an FMI 3.0 FMU unchanged.

Values are addressed by *scalar*: ``lib.vr[name]`` is the index of one scalar (an FMI 3.0
array variable has one scalar per element, named as FMI 2.0 names them, or as ``scalars``
says), and the calls group the scalars of one array into one fmi3Get/SetFloat64 call. A
number that is no scalar index goes to the FMU as a raw FMI 3.0 value reference (to test
unknown ones). ``setup(start)`` only records the start time, which fmi3EnterInitializationMode
takes. Every call returns the fmi3Status the FMU gave; each instance keeps its log.

    lib = FMULib3("PTESController.fmu")
    inst = lib.instantiate("c1")
    inst.setup(0.0); inst.enter_init(); inst.exit_init()
    st = inst.set_real([lib.vr["y"]], [4.0]); st = inst.do_step(0.0, 1e-3)
"""
from __future__ import annotations

import tempfile
from ctypes import byref, c_size_t
from dataclasses import dataclass
from pathlib import Path

import fmpy.fmi3 as f3
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

from fmi_harness import OK, Instance          # fmi3Status has the numbers of fmi2Status


@dataclass
class Scalar:
    """One scalar of an FMI 3.0 variable, in the fields the fuzzer reads of fmpy's variables."""
    name: str
    vr3: int
    element: int
    causality: str
    type: str                  # "Real" | "String"
    start: object

    @property
    def valueReference(self):
        return self._index


def scalars_of(md) -> list:
    """The scalars of an FMI 3.0 model description, named as FMI 2.0's structured naming would."""
    out = []
    for v in md.modelVariables:
        if v.causality == "independent":
            continue
        dims = [int(d.start) for d in (v.dimensions or [])]
        starts = str(v.start).split() if v.start is not None else []
        count = 1
        for d in dims:
            count *= d
        for e in range(count):
            if not dims:
                name = v.name
            elif len(dims) == 1:
                name = f"{v.name}[{e + 1}]"
            else:
                name = f"{v.name}[{e // dims[1] + 1},{e % dims[1] + 1}]"
            start = starts[e] if e < len(starts) else None
            typ = "String" if v.type == "String" else "Real"
            out.append(Scalar(name, v.valueReference, e, v.causality, typ,
                              start if typ == "String" or start is None else float(start)))
    return out


class _Description:
    """What the fuzzer reads of a model description: the token, the scalars as variables."""

    def __init__(self, md, scalars):
        self.guid = md.instantiationToken
        self.coSimulation = md.coSimulation
        self.modelVariables = scalars


class FMULib3:
    """One extracted FMI 3.0 FMU with its library loaded; instantiate() makes instances.

    scalars: [(name, FMI 3.0 value reference, element)] in scalar order (default: scalars_of)."""

    def __init__(self, fmu_path, unzip_dir=None, scalars=None):
        self.path = str(fmu_path)
        md = read_model_description(self.path)
        self.unzip_dir = unzip_dir or extract(self.path, tempfile.mkdtemp(prefix="ptes_rel_fmu3_"))
        found = scalars_of(md)
        if scalars is not None:                  # the same scalars, named by the caller
            by_place = {(x.vr3, x.element): x for x in found}
            found = [Scalar(name, vr3, e, by_place[(vr3, e)].causality, by_place[(vr3, e)].type,
                            by_place[(vr3, e)].start) for name, vr3, e in scalars]
        self.scalars = found
        for k, s in enumerate(self.scalars):
            s._index = k
        self.md = _Description(md, self.scalars)
        self.vars = {s.name: s for s in self.scalars}
        self.vr = {s.name: k for k, s in enumerate(self.scalars)}
        self.counts = {}
        for s in self.scalars:
            self.counts[s.vr3] = self.counts.get(s.vr3, 0) + 1
        self._loader = FMU3Slave(guid=md.instantiationToken, unzipDirectory=self.unzip_dir,
                                 modelIdentifier=md.coSimulation.modelIdentifier, instanceName="loader")
        self.fn = self._loader._functions

    def names(self, causality=None, vtype=None):
        return [s.name for s in self.scalars if (causality is None or s.causality == causality)
                and (vtype is None or s.type == vtype)]

    def instantiate(self, name="inst", logging=True):
        inst = Instance3(self, name, logging)
        return inst if inst.component else None

    def group(self, idx) -> tuple:
        """(FMI 3.0 value references, the position of each scalar in the values, their number):
        the scalars of one array go into one call; a number that is no scalar goes as it is."""
        vrs, offset, pos, total = [], {}, [], 0
        for k in idx:
            s = self.scalars[k] if 0 <= k < len(self.scalars) else None
            key = s.vr3 if s else ("raw", k % 2 ** 32)
            if key not in offset:
                offset[key] = total
                vrs.append(key[1] if s is None else key)
                total += self.counts[key] if s else 1
            pos.append(offset[key] + (s.element if s else 0))
        return vrs, pos, total


class Instance3(Instance):
    """An FMI 3.0 instance: the raw calls are fmi3's; init, reals and messages are fmi_harness's."""

    def __init__(self, lib: FMULib3, name: str, logging: bool = True):
        self.lib, self.name = lib, name
        self.log: list = []
        self.start = 0.0

        def logger(env, status, category, message):
            self.log.append((int(status), (category or b"").decode(errors="replace"),
                             (message or b"").decode(errors="replace")))

        self._cb = f3.fmi3LogMessageCallback(logger)     # kept alive as long as the instance
        self._update = f3.fmi3IntermediateUpdateCallback()
        resources = str(Path(lib.unzip_dir) / "resources") + "/"
        self.component = lib.fn["fmi3InstantiateCoSimulation"](
            name.encode(), lib.md.guid.encode(), resources.encode(), False, logging, False, False,
            (f3.fmi3ValueReference * 0)(), 0, None, self._cb, self._update)
        self.freed = False

    def _c(self, fname, *args) -> int:
        return int(self.lib.fn[fname](self.component, *args))

    def setup(self, start=0.0, stop=None, tolerance=None):
        self.start, self.stop = float(start), stop
        return OK

    def enter_init(self):
        stop = getattr(self, "stop", None)
        return self._c("fmi3EnterInitializationMode", False, 0.0, self.start, stop is not None, float(stop or 0.0))

    def exit_init(self):
        return self._c("fmi3ExitInitializationMode")

    def terminate(self):
        return self._c("fmi3Terminate")

    def reset(self):
        self.start = 0.0
        return self._c("fmi3Reset")

    def free(self):
        if not self.freed:
            self.lib.fn["fmi3FreeInstance"](self.component)
            self.freed = True

    def get_real(self, idx):
        vrs, pos, n = self.lib.group(idx)
        out = (f3.fmi3Float64 * max(n, 1))()
        st = self._c("fmi3GetFloat64", (f3.fmi3ValueReference * len(vrs))(*vrs), len(vrs), out, n)
        return st, [out[p] for p in pos]

    def set_real(self, idx, values):
        vrs, pos, n = self.lib.group(idx)
        buf = (f3.fmi3Float64 * max(n, 1))()
        for p, x in zip(pos, values):
            buf[p] = float(x)
        if len(set(pos)) != n:
            raise ValueError(f"set_real of part of an FMI 3.0 array: scalars {idx}")
        return self._c("fmi3SetFloat64", (f3.fmi3ValueReference * len(vrs))(*vrs), len(vrs), buf, n)

    def get_string(self, idx):
        vrs, pos, n = self.lib.group(idx)
        out = (f3.fmi3String * max(n, 1))()
        st = self._c("fmi3GetString", (f3.fmi3ValueReference * len(vrs))(*vrs), len(vrs), out, n)
        return st, [None if out[p] is None else out[p].decode(errors="replace") for p in pos]

    def set_string(self, idx, values):
        vrs, pos, n = self.lib.group(idx)
        buf = (f3.fmi3String * max(n, 1))()
        for p, x in zip(pos, values):
            buf[p] = x.encode()
        return self._c("fmi3SetString", (f3.fmi3ValueReference * len(vrs))(*vrs), len(vrs), buf, n)

    def do_step(self, t, h, no_prior=False):
        flags = [f3.fmi3Boolean() for _ in range(3)]
        last = f3.fmi3Float64()
        return self._c("fmi3DoStep", float(t), float(h), bool(no_prior), *[byref(f) for f in flags], byref(last))

    def get_state(self):
        s = f3.fmi3FMUState()
        st = self._c("fmi3GetFMUState", byref(s))
        return st, s

    def set_state(self, s):
        return self._c("fmi3SetFMUState", s)

    def free_state(self, s):
        return self._c("fmi3FreeFMUState", byref(s))

    def serialize(self, s):
        size = c_size_t()
        st = self._c("fmi3SerializedFMUStateSize", s, byref(size))
        if st != OK:
            return st, b""
        buf = (f3.fmi3Byte * size.value)()
        st = self._c("fmi3SerializeFMUState", s, buf, size)
        return st, bytes(buf)

    def deserialize(self, data: bytes):
        s = f3.fmi3FMUState()
        buf = (f3.fmi3Byte * max(len(data), 1)).from_buffer_copy(data or b"\0")
        st = self._c("fmi3DeserializeFMUState", buf, len(data), byref(s))
        return st, s
