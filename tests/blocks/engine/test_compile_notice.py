"""numba's first compile of a kernel is announced by one line on stderr, also when stderr is no
terminal (a log, CI): the run of `ptes simulate` with no C compiler and numba installed; a kernel
loaded from numba's disk cache prints nothing."""
from __future__ import annotations

import csv
import os
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("numba", reason="numba is not installed (pip install 'khv-ptes[numba]')")

# a child process with no C compiler on PATH and ziglang unimportable: numba is the default
NO_COMPILER = textwrap.dedent("""
    import sys
    from importlib.abc import MetaPathFinder

    class Refuse(MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] == "ziglang":
                raise ModuleNotFoundError(f"No module named {name!r}")
            return None

    sys.meta_path.insert(0, Refuse())
    from ptes.cli import main
    sys.exit(main(["simulate", "integrator", "--t-end", "0.5", "--out", sys.argv[1], "--quiet"]))
    """)
NOTICE = "ptes: numba is compiling a kernel for this diagram"


def _simulate(tmp_path, out: str) -> subprocess.CompletedProcess:
    empty = tmp_path / "bin"
    empty.mkdir(exist_ok=True)
    env = {k: v for k, v in os.environ.items() if k not in ("CC", "NUMBA_CACHE_DIR")}
    env.update(PATH=str(empty), PTES_CACHE_DIR=str(tmp_path / "kernels"))
    return subprocess.run([sys.executable, "-c", NO_COMPILER, out], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=300)


def _rows(path) -> list:
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def test_first_compile_prints_one_line_then_the_cache_prints_nothing(tmp_path):
    first = _simulate(tmp_path, "first.csv")
    assert first.returncode == 0, first.stderr
    lines = first.stderr.splitlines()
    notices = [ln for ln in lines if ln.startswith(NOTICE)]
    assert len(notices) == 1, first.stderr
    assert str(tmp_path / "kernels") in notices[0] and "10-60 s" in notices[0]
    second = _simulate(tmp_path, "second.csv")     # numba's index files now beside the kernel
    assert second.returncode == 0, second.stderr
    assert NOTICE not in second.stderr, second.stderr
    assert _rows(tmp_path / "second.csv") == _rows(tmp_path / "first.csv")
    assert len(_rows(tmp_path / "first.csv")) > 10
