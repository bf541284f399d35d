"""FMI call-sequence fuzzing (hypothesis stateful, fmpy raw fmi2 calls) in child processes.

Two workers run at once (controller and plant FMU), each many hypothesis examples in
one process; the reference model and what it checks are in fmi_fuzz.py. A crash or a
hang of a worker fails the test with the worker's output; so does any status the model
does not allow. PTES_FUZZ_SEED overrides the seed, PTES_FUZZ_EXAMPLES the examples per
worker (default 600: more than 1000 sequences in all).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmi_harness import small_state_blob

WORKER = Path(__file__).with_name("fmi_worker.py")
SEED = int(os.environ.get("PTES_FUZZ_SEED", "20261214"))
EXAMPLES = int(os.environ.get("PTES_FUZZ_EXAMPLES", "600"))
SUMMARY: dict = {}


def _launch(model, fmus, env, seed, examples, foreign):
    path, unzip = fmus[model]
    spec = {"fmu": path, "unzip": unzip, "model": model, "examples": examples, "steps": 40,
            "seed": seed, "foreign": foreign}
    return subprocess.Popen([sys.executable, str(WORKER), "fuzz", json.dumps(spec)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def test_fuzz_call_sequences(fmu_unzipped, fmu_libs, worker_env, tmp_path):
    foreign_c = small_state_blob(fmu_libs["DelayedQuadraticMap"], tmp_path / "plant.state")
    foreign_p = small_state_blob(fmu_libs["PTESController"], tmp_path / "ctrl.state")
    t0 = time.perf_counter()
    procs = {"PTESController": _launch("PTESController", fmu_unzipped, worker_env, SEED,
                                       EXAMPLES, foreign_c),
             "DelayedQuadraticMap": _launch("DelayedQuadraticMap", fmu_unzipped, worker_env,
                                            SEED + 1, EXAMPLES * 2 // 3, foreign_p)}
    results, problems = {}, []
    for model, proc in procs.items():
        try:
            out, err = proc.communicate(timeout=420)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
            problems.append(f"{model}: the fuzzing worker hung (killed after 420 s)\n{err[-3000:]}")
            continue
        lines = [ln for ln in out.splitlines() if ln.startswith("RESULT ")]
        if proc.returncode != 0 or not lines:
            problems.append(f"{model}: worker exited with {proc.returncode} (a crash?)\n{err[-3000:]}")
            continue
        res = json.loads(lines[-1][7:])
        results[model] = res
        if res["failure"]:
            problems.append(f"{model} (seed {SEED}): {res['failure']}")
    wall = time.perf_counter() - t0
    SUMMARY.update(wall=wall, results=results)
    (tmp_path / "fuzz_summary.json").write_text(json.dumps(SUMMARY, indent=1))
    total = sum(r["sequences"] for r in results.values())
    print(f"\nFMI fuzzing: {total} sequences, {sum(r['calls'] for r in results.values())} calls, "
          f"{sum(r['good_steps'] for r in results.values())} accepted doSteps, "
          f"{sum(sum(r['illegal'].values()) for r in results.values())} forbidden calls made (none "
          f"answered fmi2OK but fmi2SetFMUstate of a lost state), {wall:.1f} s wall; "
          f"known deviations: {[r['known'] for r in results.values()]}")
    for model, r in results.items():              # every message logged with its call's status (fmi_fuzz)
        print(f"{model}: status returned | status logged | category: count\n"
              + "\n".join(f"  {k}: {v}" for k, v in r["logged"].items()))
    assert not problems, "\n\n".join(problems)
    assert total >= 1000


def test_fatal_then_free(fmu_unzipped, worker_env):
    """20 instances that each end in fmi2Fatal (invalid T_star) and are freed, then a normal one.

    pythonfmu 0.7.0 drops the instance's references once more than it owns on a fatal; without
    the slave giving them back (fmu_build/runtime/slave.py, _hold_refs) this crashes after a few."""
    path, unzip = fmu_unzipped["PTESController"]
    spec = {"fmu": path, "unzip": unzip, "count": 20, "param": "T_star", "value": 1.0}
    proc = subprocess.run([sys.executable, str(WORKER), "fatals", json.dumps(spec)],
                          capture_output=True, text=True, env=worker_env, timeout=300)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, (f"crashed with {proc.returncode} after "
                                            f"{proc.stdout.count('PROGRESS')} fatal instance(s)")
    res = json.loads(lines[-1][7:])
    assert set(res["statuses"]) <= {"Error", "Fatal"} and res["after"] == ["OK", "OK"]
