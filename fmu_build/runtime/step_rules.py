"""The rules of a communication step that the C FMUs' glue states too (ptes_core.c): the stop
time, the most internal steps one doStep may take, the coarse-step warning. The messages are the
C glue's, word for word (tests/reliability/test_fmi_rules.py compares them)."""
from __future__ import annotations

from systems.params.checking import comm_warning

#: internal steps (of dt) one doStep may take (PTES_MAX_STEPS in ptes_core.h); a longer step is refused
MAX_STEPS = 100_000_000


def stop_slack(dt: float, stop: float) -> float:
    """How far past the stop time a step may end (rounding of the master's time grid)."""
    return 1e-3 * dt + 1e-12 * abs(stop)


def step_refusal(t: float, h: float, dt: float, stop) -> str | None:
    """Why the step [t, t + h] is refused before it runs (past ``stop``, None: no stop time; or
    more than MAX_STEPS internal steps), or None."""
    end = t + h
    if stop is not None and end > stop + stop_slack(dt, stop):
        return f"the step ends at t + h = {end!r}, past the stop time {stop!r} (the FMI standard: an error)"
    if h / dt > MAX_STEPS:
        return (f"communication step h = {h!r} needs {h / dt!r} internal steps of dt = {dt!r} s; this FMU "
                f"takes at most {MAX_STEPS} per doStep (split the step)")
    return None


def coarse_warning(params, t: float, h: float) -> str | None:
    """The warning for a step longer than the model's comm_checks allow, or None."""
    msg = comm_warning(params, h) if params is not None else None
    if msg is None:
        return None
    return f"doStep(t = {t!r}, h = {h!r}): {msg}; the step goes on (this warning is given once)"
