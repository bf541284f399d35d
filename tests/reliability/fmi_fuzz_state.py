"""The FMU-state rules of the FMI call-sequence fuzzer (fmi_fuzz.FMIMachine inherits them):
get/set/free/serialize/deserialize FMU state, also corrupt bytes and another model's state."""
from __future__ import annotations

from hypothesis import strategies as st
from hypothesis.stateful import Bundle, consumes, multiple, rule

from fmi_harness import ERROR, FATAL, OK

CORRUPT = ["none", "none", "truncate", "garbage", "empty", "foreign"]


class StateRules:
    states = Bundle("states")
    blobs = Bundle("blobs")
    foreign_blob = b""          # a serialized state of another model (set by fmi_fuzz.fuzz)
    foreign_allowed = (OK,)     # what deserializing it may answer (the C FMU: fmi2Error too)

    @rule(target=states)
    def get_state(self):
        snap = self._snapshot() if self.phase not in ("fatal", "freed") else None
        out = self._call("fmi2GetFMUstate", self.inst.get_state, side_effect=False)
        if out is None or out[0] != OK:
            return multiple()
        self.live_states.append(out[1])
        return (out[1], snap)

    @rule(s=states)
    def set_state(self, s):
        ptr, snap = s
        if not any(ptr is p for p in self.live_states):
            return
        if snap.get("foreign"):
            return self.set_foreign_state(s)
        # the FMU state includes where the instance is in its life (initialised or not)
        legal = snap["defined"] and self.phase not in ("error",)
        st_ = self._call("fmi2SetFMUstate", lambda: self.inst.set_state(ptr), legal=legal,
                         strict=False)
        if st_ == OK and legal and self.defined:
            self._restore(snap)
            if snap["outputs"] is not None:
                assert self._outputs() == snap["outputs"], "fmi2SetFMUstate did not restore the outputs"

    @rule(s=consumes(states))
    def free_state(self, s):
        ptr, _ = s
        if not any(ptr is p for p in self.live_states):
            return
        st_ = self._call("fmi2FreeFMUstate", lambda: self.inst.free_state(ptr), side_effect=False)
        if st_ is not None:
            self.live_states = [p for p in self.live_states if p is not ptr]

    @rule(target=blobs, s=states)
    def serialize(self, s):
        ptr, snap = s
        if not any(ptr is p for p in self.live_states):
            return multiple()
        out = self._call("fmi2SerializeFMUstate", lambda: self.inst.serialize(ptr), side_effect=False)
        if out is None or out[0] != OK:
            return multiple()
        return (out[1], snap)

    @rule(target=states, b=blobs, how=st.sampled_from(CORRUPT))
    def deserialize(self, b, how):
        data, snap = b
        data = {"none": data, "truncate": data[:-1], "garbage": b"\x00garbage" + data[8:],
                "empty": b"", "foreign": StateRules.foreign_blob}[how]
        out = self._call("fmi2DeSerializeFMUstate", lambda: self.inst.deserialize(data),
                         allowed=(OK,) if how == "none" else StateRules.foreign_allowed if how == "foreign"
                         else (OK, ERROR, FATAL),
                         side_effect=False)
        if out is None or out[0] != OK:
            return multiple()
        self.live_states.append(out[1])
        if how != "none":          # another model's state or corrupt bytes: setting it must fail
            return (out[1], dict(snap, foreign=True, phase="foreign", defined=False))
        return (out[1], snap)

    @rule(s=states)
    def set_foreign_state(self, s):
        ptr, snap = s
        if not snap.get("foreign") or not any(ptr is p for p in self.live_states):
            return
        before = self._outputs() if self.phase in ("step", "term") and self.defined else None
        self._call("fmi2SetFMUstate(foreign)", lambda: self.inst.set_state(ptr), allowed=(ERROR, FATAL),
                   side_effect=False)
        if before is not None:
            # the refused state left the instance as it was (read through the C API after the
            # fatal: a diagnostic only, allowed because the slave keeps the instance intact)
            st_, vals = self.inst.get_real([self.lib.vr[n] for n in self.lib.names("output")])
            assert st_ == OK and vals == before, "a refused fmi2SetFMUstate changed the outputs"
