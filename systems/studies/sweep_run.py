"""One run of a sweep, its metrics, and the executors (in-process, local processes, Dask).

    row = run_point(Job(0, "scalar", {"a": 0.3}, 100.0, 1e-4, 0.01, 1e-2, "numba"))
    execute(jobs, workers=2, dask=None, on_row=print)   # rows as runs finish (dask: connect_dask)

A run records theta_hat and Gamma only, every record_every, computes the row
(``metrics``) and drops the records. ``metrics`` applied to the Result of
``scenarios.simulate`` (or to the CSV of ``ptes simulate --out``) gives the same
numbers. Kernels: a Simulator per run; the kernel of a diagram shape is
compiled once per process (numba, C) and kept in memory and on disk, and the
parent warms the disk cache before any worker starts.
"""
from __future__ import annotations

import math
import multiprocessing
import signal
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from systems.studies import sweep_status

METRICS = ("theta_err", "Gamma_err", "settle_time", "prescribed_time")
GAMMA_WINDOW = 2.0          # s after Gamma's settle time
RECORD = ["theta_hat", "Gamma"]


@dataclass(frozen=True)
class Job:
    index: int
    scenario: str
    overrides: dict
    t_end: float
    dt: float | None
    record_every: float | None
    band: float
    backend: str


def metrics(res, p, band: float = 1e-2) -> dict:
    """theta_err, Gamma_err, settle_time and prescribed_time of one run (docs/sweeps.md).

    theta_err: max over t in [settle.theta, t_end] and over components of |theta_hat - theta*|;
    Gamma_err: max entry of |Gamma - inv(H*)| over [settle.hessian, settle.hessian + 2 s]
    (up to t_end); NaN when the run ends before the window starts. settle_time: the first
    recorded time from which max |theta_hat - theta*| stays below ``band`` to the end
    (NaN: outside the band at t_end); prescribed_time: settle.theta."""
    t = np.asarray(res.t, dtype=float)
    n = t.size
    err = np.abs(np.asarray(res["theta_hat"], dtype=float).reshape(n, -1)
                 - np.ravel(np.asarray(p.theta_star, dtype=float)))
    err = err.max(axis=1) if err.shape[1] else np.full(n, np.nan)
    H = np.asarray(p.H_star, dtype=float)
    G_star = np.linalg.inv(H) if H.ndim == 2 else 1.0 / H
    G_err = np.abs(np.asarray(res["Gamma"], dtype=float).reshape(n, -1) - np.ravel(G_star)).max(axis=1)
    s = p.settle
    tol = 1e-9                 # a record at the settle time, up to the rounding of t
    on = t >= s.theta - tol
    theta_err = float(err[on].max()) if on.any() else math.nan
    on = (t >= s.hessian - tol) & (t <= s.hessian + GAMMA_WINDOW + tol)
    Gamma_err = float(G_err[on].max()) if on.any() else math.nan
    out = ~(err < band)        # NaN counts as outside
    if not n or out[-1]:
        settle = math.nan
    else:
        settle = float(t[np.flatnonzero(out)[-1] + 1]) if out.any() else float(t[0])
    return {"theta_err": theta_err, "Gamma_err": Gamma_err, "settle_time": settle,
            "prescribed_time": float(s.theta)}


def record_run(sc, p, t_end: float, dt=None, record_every=None, backend: str | None = None):
    """(Result with theta_hat and Gamma, status code, message) of one run, as
    scenarios.simulate runs it (same dt check, the same decimation, the same kernel)."""
    from blocks import Simulator

    from systems.studies.guards import NumericalGuardWarning
    from systems.studies.scenarios import decimation

    dt = p.check_dt(sc.dt if dt is None else dt)
    every = decimation(sc.record_every if record_every is None else record_every, dt)
    sim = Simulator(sc.build(p), dt, backend=backend)
    with warnings.catch_warnings():       # the guard events go into the status instead
        warnings.simplefilter("ignore", NumericalGuardWarning)
        res = sim.simulate(t_end, record=RECORD, every=every)
    return (res, *sweep_status.of_run(sim))


def failed_row(index: int, code: str, message: str) -> dict:
    """The row of a run without metrics (invalid, diverged, lost, error)."""
    return {"run": index, **{m: math.nan for m in METRICS}, "status": code, "message": message,
            "wall_s": math.nan}


def run_point(job: Job) -> dict:
    """The row of one point: the metrics, status (a code of sweep_status), message, wall_s."""
    from systems.studies.scenarios import get

    wall = time.perf_counter()
    p = None
    try:
        sc = get(job.scenario)
        p = sc.make_params(**job.overrides)
        res, code, message = record_run(sc, p, job.t_end, job.dt, job.record_every, job.backend)
        row = {"run": job.index, **metrics(res, p, job.band), "status": code, "message": message}
        del res
    except Exception as exc:          # an invalid or failing point is a row, not a crash
        row = failed_row(job.index, *sweep_status.of_error(exc))
        if row["status"] == "diverged" and p is not None:   # it stopped at the divergence
            row["prescribed_time"] = float(p.settle.theta)
    if row["status"] == "diverged":   # its records are not finite: nothing measured
        row.update({m: math.nan for m in METRICS if m != "prescribed_time"})
    row["wall_s"] = time.perf_counter() - wall
    return row


