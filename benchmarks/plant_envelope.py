"""The envelope of the scalar loop behind a first-order lag (docs/practice.md section 4).

    python benchmarks/plant_envelope.py [envelope] [model] [noise]

The paper's map (y* = 5, theta* = 2, H* = -0.8), D = 2 s, T* = 16 s, the Hammerstein plant
y = G[Q(theta(t - D))], G = 1/(tau s + 1), 60 s runs on the C backend. "converges" means
|theta_hat - 2| <= 1e-2 on [T* + 2D, 60] s.

* envelope: for each omega the largest omega tau of the grid that converges: the paper's
  controller, the washout alone (washout = 2 at omega/3, M and N corrected for it only) and the
  remedy (the washout, M and N corrected for it and G);
* model: tau = 0.5 s, the controller's model of the lag 0.5x to 2x off (omega = 100);
* noise: measurement noise sigma on y, the lag tau = 1 ms (|G| about 1) and 0.5 s, both with the
  remedy (omega = 100): the rms of theta_hat - 2 over the last 20 s.
"""
from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import control  # noqa: E402

from blocks import Simulator  # noqa: E402
from systems.algorithms.plant_loops import hammerstein_loop  # noqa: E402
from systems.params.plant_gains import plant_gains  # noqa: E402
from systems.params.plant_lag import LagKHV  # noqa: E402

OMEGAS = (31.42, 100.0, 1000.0)
OMEGA_TAU = (0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0)
REMEDIES = {"none": "the paper's controller", "washout": "washout alone", "full": "washout and M, N corrected"}


def run(omega, tau, remedy="full", tau_model=None, noise=0.0, t_end=60.0):
    """(max |theta_hat - 2| on [T* + 2D, t_end], rms over the last 20 s, max |Gamma + 1.25| there);
    None when the run diverged. remedy: one of REMEDIES."""
    kw = {}
    if remedy == "washout":
        kw = dict(washout=2)
    elif remedy == "full":
        kw = dict(washout=2, **plant_gains(control.tf([1.0], [tau if tau_model is None else tau_model, 1.0]), omega))
    p = LagKHV(D=2.0, T_star=16.0, omega=omega, tau_lag=tau, noise=noise, **kw)
    dt = min(2e-3, 2 * math.pi / omega / 20, tau / 2.5)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = Simulator(hammerstein_loop(p), dt, backend="c").simulate(
                t_end, record=["theta_hat", "Gamma"], every=max(1, round(0.01 / dt)))
    except Exception as e:            # a DivergenceError
        if "diverged" in str(e):
            return None
        raise
    t, err = res.t, np.abs(res["theta_hat"] - 2.0)
    late = t >= t_end - 20
    return (float(err[t >= 20.0].max()), float(np.sqrt(np.mean(err[late] ** 2))),
            float(np.abs(res["Gamma"][late] + 1.25).max()))


def converges(r) -> bool:
    return r is not None and r[0] <= 1e-2


def envelope():
    print("| omega (rad/s) | " + " | ".join(f"largest omega tau, {v}" for v in REMEDIES.values()) + " |")
    print("|---|" + "---|" * len(REMEDIES))
    for omega in OMEGAS:
        cells = []
        for remedy in REMEDIES:
            best = "none"
            for wt in OMEGA_TAU:
                if converges(run(omega, wt / omega, remedy)):
                    best = f"{'>= ' if wt == OMEGA_TAU[-1] else ''}{wt:g} (tau = {wt / omega:.3g} s)"
            cells.append(best)
        print(f"| {omega:g} | " + " | ".join(cells) + " |", flush=True)


def model():
    print("| tau model / tau | max err on [20, 60] s | rms err last 20 s | Gamma last 20 s | 1/(H* r2) |")
    print("|---|---|---|---|---|")
    omega, tau = 100.0, 0.5
    for f in (0.5, 0.8, 1.0, 1.2, 2.0):
        r = run(omega, tau, tau_model=f * tau)
        G = lambda w, tt: 1.0 / (1j * w * tt + 1.0)
        r2 = (G(2 * omega, tau) / G(2 * omega, f * tau)).real
        if r is None:
            print(f"| {f:g} | diverged | | | {1 / (-0.8 * r2):.4g} |")
            continue
        print(f"| {f:g} | {r[0]:.2e} | {r[1]:.2e} | {r[2]:.3g} off -1.25 | {1 / (-0.8 * r2):.4g} |", flush=True)


def noise():
    print("| noise sigma | rms err, tau = 1 ms | rms err, tau = 0.5 s |")
    print("|---|---|---|")
    omega = 100.0
    for sigma in (0.0, 1e-4, 1e-3, 1e-2):
        free = run(omega, 1e-3, noise=sigma)
        lag = run(omega, 0.5, noise=sigma)
        show = lambda r: "diverged" if r is None else f"{r[1]:.2e}"
        print(f"| {sigma:g} | {show(free)} | {show(lag)} |", flush=True)


if __name__ == "__main__":
    for part in sys.argv[1:] or ["envelope", "model", "noise"]:
        {"envelope": envelope, "model": model, "noise": noise}[part]()
        print()
