"""The batched C kernel (blocks.engine.c_batch, blocks.engine.batch): every lane is its single
run, bit for bit; a lane that diverges stops as its single run stops; the others go on."""
from __future__ import annotations

import math

import numpy as np
import pytest

from blocks import Simulator
from blocks.engine import batch
from blocks.engine.c_batch import generate_batch_c
from blocks.engine.backends import c_compiler_command
from blocks.engine.divergence import DivergenceError

pytestmark = [pytest.mark.skipif(c_compiler_command() is None, reason="no C compiler"),
              pytest.mark.filterwarnings("ignore::blocks.engine.guards.NumericalGuardWarning")]

T_END = 3.0
RECORD = ["theta_hat", "Gamma"]
EVERY = 50


def _scalar():
    from systems.studies.scenarios import get
    return get("scalar")


def _sims(points):
    sc = _scalar()
    out = []
    for o in points:
        p = sc.make_params(D=0.0, T_star=2.0, **o)
        out.append(Simulator(sc.build(p), p.check_dt(sc.dt), backend="c"))
    return out


def _single(o):
    sim = _sims([o])[0]
    try:
        return sim.simulate(T_END, record=RECORD, every=EVERY), None
    except DivergenceError as err:
        return err.result, err


def _same(a, b):
    assert np.array_equal(a.t, b.t)
    for c in RECORD:
        assert a[c].tobytes() == b[c].tobytes(), c


