"""The co-simulation step of a ``Simulator``: one sampled input, extrapolated over the step.

``CoSimPort.step(t, h)`` is one compiled call (the kernel module's
``cosim_step``): it records the input sample of communication point t, builds
the step polynomial (``input_history`` explains the modes and their errors),
writes it into the state array and integrates to t + h. The numbers are those
of ``InputHistory.push`` + ``Simulator.set_inputs(coeffs=...)`` +
``Simulator.advance`` (tested bitwise); the Python cost per step is one call.
"""
from __future__ import annotations

import math

import numpy as np

from .cosim_kernel import (BAD_INPUT, BAD_POLY, BAD_TIME, BEHIND, C_BASE, C_COUNT, C_HELD, C_LAG, C_ORDER,
                           C_SHORT, C_TOL, C_U, C_WIDTH, DIVERGED, KEEP, OK, buffer_size, held_offset)
from .divergence import divergence
from .input_history import MODES, ORDER, checked_history_state


class SimulatorInput:
    """Writes the step polynomial of one external input of a ``Simulator`` (or of several that
    follow each other in the layout, as one flat vector).

    ``write(coeffs)`` leaves the simulator exactly as
    ``sim.set_inputs(coeffs={name: coeffs})`` does (reference time = the
    simulator's current time, four coefficients per element), minus the output
    re-evaluation, which the next step does at its start anyway. The layout is
    looked up once here, so a co-simulation step stays cheap.
    """

    def __init__(self, sim, name):
        from .layout import T_NOW, T_REF

        sim.check_runnable()
        lay = sim.layout
        names = [name] if isinstance(name, str) else list(name)
        for nm in names:
            if nm not in lay.ext:
                raise ValueError(f"unknown input {nm!r}; inputs: {lay.ext_order}")
        k = lay.ext_order.index(names[0])
        if names != lay.ext_order[k:k + len(names)]:
            raise ValueError(f"inputs {names} must follow each other as in {lay.ext_order}")
        off, n = lay.ext[names[0]][0], sum(lay.ext[nm][1] for nm in names)
        self.sim, self.name, self.width = sim, ", ".join(names), n
        self._F = sim.F
        self._base = lay.oext + 4 * off
        self._now = lay.otf + T_NOW
        self._ref = lay.otf + T_REF

    def write(self, coeffs: list) -> None:
        """coeffs: [(c0, c1, c2, c3)] per element, or the same numbers flat."""
        F = self.sim.F
        if F is not self._F:
            raise RuntimeError("the simulator's state array was replaced (reset); rebind the input")
        flat = list(coeffs) if coeffs and not isinstance(coeffs[0], (tuple, list, np.ndarray)) \
            else [float(c) for cs in coeffs for c in cs]
        if len(flat) != 4 * self.width or not all(math.isfinite(c) for c in flat):
            raise ValueError(f"input {self.name!r}: coefficients {coeffs} must be {self.width} finite "
                             "4-tuples")
        F[self._ref] = F[self._now]
        F[self._base:self._base + 4 * self.width] = flat


class PortHistory:
    """The input samples a ``CoSimPort`` keeps (a view of its buffer): times, values, count,
    and for a lagged input the held sample (None until one is held)."""

    def __init__(self, buffer: np.ndarray, width: int, mode: str):
        self._C, self.width, self.mode = buffer, width, mode
        self._ot = C_U + width
        self._ov = self._ot + KEEP
        self._oh = held_offset(width)

    @property
    def count(self) -> int:
        return int(self._C[C_COUNT])

    @property
    def times(self) -> list:
        return self._C[self._ot:self._ot + KEEP].tolist()

    @property
    def values(self) -> list:
        return self._C[self._ov:self._ov + KEEP * self.width].reshape(KEEP, self.width).tolist()

    @property
    def held(self) -> list | None:
        return self._C[self._oh:self._oh + self.width].tolist() if self._C[C_HELD] else None

    def get_state(self) -> dict:
        state = {"times": self.times, "values": self.values, "count": self.count}
        if self._C[C_LAG]:
            state["held"] = self.held
        return state

    def set_state(self, state: dict) -> None:
        times, values, count = checked_history_state(state, self.width)
        held = state.get("held")
        if ("held" in state) != bool(self._C[C_LAG]):
            raise ValueError("input history state: a held sample belongs to a lagged input, and only there")
        if held is not None:
            held = [float(v) for v in held]
            if len(held) != self.width or not all(math.isfinite(v) for v in held):
                raise ValueError(f"input history state: the held sample {held} must be {self.width} "
                                 "finite values")
        self._C[self._ot:self._ot + KEEP] = times
        self._C[self._ov:self._ov + KEEP * self.width] = [v for r in values for v in r]
        self._C[C_COUNT] = count
        self._C[C_HELD] = 0.0 if held is None else 1.0
        self._C[self._oh:self._oh + self.width] = held or [0.0] * self.width


