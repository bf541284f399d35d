"""The physically started loop through the FMUs: a plant FMU whose history is 'hold' (it saw no
dither before t = 0) and phases whose pulses act on [0, D). Without the remedy the loop
misses its prescribed times; with the controller's start_delay = D it meets them, shifted by D.
"""
from __future__ import annotations

import numpy as np
import pytest

from fmu_build.cli import prescribed_times
from fmu_build.master import controller_plant
from systems.params import ScalarKHV

PHASES = {"ctrl.zeta0_1": 0.0, "ctrl.zeta0_2": -1.0, "ctrl.xi0_1": 0.0, "ctrl.xi0_2": -1.0}
P = ScalarKHV(zeta0=(0, -1), xi0=(0, -1), map_history="hold", start_delay=5.0)
T_END = P.settle.theta + 2.0


@pytest.fixture(scope="module")
def runs(fmu_dir):
    c, p = fmu_dir / "PTESController.fmu", fmu_dir / "DelayedQuadraticMap.fmu"
    out = {}
    for name, extra in (("hold", {}), ("hold+start_delay", {"ctrl.start_delay": 5.0})):
        sim = controller_plant(c, p, {**PHASES, "plant.map_history": "hold", **extra})
        out[name] = (sim.run(T_END, 1e-4, every=100), prescribed_times(sim))
    return out


def test_start_delay_meets_the_shifted_times_through_the_fmus(runs):
    res, meta = runs["hold+start_delay"]
    s = P.settle                                    # 4T - 2 delta_xi T + D, T* + 2D + D
    assert s.hessian == pytest.approx(2 * P.T + 5.0) and s.theta == pytest.approx(55.0)
    assert meta["settle"]["theta_hat"] == pytest.approx(s.theta) and meta["notes"] == []
    t = res.t
    G = res["ctrl.Gamma"][(t >= s.hessian) & (t <= s.hessian + 2.0)]
    assert np.abs(G + 1.25).max() < 1e-3
    assert np.abs(res["ctrl.theta_hat"][t >= s.theta] - 2.0).max() < 2e-3


def test_without_the_remedy_the_fmu_loop_misses_and_says_so(runs):
    res, meta = runs["hold"]
    t = res.t
    hessian = 2 * P.T                               # 4T - 2 delta_xi T, delta_xi = 1
    assert np.abs(res["ctrl.Gamma"][(t >= hessian) & (t <= hessian + 2.0)] + 1.25).max() > 0.1
    assert "not guaranteed" in meta["notes"][0] and "start_delay" in meta["notes"][0]