def test_64_varied_lanes_are_their_single_runs_one_diverges():
    # a, omega and theta0 vary per lane; a = 0.2 with omega = 500 blows up (test_sweep)
    points = [dict(a=0.2 + 0.6 * (k % 8) / 7, omega=500.0 + 250.0 * (k // 8 % 3), theta0=-1.0 + 0.03 * k)
              for k in range(64)]
    points[5] = dict(a=0.2, omega=500.0, theta0=points[5]["theta0"])
    out = batch.simulate_batch(_sims(points), T_END, record=RECORD, every=EVERY)
    stopped = 0
    for o, (res, err) in zip(points, out):
        ref, ref_err = _single(o)
        _same(res, ref)
        assert (err is None) == (ref_err is None)
        if err is not None:
            stopped += 1
            assert (err.t, err.block, err.state, err.value) == (ref_err.t, ref_err.block, ref_err.state,
                                                                ref_err.value)
            assert str(err) == str(ref_err) and res.meta["diverged"] is err
    assert stopped >= 1 and stopped < 64


def test_shared_parameters_are_compiled_in_and_padding_lanes_are_dropped():
    points = [dict(a=0.3 + 0.05 * k, theta0=0.1 * k) for k in range(5)]      # omega the same in all
    sims = _sims(points)
    buffers: dict = {}
    out = batch.simulate_batch(sims, 1.0, record=RECORD, every=EVERY, lanes=8, buffers=buffers)
    assert len(out) == 5
    # the lanes' rows start on a cache line (the vector loads of the lane loops)
    assert sorted(buffers) == ["F", "I", "REC"]
    assert all(b.ctypes.data % batch.ALIGN == 0 and b.flags.c_contiguous for b in buffers.values())
    src = batch.batch_kernel(sims, 8).source
    assert "#define PTES_NL 8" in src and "? " in src          # a uniform entry's table lookup
    # the cache key (the source) names this machine's CPU: -march=native is never shared
    assert src.startswith(f"#define PTES_TARGET_{batch.native_target()} 1\n")
    assert "-march=native" in batch.NATIVE
    for o, (res, err) in zip(points, out):
        ref = _sims([o])[0].simulate(1.0, record=RECORD, every=EVERY)
        _same(res, ref)
        assert err is None
    # each simulator holds its lane's final state and time, as after its own run
    ref = _sims([points[2]])[0]
    ref.simulate(1.0, record=RECORD, every=EVERY)
    assert sims[2].t == ref.t and np.array_equal(sims[2].F[:ref.layout.odb], ref.F[:ref.layout.odb])


def test_bad_batches_are_refused(monkeypatch):
    sc = _scalar()
    a = _sims([dict(a=0.3)])[0]
    other = Simulator(sc.build(sc.make_params(a=0.3)), 1e-4, backend="c")    # D > 0: other delays
    with pytest.raises(ValueError, match="2 structures; group them"):
        batch.simulate_batch([a, other], 0.1)
    assert batch.group([a, other, a]) == [[0, 2], [1]]
    with pytest.raises(ValueError, match="lanes = 1 must be >= the 2 simulators"):
        batch.simulate_batch([a, a], 0.1, lanes=1)
    with pytest.raises(ValueError, match="on_nonfinite = 'ignore'"):
        batch.simulate_batch([a], 0.1, on_nonfinite="ignore")
    need = batch.lane_bytes(a, 100.0, RECORD, EVERY)
    assert need > 8 * a.F.size
    monkeypatch.setattr(batch, "available_bytes", lambda: 10 * need)
    with pytest.raises(batch.BatchMemoryError, match=r"a batch of 64 lanes needs \d+ MiB .* MiB a lane"):
        batch.simulate_batch([a], 100.0, RECORD, EVERY, lanes=64)
    assert math.isfinite(a.t) and a.t == 0.0                   # refused before anything ran


def test_vector_math_is_opt_in_and_within_1e_12_of_the_single_runs(monkeypatch):
    why = batch.vector_math_unavailable()
    if why is not None:
        pytest.skip(f"vector math: {why}")
    # the paper's scalar example (it converges: a run that does not amplifies the last bits)
    sc = _scalar()
    points = [dict(a=0.3 + 0.1 * k, omega=900.0 + 50.0 * k, theta0=-6.0 + 0.5 * k) for k in range(4)]
    t_end = 20.0

    def sims(pts):
        return [Simulator(sc.build(p), p.check_dt(sc.dt), backend="c")
                for p in (sc.make_params(**o) for o in pts)]

    lanes = sims(points)
    out = batch.simulate_batch(lanes, t_end, record=RECORD, every=EVERY, vector_math=True)
    assert "__simd__" in batch.batch_kernel(lanes, 4, True).source
    assert "__simd__" not in generate_batch_c(lanes[0].layout, 4, lanes[0].F.size)
    worst, differs = 0.0, 0
    for o, (res, err) in zip(points, out):
        ref = sims([o])[0].simulate(t_end, record=RECORD, every=EVERY)
        assert err is None and np.array_equal(res.t, ref.t)
        for c in RECORD:
            worst = max(worst, float(np.max(np.abs(res[c] - ref[c]))))
            differs += res[c].tobytes() != ref[c].tobytes()
    assert 0.0 < worst <= 1e-12 and differs > 0        # used, and within the documented bound
    monkeypatch.setattr(batch, "vector_math_unavailable", lambda: "it needs glibc's libmvec (test)")
    with pytest.raises(ValueError, match="vector_math = True: it needs glibc's libmvec"):
        batch.simulate_batch(sims(points[:2]), 1.0, record=RECORD, every=EVERY, vector_math=True)


def test_blocks_the_same_in_every_lane_run_once_and_lanes_stay_their_single_runs():
    from blocks.engine.c_batch import lane_invariant

    points = [dict(a=0.3 + 0.1 * k, theta0=0.2 * k) for k in range(4)]     # T, omega shared

    def invariant(sims):
        lay = sims[0].layout
        return lane_invariant(lay, batch._uniform(sims, lay), batch._equal_states(sims, lay))

    sims = _sims(points)
    once = invariant(sims)
    # the oscillators of T and 2T and the gains they drive; the dither's amplitude varies, and
    # a delay or a filter with a state of its own is never computed once
    assert {"ctrl/osc_T", "ctrl/osc_2T", "ctrl/K_T", "ctrl/L_T", "ctrl/K_2T"} <= once
    assert not once & {"ctrl/dither", "ctrl/Gamma_filter", "ctrl/theta_hat_T", "plant/delay"}
    assert "ptes_spread(F + " in batch.batch_kernel(sims, 4).source
    # a lane whose oscillator starts elsewhere: that oscillator and what it drives run per lane
    turned = _sims(points)
    turned[1].state("ctrl/osc_T", "chi")[:] = [0.6, 0.8]
    assert not invariant(turned) & {"ctrl/osc_T", "ctrl/K_T", "ctrl/L_T"}
    assert {"ctrl/osc_2T", "ctrl/K_2T"} <= invariant(turned)
    out = batch.simulate_batch(turned, T_END, record=RECORD, every=EVERY)
    for k, (o, (res, err)) in enumerate(zip(points, out)):
        ref = _sims([o])[0]
        if k == 1:              # it diverges, in the batch as alone (where the gain's pulse falls)
            ref.state("ctrl/osc_T", "chi")[:] = [0.6, 0.8]
        try:
            ref_res, ref_err = ref.simulate(T_END, record=RECORD, every=EVERY), None
        except DivergenceError as e:
            ref_res, ref_err = e.result, e
        _same(res, ref_res)
        assert (err is None) == (ref_err is None) and (err is None or str(err) == str(ref_err))


@pytest.mark.parametrize("name", ["multivar", "averaged-exp", "hammerstein"])
def test_identical_lanes_share_every_block_but_the_delays_and_stay_their_single_run(name):
    from blocks.engine.c_batch import lane_invariant
    from systems.studies.scenarios import get

    sc = get(name)
    p = sc.make_params()
    cols = list(sc.columns)
    sims = [Simulator(sc.build(p), p.check_dt(sc.dt), backend="c", batch_lane=True) for _ in range(3)]
    lay = sims[0].layout
    once = lane_invariant(lay, batch._uniform(sims, lay), batch._equal_states(sims, lay))
    assert once and not once & set(lay.lines)
    ref = Simulator(sc.build(p), p.check_dt(sc.dt), backend="c").simulate(1.0, record=cols, every=10)
    for res, err in batch.simulate_batch(sims, 1.0, record=cols, every=10):
        assert err is None and all(res[c].tobytes() == ref[c].tobytes() for c in cols)
