"""StepSignal: y(t) = before for t < t_switch, after for t >= t_switch.

The vanishing input of Lemma 1 and Figure 2: v(t) = 1 for t < 1 s, 0 after, added
to the single integrator x' = -K_T(t) x(t - T) + v(t) [eq:single_integrator],
[eq:time-varying_delayed-feedback_key_result]. With t_switch on the step grid the
jump falls on a step boundary (RK4 then sees the value after the jump at the
last stage of the step ending there, which changes the integral of v by at most
dt/6 and, the input still vanishing at t_switch, leaves the dead-beat time intact).
"""
from __future__ import annotations

from .base import Block, check_finite


def step_signal_output(t, x, p, y):
    y[0] = p[1] if t < p[0] else p[2]


class StepSignal(Block):
    """Scalar source: ``before`` until ``t_switch``, then ``after``."""

    output_fn = staticmethod(step_signal_output)

    def __init__(self, t_switch: float, before: float = 1.0, after: float = 0.0):
        super().__init__()
        self.add_param("t_switch", float(check_finite("t_switch", t_switch)))
        self.add_param("before", float(check_finite("before", before)))
        self.add_param("after", float(check_finite("after", after)))
        self.add_output("y", ())
