"""KHVClosedLoop.ssp: its content, and the loop run by fmpy's simulate_ssp and by libcosim.

libcosim runs the SSP's default experiment from its start, communication step 1e-4 s
(the osp:FixedStepAlgorithm annotation), to SSP_STOP = 60 s (the 100 s master run of test_cosim
has its largest |theta_hat - 2| of [50, 100] s before 60 s), with the checks of the
master's run (test_cosim): |theta_hat - 2| < 1e-3 on [50, 60] s, |Gamma + 1.25|
< 1e-3 on [25, 37] s, within 1e-3 of the native run; it runs in a child process
(conftest.py) started with the first test of the files that use the Python FMUs, next
to them (or as this module begins).
fmpy's Python loop costs about 0.1 ms a step here, so its run takes the SSP's start
time and step but stops at FMPY_STOP: the paper's values are checked once per master
(libcosim here, the project's master in test_cosim), and fmpy's run must match the
native one within 1e-3 over the delay, the pulses and the first periods of the dither.
"""
from __future__ import annotations

import zipfile

import numpy as np
import pytest

from fmu_build.host.ssp import NS, read_ssp
from fmu_helpers import same_times

FMPY_STOP = 10.0                  # s: two delays D = 5 s
pytestmark = pytest.mark.usefixtures("libcosim_background")     # libcosim's run starts first


def test_ssp_is_a_plain_ssp10_archive_with_a_default_experiment(fmu_dir):
    path = fmu_dir / "KHVClosedLoop.ssp"
    with zipfile.ZipFile(path) as z:
        assert {"SystemStructure.ssd", "resources/PTESController.fmu",
                "resources/DelayedQuadraticMap.fmu"} <= set(z.namelist())
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(path))                     # validates against the SSP 1.0 schema
    assert [c.name for c in ssd.system.elements] == ["ctrl", "plant"]
    system = read_ssp(path)
    assert system["experiment"] == (0.0, 100.0, 1e-4)
    assert sorted(system["connections"]) == [("ctrl.theta", "plant.theta"), ("plant.y", "ctrl.y")]
    assert "osp" in NS


def check_matches_native(t, theta_hat, Gamma, native):
    idx = same_times(t, native.t)
    assert np.abs(theta_hat - native["theta_hat"][idx]).max() < 1e-3
    assert np.abs(Gamma - native["Gamma"][idx]).max() < 1e-3


def check_converges(t, theta_hat, Gamma, native):
    assert np.abs(theta_hat[t >= 50.0] - 2.0).max() < 1e-3
    assert np.abs(Gamma[(t >= 25.0) & (t <= 37.0)] + 1.25).max() < 1e-3
    check_matches_native(t, theta_hat, Gamma, native)


def test_fmpy_simulate_ssp_jacobi(fmu_dir, native_scalar):
    from fmpy.ssp.simulation import simulate_ssp

    t0, _t1, h = read_ssp(fmu_dir / "KHVClosedLoop.ssp")["experiment"]
    res = simulate_ssp(str(fmu_dir / "KHVClosedLoop.ssp"), start_time=t0, stop_time=t0 + FMPY_STOP,
                       step_size=h)
    # fmpy records one row per step, after it (row k: the outputs at t_k + h, stamped t_k, its
    # clock accumulated); take every 0.01 s by row index
    every = int(round(0.01 / h))
    rows = np.arange(every - 1, res.size, every)
    t = (rows + 1) * h
    assert np.allclose(res["time"][rows] + h, t, atol=1e-6)
    assert t[-1] == pytest.approx(t0 + FMPY_STOP) and t.size == 1000
    check_matches_native(t, res["ctrl.theta_hat"][rows], res["ctrl.Gamma"][rows], native_scalar)


def test_libcosim_from_ssp_file(libcosim_background, native_scalar):
    """libcosim's fixed-step master (run in a child process started by conftest)."""
    proc = libcosim_background["proc"]
    if proc is None:
        pytest.skip("libcosimpy is not installed")
    log, _ = proc.communicate(timeout=900)
    assert proc.returncode == 0, log
    run = np.load(libcosim_background["out"])
    assert run["t"][-1] == pytest.approx(libcosim_background["stop"])
    check_converges(run["t"], run["theta_hat"], run["Gamma"], native_scalar)
