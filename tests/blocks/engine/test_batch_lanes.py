"""Simulator(batch_lane=True): a batch writes the lane's delay histories straight into its column.
Its records and states are those of a complete simulator's, bit for bit; on its own it refuses to
run, and a simulator whose delay buffers stayed in a batch is refused until it is reset."""
from __future__ import annotations

import numpy as np
import pytest

from blocks import Simulator
from blocks.engine import batch
from blocks.engine.backends import c_compiler_command
from blocks.engine.cosim_port import CoSimPort

from .test_batch import EVERY, RECORD, _same, _scalar

pytestmark = [pytest.mark.skipif(c_compiler_command() is None, reason="no C compiler"),
              pytest.mark.filterwarnings("ignore::blocks.engine.guards.NumericalGuardWarning")]

T_END = 2.0
# the scalar example's delays (the plant's 'paper' history is a sine, the others are constants)
POINTS = [dict(a=0.3 + 0.05 * k, theta0=-1.0 + 0.4 * k) for k in range(6)]


def _make(o, **kw):
    sc = _scalar()
    p = sc.make_params(**o)
    return Simulator(sc.build(p), p.check_dt(sc.dt), backend="c", **kw)


def test_lanes_are_the_complete_simulators_bit_for_bit_and_keep_state_completes_them():
    full = [_make(o) for o in POINTS]
    lanes = [_make(o, batch_lane=True) for o in POINTS]
    assert all(np.count_nonzero(s.F[s.layout.odb:]) == 0 for s in lanes)       # histories not in F
    assert lanes[0].F.size == full[0].F.size and batch.batch_key(lanes[0]) == batch.batch_key(full[0])
    a = batch.simulate_batch(full, T_END, RECORD, EVERY, lanes=8, keep_state=True)
    b = batch.simulate_batch(lanes, T_END, RECORD, EVERY, lanes=8, keep_state=True)
    for (ra, ea), (rb, eb), f, lane in zip(a, b, full, lanes):
        assert ea is None and eb is None
        _same(ra, rb)
        assert f.F.tobytes() == lane.F.tobytes() and np.array_equal(f.I, lane.I)
    # keep_state gave the lane its delay buffers: it runs on as its single run does
    alone = _make(POINTS[3])
    alone.simulate(T_END)
    _same(lanes[3].simulate(T_END + 1.0, RECORD, EVERY), alone.simulate(T_END + 1.0, RECORD, EVERY))


def test_a_batch_of_lanes_and_complete_simulators_is_each_single_run():
    sims = [_make(o, batch_lane=k % 2 == 0) for k, o in enumerate(POINTS)]
    out = batch.simulate_batch(sims, T_END, RECORD, EVERY)
    for o, (res, err) in zip(POINTS, out):
        assert err is None
        _same(res, _make(o).simulate(T_END, RECORD, EVERY))


def test_a_lane_alone_is_refused_with_the_reason():
    lane = _make(POINTS[0], batch_lane=True)
    for call in (lambda: lane.simulate(1.0), lambda: lane.advance(0.0, 1e-3), lambda: lane.outputs(),
                 lambda: lane.get_state(), lambda: lane.set_inputs({}), lambda: CoSimPort(lane, "y")):
        with pytest.raises(RuntimeError, match=r"cannot run on its own: it is a batch lane \(batch_lane=True\)"):
            call()
    assert lane.t == 0.0 and np.count_nonzero(lane.F[lane.layout.odb:]) == 0   # nothing ran
    # a complete state makes it a complete simulator
    lane.set_state(_make(POINTS[0]).get_state())
    _same(lane.simulate(0.5, RECORD, EVERY), _make(POINTS[0]).simulate(0.5, RECORD, EVERY))


def test_buffers_left_in_a_batch_are_refused_until_reset():
    sims = [_make(o, batch_lane=k == 0) for k, o in enumerate(POINTS[:2])]
    batch.simulate_batch(sims, 0.5, RECORD, EVERY)              # keep_state=False
    for s in sims:
        with pytest.raises(RuntimeError, match=r"delay buffers stayed in the batch"):
            s.simulate(1.0)
    with pytest.raises(ValueError, match=r"simulator 0 cannot run: its delay buffers stayed in the batch"):
        batch.simulate_batch(sims, 1.0, RECORD, EVERY)
    for s in sims:
        s.reset()
    out = batch.simulate_batch(sims, 0.5, RECORD, EVERY)
    for o, (res, _err) in zip(POINTS[:2], out):
        _same(res, _make(o).simulate(0.5, RECORD, EVERY))
