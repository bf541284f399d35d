"""Sum: y = sum_i s_i u_i with signs s_i in {+1, -1} (ports u1, u2, ... up to u4)."""
from __future__ import annotations

from .base import Block


def sum_output_1(t, x, p, u1, y):
    for i in range(y.shape[0]):
        y[i] = p[0] * u1[i]


def sum_output_2(t, x, p, u1, u2, y):
    for i in range(y.shape[0]):
        y[i] = p[0] * u1[i] + p[1] * u2[i]


def sum_output_3(t, x, p, u1, u2, u3, y):
    for i in range(y.shape[0]):
        y[i] = p[0] * u1[i] + p[1] * u2[i] + p[2] * u3[i]


def sum_output_4(t, x, p, u1, u2, u3, u4, y):
    for i in range(y.shape[0]):
        y[i] = p[0] * u1[i] + p[1] * u2[i] + p[2] * u3[i] + p[3] * u4[i]


_BY_ARITY = {1: sum_output_1, 2: sum_output_2, 3: sum_output_3, 4: sum_output_4}


class Sum(Block):
    """y = s_1 u1 + s_2 u2 + ...; ``signs`` is a string such as "+-+" (1 to 4 inputs)."""

    def __init__(self, signs: str = "++", shape=()):
        super().__init__()
        if not signs or any(c not in "+-" for c in signs) or len(signs) > len(_BY_ARITY):
            raise ValueError(f"signs = {signs!r} must be 1 to {len(_BY_ARITY)} characters '+' or '-'")
        self.output_fn = _BY_ARITY[len(signs)]
        self.add_param("signs", [1.0 if c == "+" else -1.0 for c in signs])
        for i in range(len(signs)):
            self.add_input(f"u{i + 1}", shape)
            self.direct(f"u{i + 1}", "y")
        self.add_output("y", shape)
