"""Time: y = t (the simulation clock as a signal)."""
from __future__ import annotations

from .base import Block


def time_output(t, x, p, y):
    y[0] = t


class Time(Block):
    """y = t."""

    output_fn = staticmethod(time_output)

    def __init__(self):
        super().__init__()
        self.add_output("y", ())
