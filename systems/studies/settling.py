"""Did a run settle? The check behind the "prescribed times met / missed" line of a summary.

    check = settle_check(res, p.settle, p.theta_star, p.H_star)   # meta["settle_check"]
    check["status"]       # "met", "late", "missed" or "unchecked"; check["text"]: the summary's words

The band is the sweep's (``ptes sweep --band``, default 1e-2), measured as the sweep measures it
(systems.studies.sweep_run.metrics): theta_hat within ``band`` of theta* (max over components)
from the prescribed time settle.theta to the end of the run, and Gamma within ``band`` of
1/H* (inv(H*)) on [settle.hessian, settle.hessian + 2 s]. Statuses:

met        both hold.
late       the run ends inside the band, but entered it after its prescribed time (or Gamma
           missed its window): converged, the prescribed times missed.
missed     the run ends outside the band: it did not converge (``ptes simulate`` and ``ptes
           cosim`` exit with MISSED_EXIT).
unchecked  no optimum is known, or the run ends before settle.theta.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

BAND = 1e-2
MISSED_EXIT = 4          # the exit status of a run that ends outside the settling band


def _fmt(v) -> str:
    return np.array2string(np.asarray(v, dtype=float), precision=6) if np.ndim(v) else f"{float(v):.6g}"


def settle_check(res, settle, theta_star=None, H_star=None, band: float = BAND) -> dict:
    """The meta entry ``settle_check`` of a run (Result with theta_hat and Gamma) whose design
    prescribes ``settle`` (a SettleTimes), against the optimum theta_star, H_star (None: unknown)."""
    from systems.studies.sweep_run import metrics

    if theta_star is None or H_star is None or "theta_hat" not in res or "Gamma" not in res:
        return {"status": "unchecked", "text": "not checked: the plant's optimum theta*, H* is not known"}
    t_end = float(res.t[-1]) if res.t.size else 0.0
    if t_end < settle.theta - 1e-9:
        return {"status": "unchecked",
                "text": f"not checked: the run ends at {t_end:g} s, before theta_hat's {settle.theta:.6g} s"}
    m = metrics(res, SimpleNamespace(theta_star=theta_star, H_star=H_star, settle=settle), band)
    end = np.asarray(res["theta_hat"][-1], dtype=float)
    off = float(np.max(np.abs(np.ravel(end) - np.ravel(np.asarray(theta_star, dtype=float)))))
    facts = {"band": band, "theta_err": m["theta_err"], "Gamma_err": m["Gamma_err"],
             "settle_time": m["settle_time"], "end_off": off}
    if not off < band:
        return {**facts, "status": "missed",
                "text": f"missed: theta_hat(end) = {_fmt(end)} is {off:.3g} from theta* = "
                        f"{_fmt(theta_star)} (band {band:g})"}
    gamma_ok = not (m["Gamma_err"] > band)          # NaN (window after t_end): not held against it
    if m["theta_err"] <= band and gamma_ok:
        return {**facts, "status": "met",
                "text": f"met (within {band:g} of theta* = {_fmt(theta_star)} and 1/H*: "
                        f"max |theta_hat - theta*| = {m['theta_err']:.2g} from {settle.theta:.6g} s, "
                        f"max |Gamma - 1/H*| = {m['Gamma_err']:.2g} on "
                        f"[{settle.hessian:.6g}, {settle.hessian + 2:.6g}] s)"}
    why = [f"theta_hat within {band:g} of theta* only from {m['settle_time']:.6g} s"
           if m["theta_err"] > band else "",
           f"max |Gamma - 1/H*| = {m['Gamma_err']:.3g} on [{settle.hessian:.6g}, {settle.hessian + 2:.6g}] s"
           if not gamma_ok else ""]
    return {**facts, "status": "late",
            "text": "missed (converged late): " + "; ".join(w for w in why if w)}


def scenario_check(res, p, optimum: bool = True, band: float = BAND) -> dict | None:
    """The settle check of a scenario run with parameter set ``p`` (None: it prescribes no
    settle times). The optimum is p's theta_star and H_star (the loop set's map's);
    ``optimum=False`` (a plant of your own) leaves it unknown."""
    settle = getattr(p, "settle", None)
    if settle is None:
        return None
    ts, hs = (getattr(p, "theta_star", None), getattr(p, "H_star", None)) if optimum else (None, None)
    return settle_check(res, settle, ts, hs, band)
