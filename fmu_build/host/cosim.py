"""A controller-plant co-simulation as one call (``ptes cosim``, ``ptes demo``): the master's
Result in the ``ptes simulate`` column layout, with the prescribed times of the run."""
from __future__ import annotations

import math

import numpy as np


def _experiment(path) -> tuple:
    from fmu_build.host.archive import read_description

    ex = read_description("--controller", path).defaultExperiment
    if ex is None:
        return 0.0, None, None
    f = lambda v: None if v is None else float(v)
    return f(ex.startTime) or 0.0, f(ex.stopTime), f(ex.stepSize)


def run_cosim(controller=None, plant=None, ssp=None, t_end=None, step=None, record_every=0.01,
              sets=None, progress=False, order="jacobi"):
    """Co-simulate controller + plant (or an SSP); returns the Result, its columns in the
    `ptes simulate` layout (theta_hat, z, Gamma, H_hat, y, theta) for a controller-plant loop.
    order: the master's step order (CoSimulation's ``order``). A diverging run raises
    CoSimDiverged, its ``result`` in the same layout."""
    from blocks.result import Result

    from fmu_build.host.archive import check_archive, read_description
    from fmu_build.host.master import CoSimDiverged, CoSimError
    from fmu_build.host.loops import controller_plant, from_ssp, ptes_columns, ptes_units
    from systems.studies.settling import settle_check

    if ssp:
        if controller or plant:
            raise CoSimError("give either --ssp or --controller/--plant, not both")
        sim, (t0, t1, h) = from_ssp(check_archive("--ssp", ssp), sets, label="--ssp", order=order)
    else:
        if not (controller and plant):
            raise CoSimError("give --controller F.fmu and --plant F.fmu (or --ssp FILE.ssp)")
        read_description("--controller", controller)       # exit 2 naming the option
        read_description("--plant", plant)
        sim = controller_plant(controller, plant, sets, order)
        t0, t1, h = _experiment(controller)
    t_end = t_end if t_end is not None else (t1 if t1 is not None else 100.0)
    step = step if step is not None else (h if h is not None else 1e-4)
    if not (isinstance(step, (int, float)) and 0.0 < step < math.inf):
        raise CoSimError(f"--step = {step!r} must be a finite number > 0")
    if record_every is not None and not (0.0 < record_every < math.inf):
        raise CoSimError(f"--record-every = {record_every!r} must be a finite number > 0")
    every = max(1, int(round(record_every / step))) if record_every else 1

    def layout(res, check=True):
        if any(n.startswith("ctrl.") for n in res.columns):
            res = Result(res.t, ptes_columns(res), {**res.meta, "units": ptes_units(res)})
        times = prescribed_times(sim)
        settle, optimum = times.pop("settle_times", None), times.pop("optimum", (None, None))
        res.meta.update(times)
        if check and settle is not None:
            res.meta["settle_check"] = settle_check(res, settle, *optimum)
        return res
    try:
        res = sim.run(t_end, step, t_start=t0 or 0.0, every=every, progress=progress)
    except CoSimDiverged as exc:              # its records, in the same layout
        exc.result = layout(exc.result, check=False)
        raise
    return layout(res)


def prescribed_times(sim) -> dict:
    """meta entries 'settle' (and 'notes') of a loop with a controller FMU whose parameter class
    knows its prescribed times (``settle``, as ScalarKHV does): its parameter set is rebuilt from
    the FMU's values (the start values of its model description, then the values set), the
    fields of the class that the controller does not expose taken from the other FMUs of the
    loop, so the times are those this run meets (start_delay included, and the controller's
    ``history_caveat`` for a plant's map_history, where it has one)."""
    from systems.studies.scenarios import settle_marks

    from fmu_build.runtime import builtin
    from fmu_build.runtime.models import collect, declarations

    loop = {}
    for inst, f in sim.fmus.items():
        try:
            spec = builtin.get_spec(f.md.modelName)
        except (KeyError, ValueError):
            continue
        vals = _parameter_values(f.md, spec)
        vals.update({k.split(".", 1)[1]: v for k, v in sim.parameters.items() if k.startswith(inst + ".")})
        try:
            loop[inst] = (spec, collect(spec, vals))
        except KeyError:
            continue
    ctrl = [i for i, (s, _) in loop.items() if s.role == "controller" and hasattr(s.model.params, "settle")]
    if len(ctrl) != 1:
        return {}
    spec, own = loop[ctrl[0]]
    _, every, options = declarations(spec.model)
    fields = {d.name for d in every} - {d.name for d in options}
    kw = {k: (tuple(v) if spec.kinds.get(k) == "phase" else v) for k, v in own.items() if k in fields}
    for inst, (_, vals) in loop.items():
        kw.update({k: v for k, v in vals.items() if inst != ctrl[0] and k in fields and k not in kw})
    try:
        p = spec.model.params(**dict(spec.model.defaults, **kw))
    except (TypeError, ValueError):
        return {}
    histories = [vals["map_history"] for inst, (_, vals) in loop.items() if inst != ctrl[0] and "map_history" in vals]
    caveat = p.history_caveat(str(histories[0])) if len(histories) == 1 and hasattr(p, "history_caveat") else ""
    out = {"settle": settle_marks(p), "notes": [caveat] if caveat else []}
    maps = [vals for inst, (_, vals) in loop.items() if inst != ctrl[0] and {"theta_star", "H_star"} <= set(vals)]
    if len(maps) == 1:                       # the plant's optimum: the settle check of the run
        ts, hs = np.asarray(maps[0]["theta_star"], dtype=float), np.asarray(maps[0]["H_star"], dtype=float)
        out["optimum"] = (ts, hs.reshape(ts.size, ts.size) if ts.ndim and hs.size > 1 else hs)
    out["settle_times"] = p.settle
    return out


def _parameter_values(md, spec) -> dict:
    """The start values of a model description's parameters by the spec's (FMI 2.0) names: an
    FMI 3.0 array variable (zeta0 = "0.0 1.0") gives the entries of the names of its key."""
    vals = {}
    for v in md.modelVariables:
        if v.causality != "parameter" or v.start is None:
            continue
        if getattr(v, "dimensions", None):
            entries = str(v.start).split()
            for w in spec.parameters:
                if w.key == v.name and w.index < len(entries):
                    vals[w.name] = float(entries[w.index])
        else:
            vals[v.name] = _start(v)
    return vals


def _start(v):
    """A model description's start value as the spec takes it (None where it is no number)."""
    if v.type == "String":
        return v.start
    try:
        return float(v.start)
    except (TypeError, ValueError):
        return None
