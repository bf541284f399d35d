"""A refused sweep writes nothing: `ptes sweep --dask` without dask.distributed exits 2 before
any work, with no --out file, and with --resume the file it would go on with is left as it was."""
from __future__ import annotations

import sys

import pytest

from ptes import cli

SWEEP = ["sweep", "scalar", "--vary", "a=0.5;0.7", "--set", "D=1", "--set", "T_star=10", "--t-end", "14",
         "--backend", "c", "--quiet"]
ADDRESS = "tcp://127.0.0.1:8786"


@pytest.fixture
def no_dask(monkeypatch):
    """`import distributed` fails, as where the dask extra is not installed."""
    monkeypatch.setitem(sys.modules, "distributed", None)


def _assert_message(capsys):
    err = capsys.readouterr().err
    assert f"--dask {ADDRESS}: needs dask.distributed" in err and "pip install 'khv-ptes[dask]'" in err, err
    assert "Traceback" not in err


def test_without_dask_no_out_file_is_written(tmp_path, capsys, no_dask):
    out = tmp_path / "a.csv"
    assert cli.main(SWEEP + ["--dask", ADDRESS, "--out", str(out)]) == 2
    assert list(tmp_path.iterdir()) == []
    _assert_message(capsys)


def test_without_dask_a_resumed_file_is_left_as_it_was(tmp_path, capsys, monkeypatch):
    out = tmp_path / "a.csv"
    assert cli.main(SWEEP + ["--workers", "1", "--out", str(out)]) == 0
    header, first, _second = out.read_bytes().splitlines(keepends=True)
    out.write_bytes(header + first)                      # one run done, one still to run
    before = out.stat()
    monkeypatch.setitem(sys.modules, "distributed", None)
    capsys.readouterr()
    assert cli.main(SWEEP + ["--dask", ADDRESS, "--out", str(out), "--resume"]) == 2
    after = out.stat()                                   # not rewritten, not even with the same bytes
    assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)
    assert out.read_bytes() == header + first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    _assert_message(capsys)


@pytest.mark.parametrize("extra, says", [(["--batch", "1"], "--vector-math is for the batched C kernels: not with --batch 1"),
                                         (["--backend", "numba"], "and --backend numba")])
def test_vector_math_without_a_batched_c_kernel_is_refused(tmp_path, capsys, extra, says):
    out = tmp_path / "a.csv"
    assert cli.main(SWEEP + ["--vector-math", "--out", str(out)] + extra) == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []


def test_vector_math_where_it_is_unavailable_says_why(tmp_path, capsys, monkeypatch):
    from blocks.engine import batch

    monkeypatch.setattr(batch, "vector_math_unavailable", lambda: "it needs glibc's libmvec (test)")
    assert cli.main(SWEEP + ["--vector-math", "--out", str(tmp_path / "a.csv")]) == 2
    err = capsys.readouterr().err
    assert "--vector-math: it needs glibc's libmvec (test); leave it off" in err, err
    assert list(tmp_path.iterdir()) == []
