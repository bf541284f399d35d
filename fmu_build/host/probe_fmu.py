"""The dither probe on a plant FMU (FMI 2.0 or 3.0 co-simulation, from any tool): the method and
the result of ``systems.studies.probe``, the FMU stepped by the master's instance layer
(``fmu_build.host.master_instance``) with its input sampled at every communication point.

    from fmu_build.host.probe_fmu import probe_fmu
    r = probe_fmu("Plant.fmu", theta0=-1.0, a=0.1, omega=31.4, input_name="lambda_cmd", output_name="P")

Each of the three runs is a fresh instance: parameters set in initialization mode, then
theta(t_k) = c + a sin(omega (t_k + delay)) set before every doStep(t_k, h), y read after
it. h divides the dither period (at most ``step``, default the FMU's default experiment step
or 1e-4 s). How the FMU continues its input over a step is its own business (this project's
FMUs extrapolate, docs/fmu.md section 4); one that holds it adds a phase lag omega h/2 to
G1_phase (omega h to G2_phase): choose h small against 1/omega. The operating point is
checked against the input variable's min and max.
"""
from __future__ import annotations

import math

import numpy as np

from systems.studies.probe import MEASURE_PERIODS, SETTLE_PERIODS, check_probe, harmonics, probe, sampling

from fmu_build.host.master_instance import REAL, CoSimDiverged, CoSimError, _Fmu, _Log

DEFAULT_STEP = 1e-4


def _bound(v, attr):
    x = getattr(v, attr, None)
    try:
        return None if x is None else float(x)
    except ValueError:
        return None


def _value(v, value):
    """A --set value as the parameter's type takes it (one value; a CoSimError naming it otherwise)."""
    kind = "number" if v.type in REAL else "word" if v.type == "String" else "integer"
    try:
        if v.type in REAL:
            return float(value)
        if v.type == "String":
            if not isinstance(value, str):
                raise TypeError
            return value
        if isinstance(value, str) or float(value) != int(value):
            raise ValueError
        return bool(value) if v.type == "Boolean" else int(value)
    except (TypeError, ValueError):
        raise CoSimError(f"--set {v.name}={value!r}: plant.{v.name} is a {v.type} parameter and takes one "
                         f"{kind}") from None


def probe_fmu(path, theta0, a, omega, *, input_name: str = "theta", output_name: str = "y",
              parameters: dict | None = None, offset=None, settle: int = SETTLE_PERIODS,
              periods: int = MEASURE_PERIODS, delay=0.0, step=None):
    """Probe the plant FMU at ``path`` (see the module doc); parameters: {name: value} set at
    initialization. Errors name the variable (with a suggestion); an output that goes
    non-finite raises CoSimDiverged (a DivergenceError)."""
    log = _Log(False)
    fmu = _Fmu("plant", path, log)
    vin = fmu.variable(input_name, "input")
    vout = fmu.variable(output_name, "output")
    for v, causality in ((vin, "input"), (vout, "output")):
        if v.causality != causality:
            raise CoSimError(f"plant ({fmu.path.name}): {v.name!r} is {'an' if v.causality[0] in 'aeiou' else 'a'} "
                             f"{v.causality}, not an {causality} (choose with --{causality} NAME)")
        if v.type not in REAL or fmu.size(v.name) != 1:
            raise CoSimError(f"plant ({fmu.path.name}): {v.name!r} must be one Real value (the probe drives a "
                             "scalar input and reads a scalar output)")
    others = [v.name for v in fmu.md.modelVariables if v.causality == "input" and v.name != input_name]
    if others:
        raise CoSimError(f"plant ({fmu.path.name}) has other inputs ({', '.join(others)}) besides "
                         f"{input_name!r}: the probe drives one input only")
    values = {}
    for name, value in (parameters or {}).items():
        v = fmu.variable(name, "parameter")
        if v.causality != "parameter" or v.variability == "constant":
            raise CoSimError(f"plant.{name} is a {v.causality} ({v.variability}), not a settable parameter")
        values[name] = _value(v, value)
    s = check_probe(theta0, a, omega, offset, settle, periods, delay, (_bound(vin, "min"), _bound(vin, "max")),
                    input_name)
    if step is None:
        ex = fmu.md.defaultExperiment
        step = float(ex.stepSize) if ex is not None and ex.stepSize is not None else DEFAULT_STEP
    if not (isinstance(step, (int, float)) and 0.0 < step < math.inf):
        raise CoSimError(f"--step = {step!r} must be a finite number > 0")
    n, h = sampling(s["omega"], float(step))
    steps = int(round(s["delay"] / h)) + (s["settle"] + s["periods"]) * n

    def measure(center):
        return harmonics(center, *_run(fmu, vin, vout, values, center, s, h, steps), s["omega"], n,
                         s["periods"])
    return probe(measure, s)


def _run(fmu, vin, vout, parameters, center, s, h, steps) -> tuple:
    """One run of ``steps`` communication steps of h: at each t_k the input set, the output read
    (after the input, as a master does for an FMU with direct feedthrough), then doStep."""
    from fmpy.fmi2 import fmi2Real, fmi2ValueReference

    a, omega, delay = s["a"], s["omega"], s["delay"]
    ivr, ovr = (fmi2ValueReference * 1)(vin.valueReference), (fmi2ValueReference * 1)(vout.valueReference)
    ibuf, obuf = (fmi2Real * 1)(), (fmi2Real * 1)()
    y = np.empty(steps)
    fmu.initialized = False
    try:
        fmu.instantiate()
        fmu.start(0.0)
        for name, value in parameters.items():
            setter, _ = fmu.setter(name)
            fmu.call(f"setting plant.{name} = {value!r}", setter, [fmu.vars[name].valueReference], [value])
        fmu.exit_initialization()
        for k in range(steps):
            t = k * h
            ibuf[0] = center + a * math.sin(omega * (t + delay))
            if fmu.f_set(fmu.c, ivr, 1, ibuf) > 1:
                raise CoSimError(f"plant: {fmu.call_names[1]} failed at t = {t!r}{fmu._messages()}")
            if fmu.f_get(fmu.c, ovr, 1, obuf) > 1:
                raise CoSimError(f"plant: {fmu.call_names[0]} failed at t = {t!r}{fmu._messages()}")
            if not math.isfinite(obuf[0]):
                raise CoSimDiverged(t, "plant", vout.name, obuf[0])
            y[k] = obuf[0]
            status = fmu.f_step(fmu.c, t, h, 1)
            if status > 1:
                if status == 2:
                    fmu.f_get(fmu.c, ovr, 1, obuf)
                    if not math.isfinite(obuf[0]):
                        raise CoSimDiverged(fmu.last_successful_time(t + h), "plant", vout.name, obuf[0])
                raise CoSimError(f"plant: {fmu.call_names[2]}(t = {t!r}, h = {h!r}) failed with status "
                                 f"{status}{fmu._messages()}")
    finally:
        fmu.close()
    return np.arange(steps) * h, y
