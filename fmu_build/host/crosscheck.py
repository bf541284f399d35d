"""Reference results in the FMI Cross-Check layout, next to each FMU (``--with-ref``).

For ``Model.fmu``: ``Model_in.csv`` (the input signals), ``Model_ref.csv`` (the outputs of
the native engine's run of the same diagram, ``engine_reference``) and ``Model_ref.opt``
(StartTime, StopTime, StepSize, RelTol). The engine run is the co-simulation fmpy's
``simulate_fmu`` makes of the FMU, without the FMU: the model's diagram for the FMU's start
values, the same input samples (read back from Model_in.csv and interpolated by fmpy's own
``Input.interpolate``) at the same communication points, each step one
``blocks.engine.cosim_port.CoSimPort`` step, the outputs read where the FMU gives them. So
``ptes fmu verify`` checks an FMU against the engine, not against itself. StepSize is the communication step:
pass it to ``simulate_fmu`` as ``output_interval`` to repeat the reference
(``check_reference`` does; fmpy's cross-check runner derives the CS
communication step from the DefaultExperiment instead). The inputs are slow
signals (a few tenths of a hertz) sampled every 0.01 s and interpolated
linearly by fmpy, so 1 ms steps resolve them; the FMUs keep their internal
RK4 step dt = 1e-4 s. A plant's theta moves around its declared operating point
(theta_history or theta0, by the dither's amplitude a: ``operating_point``), or the
inputs are read from ``--ref-input FILE.csv``.

fmpy's ``read_csv`` splits the header at every comma, so variables whose
structured names contain one (matrix entries such as ``Gamma[1,2]``) are left
out of the CSV files; scalars and vectors (``theta[1]``) are all there. An FMI 3.0 array is one
column of space-separated values (fmpy's layout), so every output of an FMI 3.0 FMU is there.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

REF_STOP = 4.0                   # < D = 5 s: y has no jump from the history; 4001 rows, every file < 1 MB
REF_STEP = 1e-3
IN_DT = 0.01
REL_TOL = 1e-4


def _entry(value, index: int) -> float | None:
    """Entry ``index`` of a declared number or vector (one number: for every entry); None if not numeric."""
    try:
        v = np.ravel(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        return None
    return float(v[index] if v.size > index else v[0]) if v.size else None


def operating_point(spec, v) -> tuple:
    """(centre, amplitude) of the reference input ``v``: a plant's input theta (or its only input)
    moves around its declared operating point, the parameter set's theta_history or theta0, by the
    dither's amplitude a (0.5 where none is declared); any other input around its start value."""
    p = spec.params
    if v.key == "theta" or (len(spec.inputs) == 1 and v.key != "y"):
        for name in ("theta_history", "theta0"):
            centre = _entry(getattr(p, name, None), v.index)
            if centre is not None and math.isfinite(centre):
                amplitude = _entry(getattr(p, "a", None), v.index)
                return centre, amplitude if amplitude is not None and math.isfinite(amplitude) else 0.5
    return float(v.start or 0.0), 0.5


def _input_signal(name: str, centre: float, amplitude: float, t: np.ndarray) -> np.ndarray:
    """A slow, smooth input around ``centre`` (a few tenths of a hertz: the 1 ms steps resolve it)."""
    if name == "y":
        return -14.6 + 0.5 * np.sin(2 * math.pi * 0.2 * t)      # the scalar map's y(0) = Q(-5)
    k = int(name[name.index("[") + 1:-1]) if "[" in name else 1
    return centre + amplitude * np.sin(2 * math.pi * 0.5 * k * t)


