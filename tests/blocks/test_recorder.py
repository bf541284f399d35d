"""Recorder decimation and simulate(record=..., every=...)."""
from __future__ import annotations

import numpy as np
import pytest

from blocks import Constant, Diagram, Integrator, Recorder, Simulator, Time


def _diagram(every=5, prefix=False):
    d = Diagram("rec")
    d.add("t", Time())
    d.add("c", Constant([1.0, 2.0]))
    d.add("i", Integrator([0.0, 0.0]))
    d.connect("c.y", "i.u")
    d.add("rec", Recorder({"time": (), "ramp": (2,)}, every=every, prefix=prefix))
    d.connect("t.y", "rec.time").connect("i.y", "rec.ramp")
    return d


def test_recorder_decimation():
    dt = 0.01
    sim = Simulator(_diagram(every=5), dt, compiled=False)
    res = sim.simulate(1.0)
    assert set(res.keys()) == {"time", "ramp"}
    np.testing.assert_allclose(res.t, 0.05 * np.arange(21), rtol=0, atol=1e-14)
    np.testing.assert_allclose(res["time"], res.t, rtol=0, atol=1e-14)
    assert res["ramp"].shape == (21, 2)
    np.testing.assert_allclose(res["ramp"], np.outer(res.t, [1.0, 2.0]), rtol=0, atol=1e-13)
    # a second call continues on the same decimation grid without repeating t = 1.0
    res2 = sim.simulate(1.5)
    np.testing.assert_allclose(res2.t, 1.0 + 0.05 * np.arange(11), rtol=0, atol=1e-13)
    res3 = sim.simulate(1.52)                             # starts off the decimation grid
    np.testing.assert_allclose(res3.t, [1.5], rtol=0, atol=1e-13)


def test_record_list_every_and_time_axis():
    # res.t follows the explicit record list, the Recorder's rows keep their own times
    # (regression: res.t used to be the Recorder's decimated axis)
    sim = Simulator(_diagram(every=5), 0.01, compiled=False)
    res = sim.simulate(0.3, record={"x": "i.y", "clock": "t.y"}, every=3)
    np.testing.assert_allclose(res.t, 0.03 * np.arange(11), rtol=0, atol=1e-14)
    assert len(res["x"]) == len(res.t) == len(res["clock"])
    np.testing.assert_allclose(res["clock"], res.t, rtol=0, atol=1e-14)
    assert len(res["time"]) == 7
    np.testing.assert_allclose(res.times["time"], 0.05 * np.arange(7), rtol=0, atol=1e-14)


def test_prefixed_columns_in_subsystem():
    outer = Diagram("outer")
    outer.add("sub", _diagram(every=2, prefix=True))
    res = Simulator(outer, 0.1, compiled=False).simulate(1.0)
    assert set(res.keys()) == {"sub/rec.time", "sub/rec.ramp"}
    assert len(res.t) == 6


def test_validation():
    with pytest.raises(ValueError, match=r"every = 0 must be an integer >= 1"):
        Recorder(["a"], every=0)
    rec = Recorder(["a", "b"])
    assert rec.inputs == {"a": (), "b": ()} and not rec.outputs
