"""Run KHVClosedLoop.ssp in libcosim (child process of test_ssp); write theta_hat and Gamma.

    python libcosim_run.py FILE.ssp STOP OUT.npz

libcosim hands every FMI call to a worker thread, about 0.15 ms a step for these
Python FMUs, so the session starts this run in the background (conftest) while
the other tests go on. A time-series observer of the two variables: libcosim's
last-value observer would read every variable of both FMUs after every step (a
fifth of the run's time); the values are the same. The process keeps to one core: libcosim's
threads hand each call to each other, which costs less there (a third less time).
"""
from __future__ import annotations

import os
import sys

import numpy as np


def main(ssp: str, stop: float, out: str) -> int:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    from fmu_build.host.ssp import read_ssp
    from fmu_build.runtime import hostfix

    hostfix.install()
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(ssp)               # the step from the SSD's annotation
    step_ns = int(round(read_ssp(ssp)["experiment"][2] * 1e9))
    obs = CosimObserver.create_time_series()
    assert ex.add_observer(obs)
    infos = {i.name.decode(): i.index for i in ex.slave_infos()}
    ctrl = infos["ctrl"]
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(ctrl)}
    vrs = [refs["theta_hat"], refs["Gamma"]]
    for vr in vrs:
        assert obs.start_time_series(ctrl, vr, CosimVariableType.REAL)
    ts, rows = [], []
    for k in range(1, int(round(stop / 0.01)) + 1):       # sample every 0.01 s
        t_ns = int(round(k * 0.01 * 1e9))
        if not ex.simulate_until(t_ns):
            raise SystemExit(f"libcosim: simulate_until({k * 0.01}) failed")
        ts.append(k * 0.01)
        row = []
        for vr in vrs:                                   # the sample of the step that ends at t
            times, _, values = obs.time_series_real_samples(ctrl, vr, t_ns // step_ns, 1)
            assert times == [t_ns], (t_ns, times)
            row.append(values[0])
        rows.append(row)
    rows = np.array(rows)
    np.savez(out, t=np.array(ts), theta_hat=rows[:, 0], Gamma=rows[:, 1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], float(sys.argv[2]), sys.argv[3]))
