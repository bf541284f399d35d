"""A diverging co-simulation: the FMUs of both kinds stop their step (fmi2Discard, logged), the
master stops at a non-finite output (CoSimDiverged) and `ptes cosim` exits 3 with the CSV up
to that point.

The loop: the paper's FMUs from the poor start ctrl.Gamma0 = -20 (communication step 0.01 s),
whose controller state goes non-finite at t = 23.7601 s (z first); and a plant alone whose
input 1e200 makes its output overflow once the delay D = 5 s has passed.
"""
from __future__ import annotations

import numpy as np
import pytest

from blocks.engine.divergence import DivergenceError
from fmu_build.host.master import CoSimDiverged, CoSimError, CoSimulation
from fmu_build.host.loops import controller_plant
from ptes.cli import main


@pytest.fixture(params=["python", "c", "c-fmi3"])
def fmus(request):
    return request.getfixturevalue({"python": "fmu_dir", "c": "c_fmu_dir", "c-fmi3": "c_fmu3_dir"}[request.param])


def test_an_fmu_that_stops_at_a_divergence_stops_the_master(fmus):
    sim = controller_plant(fmus / "PTESController.fmu", fmus / "DelayedQuadraticMap.fmu",
                           {"ctrl.Gamma0": -20.0})
    with pytest.raises(CoSimDiverged) as info:
        sim.run(30.0, 0.01)
    err = info.value
    assert isinstance(err, DivergenceError) and isinstance(err, CoSimError)
    assert (err.block, err.state, err.value) == ("ctrl", "z", -np.inf)
    assert 23.76 <= err.t <= 23.7601 + 1e-9
    assert str(err).startswith(f"diverged at t = {err.t:.6g} s: FMU instance ctrl, output z = -inf")
    res = err.result                                  # the rows up to the failed step's start
    assert res.t[-1] == pytest.approx(23.76) and res.t.size == 2377
    assert all(np.all(np.isfinite(v)) for v in res.columns.values())
    logged = [m for inst, st, _, m in sim.log.messages if inst == "ctrl" and st == 2]   # logged as the Discard it returns
    assert logged == ["doStep(t = 23.76, h = 0.00999999999999801) stopped: diverged at t = 23.7601 s: "
                      "block z_filter, state z = -inf; the step stopped there (the outputs are those "
                      "of that time)"]


def test_an_output_that_overflows_stops_the_master(fmus):
    sim = CoSimulation({"plant": fmus / "DelayedQuadraticMap.fmu"}, [], inputs={"plant.theta": 1e200})
    with pytest.raises(CoSimDiverged, match=r"^diverged at t = 5 s: FMU instance plant, output y = -inf$") as info:
        sim.run(10.0, 0.01)
    assert info.value.t == pytest.approx(5.0)
    assert info.value.result.t[-1] == pytest.approx(4.99)


def test_ptes_cosim_exits_3_and_keeps_the_rows(fmu_dir, tmp_path, capsys):
    out = tmp_path / "div.csv"
    rc = main(["cosim", "--controller", str(fmu_dir / "PTESController.fmu"),
               "--plant", str(fmu_dir / "DelayedQuadraticMap.fmu"), "--set", "ctrl.Gamma0=-20",
               "--t-end", "30", "--step", "0.01", "--out", str(out), "--quiet"])
    assert rc == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("ptes: diverged at t = 23.76") and "FMU instance ctrl, output z = -inf" in err[-1]
    assert err[-1].endswith(f"(the records up to then are in {out})") and len(err) == 1
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert out.read_text().splitlines()[0] == "time,theta_hat,z,Gamma,H_hat,y,theta"
    assert data[-1, 0] == pytest.approx(23.76) and np.all(np.isfinite(data))
