"""The prescribed times under every step order of the master (docs/theory.md section 11).

Both Gauss-Seidel orders, on both FMU kinds. Without ``master_order`` they take one
communication step h off the loop delay D: the theory predicts Gamma = 1/(H* cos(2 omega h))
and the loop of a plant whose delay is D - h. With ``master_order = 'gauss-seidel'`` the
controller uses each y one step late and the loop meets the paper's bars again, with the
controller records of the Jacobi loop (all records, bit for bit, when the plant steps first).
The pythonfmu kind's long runs go to a child process (order_runs.py), next to the C kind's.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from fmu_build.host.master import CoSimError, CoSimulation

from fmu_build.host.loops import controller_plant
from fmu_build.host.step_study import ORDERS
from fmu_helpers import Fmu
from systems.params.declare import declared
from systems.params.scalar import ScalarKHV

#: the controller's variables added after master_order (declared appended=True)
APPENDED = [d.name for d in declared(ScalarKHV, "controller") if d.appended]


def _after_master_order(md) -> list:
    """master_order is a parameter after every variable of the release that added it: only the
    variables declared appended since then follow it, in value reference order."""
    by_vr = sorted(md.modelVariables, key=lambda v: v.valueReference)
    k = [v.name for v in by_vr].index("master_order")
    assert by_vr[k].causality == "parameter"
    return [v.name for v in by_vr[k + 1:]]
from order_runs import H, RUNS, T_END, load, run

OMEGA, H_STAR, D = 1000.0, -0.8, 5.0       # the paper's scalar example
GAMMA_GS = 1.0 / (H_STAR * math.cos(2.0 * OMEGA * H))     # the averaged Riccati filter, loop delay D - h
# The Jacobi co-simulation itself misses the averaged Gamma by 5.8e-5 and the native loop by
# 4.7e-5 in theta_hat at h = 1e-4 s (docs/fmu.md section 5): the theory's tolerance here.
TOL = 1e-4
GAUSS_SEIDEL = ("ctrl-first", "plant-first")


def _window(res, name, lo, hi):
    return res[name][(res.t >= lo - 1e-9) & (res.t <= hi + 1e-9)]


@pytest.fixture(scope="module", autouse=True)
def python_runs(fmu_dir, tmp_path_factory):
    """The pythonfmu kind's RUNS, started in a child process as the module begins."""
    out = tmp_path_factory.mktemp("orders") / "python_runs.npz"
    proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("order_runs.py")), str(fmu_dir),
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    done: dict = {}

    def get(order, master_order):
        if not done:
            log, _ = proc.communicate(timeout=1800)
            assert proc.returncode == 0, log
            done.update(load(out))
        return done[(order, master_order)]

    yield get
    if proc.poll() is None:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="module", params=["c", "python"])
def kind(request):
    """(FMU kind, its folder); the C kind first, while the child runs the pythonfmu one."""
    return request.param, request.getfixturevalue("fmu_dir" if request.param == "python" else "c_fmu_dir")


def _result(kind, python_runs, order, master_order):
    if kind[0] == "python":
        return python_runs(order, master_order)
    return run(kind[1], order, master_order, next(t for o, m, t in RUNS if (o, m) == (order, master_order)))


@pytest.fixture(scope="module")
def delay_less_h(c_fmu_dir):
    """The theory's loop: Jacobi (no added delay) with the plant's delay D - h, 0-60 s."""
    return run(c_fmu_dir, "jacobi", "jacobi", T_END, plant_D=D - H)


def test_the_step_order_is_checked_before_anything_runs(fmu_dir):
    c, p = fmu_dir / "PTESController.fmu", fmu_dir / "DelayedQuadraticMap.fmu"
    conns = [("ctrl.theta", "plant.theta"), ("plant.y", "ctrl.y")]
    for bad in ("seidel", ["ctrl"], ["ctrl", "ctrl"], "ctrl,plnt"):
        with pytest.raises(CoSimError, match=r"order = .* must be 'jacobi', 'gauss-seidel' or the "
                                             r"instances \['ctrl', 'plant'\]"):
            CoSimulation({"ctrl": c, "plant": p}, conns, order=bad)
    assert CoSimulation({"plant": p, "ctrl": c}, conns, order="gauss-seidel").sequence == ["plant", "ctrl"]
    assert controller_plant(c, p, order="plant, ctrl").sequence == ["plant", "ctrl"]
    assert controller_plant(c, p).sequence is None