def read_ref_input(path, spec, stop_time: float) -> np.ndarray:
    """The inputs of ``--ref-input FILE.csv``: a time column from 0 to at least ``stop_time`` and a
    column per input (FMI 2.0 names, theta[1] ...); a ValueError names what is missing."""
    from fmpy.util import read_csv

    try:
        table = read_csv(str(path))
    except Exception as e:
        raise ValueError(f"--ref-input {path}: not a CSV of input signals ({e})") from None
    names = table.dtype.names
    missing = [v.name for v in spec.inputs if v.name not in names[1:]]
    if missing:
        raise ValueError(f"--ref-input {path}: no column {missing[0]!r} (the inputs of {spec.name}: "
                         f"{', '.join(v.name for v in spec.inputs)}; its columns: {', '.join(names)})")
    t = np.asarray(table[names[0]], dtype=float)
    if t.size < 2 or t[0] != 0.0 or t[-1] < stop_time or np.any(np.diff(t) <= 0):
        raise ValueError(f"--ref-input {path}: its first column must be increasing times from 0 to at "
                         f"least {stop_time:g} s (the reference's stop time)")
    out = np.zeros(t.size, dtype=[("time", np.float64)] + [(v.name, np.float64) for v in spec.inputs])
    out["time"] = t
    for v in spec.inputs:
        out[v.name] = np.asarray(table[v.name], dtype=float)
    return out


def write_reference(fmu, spec, stop_time: float = REF_STOP, step: float = REF_STEP, ref_input=None) -> list:
    """Write Model_in.csv (if it has inputs), Model_ref.csv (the engine's run of ``spec``, the
    FMU's model) and Model_ref.opt next to the FMU; return the paths. The inputs: those of the
    CSV ``ref_input``, else slow signals around the operating point (``operating_point``)."""
    from fmpy import read_model_description
    from fmpy.util import read_csv, write_csv

    fmu = Path(fmu)
    stem = fmu.with_suffix("")
    outputs = [v.name for v in spec.outputs if "," not in v.name]
    written = []
    if ref_input is not None:
        signals = read_ref_input(ref_input, spec, stop_time)
    else:
        t = np.linspace(0.0, stop_time, int(round(stop_time / IN_DT)) + 1)
        signals = np.zeros(t.size, dtype=[("time", np.float64)] + [(v.name, np.float64) for v in spec.inputs])
        signals["time"] = t
        for v in spec.inputs:
            signals[v.name] = _input_signal(v.name, *operating_point(spec, v), t)
    fmi3 = read_model_description(str(fmu)).fmiVersion.startswith("3")
    path = Path(f"{stem}_in.csv")
    write_csv(str(path), _as_arrays(signals, spec.inputs) if fmi3 else signals)
    written.append(path)
    back = read_csv(str(path))             # the inputs as the master reads them back
    result = engine_reference(spec, _as_columns(back, spec.inputs) if fmi3 else back, 0.0, stop_time, step,
                              outputs)
    if fmi3:
        result = _as_arrays(result, [v for v in spec.outputs if v.name in outputs])
    path = Path(f"{stem}_ref.csv")
    write_csv(str(path), result)           # every communication point (theta carries the dither)
    written.append(path)
    path = Path(f"{stem}_ref.opt")
    path.write_text(f"StartTime, 0.0\nStopTime, {stop_time!r}\nStepSize, {step!r}\nRelTol, {REL_TOL!r}\n")
    written.append(path)
    return written


def _as_arrays(table: np.ndarray, variables: list) -> np.ndarray:
    """The columns of an FMI 2.0 table (``theta[1]``, ``theta[2]``) as the FMI 3.0 FMU's arrays
    (one column ``theta`` of shape (2,), fmpy's CSV layout for FMI 3.0)."""
    keys: dict = {}
    for v in variables:
        keys.setdefault(v.key, []).append(v.name)
    dtype = [("time", np.float64)] + [(k, np.float64) if names == [k] else (k, np.float64, (len(names),))
                                      for k, names in keys.items()]
    out = np.zeros(table.size, dtype=dtype)
    out["time"] = table["time"]
    for k, names in keys.items():
        out[k] = table[names[0]] if names == [k] else np.stack([table[n] for n in names], axis=1)
    return out


def _as_columns(table: np.ndarray, variables: list) -> np.ndarray:
    """The inverse of ``_as_arrays``: one column per FMI 2.0 name."""
    out = np.zeros(table.size, dtype=[("time", np.float64)] + [(v.name, np.float64) for v in variables])
    out["time"] = table[table.dtype.names[0]]
    for v in variables:
        col = table[v.key]
        out[v.name] = col[:, v.index] if col.ndim > 1 else col
    return out


