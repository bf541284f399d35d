"""The fixed-step loop of every kernel, written once: numba, plain Python and C run this text.

``run_steps`` advances the stored state to t_end on the grid t0 + k dt with an explicit
Runge-Kutta method of staircase form (RK4, Heun, Euler): stage s evaluates at t + c_s h with
X = Xn + c_s h K_{s-1}, the step ends with X = Xn + h sum_s b_s K_s; delays commit and
recorders sample at grid points (at the first stage); an end time between grid points is
reached with one shorter step. After every step (projections included) the state is
checked: the first step that leaves an entry that is not finite stops the loop with
DIVERGED (blocks.engine.divergence), unless F's T_CARRY_ON slot says to carry on.
``cosim_step`` is the co-simulation entry: the input sample and step polynomial
(cosim_kernel.cosim_prepare), then the kernel.

The loop uses names that belong to one layout, bound by the code generators:

* ``bindings(layout, method)``: the constants (offsets in F and I, the method's tableau,
  the slots and the return code), emitted as module constants by codegen (numba, Python)
  and given to the C translator by c_codegen;
* the stage functions of the layout, generated from one description (stages.py):
  ``_outputs(t, F, I, full, fresh, VV)`` (the blocks' outputs in sorted order; full = False
  skips those only the step start needs, fresh = False those that are functions of t alone,
  at a stage time equal to the last one: RK4's two midpoints), ``_derivs(t, F, dxo, VV)`` (the slopes into
  F[dxo:dxo + NX]), ``_commit(F, I, k, dt, VV)`` (the delay lines at grid point k),
  ``_project(F, VV)``, ``_evaluate_outputs(t, F, I)`` (outputs of the stored state) and
  ``kernel(F, I, REC, t_end)`` (the entry around run_steps).

The loop itself writes nothing into F, I or REC: every write is a call (a stage function,
a helper of HELPERS, the recorder), so the same text also drives a batch of lanes in
lockstep (c_batch: each call runs over the lanes; the loop's own reads see lane 0, whose
time, grid index and commits are those of every lane).

VV is the tuple of array views that the numba kernel makes once per call; in C a view is
a pointer expression, and VV is not an argument at all (c_types.OPAQUE).
"""
from __future__ import annotations

from .cosim_kernel import DIVERGED, cosim_prepare as _cosim_prepare  # noqa: F401
from .layout import I_KG, I_NEXT, T_CARRY_ON, T_DT, T_FRAC, T_NOW, T_REF, T_ZERO
from .runtime import first_nonfinite as _first_nonfinite, record_row as _record_row  # noqa: F401

METHODS = ("rk4", "heun", "euler")
#: stage times c_s (as fractions of h) and final weights b_s of each method
TABLEAU = {
    "euler": ((0.0,), (1.0,)),
    "heun": ((0.0, 1.0), (0.5, 0.5)),
    "rk4": ((0.0, 0.5, 0.5, 1.0), (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)),
}
#: the functions whose text the kernels run
LOOP = ("run_steps", "cosim_step")
#: the loop's helpers: each writes one lane's F or I (per lane in a batch)
HELPERS = ("_save_state", "_stage_state", "_combine_stages", "_set_next", "_store_time", "_stopped")


def bindings(lay, method: str) -> dict:
    """The layout's and the method's constants that the loop text names."""
    if method not in METHODS:
        raise ValueError(f"method = {method!r} must be one of {METHODS}")
    c, b = TABLEAU[method]
    return {"NX": lay.nx, "OX": lay.ox, "OW": lay.owork, "OS": lay.os, "OTF": lay.otf, "OREC": lay.orec,
            "NSTAGE": len(c), "STAGE_C": c, "STAGE_B": b, "I_KG": I_KG, "I_NEXT": I_NEXT,
            "T_NOW": T_NOW, "T_ZERO": T_ZERO, "T_DT": T_DT, "T_REF": T_REF, "T_FRAC": T_FRAC,
            "T_CARRY_ON": T_CARRY_ON, "DIVERGED": DIVERGED}


def _save_state(F):
    """X_n into the work area."""
    for i in range(NX):
        F[OW + i] = F[OX + i]


