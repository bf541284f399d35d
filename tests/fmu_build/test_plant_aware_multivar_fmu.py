"""The multivariable controller's plant-aware demodulation in its C FMU: the gains per channel and
per frequency pair, set at run time, act as in the native loop (the translated coefficients are
those of Python)."""
from __future__ import annotations

import numpy as np

from blocks import Simulator
from fmu_build.host.loops import controller_plant
from ptes.cli import main as ptes
from systems.algorithms.khv_multivar import multivar_closed_loop
from systems.params.loops import MultivarKHVLoop

GAINS = {"G1_gain": [0.8, 1.2], "G1_phase": [0.1, -0.2], "G2_gain": [[0.7, 0.9], [0.9, 1.1]],
         "G2_phase": [[0.2, -0.1], [-0.1, 0.3]], "Gd_gain": [[1.0, 0.8], [0.8, 1.0]],
         "Gd_phase": [[0.0, 0.25], [0.25, 0.0]]}
T_END = 10.0                   # past 2T = 7.5 s: the Hessian filter has run on the corrected N


def _fmi(gains: dict) -> dict:
    out = {}
    for k, v in gains.items():
        a = np.asarray(v, dtype=float)
        for idx in np.ndindex(a.shape):
            out[f"ctrl.{k}[{','.join(str(i + 1) for i in idx)}]"] = float(a[idx])
    return out


def test_multivariable_gains_set_at_run_time_act_as_in_the_native_loop(tmp_path):
    out = tmp_path / "fmu"
    for model in ("PTESController_n2", "DelayedQuadraticMap_n2"):
        assert ptes(["fmu", "build", "--target", "c", "--model", model, "--out", str(out), "--set", "washout=2"
                     if model.startswith("PTES") else "D=0", "--quiet"]) == 0
    rec = ["ctrl.theta_hat[1]", "ctrl.Gamma[1,2]", "ctrl.H_hat[1,2]"]
    runs = {}
    for label, gains in (("plain", {}), ("corrected", GAINS)):
        sim = controller_plant(out / "PTESController_n2.fmu", out / "DelayedQuadraticMap_n2.fmu", _fmi(gains))
        runs[label] = sim.run(T_END, 1e-4, every=100, record=rec)
    native = Simulator(multivar_closed_loop(MultivarKHVLoop(washout=2, **GAINS)), 1e-4, backend="c").simulate(
        T_END, record=["theta_hat", "H_hat"], every=100)
    i = np.searchsorted(native.t, runs["corrected"].t - 1e-9)
    fmu_H, plain_H = runs["corrected"]["ctrl.H_hat[1,2]"], runs["plain"]["ctrl.H_hat[1,2]"]
    nat_H = native["H_hat"][i, 0, 1]
    assert np.abs(fmu_H - plain_H).max() > 0.03                      # the gains change the estimate
    assert np.abs(fmu_H - nat_H).max() < 1e-3 * np.abs(fmu_H - plain_H).max()
    assert np.abs(runs["corrected"]["ctrl.theta_hat[1]"] - native["theta_hat"][i, 0]).max() < 1e-4
