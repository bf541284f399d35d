"""Numerical guards of a run: read the Gamma-filter clamp counts, warn about them.

``blocks.gamma_filter.GammaFilter`` bounds max |Gamma_ij| by ``gamma_max`` after
every accepted step and counts the events on its output ``clamped`` (see that
module for why and what it costs). This module turns the counts into a report:

    sim.simulate(100.0)
    warn_guards(sim)                       # NumericalGuardWarning per clamping filter
    GuardMonitor(sim).poll()               # new events since the last poll (co-simulation)
    sim.signal("ctrl/Gamma_filter.clamped")  # the raw count

It also reports a state that is no longer finite (the run diverged), which the
simulator itself does not check.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from blocks.gamma_filter import GammaFilter

__all__ = ["NumericalGuardWarning", "ClampReport", "gamma_clamps", "nonfinite_blocks",
           "guard_messages", "warn_guards", "GuardMonitor"]


class NumericalGuardWarning(RuntimeWarning):
    """A numerical safeguard acted during a run (the results are not the plain algorithm's)."""


@dataclass
class ClampReport:
    path: str            # block path, e.g. "ctrl/Gamma_filter"
    count: int           # accepted steps after which Gamma was clamped
    gamma_max: float     # the bound

    @property
    def signal(self) -> str:
        return f"{self.path}.clamped"

    def message(self, t: float | None = None) -> str:
        when = f" by t = {t:.6g} s" if t is not None else ""
        return (f"{self.path}: Gamma was clamped to max |Gamma| = gamma_max = {self.gamma_max:g} "
                f"in {self.count} accepted step(s){when}: the Hessian estimate H_hat passed near zero "
                "(a poor start such as |Gamma0| large or of the wrong sign, or a disturbed map); "
                "Gamma is no longer 1/H_hat and the prescribed-time guarantee does not hold for "
                "this run (signal '" + self.signal + "')")


def _gamma_filters(sim):
    return [(path, sl) for path, sl in sim.layout.slots.items() if isinstance(sl.block, GammaFilter)]


def gamma_clamps(sim) -> list[ClampReport]:
    """One report per GammaFilter of the simulator's diagram (count may be 0)."""
    out = []
    for path, sl in _gamma_filters(sim):
        count = float(sim.state(path, "clamped")[0])
        gmax = float(sim.param(path, "gamma_max")[0])
        out.append(ClampReport(path, int(count), gmax))
    return out


def nonfinite_blocks(sim) -> list[str]:
    """Paths of the blocks whose state holds a NaN or an infinity."""
    bad, ox = [], sim.layout.ox
    for path, sl in sim.layout.slots.items():
        if sl.x[1] and not np.all(np.isfinite(sim.F[ox + sl.x[0]: ox + sl.x[0] + sl.x[1]])):
            bad.append(path)
    return bad


def guard_messages(sim) -> list[str]:
    """Messages for every clamping filter and for a non-finite state (empty: all well)."""
    msgs = [r.message(sim.t) for r in gamma_clamps(sim) if r.count > 0]
    bad = nonfinite_blocks(sim)
    if bad:
        msgs.append(f"the state of {', '.join(bad)} is not finite at t = {sim.t:.6g} s: the run "
                    "diverged (NaN/inf); check the start values and the input")
    return msgs


def warn_guards(sim, stacklevel: int = 2) -> list[str]:
    """warnings.warn(NumericalGuardWarning) for each message of guard_messages; return them."""
    msgs = guard_messages(sim)
    for m in msgs:
        warnings.warn(m, NumericalGuardWarning, stacklevel=stacklevel)
    return msgs


class GuardMonitor:
    """Cheap per-step check for co-simulation: ``poll()`` returns the messages of new
    clamp events since the previous poll (and one message when the state first turns
    non-finite). Offsets are resolved once."""

    def __init__(self, sim):
        self.sim = sim
        lay = sim.layout
        self._idx = []
        for path, sl in _gamma_filters(sim):
            off = lay.ox + sl.x[0] + sl.block.state_offset("clamped")
            self._idx.append((path, off, float(sim.param(path, "gamma_max")[0])))
        self._seen = {path: float(sim.F[off]) for path, off, _ in self._idx}
        self._xs = slice(lay.ox, lay.ox + lay.nx)
        self._diverged = False

    def reset(self):
        """Forget what was reported (after a state restore or a reset)."""
        self._seen = {path: float(self.sim.F[off]) for path, off, _ in self._idx}
        self._diverged = not np.all(np.isfinite(self.sim.F[self._xs]))

    @property
    def watches(self) -> bool:
        """Whether the diagram has a guarded filter to watch."""
        return bool(self._idx)

    @property
    def offsets(self) -> list:
        """Where in F each watched clamp count lives: a cheap test for "poll has news"."""
        return [off for _, off, _ in self._idx]

    def poll(self, check_finite: bool = True) -> list[str]:
        """New clamp events (and, with check_finite, a first non-finite state)."""
        F = self.sim.F
        msgs = []
        for path, off, gmax in self._idx:
            c = float(F[off])
            if c != self._seen[path]:
                if c > self._seen[path]:
                    msgs.append(ClampReport(path, int(c), gmax).message(self.sim.t))
                self._seen[path] = c
        if check_finite and not self._diverged and not np.all(np.isfinite(F[self._xs])):
            self._diverged = True
            msgs.append(f"the state of {', '.join(nonfinite_blocks(self.sim))} is not finite at "
                        f"t = {self.sim.t:.6g} s: the run diverged (NaN/inf)")
        return msgs
