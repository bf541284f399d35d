"""A sweep's points in the lanes of batched C kernels (blocks.engine.batch): the rows of run_point.

    rows = run_batch(jobs, lanes=64)      # one row per job, as run_point gives it

Each job's parameter set is made and checked first: an invalid point is its row at once and
enters no batch. The others are grouped by the structure of their diagram (batch.group: the
layout's key and the delay rings), and each group runs in batches of at most ``lanes``
(fewer where the memory available asks for it); a batch records theta_hat and Gamma, the
rows are measured from each lane's records (sweep_run.metrics), and the records are dropped
before the next batch. A lane that diverged is the row of a DivergenceError, as its own run.
"""
from __future__ import annotations

import math
import time
import warnings
from functools import partial

from systems.studies import sweep_status
from systems.studies.sweep_run import RECORD, Job, failed_row, metrics, one_point_tasks

#: the batches' arrays, reused by every batch of this process of the same shape (a worker runs
#: many tasks: their pages are allocated and zeroed once); one set (simulate_batch replaces an
#: array of another shape), dropped by release_buffers at the end of a sweep
_BUFFERS: dict = {}


def release_buffers() -> None:
    """Free the batches' arrays of this process."""
    _BUFFERS.clear()


def check_batch(batch) -> int | None:
    """--batch as an integer >= 1, or None: chosen per structure (batch.default_lanes);
    ValueError naming the value and the bound otherwise."""
    if batch is None:
        return None
    if isinstance(batch, bool) or not isinstance(batch, (int, float)) or int(batch) != batch or batch < 1:
        raise ValueError(f"--batch {batch!r} must be an integer >= 1 (1: one run at a time)")
    return int(batch)


def _prepared(job: Job):
    """(simulator, params, every) of a job, or the row of a point refused before it runs."""
    from blocks import Simulator

    from systems.studies.scenarios import decimation, get

    try:
        sc = get(job.scenario)
        p = sc.make_params(**job.overrides)
        dt = p.check_dt(sc.dt if job.dt is None else job.dt)
        every = decimation(sc.record_every if job.record_every is None else job.record_every, dt)
        return Simulator(sc.build(p), dt, backend="c", batch_lane=True), p, every
    except Exception as exc:
        return failed_row(job.index, *sweep_status.of_error(exc))


def _row(job, sim, p, res, err, wall):
    if err is not None:
        row = failed_row(job.index, *sweep_status.of_error(err))
        row["prescribed_time"] = float(p.settle.theta)
    else:
        row = {"run": job.index, **metrics(res, p, job.band), "status": "", "message": ""}
        row["status"], row["message"] = sweep_status.of_run(sim)
        if row["status"] == "diverged":
            row.update({m: math.nan for m in ("theta_err", "Gamma_err", "settle_time")})
    row["wall_s"] = wall
    return row


def _single(sim, t_end, every):
    from blocks.engine.divergence import DivergenceError

    sim.batch_lane = False       # alone: its delay histories in its own F
    sim.reset()
    try:
        return sim.simulate(t_end, record=RECORD, every=every), None
    except DivergenceError as err:
        return err.result, err


def lanes_that_fit(sim, t_end: float, every: int, lanes: int) -> int:
    """``lanes``, or fewer where a batch of them would not fit half of the memory available."""
    from blocks.engine.batch import available_bytes, lane_bytes

    have = available_bytes()
    if have is None:
        return lanes
    per = lane_bytes(sim, t_end, RECORD, every)
    return max(1, min(lanes, int(0.5 * have // per)))


def _pow2(n: int) -> int:
    """The least power of two >= n (a short batch pads to it: a handful of kernel sizes)."""
    return 1 << max(0, (int(n) - 1).bit_length())


def chunks(jobs, size: int) -> list:
    """The jobs in order, in lists of at most ``size`` (what one task of a worker runs)."""
    jobs = list(jobs)
    return [jobs[k:k + size] for k in range(0, len(jobs), size)]


def tasks(jobs, workers: int, batch: int | None = None, vector_math: bool = False) -> tuple:
    """(function, [list of jobs]) of a sweep's tasks: a batch each (run_batch; ``batch`` None:
    lanes chosen per structure), the jobs shared among the workers (two tasks or more a worker,
    while a task keeps >= 1 point: the last tasks do not wait on one worker); one point each
    for --batch 1 or a backend other than C."""
    from blocks.engine.batch import MOST_LANES

    jobs = list(jobs)
    if batch == 1 or any(job.backend != "c" for job in jobs):
        return one_point_tasks(jobs, workers)
    most = MOST_LANES if batch is None else batch
    size = max(1, min(most, math.ceil(len(jobs) / (2 * max(workers, 1)))))   # >= 2 tasks a worker
    return partial(run_batch, lanes=batch, vector_math=vector_math), chunks(jobs, size)


def run_batch(jobs, lanes: int | None = None, vector_math: bool = False) -> list:
    """The rows of ``jobs`` (one each, in no particular order), run in batches of ``lanes``
    (None: batch.default_lanes of each structure; ``vector_math``: simulate_batch's)."""
    from blocks.engine.batch import default_lanes, group, simulate_batch
    from systems.studies.guards import NumericalGuardWarning

    jobs, rows, ready = list(jobs), [], []
    for job in jobs:
        got = _prepared(job)
        if isinstance(got, dict):
            rows.append(got)
        else:
            ready.append((job, *got))
    for members in group([r[1] for r in ready]):
        todo = [ready[k] for k in members]
        while todo:
            job0, sim0, _p, every = todo[0]
            most = default_lanes(sim0) if lanes is None else lanes
            n = lanes_that_fit(sim0, job0.t_end, every, min(most, _pow2(len(todo))))
            part, todo = todo[:n], todo[n:]
            wall = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NumericalGuardWarning)
                if len(part) == 1:        # alone: the single kernel (a batch of one compiles its values in)
                    out = [_single(part[0][1], job0.t_end, every)]
                else:
                    out = simulate_batch([r[1] for r in part], job0.t_end, RECORD, every, lanes=n,
                                         on_nonfinite="raise", buffers=_BUFFERS, vector_math=vector_math)
            wall = (time.perf_counter() - wall) / len(part)
            for (job, sim, p, _e), (res, err) in zip(part, out):
                rows.append(_row(job, sim, p, res, err, wall))
            del out
    return rows