def engine_reference(spec, signals, t0: float, t1: float, step: float, outputs: list) -> np.ndarray:
    """What fmpy's simulate_fmu records of an FMU of ``spec`` at its start values, computed by the
    engine: at t0 the inputs are set and the outputs read; then per communication point t_k =
    t0 + k step the inputs are set to their samples at t_k, one step [t_k, t_k+1] is made, and
    the outputs are read (re-evaluated for the inputs held, when an output depends on an input,
    as the FMUs do)."""
    from fmpy.simulation import Input

    from blocks.engine import c_compiler
    from blocks.engine.cosim_port import CoSimPort
    from blocks.engine.simulator import Simulator
    from fmu_build.runtime.models import collect

    built = spec.build(collect(spec, spec.starts()))
    try:
        sim = Simulator(built.diagram, built.dt, t0=t0, backend="c")
    except c_compiler.CCompilerError:
        sim = Simulator(built.diagram, built.dt, t0=t0, backend="numba")
    port = CoSimPort(sim, spec.input_names, built.input_mode, built.delay_only)
    lay = sim.layout
    src = {v.name: lay.os + lay.out[v.key][0] + v.index for v in spec.outputs}
    names = [v.name for v in spec.inputs]
    table = np.stack([np.asarray(signals[n], dtype=float) for n in names])
    times = np.asarray(signals[signals.dtype.names[0]], dtype=float)

    def u(t):
        return [float(x) for x in Input.interpolate(time=t, t=times, table=table, after_event=True)[0]]

    def row(t):
        return (t, *[sim.F[src[n]] for n in outputs])
    port.hold(u(t0))
    rows = [row(t0)]
    k, t = 0, t0
    while not (t > t1 or math.isclose(t, t1, rel_tol=1e-9, abs_tol=0.0)):
        t_next = t0 + (k + 1) * step
        ut = u(t)
        if not port.step(t, t_next - t, ut):
            raise RuntimeError(f"{spec.name}: the engine refused the step at t = {t!r}")
        if built.feedthrough:
            port.hold(ut)
        k, t = k + 1, t_next
        rows.append(row(t))
    return np.array(rows, dtype=[("time", np.float64)] + [(n, np.float64) for n in outputs])


def check_reference(fmu) -> float:
    """Simulate the FMU as its _ref.opt says and compare with _ref.csv (fmpy's validate_result).

    Returns the fraction of samples outside fmpy's band (0.0: a perfect match).
    """
    from fmpy import simulate_fmu
    from fmpy.util import read_csv, read_ref_opt_file, validate_result

    from fmu_build.runtime import hostfix

    hostfix.install()
    fmu = Path(fmu)
    stem = fmu.with_suffix("")
    opts = read_ref_opt_file(f"{stem}_ref.opt")
    reference = read_csv(f"{stem}_ref.csv")
    in_path = Path(f"{stem}_in.csv")
    signals = read_csv(str(in_path)) if in_path.is_file() else None
    result = simulate_fmu(str(fmu), start_time=opts["StartTime"], stop_time=opts["StopTime"],
                          output_interval=opts["StepSize"], input=signals,
                          output=list(reference.dtype.names[1:]), validate=False)
    return float(validate_result(scalar_columns(result), scalar_columns(reference), stop_time=opts["StopTime"]))


def scalar_columns(table: np.ndarray) -> np.ndarray:
    """The table with each array column (an FMI 3.0 array) split into scalar columns name[k],
    k = 1.. in row-major order (fmpy's validate_result compares scalar signals only, and a
    matrix read back from the CSV is flat)."""
    cols = []
    for name in table.dtype.names:
        if not table.dtype[name].shape:
            cols.append((name, table[name]))
            continue
        flat = table[name].reshape(table.size, -1)
        cols += [(f"{name}[{k + 1}]", flat[:, k]) for k in range(flat.shape[1])]
    out = np.zeros(table.size, dtype=[(n, np.float64) for n, _ in cols])
    for n, c in cols:
        out[n] = c
    return out
