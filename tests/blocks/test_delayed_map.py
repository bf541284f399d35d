"""DelayedMap: y(t) = Q(theta(t - D))  [outputmap]."""
from __future__ import annotations

import numpy as np
import pytest

from blocks import DelayedMap, Diagram, Simulator, Time


@pytest.mark.parametrize("D", [0.0, 0.25])
def test_delayed_quadratic(D):
    d = Diagram("plant_test")
    d.add("t", Time())
    d.add("plant", DelayedMap(D, 5.0, 2.0, -0.8, theta_history=lambda s: np.asarray(s, float)))
    d.connect("t.y", "plant.theta")
    d.expose_output("y", "plant.y")
    res = Simulator(d, 0.01, compiled=False).simulate(1.0, record=["y"])
    # theta(t) = t (history included), so y = 5 - 0.4 (t - D - 2)^2 exactly (quadratic < cubic)
    np.testing.assert_allclose(res["y"], 5.0 - 0.4 * (res.t - D - 2.0) ** 2, rtol=0, atol=1e-12)
    plant = d.block("plant")
    assert ("delay" in plant.children) == (D > 0)
    # the map delay breaks feedthrough theta -> y; without it the map feeds through
    assert plant.feedthrough == (set() if D > 0 else {("theta", "y")})


def test_validation():
    with pytest.raises(ValueError, match=r"D = -1.*>= 0"):
        DelayedMap(-1.0)
