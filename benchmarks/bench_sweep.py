"""Benchmark: runs per second of `ptes sweep` on the scalar example (t_end = 100 s, dt = 1e-4).

    python benchmarks/bench_sweep.py [--runs 6] [--backend numba|c] [--t-end 100]
    python benchmarks/bench_sweep.py --batches 1,4,16,64,256 [--t-end 10] [--runs 16] [--rounds 2]

Four ways to make the same runs (a over [0.4, 0.7], one diagram shape; the kernel is
built before any timing):
  single   one Simulator per run, one after the other in this process (the baseline)
  1 worker sweep(workers=1)  (in this process, with the metrics and the CSV rows)
  2 workers sweep(workers=2) (two local processes; their start-up is timed)
  dask     sweep(dask=client) on a LocalCluster of 2 single-threaded worker processes
           on 127.0.0.1 (the cluster's start-up and the first kernel load in each
           worker are not timed: a long-lived cluster pays them once)
With --batches 1,4,16,64,256: runs/s per core (sweep(workers=1), one process) of the
batched C kernel at each batch size, and at the default (no --batch: batch.default_lanes),
against --batch 1 in the same run, for the scalar
example (theta0 and a varied, omega shared; then omega varied per lane too) and the
multivariable one (a and y_star; then omega per lane, also with --vector-math), over --t-end
(default 10 s here); each of --rounds rounds times --batch 1 and then every size, and the
best rate of each is kept (a noisy machine slows some runs, never speeds one up).

Prints runs/s; busy: the time the workers spent in runs over workers x wall time (1: the
sweep machinery costs nothing between runs; below 1 on a loaded machine the workers
wait for a core too); the parallel efficiency at 2 workers (rate(2) / (2 rate(1)), target
>= 0.9), the Dask overhead (time(dask) / time(2 workers) - 1, target <= 10 %) and the
peak resident memory per worker. A shared, noisy machine moves these numbers:
repeat, and read them against `nproc` and the load.
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--t-end", type=float, default=None, help="horizon (default 100 s; 10 s with --batches)")
    ap.add_argument("--backend", default="numba", choices=("numba", "c"))
    ap.add_argument("--batches", default=None, metavar="B1,B2,...",
                    help="batch sizes to time against --batch 1 (the batched kernel's table)")
    ap.add_argument("--rounds", type=int, default=2,
                    help="with --batches: rounds of every batch size after --batch 1; the best of each is kept")
    ap.add_argument("--cases", default=None, metavar="scalar,multivar",
                    help="with --batches: the examples to time (default both)")
    args = ap.parse_args(argv)
    if args.batches:
        return batch_table(args)
    args.t_end = 100.0 if args.t_end is None else args.t_end
    os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))

    from blocks import Simulator
    from systems.studies.scenarios import get
    from systems.studies.sweep import sweep
    from systems.studies.sweep_run import RECORD, Job, warm

    sc = get("scalar")
    vary = [f"a=0.4:0.7:{args.runs}"]
    values = [0.4 + 0.3 * k / (args.runs - 1) for k in range(args.runs)]
    Simulator(sc.build(sc.make_params()), 1e-4, backend=args.backend).simulate(1e-4, record=RECORD)
    common = dict(t_end=args.t_end, backend=args.backend)

    t = time.perf_counter()
    for a in values:
        p = sc.make_params(a=a)
        Simulator(sc.build(p), 1e-4, backend=args.backend).simulate(args.t_end, record=RECORD, every=100)
    times = {"single": time.perf_counter() - t}
    mem, busy = {"single": peak_mib()}, {"single": 1.0}
    with tempfile.TemporaryDirectory() as tmp:
        for label, kw in (("1 worker", {"workers": 1}), ("2 workers", {"workers": 2})):
            t = time.perf_counter()
            res = sweep("scalar", vary, out=Path(tmp) / "s.csv", **kw, **common)
            times[label] = time.perf_counter() - t
            busy[label] = float(res["wall_s"].sum()) / (kw["workers"] * times[label])
        mem["1 worker"] = peak_mib()
        mem["2 workers"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            print("dask.distributed not installed: pip install 'khv-ptes[dask]'; no dask timing")
        else:
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                              dashboard_address=None) as cluster, Client(cluster) as client:
                client.run(warm, [Job(0, "scalar", {}, args.t_end, None, None, 1e-2, args.backend)])
                t = time.perf_counter()
                res = sweep("scalar", vary, dask=client, out=Path(tmp) / "d.csv", **common)
                times["dask"] = time.perf_counter() - t
                busy["dask"] = float(res["wall_s"].sum()) / (2 * times["dask"])
                rss = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
                mem["dask"] = max(rss.values())
    print(f"scalar example, {args.runs} runs of {args.t_end:g} s (dt = 1e-4, backend {args.backend}), "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}:")
    for label, sec in times.items():
        print(f"  {label:10s} {sec:7.2f} s  {args.runs / sec:6.2f} runs/s  busy {busy[label]:4.2f}  "
              f"peak RSS {mem[label]:4.0f} MiB" + (" per worker" if label in ("2 workers", "dask") else ""))
    eff = times["1 worker"] / (2 * times["2 workers"])
    print(f"parallel efficiency at 2 workers: {eff:.2f} (target >= 0.9); 1 worker vs single Simulator "
          f"runs: {times['single'] / times['1 worker']:.2f}")
    if "dask" in times:
        print(f"Dask overhead against 2 local workers: {100 * (times['dask'] / times['2 workers'] - 1):+.1f} % "
              "(target <= 10 %)")


# T_star sets the delays' lengths, hence the rings' sizes: points of different T_star never
# share a batch, so the multivariable cases vary y_star (the map's value at its optimum)
# the last of each example: omega per lane with the opt-in vector math (where available)
CASES = (("scalar", "omega shared", ["theta0=-6:-4", "a=0.3:0.7"], False),
         ("scalar", "omega per lane", ["theta0=-6:-4", "a=0.3:0.7", "omega=900:1100"], False),
         ("scalar", "+ vector math", ["theta0=-6:-4", "a=0.3:0.7", "omega=900:1100"], True),
         ("multivar", "omega shared", ["a=0.3:0.7", "y_star=0.5:1.5"], False),
         ("multivar", "omega per lane", ["a=0.3:0.7", "y_star=0.5:1.5", "omega=8:12"], False),
         ("multivar", "+ vector math", ["a=0.3:0.7", "y_star=0.5:1.5", "omega=8:12"], True))


def batch_table(args) -> None:
    """runs/s per core of --batch B against --batch 1, in this process, side by side."""
    from blocks.engine.batch import lane_bytes
    from systems.studies.sweep import sweep
    from systems.studies.sweep_run import RECORD

    sizes = [int(b) for b in args.batches.split(",")]
    t_end = 10.0 if args.t_end is None else args.t_end
    print(f"batched kernels: runs/s per core, t_end = {t_end:g} s (dt = 1e-4), {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}")
    from blocks import Simulator
    from blocks.engine.batch import default_lanes, vector_math_unavailable
    from systems.studies.scenarios import get

    for scenario, label, vary, vm in [c for c in CASES if not args.cases or c[0] in args.cases.split(",")]:
        if vm and vector_math_unavailable():
            print(f"  {scenario:8s} {label:14s} not here: {vector_math_unavailable()}")
            continue

        def rate(batch, n):
            kw = dict(samples=n, seed=0, t_end=t_end, backend="c", workers=1, batch=batch,
                      vector_math=vm and batch != 1)
            sweep(scenario, vary, **dict(kw, t_end=1e-3))       # the same points: kernels built
            t = time.perf_counter()
            sweep(scenario, vary, **kw)
            return n / (time.perf_counter() - t)

        auto = default_lanes(Simulator(get(scenario).build(get(scenario).make_params()), 1e-4, backend="c",
                                       batch_lane=True))
        best = dict.fromkeys([1, *sizes, None], 0.0)
        for _round in range(args.rounds):          # each size right after --batch 1, in turn
            for b in best:
                # 2 b points: sweep(workers=1) makes two tasks or more, so each is a batch of b lanes
                lanes = auto if b is None else b
                best[b] = max(best[b], rate(b, args.runs if b == 1 else max(2 * lanes, args.runs)))
        base = best[1]
        cells = [f"{'default ' + str(auto) if b is None else b}: {best[b]:6.2f} ({best[b] / base:4.1f}x)"
                 for b in [*sizes, None]]
        print(f"  {scenario:8s} {label:14s} --batch 1 {base:6.2f} runs/s | " + " | ".join(cells))
    for scenario in ("scalar", "multivar"):
        sc = get(scenario)
        p = sc.make_params()
        sim = Simulator(sc.build(p), p.check_dt(sc.dt), backend="c")
        print(f"  memory per lane, {scenario} over 100 s: {lane_bytes(sim, 100.0, RECORD, 100) / 2**20:.1f} MiB")


if __name__ == "__main__":
    main()
