"""Issue 21's lagged plant as C FMUs (FMI 2.0 and 3.0): the controller with the washout and the
plant-aware demodulation, the Hammerstein plant with tau = 0.5 s, co-simulated by ``ptes cosim``.

One dither frequency (100 rad/s) keeps it cheap; tests/systems/test_plant_aware.py runs the
others natively. The gains are FMU parameters set at run time (``--set ctrl.G1_gain=...``): the
FMU is built with the paper's values, only the washout (structural) is fixed by the build.
"""
from __future__ import annotations

import control
import numpy as np
import pytest

from ptes.cli import main as ptes
from systems.params.plant_gains import plant_gains

OMEGA = 100.0
D, T_STAR = 2.0, 16.0
COMMON = ["--set", f"D={D}", "--set", f"omega={OMEGA}", "--set", "dt=1e-3"]


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_lagged_plant_converges_in_cosim_of_c_fmus(tmp_path, fmi):
    out = tmp_path / "fmu"
    assert ptes(["fmu", "build", "--target", "c", "--fmi", fmi, "--model", "PTESController", "--out", str(out),
                 "--set", f"T_star={T_STAR}", "--set", "washout=2", *COMMON, "--quiet"]) == 0
    assert ptes(["fmu", "build", "--target", "c", "--fmi", fmi, "--model", "HammersteinPlant", "--out", str(out),
                 "--set", "tau_lag=0.5", *COMMON, "--quiet"]) == 0
    gains = plant_gains(control.tf([1.0], [0.5, 1.0]), OMEGA)
    csv = tmp_path / "run.csv"
    sets = [a for k, v in gains.items() for a in ("--set", f"ctrl.{k}={v!r}")]
    assert ptes(["cosim", "--controller", str(out / "PTESController.fmu"), "--plant",
                 str(out / "HammersteinPlant.fmu"), "--t-end", "60", "--step", "1e-3", *sets,
                 "--out", str(csv), "--quiet"]) == 0
    run = np.genfromtxt(csv, delimiter=",", names=True)
    t, th, gamma = run["time"], run["theta_hat"], run["Gamma"]
    settled = t >= T_STAR + 2 * D
    assert np.abs(th[settled] - 2.0).max() <= 1e-2
    assert np.abs(gamma[settled] + 1.25).max() <= 2e-3
    assert np.abs(th[t >= 40.0] - 2.0).max() <= 1e-4
