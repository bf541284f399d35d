"""Sweeps in batches (systems.studies.sweep_batch): the rows of --batch N are those of
--batch 1, an invalid point is its own row outside any batch, a diverged lane its row."""
from __future__ import annotations

import math

import pytest

from ptes import cli
from systems.studies.sweep import sweep
from systems.studies.sweep_batch import check_batch, chunks

SET = ["D=0", "T_star=2"]


def _rows(res):
    return [[str(v) for v in (res[c][k] for c in res.columns if c != "wall_s")] for k in range(res.t.size)]


def test_batch_rows_are_the_rows_of_one_run_at_a_time(tmp_path):
    # a = 0.2 with omega = 500 diverges (test_sweep); a = 1.5 is invalid (0 < a < 1)
    vary = ["a=0.2;0.5;1.5;0.8", "omega=500;1000", "theta0=-0.8:0.8:8"]      # 64 points
    one = sweep("scalar", vary, SET, t_end=3.0, backend="c", workers=1, batch=1)
    many = sweep("scalar", vary, SET, t_end=3.0, backend="c", workers=1, batch=64,
                 out=tmp_path / "b.csv")
    assert _rows(many) == _rows(one)
    st = list(many["status"])
    assert st.count("invalid") == 16 and "diverged" in st and "ok" in st
    k = st.index("diverged")
    assert many["message"][k].startswith("at t = ") and many["prescribed_time"][k] == 2.0
    assert math.isnan(many["theta_err"][k])
    assert (tmp_path / "b.csv").read_text().count("\n") == 1 + 64


def test_bad_batch_values_exit_2(capsys):
    for bad in (0, -3, 2.5, "8", True):
        with pytest.raises(ValueError, match=r"--batch .* must be an integer >= 1"):
            check_batch(bad)
    assert check_batch(64) == 64 and check_batch(1.0) == 1
    for arg in ("0", "-1", "x"):
        argv = ["sweep", "scalar", "--vary", "a=0.5", "--batch", arg, "--out", "-", "--quiet"]
        try:
            code = cli.main(argv)
        except SystemExit as exc:             # argparse: not an integer
            code = exc.code
        assert code == 2
        assert "--batch" in capsys.readouterr().err


def test_chunks_keep_every_point_once():
    parts = chunks(range(10), 4)
    assert parts == [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9]]


def test_the_default_batch_fits_the_l1_data_cache(monkeypatch):
    from blocks import Simulator
    from blocks.engine import batch
    from systems.studies.scenarios import get

    assert batch.l1_data_bytes() >= 4096 and batch.l1_data_bytes() % 1024 == 0
    sc = get("scalar")
    sim = Simulator(sc.build(sc.make_params()), 1e-4, backend="c", batch_lane=True)
    per_lane = 8 * sim.layout.odb                     # F before the delay buffers
    for l1, lanes in ((48 * 1024, 32), (32 * 1024, 16), (2**20, batch.MOST_LANES), (1024, batch.FEWEST_LANES)):
        monkeypatch.setattr(batch, "l1_data_bytes", lambda l1=l1: l1)
        got = batch.default_lanes(sim)
        assert got == lanes and (got * per_lane <= l1 or got == batch.FEWEST_LANES)
    # a sweep without --batch runs each structure in batches of its default_lanes
    monkeypatch.setattr(batch, "default_lanes", lambda s: 4)
    seen = []
    real = batch.simulate_batch
    monkeypatch.setattr(batch, "simulate_batch",
                        lambda sims, *a, **kw: seen.append(kw["lanes"]) or real(sims, *a, **kw))
    res = sweep("scalar", ["a=0.3:0.6:8"], SET, t_end=0.5, backend="c", workers=1)
    assert seen == [4, 4] and list(res["status"]) == ["ok"] * 8
    assert check_batch(None) is None
