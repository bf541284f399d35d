"""SaturatingIntegrator: x' = u inside [lo, hi], stops at a bound (anti-windup), projected."""
import numpy as np
import pytest

from blocks import Constant, Diagram, Simulator
from blocks.saturating_integrator import SaturatingIntegrator, actuator_bounds


def _run(u, lo, hi, x0=0.0, backend="c"):
    d = Diagram("sat")
    d.add("u", Constant(u))
    d.add("i", SaturatingIntegrator(x0, lo, hi))
    d.connect("u.y", "i.u")
    d.expose_output("y", "i.y")
    return Simulator(d, 1e-2, backend=backend).simulate(1.0, record=["y"])["y"]


@pytest.mark.parametrize("backend", ["c", "python"])
def test_stops_at_the_upper_bound_and_leaves_it(backend):
    y = _run(1.0, -1.0, 0.5, backend=backend)
    assert y[40] == pytest.approx(0.4) and y[-1] == 0.5 and y.max() == 0.5
    y = _run(-1.0, -1.0, 0.5, x0=0.5, backend=backend)       # leaves the bound inwards at once
    assert y[10] == pytest.approx(0.4) and y[-1] == pytest.approx(-0.5)


def test_vector_with_an_open_side():
    y = _run(np.array([1.0, -1.0]), [-np.inf, -0.25], [0.5, np.inf], x0=np.zeros(2))
    assert y[-1].tolist() == [0.5, -0.25]


def test_actuator_bounds_shrink_by_the_dither_and_name_the_bound():
    assert actuator_bounds(-1.0, 3.0, 0.5) == (-0.5, 2.5)
    lo, hi = actuator_bounds(-np.inf, [1.0, 2.0], [0.5, 0.25], n=2)
    assert lo.tolist() == [-np.inf, -np.inf] and hi.tolist() == [0.5, 1.75]
    with pytest.raises(ValueError, match=r"theta_max - theta_min = 0.5 must be > 2 a = 1.0"):
        actuator_bounds(0.0, 0.5, 0.5)
    with pytest.raises(ValueError, match=r"theta0 = -5.0 must lie in \[theta_min \+ a, theta_max - a\]"):
        actuator_bounds(-4.0, 3.0, 0.5, theta0=-5.0)
    with pytest.raises(ValueError, match="initial"):
        SaturatingIntegrator(2.0, 0.0, 1.0)