class CoSimPort:
    """The co-simulation step of a ``Simulator`` with one extrapolated input (``name``; a list
    of names makes consecutive inputs one flat input, as an FMU with several inputs needs).

    ``set_input(row)`` gives the sample u(t) of the next step (or write the view
    ``sample`` directly); ``step(t, h)`` then does what

        history.push(t, row)
        sim.set_inputs(coeffs={name: history.coeffs(h)})
        sim.advance(t, h)

    does, in one compiled call.

    ``delay_only=True`` says that the input feeds nothing but transport delays
    (a delayed map with D >= dt). A delay commits its input only at the internal
    grid points, so a step that starts on the grid and is at most dt long uses
    the input at its start alone; there the input is held (the sample is still
    recorded), which gives the same numbers.

    ``lag=True``: each sample is used one communication step late, as the sample
    of the next step's start (the first step uses its own); see cosim_kernel.
    """

    def __init__(self, sim, name: str, mode: str = "extrapolate", delay_only: bool = False,
                 lag: bool = False):
        if mode not in MODES:
            raise ValueError(f"input_mode = {mode!r} must be one of {list(MODES)}")
        self.sim = sim
        self.input = SimulatorInput(sim, name)
        w = self.width = self.input.width
        C = self.buffer = np.zeros(buffer_size(w))
        C[C_WIDTH], C[C_ORDER], C[C_BASE] = w, ORDER[mode], self.input._base
        C[C_SHORT] = sim.dt * (1.0 + 1e-9) if delay_only else -1.0
        C[C_TOL] = 1e-3 * sim.dt                   # the tolerance of Simulator.advance
        C[C_LAG] = 1.0 if lag else 0.0
        self.history = PortHistory(C, w, mode)
        self.sample = C[C_U:C_U + w]               # the next step's input sample (a view)
        self._cosim = sim.module.cosim_step
        self._now = self.input._now

    @property
    def now(self) -> float:
        return float(self.sim.F[self._now])

    def set_input(self, row) -> None:
        """The sample of the next step (no check here: ``step`` refuses a non-finite one)."""
        if len(row) != self.width:
            raise ValueError(f"input {self.input.name!r} has {len(row)} values, expected {self.width}")
        self.buffer[C_U:C_U + self.width] = row

    def hold(self, row: list) -> None:
        """Set the input to the constant row and re-evaluate the outputs at the current time:
        what ``sim.set_inputs(values={name: row})`` does (for outputs with feedthrough)."""
        for v in row:
            if not math.isfinite(v):
                raise ValueError(f"input {self.input.name!r} = {row} must be finite")
        c = []
        for v in row:
            c += (float(v), 0.0, 0.0, 0.0)
        self.input.write(c)
        sim = self.sim
        sim._outputs(sim.F.item(self._now), sim.F, sim.I)

    def step(self, t: float, h: float, row=None) -> bool:
        """One communication step [t, t + h] from the input sample u(t) (``row``, or the one set).

        Returns False, changing nothing, unless t is the simulator's time (within
        1e-3 dt, the tolerance of ``Simulator.advance``) and h is finite and > 0.
        Raises ValueError, changing nothing, for a non-finite sample, and DivergenceError
        when the state went non-finite (the simulator stopped at that time).
        """
        if row is not None:
            self.set_input(row)
        sim = self.sim
        if sim.F is not self.input._F:
            raise RuntimeError("the simulator's state array was replaced (reset); rebind the port")
        r = self._cosim(sim.F, sim.I, sim.REC, self.buffer, t, h)
        if r == OK:
            return True
        if r == BAD_TIME:
            return False
        if r == DIVERGED:
            raise divergence(sim.layout, sim.F, sim.t)
        raise ValueError(self.explain(r, t))

    def explain(self, code: int, t: float) -> str:
        u = self.buffer[C_U:C_U + self.width].tolist()
        name = self.input.name
        if code == BAD_INPUT:
            return f"input sample {name}({t!r}) = {u} must be finite"
        if code == BEHIND:
            return f"sample time {t!r} is before the newest sample at {self.history.times[0]!r}"
        if code == BAD_POLY:
            return f"input {name!r}: the step polynomial from the samples {u} is not finite"
        if code == DIVERGED:
            sim = self.sim
            return (f"{divergence(sim.layout, sim.F, sim.t)}; the step stopped there (the outputs "
                    "are those of that time)")
        return f"co-simulation step failed with code {code}"