@pytest.mark.parametrize("order", GAUSS_SEIDEL)
def test_gauss_seidel_without_master_order_has_the_bias_the_theory_predicts(kind, order, delay_less_h,
                                                                           python_runs):
    res = _result(kind, python_runs, order, "jacobi")
    G = _window(res, "ctrl.Gamma", 25.0, 37.0)
    assert np.abs(G + 1.25).max() > 2e-2                        # misses the paper's bar ...
    assert np.abs(G - GAMMA_GS).max() <= TOL                    # ... by 1/(H* cos(2 omega h)) - 1/H*
    assert res.t.size == delay_less_h.t.size
    for name in ("ctrl.theta_hat", "ctrl.Gamma", "ctrl.z"):     # the loop of the delay D - h
        assert np.abs(res[name] - delay_less_h[name]).max() <= TOL, name
    assert np.abs(_window(res, "ctrl.theta_hat", 50.0, T_END) - 2.0).max() > 1e-3


@pytest.mark.parametrize("order", GAUSS_SEIDEL)
def test_master_order_gauss_seidel_meets_the_paper_values(kind, order, scalar_cosim, python_runs):
    res = _result(kind, python_runs, order, "gauss-seidel")
    assert np.abs(_window(res, "ctrl.Gamma", 25.0, 37.0) + 1.25).max() <= 1e-3
    assert np.abs(_window(res, "ctrl.theta_hat", 50.0, T_END) - 2.0).max() <= 1e-3
    n = res.t.size                                              # the Jacobi loop's first 60 s
    assert res.t[-1] == pytest.approx(T_END) and np.array_equal(res.t, scalar_cosim.t[:n])
    for name in [c for c in scalar_cosim.columns if c.startswith("ctrl.")]:   # the Jacobi loop's
        assert np.abs(res[name] - scalar_cosim[name][:n]).max() <= 1e-9, name  # controller
    if order == "plant-first" and kind[0] == "python":          # the same samples, bit for bit
        assert all(np.array_equal(res[c], scalar_cosim[c][:n]) for c in scalar_cosim.columns)


def test_plant_first_with_master_order_is_the_jacobi_loop_for_any_steps(kind):
    """Variable communication steps, driven by hand: plant first, the held y is y(t_k) exactly,
    so the controller sees the Jacobi samples (docs/theory.md section 11, variable steps)."""
    short = ({"D": 0.1, "T_star": 1.0}, {"D": 0.1})             # T = 0.15 s: the loop acts at once
    steps = [(1e-4, 5e-5, 2.3e-4, 1e-4, 7e-5)[k % 5] for k in range(4000)]

    def loop(order, master_order):
        c = Fmu(kind[1] / "PTESController.fmu", "ctrl").init(**short[0], master_order=master_order)
        p = Fmu(kind[1] / "DelayedQuadraticMap.fmu", "plant").init(**short[1])
        t, out = 0.0, []
        p.set("theta", c.get("theta")[0])
        c.set("y", p.get("y")[0])
        for h in steps:
            if order == "jacobi":
                p.set("theta", c.get("theta")[0])
                c.set("y", p.get("y")[0])
                c.slave.doStep(t, h)                                # fmpy raises on a refusal
                p.slave.doStep(t, h)
            else:
                p.set("theta", c.get("theta")[0])
                p.slave.doStep(t, h)
                c.set("y", p.get("y")[0])
                c.slave.doStep(t, h)
            t += h
            out.append(c.get("theta", "theta_hat", "Gamma"))
        c.close()
        p.close()
        return np.array(out)

    jacobi, late = loop("jacobi", "jacobi"), loop("plant-first", "jacobi")
    assert np.abs(late - jacobi).max() > 1e-6                  # uncorrected: another loop
    assert np.array_equal(loop("plant-first", "gauss-seidel"), jacobi)


