"""StartGate: g = 0 before t_start, g = 1 from t_start on, switched on a step boundary.

A controller that starts its algorithm late (``start_delay`` of the scalar parameter
sets) multiplies its pulse gains and its learning-law input by g, so that on
[0, t_start) every state stays at its initial value while the dither already runs.

Why not a StepSignal of t: RK4 evaluates the right-hand side at both ends of a
step, so the stage at t = t_start belongs to the step before it (as its last
stage) and to the step after it (as its first); a gate read off t at the stage
times leaks one stage of the started dynamics into [t_start - dt, t_start] (or
withholds one from the step after). StartGate holds g in a state instead: g' = 0
at every stage, and the projection after each accepted step sets g = 1 once the
clock state c (c' = 1, c(0) = 0, exact under RK4) has reached t_start. The switch
therefore falls exactly on the first step boundary at or after t_start (to a
relative rounding tolerance of 1e-9), every stage of the steps before it sees
g = 0 and every stage after it g = 1. With t_start on the step grid that boundary
is t_start itself.
"""
from __future__ import annotations

from .base import Block, check_finite

#: the clock has reached t_start when c >= t_start - START_TOL * max(1, t_start)
START_TOL = 1e-9


def start_gate_output(t, x, p, g):
    g[0] = x[1]


def start_gate_derivative(t, x, p, dx):
    dx[0] = 1.0
    dx[1] = 0.0


def start_gate_project(x, p):
    t_start = p[0]
    if x[1] == 0.0 and x[0] >= t_start - START_TOL * max(1.0, t_start):
        x[1] = 1.0


class StartGate(Block):
    """Output g: 0 on [0, t_start), 1 after (t_start = 0: 1 from the start)."""

    output_fn = staticmethod(start_gate_output)
    derivative_fn = staticmethod(start_gate_derivative)
    project_fn = staticmethod(start_gate_project)

    def __init__(self, t_start: float):
        super().__init__()
        t_start = float(check_finite("t_start", t_start))
        if t_start < 0:
            raise ValueError(f"t_start = {t_start!r} must be >= 0")
        self.t_start = t_start
        self.add_param("t_start", t_start)
        self.add_state("clock_and_gate", [0.0, 1.0 if t_start == 0.0 else 0.0])
        self.add_output("g", ())
