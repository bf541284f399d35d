"""The FMU state of the slave: everything the future depends on, saved, restored, serialised.

A state holds the simulator's two arrays (all states, delay ring buffers, time,
input polynomials), the co-simulation port's input samples, the held inputs,
the parameters, the FMI phase and the failure flags. Restoring is all or
nothing: a state that does not fit is refused and the instance left as it was.
"""
from __future__ import annotations

import math

import numpy as np
from blocks.engine.layout import I_KG, I_NEXT, N_IHEAD, T_CARRY_ON, T_DT, T_FRAC, T_NOW, T_ZERO

from fmu_build.runtime.fmi_guard import FMUCallRefused, fmi_callback
from fmu_build.runtime.state_codec import state_from_bytes, state_to_bytes

PHASES = ("instantiated", "initialization", "stepping", "terminated")


class SlaveState:
    """Mixin of ``PTESSlave``: fmi2Get/SetFMUstate and the (de)serialisation pythonfmu calls."""

    @fmi_callback
    def _get_fmu_state(self):
        state = {"model": self.MODEL, "bundle": self.BUNDLE, "t_start": self._t_start,
                 "params": self._param_values(), "u": list(self._u), "vals": list(self._vals),
                 "phase": self._phase, "failed": self._failed, "t_stop": self._t_stop, "warned": self._warned,
                 "bad": list(self._bad) if self._bad else None}
        if self._sim is not None:
            F, I = self._sim.get_state()
            state.update(F=F, I=I, sim_params=self._sim_params, hist=self._port.history.get_state(),
                         dirty=self._dirty)
        return state

    @fmi_callback
    def _set_fmu_state(self, state):
        backup = dict(self.__dict__)
        snap = (self._sim.get_state(), self._port.history.get_state()) if self._sim is not None else None
        try:
            self._restore(state)
        except Exception as e:
            self.__dict__.clear()
            self.__dict__.update(backup)
            if snap is not None:
                self._sim.set_state(snap[0])
                self._port.history.set_state(snap[1])
            if isinstance(e, FMUCallRefused):
                raise
            self._refuse(f"fmi2SetFMUstate: {type(e).__name__}: {e} (the instance is unchanged)")

    def _restore(self, state):
        if "invalid" in state:
            self._refuse(f"fmi2SetFMUstate: the serialized state is invalid ({state['invalid']}); "
                         "the instance is unchanged")
        if state.get("model") != self.MODEL or state.get("bundle") != self.BUNDLE:
            self._refuse(f"fmi2SetFMUstate: the state belongs to {state.get('model')!r} (build "
                         f"{state.get('bundle')!r}), not to this {self.MODEL!r} (build "
                         f"{self.BUNDLE!r}); the instance is unchanged")
        vals = list(state["vals"])
        if len(vals) != len(self._vals) or state["phase"] not in PHASES:
            raise ValueError("the state does not fit this FMU's variables")
        t_start, t_stop = float(state["t_start"]), state["t_stop"]
        if not math.isfinite(t_start) or not (t_stop is None or math.isfinite(t_stop) and t_stop >= t_start):
            raise ValueError(f"the start time {t_start!r} or the stop time {t_stop!r} is not finite or out of range")
        if not all(math.isfinite(float(x)) for x in state["u"]) and not state["bad"]:
            raise ValueError("an input is not finite")
        if "F" in state:
            if self._sim is None or state["sim_params"] != self._sim_params or self._sim.t0 != t_start:
                old = self._t_start
                self._t_start = t_start
                try:
                    self._build(dict(state["sim_params"]))
                finally:
                    self._t_start = old
            self._check_times(state["F"], state["I"], t_start)
            self._sim.set_state((state["F"], state["I"]))
            self._port.history.set_state(state["hist"])
            if self._guard is not None:
                self._guard.reset()
            self._watch_seen = [self._item(o) for o in self._watch]
            self._dirty = bool(state["dirty"])
        else:
            self._drop_sim()
        self._t_start, self._t_stop, self._warned = t_start, t_stop, bool(state["warned"])
        self._vals = vals
        self._u = [float(x) for x in state["u"]]
        self._bad = tuple(state["bad"]) if state["bad"] else None
        self._failed = state["failed"]
        self._set_phase(state["phase"])

    def _check_times(self, F, I, t_start):
        """The simulator's times in a state (now, t0, dt, the grid index) finite and in range, its
        delay rings those of the build: nothing out of range reaches the kernel."""
        lay, built_I = self._sim.layout, self._sim.I
        tf = F[lay.otf:lay.otf + T_CARRY_ON + 1]
        if (F.shape != self._sim.F.shape or not np.all(np.isfinite(tf)) or tf[T_DT] != self._dt
                or tf[T_ZERO] != t_start or tf[T_NOW] < tf[T_ZERO] or not 0 <= tf[T_FRAC] < tf[T_DT]):
            raise ValueError("the simulator's times are not finite or out of range")
        if (I.size < lay.orec + 1 or not 0 <= I[I_KG] <= I[I_NEXT] <= I[I_KG] + 1
                or not np.array_equal(I[N_IHEAD:lay.orec], built_I[N_IHEAD:lay.orec])):
            raise ValueError("the simulator's integer state does not fit this FMU")

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(data) -> dict:
        # called on the class, where a raised exception could not give back the instance's
        # references: a corrupt state becomes a marker that fmi2SetFMUstate refuses, logged
        try:
            return state_from_bytes(data)
        except Exception as e:
            return {"invalid": f"{type(e).__name__}: {e}"}
