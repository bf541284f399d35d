"""Integrator x' = u, y = x for scalar, vector and matrix signals; Time and Constant sources."""
from __future__ import annotations

import numpy as np
import pytest

from blocks import Constant, Diagram, Integrator, Simulator, Time


def test_shapes_and_exact_polynomials():
    d = Diagram("int")
    d.add("t", Time())
    d.add("i1", Integrator(1.0))           # int t  -> 1 + t^2/2
    d.add("i2", Integrator(0.0))           # int (1 + t^2/2) -> t + t^3/6 (RK4 exact)
    d.add("c", Constant([[1.0, 2.0], [3.0, 4.0]]))
    d.add("m", Integrator(np.eye(2)))
    d.connect("t.y", "i1.u").connect("i1.y", "i2.u").connect("c.y", "m.u")
    assert d.block("m").inputs == {"u": (2, 2)} and d.block("m").feedthrough == set()
    res = Simulator(d, 0.1, compiled=False).simulate(2.0, record=["i1.y", "i2.y", "m.y"])
    t = res.t
    np.testing.assert_allclose(res["i1.y"], 1 + t ** 2 / 2, rtol=0, atol=1e-13)
    np.testing.assert_allclose(res["i2.y"], t + t ** 3 / 6, rtol=0, atol=1e-13)
    assert res["m.y"].shape == (21, 2, 2)
    np.testing.assert_allclose(res["m.y"][-1], np.eye(2) + 2.0 * np.array([[1, 2], [3, 4]]),
                               rtol=0, atol=1e-13)


def test_validation():
    with pytest.raises(ValueError, match="initial"):
        Integrator([0.0, np.nan])
