"""Parameter sweeps of a scenario: one row of metrics per run (the API of ``ptes sweep``).

    from systems.studies.sweep import sweep
    res = sweep("scalar", ["a=0.2:0.8:4", "omega=500;1000"], t_end=100, out="a.csv", workers=2)
    res.t                       # the run index 0..N-1 (the row order of the grid or the samples)
    res["a"], res["theta_err"], res["status"]      # one entry per run
    res.to_csv("a.csv"); res.plot("a.png"); print(res.summary())

The table (docs/sweeps.md): ``run``, the varied values (vector entries NAME[i]),
``theta_err``, ``Gamma_err``, ``settle_time``, ``prescribed_time``, ``status`` (a code
of systems.studies.sweep_status), ``wall_s``, ``message``. Rows are appended to ``out``
as runs finish (flushed each); at the end the file is replaced by the table in run
order. ``resume=True`` keeps the rows of an earlier, interrupted sweep into the same
file (rewritten in one step before any run) and runs only the rest.
"""
from __future__ import annotations

import csv
import io
import math
import os
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

from blocks import Result
from blocks.engine.backends import resolve as resolve_backend

from systems.studies import sweep_status
from systems.studies.cli_tools import check_input_path
from systems.studies.sweep_batch import check_batch, release_buffers, tasks as batch_tasks
from systems.studies.sweep_run import METRICS, Job, connect_dask, execute
from systems.studies.sweep_spec import PHASES, Plan, make_plan

def sweepable(sc) -> bool:
    """A scenario records theta_hat and Gamma, and its parameter sets have prescribed settle times."""
    return {"theta_hat", "Gamma"} <= set(sc.columns) and hasattr(sc.params, "settle")


def sweep_scenario(name: str):
    """The scenario, refused unless it has theta_hat, Gamma and prescribed settle times."""
    from systems.studies.scenarios import SCENARIOS, get

    sc = get(name)
    if not sweepable(sc):
        why = ("has no prescribed settle times (the exponential baseline)" if "Gamma" in sc.columns
               else f"records {', '.join(sc.columns)}, not theta_hat and Gamma")
        ok = [s.name for s in SCENARIOS.values() if sweepable(s)]
        raise ValueError(f"ptes sweep: scenario {name!r} {why}; the sweep metrics are measured "
                         f"from them: sweep one of {', '.join(ok)}")
    return sc


def _text(v) -> str:
    if isinstance(v, str):
        return v
    v = float(v)
    return "nan" if math.isnan(v) else repr(v)


class SweepResult(Result):
    """A sweep's table as a Result: ``t`` is the run index, one column per CSV column."""

    @property
    def header(self) -> list:
        return ["run", *self.columns]

    def rows(self) -> list:
        cols = list(self.columns.values())
        return [[str(int(r)), *(_text(c[k]) for c in cols)] for k, r in enumerate(self.t)]

    def to_csv(self, path) -> list:
        """The table, in run order ('-': stdout); returns the header."""
        if str(path) == "-":
            w = csv.writer(sys.stdout, lineterminator="\n")
            w.writerow(self.header)
            w.writerows(self.rows())
        else:
            _write_table(path, self.header, self.rows())
        return self.header

    def plot(self, path, names=None, title: str | None = None) -> str:
        from systems.studies.sweep_plot import plot_sweep
        return plot_sweep(self, path, title)

    def figure(self, names=None, title: str | None = None):
        from systems.studies.sweep_plot import sweep_figure
        return sweep_figure(self, title)

    def summary(self) -> str:
        st = list(self["status"])
        err = np.asarray(self["theta_err"], dtype=float)
        lines = [self.meta.get("title", "sweep"),
                 f"  {self.t.size} runs: {sweep_status.count_text(st)}; "
                 f"{self.meta.get('wall_s', 0.0):.1f} s wall"]
        if np.isfinite(err).any():
            k = int(np.nanargmax(err))
            lines.append(f"  theta_err: max {err[k]:.3g} (run {int(self.t[k])}), "
                         f"median {np.nanmedian(err):.3g}")
        missed = self.settle_counts()
        if any(missed.values()):
            lines.append(f"  prescribed times missed: {missed['outside']} runs end outside the band "
                         f"{self.meta.get('band', 1e-2):g}, {missed['late']} settle after their prescribed time")
        bad = [k for k, s in enumerate(st) if s != "ok"]
        if bad:
            k = bad[0]
            lines.append(f"  first run not ok: run {int(self.t[k])}, {st[k]}: {self['message'][k]}")
        return "\n".join(lines)

    def settle_counts(self) -> dict:
        """{"outside": runs that end outside the band, "late": runs that enter it after their
        prescribed time}, of the runs with metrics (not failed) that reach the prescribed time."""
        settle = np.asarray(self["settle_time"], dtype=float)
        due = np.asarray(self["prescribed_time"], dtype=float)
        measured = np.isfinite(np.asarray(self["theta_err"], dtype=float))   # ran past its prescribed time
        return {"outside": int(np.sum(measured & np.isnan(settle))),
                "late": int(np.sum(measured & (settle > due + 1e-9)))}

    def not_ok_note(self) -> str:
        """'' when every run is ok, else one line saying how many are not, and which codes."""
        st = list(self["status"])
        n = sweep_status.not_ok(st)
        if not n:
            return ""
        bad = sweep_status.count_text([s for s in st if s != "ok"])
        return f"{n} of {len(st)} runs not ok ({bad}): see the status and message columns"


