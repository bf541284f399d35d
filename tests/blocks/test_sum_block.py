"""Sum with signs, 1 to 6 inputs, scalar or vector; Gain and Constant alongside."""
from __future__ import annotations

import numpy as np
import pytest

from blocks import Constant, Diagram, Gain, Simulator, Sum
from blocks.sum_block import _BY_ARITY

MAX = max(_BY_ARITY)


@pytest.mark.parametrize("signs", [s for s in ["+", "-", "+-", "-+-", "++-+", "+-+-+", "-+++-+"]
                                   if len(s) <= MAX])
def test_signs(signs):
    vals = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0][: len(signs)]
    d = Diagram("sum")
    d.add("s", Sum(signs, shape=(2,)))
    for i, v in enumerate(vals):
        d.add(f"c{i}", Constant([v, -v]))
        d.connect(f"c{i}.y", f"s.u{i + 1}")
    d.add("g", Gain(0.5, shape=(2,)))
    d.connect("s.y", "g.u")
    sim = Simulator(d, 0.1, compiled=False)
    expect = sum((1 if c == "+" else -1) * v for c, v in zip(signs, vals))
    np.testing.assert_array_equal(sim.signal("s.y"), [expect, -expect])
    np.testing.assert_array_equal(sim.signal("g.y"), [expect / 2, -expect / 2])


def test_validation():
    for bad in ("", "+*", "+" * (MAX + 1)):
        with pytest.raises(ValueError, match="signs = "):
            Sum(bad)
    assert Sum("+-").feedthrough == {("u1", "y"), ("u2", "y")}
    with pytest.raises(ValueError, match=r"k = nan must be finite"):
        Gain(float("nan"))
    with pytest.raises(ValueError, match="value"):
        Constant([1.0, float("inf")])