def test_the_held_sample_is_part_of_the_fmu_state(kind):
    """A state saved and serialized mid-run, restored into a fresh instance: the same outputs,
    bit for bit (the first step after it uses the held y, which must have travelled along)."""
    def fresh():
        return Fmu(kind[1] / "PTESController.fmu").init(D=0.1, T_star=1.0, master_order="gauss-seidel")

    ys = [4.0 + math.sin(0.37 * k) for k in range(3200)]

    def steps(f, k0, k1):
        out = []
        for k in range(k0, k1):
            f.set("y", ys[k])
            f.slave.doStep(k * H, H)
            out.append(f.get("theta", "z", "Gamma"))
        return out

    a = fresh()
    steps(a, 0, 3000)                                          # past T = 0.15 s: y matters
    blob = a.slave.serializeFMUstate(a.slave.getFMUstate())
    first = steps(a, 3000, 3200)
    b = fresh()
    b.slave.setFMUstate(b.slave.deSerializeFMUstate(blob))
    assert steps(b, 3000, 3200) == first
    a.close()
    b.close()


def test_master_order_follows_every_earlier_variable_and_is_checked(kind):
    kind_dir = kind[1]
    md = read_model_description(str(kind_dir / "PTESController.fmu"))
    assert APPENDED and _after_master_order(md) == APPENDED
    assert [v.name for v in md.modelVariables][-len(APPENDED) - 1:] == ["master_order", *APPENDED]
    assert next(v for v in md.modelVariables if v.name == "master_order").start == "jacobi"
    assert "master_order" not in {v.name for v in
                                  read_model_description(str(kind_dir / "DelayedQuadraticMap.fmu")).modelVariables}
    f = Fmu(kind_dir / "PTESController.fmu").init(master_order="gauss-seidel")
    assert f.slave.getString([f.vr["master_order"]]) == [b"gauss-seidel"]
    f.close()
    sim = controller_plant(kind_dir / "PTESController.fmu", kind_dir / "DelayedQuadraticMap.fmu",
                           {"ctrl.master_order": "seidel"})
    with pytest.raises(CoSimError, match=r"(?s)ctrl: fmi2ExitInitializationMode failed.*invalid parameter: "
                                         r"master_order = 'seidel' must be one of \['jacobi', 'gauss-seidel'\]"):
        sim.run(0.01, H)


def test_a_plant_with_direct_feedthrough_is_not_shifted(c_fmu_dir):
    """D = 0 (DelayedQuadraticMap_n2): the master reads y for the theta it has just set, in
    every order, so the controller's records are Jacobi's and 'gauss-seidel' would add h."""
    def run(order, master_order):
        sim = controller_plant(c_fmu_dir / "PTESController_n2.fmu", c_fmu_dir / "DelayedQuadraticMap_n2.fmu",
                               {"ctrl.T_star": 2.0, "ctrl.master_order": master_order}, order=ORDERS[order])
        r = sim.run(1.0, H, every=10)                          # T = 0.25 s: the loop acts at once
        return {n: r[n] for n in r.columns if n.startswith("ctrl.")}

    jacobi = run("jacobi", "jacobi")
    for order in GAUSS_SEIDEL:
        assert all(np.array_equal(x, jacobi[n]) for n, x in run(order, "jacobi").items()), order
    lagged = run("plant-first", "gauss-seidel")
    assert max(np.abs(x - jacobi[n]).max() for n, x in lagged.items()) > 1e-3