def _read_done(path: Path, header: list, plan: Plan) -> dict:
    """run -> text row of an earlier sweep in ``path`` (complete lines; the runs whose status
    is in sweep_status.RERUN are dropped, to run again)."""
    check_input_path("--resume", path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"--resume {path}: cannot be read as a sweep table ({exc})") from None
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]          # an interrupted last line
    try:
        lines = list(csv.reader(io.StringIO(text)))
    except csv.Error as exc:
        raise ValueError(f"--resume {path}: not a sweep table ({exc})") from None
    if not lines:
        return {}
    if lines[0] != header:
        raise ValueError(f"--resume {path}: its columns ({','.join(lines[0])}) are not this "
                         f"sweep's ({','.join(header)}); use another --out or drop --resume")
    done, nvar = {}, len(plan.columns())
    for row in lines[1:]:
        if len(row) != len(header) or not row[0].isdigit():
            continue                                  # a damaged line: that run is run again
        run = int(row[0])
        want = [_text(v) for v in plan.flat(plan.points[run])] if run < len(plan.points) else None
        if want != row[1:1 + nvar]:
            raise ValueError(f"--resume {path}: run {run} has {','.join(row[1:1 + nvar])} there, "
                             "not a point of this sweep; use another --out or drop --resume")
        if row[header.index("status")] not in sweep_status.RERUN:
            done[run] = row
    return done