def _stage_state(F, ch, kprev):
    """The state of a stage: X_n + c_s h K_{s-1} (ch = c_s h; K_{s-1} at F[kprev:])."""
    for i in range(NX):
        F[OX + i] = F[OW + i] + ch * F[kprev + i]


def _combine_stages(F, h):
    """The step's end: X_n + h sum_s b_s K_s."""
    for i in range(NX):
        acc = STAGE_B[0] * F[OW + NX + i]
        for s in range(1, NSTAGE):
            acc = acc + STAGE_B[s] * F[OW + NX * (s + 1) + i]
        F[OX + i] = F[OW + i] + h * acc


def _set_next(I, k):
    """The next grid index whose delay values are still to commit."""
    I[I_NEXT] = k


def _store_time(F, I, t, frac, kg):
    F[OTF + T_NOW] = t
    F[OTF + T_FRAC] = frac
    I[I_KG] = kg


def _stopped(F, t):
    """Is an entry of the state not finite (the divergence check)?"""
    return _first_nonfinite(F, OX, NX) < NX


def _lane_fault(F):
    """A batch's lane (c_batch), without a branch so that the loop over the lanes vectorizes:
    1 when it runs and an entry of its state is not finite (x * 0.0 is 0 for a finite x,
    NaN otherwise), else 0. Only then does _lane_stopped look for the entry."""
    acc = 0.0
    for i in range(NX):
        acc += F[OX + i] * 0.0
    return (acc != acc) & (F[OLANE] != F[OLANE])


def _lane_done(F):
    """A batch's lane: 1 once it has stopped, 0 while it runs."""
    return F[OLANE] == F[OLANE]


def _lane_stopped(F, t):
    """A batch's lane (c_batch): 1 once its state has been not finite, 0 while it runs. The
    first time, its time, the entry's index and its value go to F[OLANE:OLANE + 3] (the time
    is NaN while the lane runs)."""
    if F[OLANE] == F[OLANE]:
        return 1
    i = _first_nonfinite(F, OX, NX)
    if i < NX:
        F[OLANE] = t
        F[OLANE + 1] = i
        F[OLANE + 2] = F[OX + i]
        return 1
    return 0


def run_steps(F, I, REC, t_end, VV):
    """Advance from the stored time to t_end on the fixed grid t0 + k dt; 0 or DIVERGED."""
    t = F[OTF + T_NOW]
    t0 = F[OTF + T_ZERO]
    dt = F[OTF + T_DT]
    frac = F[OTF + T_FRAC]
    kg = I[I_KG]
    snap = 1e-9 * dt
    check = F[OTF + T_CARRY_ON] == 0.0
    code = 0
    t_last = t
    first = True
    while t_end - t > snap:
        to_grid = dt - frac
        lands = t_end - t >= to_grid - snap
        h = to_grid if lands else t_end - t
        _save_state(F)
        for st in range(NSTAGE):
            cst = STAGE_C[st]
            ts = t + cst * h
            if st > 0:
                _stage_state(F, cst * h, OW + NX + NX * (st - 1))
            _outputs(ts, F, I, st == 0, first or ts != t_last, VV)
            t_last = ts
            first = False
            if st == 0 and frac == 0.0:
                if kg == I[I_NEXT]:
                    _commit(F, I, kg, dt, VV)
                    _set_next(I, kg + 1)
                _record_row(F, I, REC, OREC, OS, kg, t)
            _derivs(ts, F, OW + NX + NX * st, VV)
        _combine_stages(F, h)
        _project(F, VV)
        if lands:
            kg += 1
            frac = 0.0
            t = t0 + kg * dt
        else:
            frac += h
            t = t0 + kg * dt + frac
        if check and _stopped(F, t):
            code = DIVERGED
            break
    _evaluate_outputs(t, F, I)
    if frac == 0.0 and code == 0:
        _record_row(F, I, REC, OREC, OS, kg, t)
    _store_time(F, I, t, frac, kg)
    return code


def cosim_step(F, I, REC, C, t, h):
    """One co-simulation step [t, t + h]: the input sample in C (see cosim_kernel)."""
    now = F[OTF + T_NOW]
    r = _cosim_prepare(F, C, t, h, now, F[OTF + T_FRAC], OTF + T_REF)
    if r != 0:
        return r
    t_end = t + h
    return kernel(F, I, REC, t_end if t_end > now else now)
