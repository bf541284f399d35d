"""Bounded memory on long runs (each in a child process, both at once).

  * native: the scalar KHV closed loop, 5e6 internal RK4 steps (500 s at dt = 1e-4),
    half through Simulator.simulate chunks, half through Simulator.advance;
  * FMU: PTESController + DelayedQuadraticMap co-simulated by a minimal raw-fmi2 master,
    5e5 communication steps of 1e-4 s (to t = 50 s, where theta_hat has converged).
After the warm-up (1e6 native steps / 5e4 communication steps) the resident set may grow, and
the Python allocations still alive (tracemalloc) may reach, LEAK_BYTES_PER_STEP times the
steps after the warm-up: 5 MB over the 9e6 native and the 9e5 FMU steps that this test ran
before (2.2 MB and 2.5 MB now; measured growth: under 0.02 MB).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

WORKER = Path(__file__).with_name("mem_worker.py")
#: the smallest leak each run must catch, bytes per step after the warm-up (5 MB over 9e6
#: native steps, over 9e5 communication steps)
LEAK_BYTES_PER_STEP = {"native": 5.0 * 2 ** 20 / 9e6, "fmu": 5.0 * 2 ** 20 / 9e5}
FIGURES: dict = {}


def test_long_runs_keep_memory_bounded(fmu_paths, worker_env):
    specs = {"native": {"steps": 5e6},
             "fmu": {"controller": str(fmu_paths["PTESController"]),
                     "plant": str(fmu_paths["DelayedQuadraticMap"]), "steps": 5e5,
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
        limit_mb = LEAK_BYTES_PER_STEP[name] * (r["steps"] - r["warm_steps"]) / 2 ** 20
        assert r["rss_growth_mb"] < limit_mb, (name, limit_mb, r)
        assert r["rss_max_growth_mb"] < limit_mb, (name, limit_mb, r)
        assert r["tracemalloc_current_mb"] < limit_mb, (name, limit_mb, r)
        assert abs(r["theta_hat"] - 2.0) < 1e-3, (name, r)       # and the loop still works
    assert FIGURES["native"]["steps"] - FIGURES["native"]["warm_steps"] >= 4 * 10 ** 6
    assert FIGURES["fmu"]["steps"] - FIGURES["fmu"]["warm_steps"] >= 4 * 10 ** 5