def _write_table(path, header: list, rows: list) -> None:
    """Replace ``path`` by the header and ``rows`` in one step (a kill leaves old or new)."""
    tmp = Path(f"{path}.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)
    os.replace(tmp, path)


def _units(sc, plan: Plan) -> dict:
    """The units of the table's columns: the varied parameters' declared units, the metrics'."""
    from systems.studies.scenarios import UNITS

    declared = {d.name: d.unit for d in sc.parameters()} | {name: "1" for name in PHASES}
    return {**{n: declared[n] for n in plan.names if n in declared},
            "theta_err": UNITS["theta_hat"], "Gamma_err": UNITS["Gamma"], "settle_time": "s",
            "prescribed_time": "s", "wall_s": "s"}


def _as_list(items) -> list:
    if isinstance(items, dict):
        return [f"{k}={v}" for k, v in items.items()]
    return [items] if isinstance(items, str) else list(items or [])


def sweep(scenario: str, vary, set=(), samples: int | None = None, seed: int | None = None,
          t_end: float | None = None, dt: float | None = None, record_every: float | None = None,
          band: float = 1e-2, workers: int | None = None, dask=None, out=None, resume: bool = False,
          progress=None, backend: str | None = None, plot=None, batch: int | None = None,
          vector_math: bool = False) -> SweepResult:
    """Run the sweep and return its table (see the module docstring).

    vary: ["NAME=SPEC", ...] (or {NAME: SPEC}); set: ["NAME=VALUE", ...] (or a dict of
    strings) fixed for every run; workers: local processes (default: all cores; 1: this
    process); dask: a scheduler address or a distributed.Client instead; progress(done, total);
    plot: a PNG written at the end (checked to be plottable before any run); batch: the lanes
    of a batched C kernel (default: chosen per structure, blocks.engine.batch.default_lanes;
    1: one run at a time);
    vector_math: opt-in, glibc's vector sin and cos in the batched kernels (records within
    1e-12 of the single runs', not bit-identical; blocks.engine.batch.simulate_batch)."""
    wall = time.perf_counter()
    backend = resolve_backend(backend)      # None: C where a compiler is found, else numba
    sc = sweep_scenario(scenario)
    plan = make_plan(sc, _as_list(vary), _as_list(set), samples, seed)
    if not sc.optimum and not {"theta_star", "H_star"} <= {*plan.names, *plan.fixed}:
        raise ValueError("--plant: the sweep measures theta_err and Gamma_err against theta_star and "
                         "H_star; give your plant's optimum, e.g. --set theta_star=2 --set H_star=-0.8")
    if t_end is None and math.isnan(sc.t_end):
        raise ValueError(f"--t-end: {sc.description} has no default horizon; give --t-end S")
    t_end = sc.t_end if t_end is None else float(t_end)
    for opt, v in (("--t-end", t_end), ("--band", band), ("--dt", dt), ("--record-every", record_every)):
        if v is not None and not (math.isfinite(float(v)) and float(v) > 0):
            raise ValueError(f"{opt} {v!r} must be a finite number > 0")
    workers = (os.cpu_count() or 1) if workers is None else workers
    if int(workers) != workers or workers < 1:
        raise ValueError(f"--workers {workers!r} must be an integer >= 1")
    batch = check_batch(batch)
    if vector_math:
        from blocks.engine.batch import vector_math_unavailable

        if batch == 1 or backend != "c":
            raise ValueError(f"--vector-math is for the batched C kernels: not with --batch {batch} "
                             f"and --backend {backend}")
        why = vector_math_unavailable()
        if why is not None:
            raise ValueError(f"--vector-math: {why}; leave it off (libm's scalar sin and cos)")
    if resume and (out is None or str(out) == "-"):
        raise ValueError("--resume needs --out FILE.csv (the file of the sweep to go on with)")
    kinds = {d.name: d.kind for d in sc.parameters()}
    if plot is not None:
        from systems.studies.sweep_plot import check_plottable
        check_plottable(plan, kinds)
    header = ["run", *plan.columns(), *METRICS, "status", "wall_s", "message"]
    text_cols = {n for n in plan.names if kinds.get(n) == "choice"} | {"status", "message"}
    stream = out is not None and str(out) != "-"
    done = _read_done(Path(out), header, plan) if resume and Path(out).exists() else {}
    rows = dict(done)
    jobs = [Job(k, sc.name, plan.overrides(pt), t_end, dt, record_every, float(band), backend)
            for k, pt in enumerate(plan.points) if k not in done]
    total = len(plan.points)
    fh = writer = None

    def on_row(row):
        k = row["run"]
        text = [str(k), *(_text(v) for v in plan.flat(plan.points[k])),
                *(_text(row[m]) for m in METRICS), row["status"], _text(row["wall_s"]),
                row["message"]]
        rows[k] = text
        if writer is not None:
            writer.writerow(text)
            fh.flush()
        if progress is not None:
            progress(len(rows), total)

    client, own = connect_dask(dask) if dask is not None else (None, False)   # refused: nothing written
    try:
        if stream:
            _write_table(out, header, [done[k] for k in sorted(done)])   # the kept rows, atomically
            fh = open(out, "a", newline="")
            writer = csv.writer(fh, lineterminator="\n")
        if progress is not None:
            progress(len(done), total)
        execute(jobs, on_row, int(workers), client, partial(batch_tasks, batch=batch, vector_math=bool(vector_math)))
    finally:
        release_buffers()             # those of the batches run in this process (workers = 1)
        if fh is not None:
            fh.close()
        if own:
            client.close()
    order = sorted(rows)
    cols = {}
    for j, name in enumerate(header[1:], start=1):
        vals = [rows[k][j] for k in order]
        cols[name] = np.array(vals, dtype=object) if name in text_cols else np.array(vals, dtype=float)
    fixed = "".join(f", {k} = {_text(v) if not isinstance(v, list) else ','.join(map(_text, v))}"
                    for k, v in plan.fixed.items())
    meta = {"title": f"ptes sweep {sc.name}: {len(order)} runs of {', '.join(plan.names)} "
                     f"(t_end = {t_end:g} s{fixed}; backend {backend})",
            "units": _units(sc, plan),
            "scenario": sc.name, "plan": plan, "t_end": t_end, "band": float(band),
            "backend": backend, "batch": batch, "vector_math": bool(vector_math), "resumed": len(done), "wall_s": time.perf_counter() - wall}
    res = SweepResult(np.array(order, dtype=float), cols, meta)
    if stream:
        res.to_csv(out)                              # in run order
    if plot is not None:
        res.plot(plot)
    return res