def test_libcosim_steps_jacobi(c_fmu_dir):
    """libcosim (libcosimpy 0.0.6) against this master's three orders, on a short loop that
    leaves D and T in a fraction of a second (D = 0.1 s, T_star = 1 s: T = 0.15 s)."""
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimConstants import success
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    ctrl_p, plant_p = {"D": 0.1, "T_star": 1.0}, {"D": 0.1}
    n = 5000
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(int(round(H * 1e9)))
    c = ex.add_local_slave(CosimLocalSlave(str(c_fmu_dir / "PTESController.fmu"), "ctrl"))
    p = ex.add_local_slave(CosimLocalSlave(str(c_fmu_dir / "DelayedQuadraticMap.fmu"), "plant"))
    cv = {v.name.decode(): v.reference for v in ex.slave_variables(c)}
    pv = {v.name.decode(): v.reference for v in ex.slave_variables(p)}
    for slave, refs, values in ((c, cv, ctrl_p), (p, pv, plant_p)):
        for k, x in values.items():
            assert ex.real_initial_value(slave, refs[k], x)
    assert ex.connect_real_variables(c, cv["theta"], p, pv["theta"]) == success
    assert ex.connect_real_variables(p, pv["y"], c, cv["y"]) == success
    obs = CosimObserver.create_last_value()
    assert ex.add_observer(obs)
    rows = []
    for _ in range(n):
        assert ex.step(1)
        rows.append((obs.last_real_values(p, [pv["y"]])[0], obs.last_real_values(c, [cv["theta"]])[0]))
    lib = np.array(rows)
    params = {**{f"ctrl.{k}": x for k, x in ctrl_p.items()}, **{f"plant.{k}": x for k, x in plant_p.items()}}
    gap = {}
    for order in ORDERS:
        sim = controller_plant(c_fmu_dir / "PTESController.fmu", c_fmu_dir / "DelayedQuadraticMap.fmu",
                               params, order=ORDERS[order])
        r = sim.run(n * H, H, record=["plant.y", "ctrl.theta"])
        ours = np.column_stack([r["plant.y"][1:], r["ctrl.theta"][1:]])
        gap[order] = np.abs(ours - lib).max(axis=0)
    assert gap["jacobi"].max() <= 1e-12, gap
    assert gap["ctrl-first"][0] > 1e-3 and gap["plant-first"][1] > 1e-6, gap   # y resp. theta differ


def test_fmi3_c_fmus_lag_as_the_fmi2_ones(c_fmu_dir, c_fmu3_dir):
    """FMI 3.0 C FMUs: master_order comes after every earlier variable, checked by the shared
    state machine, and each Gauss-Seidel loop gives the FMI 2.0 records (short loop, T = 0.15 s)."""
    md = read_model_description(str(c_fmu3_dir / "PTESController.fmu"))
    assert md.fmiVersion == "3.0" and _after_master_order(md) == APPENDED
    params = {"ctrl.D": 0.1, "ctrl.T_star": 1.0, "plant.D": 0.1}

    def run(d, order, master_order):
        sim = controller_plant(d / "PTESController.fmu", d / "DelayedQuadraticMap.fmu",
                               dict(params, **{"ctrl.master_order": master_order}), order=ORDERS[order])
        return sim.run(1.0, H, every=10)

    jacobi = run(c_fmu3_dir, "jacobi", "jacobi")
    for order in GAUSS_SEIDEL:
        for master_order in ("jacobi", "gauss-seidel"):
            a, b = run(c_fmu3_dir, order, master_order), run(c_fmu_dir, order, master_order)
            assert max(np.abs(a[n] - b[n]).max() for n in b.columns) <= 1e-12, (order, master_order)
        late = run(c_fmu3_dir, order, "jacobi")
        assert np.abs(late["ctrl.theta"] - jacobi["ctrl.theta"]).max() > 1e-6, order   # the bias acts
    fixed = run(c_fmu3_dir, "plant-first", "gauss-seidel")
    assert all(np.array_equal(fixed[n], jacobi[n]) for n in jacobi.columns if n.startswith("ctrl."))
    with pytest.raises(CoSimError, match=r"(?s)ctrl: fmi3ExitInitializationMode failed.*invalid parameter: "
                                         r"master_order = 'seidel' must be one of \['jacobi', 'gauss-seidel'\]"):
        controller_plant(c_fmu3_dir / "PTESController.fmu", c_fmu3_dir / "DelayedQuadraticMap.fmu",
                         {"ctrl.master_order": "seidel"}).run(0.01, H)