def warm(jobs) -> None:
    """Build and call the kernel of each job's diagram (compiled or loaded once per process)."""
    from blocks import Simulator

    from systems.studies.scenarios import get

    for job in jobs:
        try:
            sc = get(job.scenario)
            p = sc.make_params(**job.overrides)
            dt = p.check_dt(sc.dt if job.dt is None else job.dt)
            Simulator(sc.build(p), dt, backend=job.backend).simulate(dt, record=RECORD)  # jit on 1st call
        except Exception:             # the run itself reports the error
            pass


class WorkerDied(OSError):
    """A local worker process ended abruptly (killed, out of memory): exit status 1."""


def _worker_start(jobs) -> None:
    """A local worker ignores Ctrl-C (the terminal sends it to the whole process group): the
    parent keeps the rows written and stops the workers. Then warm its kernels."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm(jobs)


def shapes(jobs) -> list:
    """One job per distinct shape of the varied values (a new vector length or word may
    change the diagram; numbers never do)."""
    seen, out = set(), []
    for job in jobs:
        key = tuple((k, np.shape(v) if not isinstance(v, str) else v) for k, v in job.overrides.items())
        if key not in seen:
            seen.add(key)
            out.append(job)
    return out


def connect_dask(dask):
    """(client, own) for ``--dask``: ``dask`` itself when it is a distributed.Client (own False),
    else a Client connected to the address (own True: the caller closes it). ValueError, before
    any work, when dask.distributed is not installed or the scheduler cannot be reached."""
    try:
        from distributed import Client
    except ImportError:
        raise ValueError(f"--dask {dask}: needs dask.distributed, which is not installed "
                         "(pip install 'khv-ptes[dask]')") from None
    if isinstance(dask, Client):
        return dask, False
    try:
        return Client(dask, timeout="20s"), True
    except OSError as exc:
        raise ValueError(f"--dask {dask}: cannot reach the scheduler ({exc})") from None


def run_points(jobs) -> list:
    """The rows of a task of one run at a time (--batch 1)."""
    return [run_point(job) for job in jobs]


def one_point_tasks(jobs, workers: int) -> tuple:
    """(function, [list of jobs]) of the tasks of one run at a time: one point each."""
    return run_points, [[job] for job in jobs]


def execute(jobs, on_row, workers: int = 1, dask=None, tasks=one_point_tasks) -> None:
    """Run ``jobs``, calling ``on_row(row)`` in this process as each finishes (a batch's rows
    when its batch finishes: a worker that dies mid-batch loses none of them to a half-written
    table, ``--resume`` runs them again).

    workers = 1 and no dask: in this process. dask: a distributed.Client (``connect_dask``);
    the scheduler reruns the tasks of a lost worker, and a task lost for good gives a row
    with status 'lost' for each of its points (``--resume`` runs them again).
    tasks(jobs, workers): (function, [list of jobs]) of the tasks, one point each by default
    (sweep_batch.tasks: batches)."""
    jobs = list(jobs)
    if not jobs:
        return
    warm(shapes(jobs))                # parent: compile once, fill the disk cache
    if dask is not None:
        return _execute_dask(jobs, tasks, on_row, dask)
    fn, work = tasks(jobs, workers)
    if workers <= 1:
        for part in work:
            for row in fn(part):
                on_row(row)
        return
    method = "fork" if sys.platform == "linux" else "spawn"
    ctx = multiprocessing.get_context(method)
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx,
                               initializer=_worker_start, initargs=(shapes(jobs),))
    try:
        futures = [pool.submit(fn, part) for part in work]
        for fut in as_completed(futures):
            for row in fut.result():
                on_row(row)
    except BrokenProcessPool as exc:
        raise WorkerDied(f"a sweep worker process died ({exc}); the finished rows are kept: "
                         "run the same command with --resume") from None
    except BaseException:             # Ctrl-C: keep the rows written, stop the workers
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _execute_dask(jobs, tasks, on_row, client) -> None:
    from distributed import as_completed as dask_completed

    client.run(warm, shapes(jobs))            # every worker: load or compile the kernels
    fn, work = tasks(jobs, len(client.scheduler_info().get("workers", {})) or 1)
    futures = {client.submit(fn, part, pure=False): part for part in work}
    for fut in dask_completed(futures):
        try:
            rows = fut.result()
        except Exception as exc:             # KilledWorker after the scheduler's retries
            rows = [failed_row(job.index, *sweep_status.of_error(exc, lost=True)) for job in futures[fut]]
        for row in rows:
            on_row(row)
