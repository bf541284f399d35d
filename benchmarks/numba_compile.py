"""Benchmark: numba's compile of each paper scenario's kernel, and what it compiled to.

    python benchmarks/numba_compile.py [--scenarios scalar,wiener]

Each scenario in a fresh process with an empty kernel cache, as
tests/blocks/engine/test_c_backend.py compiles it: the Simulator (numba compiles
``evaluate_outputs``) and a first simulate of 0.01 s (``kernel``). Prints the CPU time of
that (user + system of the process, import excluded) and a sha256 of the LLVM IR and of the
assembly of both entries. Run it in two checkouts, one after the other, to compare a change
of the numba backend: the same hashes are the same machine code, so the same records and the
same run speed (benchmarks/bench_engine.py measures that).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ENTRIES = ("evaluate_outputs", "kernel")


def _one(name: str) -> dict:
    """In the child: compile the scenario's kernel; its CPU time and the hashes."""
    sys.path.insert(0, str(ROOT))
    from blocks import Simulator
    from systems.studies.scenarios import SCENARIOS

    sc = SCENARIOS[name]
    diagram = sc.build(sc.make_params())
    t0 = time.process_time()
    sim = Simulator(diagram, sc.dt, backend="numba")
    sim.simulate(0.01)
    cpu = time.process_time() - t0
    llvm, asm = hashlib.sha256(), hashlib.sha256()
    for entry in ENTRIES:
        dispatcher = getattr(sim.module, entry)
        for sig in dispatcher.signatures:
            llvm.update(dispatcher.inspect_llvm(sig).encode())
            asm.update(dispatcher.inspect_asm(sig).encode())
    return {"cpu": cpu, "llvm": llvm.hexdigest()[:12], "asm": asm.hexdigest()[:12]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", help="comma-separated names (default: all)")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print("RESULT " + json.dumps(_one(args.one)))
        return 0
    sys.path.insert(0, str(ROOT))
    from systems.studies.scenarios import SCENARIOS

    names = args.scenarios.split(",") if args.scenarios else sorted(SCENARIOS)
    unknown = sorted(set(names) - set(SCENARIOS))
    if unknown:
        ap.error(f"--scenarios: {', '.join(unknown)} unknown; scenarios: {', '.join(sorted(SCENARIOS))}")
    print(f"{'scenario':<14} {'compile CPU':>11}  {'LLVM IR':<12}  {'assembly':<12}")
    total = 0.0
    for name in names:
        with tempfile.TemporaryDirectory() as cache:
            proc = subprocess.run([sys.executable, __file__, "--one", name], capture_output=True, text=True,
                                  env=dict(os.environ, PTES_CACHE_DIR=cache))
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
        if proc.returncode != 0 or not lines:
            print(f"{name}: failed (exit status {proc.returncode})\n{proc.stderr[-2000:]}", file=sys.stderr)
            return 1
        res = json.loads(lines[-1][7:])
        total += res["cpu"]
        print(f"{name:<14} {res['cpu']:>9.1f} s  {res['llvm']:<12}  {res['asm']:<12}", flush=True)
    print(f"{'all':<14} {total:>9.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
