"""Simulator: runs a Diagram with fixed-step RK4 (Heun, Euler) through one fused kernel.

    sim = Simulator(diagram, dt=1e-4)                 # compiled (C, else numba)
    res = sim.simulate(100.0, record=["ctrl.theta_hat"], every=100)
    sim.advance(t, h, {"y": 4.2})                     # co-simulation step

Time runs on the fixed grid t0 + k dt. A call that ends between grid points
takes a shorter step to its end time; delays commit only on the grid (once
per accepted step), so their buffers stay uniform and bounded by tau/dt.
External inputs are held over [t, t + h] (zero-order hold) unless polynomial
coefficients are given (see ``set_inputs``).

A state that goes non-finite stops the run at that step (``on_nonfinite``, see
blocks.engine.divergence); the first event of each numerical guard is warned
(NumericalGuardWarning, see blocks.engine.guards).
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from ..diagram import Diagram, DiagramError
from ..result import Result
from .backends import resolve
from .codegen import generate
from .compiler import load_kernel
from .cosim_kernel import DIVERGED
from .divergence import DivergenceWarning, checked_mode, divergence, set_check
from .guards import FirstEvents
from .layout import (I_KG, I_NEXT, N_IREC, T_FRAC, T_NOW, Recording, build_layout,
                     initial_arrays, recording_arrays)


class Simulator:
    def __init__(self, diagram: Diagram, dt: float, method: str = "rk4",
                 compiled: bool = True, t0: float = 0.0, backend: str | None = None,
                 batch_lane: bool = False):
        """backend: "c" (generated C, see c_codegen), "numba" or "python" (interpreted);
        None (default): "c" where a C compiler is found, else "numba" (blocks.engine.backends);
        ``compiled=False`` without a backend means "python".

        batch_lane: a lane of ``blocks.engine.batch.simulate_batch``, which writes its delay
        histories (``lane_histories``) straight into the lane's column of the batch: F's delay
        buffers stay untouched zeros (a sweep's point writes and copies megabytes less), and
        the simulator runs only in a batch until one with keep_state=True gives them back."""
        if not isinstance(diagram, Diagram):
            raise TypeError(f"Simulator needs a Diagram, got {type(diagram).__name__}")
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt = {dt!r} must be a finite number > 0")
        if not math.isfinite(float(t0)):
            raise ValueError(f"t0 = {t0!r} must be finite")
        self.diagram = diagram
        self.dt = dt
        self.t0 = float(t0)
        self.method = method
        backend = resolve(backend, compiled)
        self.backend = backend
        self.compiled = backend != "python"
        self.layout = build_layout(diagram.flatten())
        if backend == "c":
            from .c_compiler import load_c_kernel

            self.module = load_c_kernel(self.layout, method)
        else:
            source, funcs = generate(self.layout, method)
            self.module = load_kernel(source, funcs, backend == "numba")
        self._kernel = self.module.kernel
        self._outputs = self.module.evaluate_outputs
        self._guards = FirstEvents(self)
        self.batch_lane = bool(batch_lane)
        self.reset()

    # --- state ------------------------------------------------------------------
    def reset(self):
        """Initial states, parameters and delay histories; time back to t0."""
        if self.batch_lane:
            self.F, I0, self.lane_histories = initial_arrays(self.layout, self.t0, self.dt, histories=False)
            self.not_runnable = ("it is a batch lane (batch_lane=True), whose delay histories only a "
                                 "batch writes (blocks.engine.batch.simulate_batch); make it with "
                                 "batch_lane=False to run it alone")
        else:
            self.F, I0 = initial_arrays(self.layout, self.t0, self.dt)
            self.lane_histories = self.not_runnable = None
        self.I, self.REC = recording_arrays(self.layout, I0, [], [])
        self._recs: list = []
        self._guards.reset()
        if not self.batch_lane:           # a batch evaluates its lanes' outputs (their delays)
            self._outputs(self.t0, self.F, self.I)

    def check_runnable(self) -> None:
        """RuntimeError where F lacks the delay buffers to run this simulator on its own."""
        if self.not_runnable is not None:
            raise RuntimeError(f"this Simulator cannot run on its own: {self.not_runnable}")

    @property
    def t(self) -> float:
        return float(self.F[self.layout.otf + T_NOW])

    def get_state(self) -> tuple:
        """A copy of the complete simulation state (states, delay buffers, time, inputs)."""
        self.check_runnable()
        return (self.F.copy(), self.I.copy())

    def set_state(self, state: tuple):
        """Restore a state from get_state (of this simulator or one of the same diagram).

        Only the integer header (grid index, commits, delay rings) is restored
        from I; the recorder tables that follow it depend on the last
        ``simulate`` call's recording and are dropped (simulate rebuilds them).
        """
        F, I = state
        head = self.layout.orec
        F, I = np.asarray(F), np.asarray(I)
        if F.shape != self.F.shape or I.ndim != 1 or I.size < head + 1:
            raise ValueError(f"state of shape {F.shape}/{I.shape} does not fit this simulator "
                             f"(F {self.F.shape}, I at least ({head + 1},))")
        self.F[:] = F
        self.I = np.array(I[:head + 1], dtype=np.int64)
        self.I[head] = 0          # no recorders until the next simulate
        self.REC = np.zeros(1)
        self.lane_histories = self.not_runnable = None      # a complete state
        self._guards.reset()

    # --- parameters and states by name -----------------------------------------
    def _slots(self, path):
        try:
            return self.layout.slots[path]
        except KeyError:
            raise DiagramError(f"unknown block {path!r}; blocks: {sorted(self.layout.slots)}") from None

    def param(self, path: str, name: str) -> np.ndarray:
        sl = self._slots(path)
        off = self.layout.op + sl.p[0] + sl.block.param_offset(name)
        return self.F[off: off + sl.block.params[name].size]

    def state(self, path: str, name: str) -> np.ndarray:
        sl = self._slots(path)
        off = self.layout.ox + sl.x[0] + sl.block.state_offset(name)
        return self.F[off: off + sl.block.states[name].size]

    def signal(self, ref: str) -> np.ndarray:
        off, n = self.layout.signal(ref)
        return self.F[self.layout.os + off: self.layout.os + off + n]

    # --- stepping -----------------------------------------------------------------
    def set_inputs(self, values: dict | None = None, coeffs: dict | None = None):
        """Set external inputs from time t on.

        values: name -> value, held constant; coeffs: name -> (c0, c1, c2, c3)
        per element, so the input is c0 + c1 (s - t) + c2 (s - t)^2 + c3 (s - t)^3.
        Everything is checked before anything is written: a rejected call leaves
        the state exactly as it was.
        """
        self.check_runnable()
        lay = self.layout
        rows = [self._input_rows(name, np.ravel(np.asarray(val, dtype=float)), None)
                for name, val in (values or {}).items()]
        rows += [self._input_rows(name, None, np.asarray(cs, dtype=float))
                 for name, cs in (coeffs or {}).items()]
        for base, block in rows:
            self.F[base: base + block.size] = block.ravel()
        self.F[lay.otf + 3] = self.t
        self._outputs(self.t, self.F, self.I)

    def _input_rows(self, name, value, coeffs):
        """(offset in F, n x 4 polynomial coefficients) of a validated input."""
        lay = self.layout
        if name not in lay.ext:
            raise DiagramError(f"unknown input {name!r}; inputs: {lay.ext_order}")
        off, n = lay.ext[name]
        block = np.zeros((n, 4))
        if coeffs is not None:
            if coeffs.size != 4 * n:
                raise ValueError(f"input {name!r}: coefficients must have shape ({n}, 4)")
            block[:, :] = coeffs.reshape(n, 4)
            value = block[:, 0]
        elif value.size != n:
            raise ValueError(f"input {name!r} expects {n} value(s), got {value.size}")
        else:
            block[:, 0] = value
        if not np.all(np.isfinite(block)):
            raise ValueError(f"input {name!r} = {value.tolist()} must be finite")
        return lay.oext + 4 * off, block

    def advance(self, t: float, h: float, inputs: dict | None = None,
                on_nonfinite: str = "raise") -> dict:
        """Advance from t (must be the current time) to t + h; return the outputs.

        A state that goes non-finite stops the step there: DivergenceError ('raise'),
        a DivergenceWarning and the outputs at that time ('warn'), or no check ('ignore').
        """
        self.check_runnable()
        set_check(self.layout, self.F, on_nonfinite)
        h = float(h)
        if not (math.isfinite(h) and h > 0):
            raise ValueError(f"step h = {h!r} must be a finite number > 0")
        t = float(t)
        # A master that accumulates t += h drifts from the grid time by rounding
        # (about n eps t after n steps); accept that, reject a genuinely wrong t.
        if not abs(t - self.t) <= 1e-3 * self.dt + 1e-12 * abs(self.t):
            raise ValueError(f"step starts at t = {t!r} but the simulator is at t = {self.t!r}")
        if inputs:
            self.set_inputs(inputs)
        # end at the caller's t + h, so the simulator follows the master's clock
        code = self._kernel(self.F, self.I, self.REC, max(t + h, self.t))
        self._guards.warn()
        if code == DIVERGED:
            self._diverged(None, on_nonfinite)
        return self.outputs()

    def outputs(self) -> dict:
        self.check_runnable()
        lay, F = self.layout, self.F
        out = {}
        for name, (off, n) in lay.out.items():
            v = F[lay.os + off: lay.os + off + n]
            shape = self.diagram.outputs[name]
            out[name] = float(v[0]) if shape == () else v.reshape(shape).copy()
        return out

    def simulate(self, t_end: float, record=None, every: int = 1, on_nonfinite: str = "raise") -> Result:
        """Run to t_end, recording every ``every``-th grid point.

        record: list of signal names ('block.port', 'sub/block.port' or a
        diagram port), or a dict column name -> signal; Recorder blocks in the
        diagram are recorded too.
        on_nonfinite: a state that goes non-finite stops the run at that step and
        'raise' raises DivergenceError (its .result: the records up to then),
        'warn' warns DivergenceWarning and returns those records (meta 'diverged':
        the error); 'ignore' does not check (the run goes on to t_end).
        """
        checked_mode(on_nonfinite)
        self.check_runnable()
        t_end = float(t_end)
        if not math.isfinite(t_end) or t_end < self.t:
            raise ValueError(f"t_end = {t_end!r} must be finite and >= the current time {self.t!r}")
        every = int(every)
        if every < 1:
            raise ValueError(f"every = {every!r} must be an integer >= 1")
        if isinstance(record, dict):
            names, refs = list(record), list(record.values())
        else:
            refs = list(record or [])
            names = list(refs)
        recs = list(self.layout.recordings)
        if refs:
            recs.append(Recording(names, [self.layout.signal(r) for r in refs], every,
                                  [self.layout.signal_shape(r) for r in refs]))
        n_steps = (t_end - self.t) / self.dt
        rows = [int(n_steps / r.every) + 3 for r in recs]
        head = self.I[: self.layout.orec + 1]
        self.I, self.REC = recording_arrays(self.layout, head, recs, rows)
        set_check(self.layout, self.F, on_nonfinite)
        code = self._kernel(self.F, self.I, self.REC, t_end)
        res = self._collect(recs, rows, explicit=bool(refs))
        self._guards.warn()
        if code == DIVERGED:
            self._diverged(res, on_nonfinite)
        return res

    def _diverged(self, res, on_nonfinite):
        err = divergence(self.layout, self.F, self.t, res)
        if on_nonfinite == "raise":
            raise err
        if res is not None:
            res.meta["diverged"] = err
        warnings.warn(str(err), DivergenceWarning, stacklevel=3)

    def _collect(self, recs, rows, explicit=False):
        columns, times = {}, {}
        base = self.layout.orec + 1
        for r, rec in enumerate(recs):
            b = base + N_IREC * r
            off, width, count = self.I[b], self.I[b + 1], self.I[b + 4]
            data = self.REC[off: off + width * count].reshape(count, width)
            col = 1
            for name, (_, n), shape in zip(rec.names, rec.slots, rec.shapes):
                columns[name] = data[:, col: col + n].reshape((count,) + tuple(shape)).copy()
                times[name] = data[:, 0].copy()
                col += n
        # res.t follows the explicit ``record`` list when there is one (it is the
        # last recording); otherwise the first Recorder's rows
        named = [rec.names[0] for rec in recs if rec.names]
        if explicit and named:
            t_axis = times[named[-1]]
        elif named:
            t_axis = times[named[0]]
        else:
            t_axis = np.array([self.t])
        return Result(t_axis, columns, {"dt": self.dt}, times)

    @property
    def grid_index(self) -> int:
        return int(self.I[I_KG])

    @property
    def committed(self) -> int:
        return int(self.I[I_NEXT])

    @property
    def off_grid(self) -> float:
        return float(self.F[self.layout.otf + T_FRAC])
