"""StaticMap y = Q(theta)  [eq:static_map_without_perturbation], [eq:outout_function_static_maps_MULTIVAR]."""
from __future__ import annotations

import math

import numpy as np
import pytest

from blocks import Constant, Diagram, Simulator, StaticMap, Time
from blocks.static_map import quadratic_map_output


def _eval(blk, theta):
    y = np.zeros(1)
    quadratic_map_output(0.0, np.zeros(0), blk.param_vector(), np.atleast_1d(np.asarray(theta, float)), y)
    return y[0]


def test_scalar_quadratic_paper_map():
    # the paper's scalar example: Q = 5 - 0.4 (theta - 2)^2
    q = StaticMap(5.0, 2.0, -0.8)
    assert q.inputs == {"theta": ()} and q.outputs == {"y": ()}
    assert q.feedthrough == {("theta", "y")}
    for th in (-5.0, 0.0, 2.0, 3.5):
        assert _eval(q, th) == pytest.approx(5.0 - 0.4 * (th - 2.0) ** 2, abs=1e-14)


def test_vector_quadratic():
    H = np.array([[-2.0, -2.0], [-2.0, -4.0]])
    q = StaticMap(1.0, [0.0, 1.0], H)
    assert q.inputs == {"theta": (2,)}
    th = np.array([-1.0, 2.0])
    e = th - np.array([0.0, 1.0])
    assert _eval(q, th) == pytest.approx(1.0 + 0.5 * e @ H @ e, abs=1e-14)


def test_in_a_diagram_and_from_function():
    d = Diagram("maps")
    d.add("t", Time())
    d.add("q", StaticMap(5.0, 2.0, -0.8))
    d.add("f", StaticMap.from_function(lambda th: math.exp(-th[0]) * math.cos(th[0])))
    d.add("c", Constant([1.0, 2.0]))
    d.add("g", StaticMap.from_function(lambda th: th[0] * th[1] + 1.0, n=2))
    d.connect("t.y", "q.theta").connect("t.y", "f.theta").connect("c.y", "g.theta")
    res = Simulator(d, 0.05, compiled=False).simulate(1.0, record=["q.y", "f.y", "g.y"])
    t = res.t
    np.testing.assert_allclose(res["q.y"], 5.0 - 0.4 * (t - 2.0) ** 2, rtol=0, atol=1e-14)
    np.testing.assert_allclose(res["f.y"], np.exp(-t) * np.cos(t), rtol=0, atol=1e-15)
    np.testing.assert_allclose(res["g.y"], 3.0, rtol=0, atol=0)


def test_validation():
    with pytest.raises(ValueError, match=r"H_star has shape \(1, 1\), expected \(2, 2\)"):
        StaticMap(0.0, [0.0, 1.0], -1.0)
    with pytest.raises(ValueError, match=r"H_star = .*must be symmetric"):
        StaticMap(0.0, [0.0, 1.0], [[-1.0, 0.5], [0.0, -1.0]])
    with pytest.raises(ValueError, match="theta_star"):
        StaticMap(0.0, math.nan, -1.0)
    with pytest.raises(ValueError, match="y_star"):
        StaticMap(math.inf, 0.0, -1.0)
    with pytest.raises(TypeError, match="callable"):
        StaticMap.from_function(3.0)
