"""Bounded memory on long runs (each in a child process, both at once).

  * native: the scalar KHV closed loop, 1e7 internal RK4 steps (1000 s at dt = 1e-4),
    half through Simulator.simulate chunks, half through Simulator.advance;
  * FMU: PTESController + DelayedQuadraticMap co-simulated by a minimal raw-fmi2 master,
    1e6 communication steps of 1e-4 s.
After the warm-up (1e6 native steps / 1e5 communication steps) the resident set may grow
by less than 5 MB, and the Python allocations still alive (tracemalloc) stay below 5 MB.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

WORKER = Path(__file__).with_name("mem_worker.py")
LIMIT_MB = 5.0
FIGURES: dict = {}


def test_long_runs_keep_memory_bounded(fmu_paths, worker_env):
    specs = {"native": {"steps": 1e7},
             "fmu": {"controller": str(fmu_paths["PTESController"]),
                     "plant": str(fmu_paths["DelayedQuadraticMap"]), "steps": 1e6,
                     "trace_steps": 20000}}
    procs = {k: subprocess.Popen([sys.executable, str(WORKER), k, json.dumps(v)], text=True,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=worker_env)
             for k, v in specs.items()}
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=400)
        lines = [ln for ln in out.splitlines() if ln.startswith("RESULT ")]
        assert proc.returncode == 0 and lines, f"{name}: rc {proc.returncode}\n{err[-3000:]}"
        FIGURES[name] = json.loads(lines[-1][7:])
    print("\nmemory:", json.dumps(FIGURES, indent=1))
    for name, r in FIGURES.items():
        assert r["rss_growth_mb"] < LIMIT_MB, (name, r)
        assert r["rss_max_growth_mb"] < LIMIT_MB, (name, r)
        assert r["tracemalloc_current_mb"] < LIMIT_MB, (name, r)
        assert abs(r["theta_hat"] - 2.0) < 1e-3, (name, r)       # and the loop still works
    assert FIGURES["native"]["steps"] >= 10 ** 7
    assert FIGURES["fmu"]["steps"] >= 10 ** 6
