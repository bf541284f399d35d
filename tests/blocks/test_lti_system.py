"""LTISystem: x' = A x + B u, y = C x + D u, wrapping python-control systems."""
from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks import (Diagram, DiagramError, Dither, Gain, LTISystem, Simulator, StaticMap, Sum,
                    Time)
from blocks.lti_system import lti_derivative, lti_output_feedthrough

WN, ZETA = 3.0, 0.3
G2 = control.tf([WN ** 2], [1.0, 2 * ZETA * WN, WN ** 2])     # second-order low-pass


def _driven(lti: LTISystem) -> Diagram:
    d = Diagram("lti")
    d.add("t", Time())
    d.add("u", StaticMap.from_function(lambda th: math.sin(2.0 * th[0]) + 0.5))
    d.add("sys", lti)
    d.connect("t.y", "u.theta")
    d.connect("u.y", "sys.u")
    d.expose_output("y", "sys.y")
    return d


@pytest.mark.parametrize("form", ["tf", "ss"])
def test_matches_forced_response_second_order(form):
    dt, t_end = 1e-3, 5.0
    if form == "tf":
        sys, x0 = G2, None
    else:
        sys, x0 = control.ss([[0.0, 1.0], [-WN ** 2, -2 * ZETA * WN]], [[0.0], [WN ** 2]],
                             [[1.0, 0.0]], [[0.0]]), [0.4, -1.0]
    blk = LTISystem(sys, x0=x0)
    assert blk.inputs == {"u": ()} and blk.outputs == {"y": ()}
    assert blk.feedthrough == set()
    res = Simulator(_driven(blk), dt, compiled=False).simulate(t_end, record=["y"])
    # forced_response interpolates u linearly: use a 10x finer grid for it
    tf_ = np.linspace(0.0, t_end, 10 * int(round(t_end / dt)) + 1)
    ref = control.forced_response(blk.sys, tf_, np.sin(2.0 * tf_) + 0.5,
                                  X0=0.0 if x0 is None else x0)
    y_ref = np.asarray(ref.outputs)[::10]
    assert res["y"].shape == y_ref.shape
    np.testing.assert_allclose(res["y"], y_ref, rtol=0, atol=1e-7)
    assert np.max(np.abs(res["y"])) > 0.5                      # it is really driven


def test_mimo_with_feedthrough_matches_forced_response():
    A = np.array([[-1.0, 2.0, 0.0], [-2.0, -1.0, 0.5], [0.0, 0.0, -3.0]])
    B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, -1.0]])
    C = np.array([[1.0, 0.0, 1.0], [0.0, 2.0, 0.0]])
    D = np.array([[0.5, 0.0], [0.0, -0.25]])
    blk = LTISystem((A, B, C, D), x0=[1.0, 0.0, -1.0])
    assert blk.inputs == {"u": (2,)} and blk.outputs == {"y": (2,)}
    assert blk.feedthrough == {("u", "y")}
    d = Diagram("mimo")
    d.add("dither", Dither([1.0, 0.5], [2.0, 3.0]))          # S_i = a_i sin(omega_i t)
    d.add("sys", blk)
    d.connect("dither.S", "sys.u")
    dt, t_end = 1e-3, 3.0
    res = Simulator(d, dt, compiled=False).simulate(t_end, record=["sys.y"])
    tf_ = np.linspace(0.0, t_end, 10 * int(round(t_end / dt)) + 1)
    U = np.vstack([np.sin(2.0 * tf_), 0.5 * np.sin(3.0 * tf_)])
    ref = control.forced_response(control.ss(A, B, C, D), tf_, U, X0=[1.0, 0.0, -1.0])
    np.testing.assert_allclose(res["sys.y"], np.asarray(ref.outputs).T[::10], rtol=0, atol=1e-7)


def test_feedback_loop_without_feedthrough_matches_closed_loop():
    # y = G2 u, u = r - k y: no algebraic loop since D = 0; compare with control.feedback
    k = 2.0
    d = Diagram("fb")
    d.add("r", StaticMap.from_function(lambda th: 1.0))
    d.add("t", Time())
    d.add("e", Sum("+-"))
    d.add("k", Gain(k))
    d.add("plant", LTISystem(G2))
    d.connect("t.y", "r.theta")
    d.connect("r.y", "e.u1")
    d.connect("plant.y", "e.u2")
    d.connect("e.y", "k.u")
    d.connect("k.y", "plant.u")
    res = Simulator(d, 1e-3, compiled=False).simulate(4.0, record=["plant.y"])
    ref = control.step_response(control.feedback(k * G2, 1), res.t)
    np.testing.assert_allclose(res["plant.y"], np.asarray(ref.outputs), rtol=0, atol=1e-8)
    compiled = Simulator(d, 1e-3).simulate(4.0, record=["plant.y"])
    np.testing.assert_allclose(compiled["plant.y"], res["plant.y"], rtol=0, atol=1e-12)


def test_feedthrough_only_when_D_nonzero_and_loops():
    biproper = control.tf([1.0, 1.0], [1.0, 2.0])               # D = 1
    blk = LTISystem(biproper)
    assert blk.feedthrough == {("u", "y")}
    d = Diagram("alg")
    d.add("sys", blk)
    d.add("g", Gain(-1.0))
    d.connect("sys.y", "g.u")
    d.connect("g.y", "sys.u")
    with pytest.raises(DiagramError, match=r"algebraic loop.*sys\.y"):
        Simulator(d, 1e-3, compiled=False)


def test_static_gain_has_no_state():
    blk = LTISystem(control.tf([2.5], [1.0]))
    assert blk.n_states == 0 and blk.derivative_fn is None
    assert blk.feedthrough == {("u", "y")}
    d = _driven(blk)
    res = Simulator(d, 0.01, compiled=False).simulate(1.0, record=["y"])
    np.testing.assert_allclose(res["y"], 2.5 * (np.sin(2 * res.t) + 0.5), rtol=0, atol=1e-14)


def test_port_shapes_simo():
    sys = control.ss([[-1.0]], [[1.0]], [[1.0], [2.0]], [[0.0], [0.0]])
    blk = LTISystem(sys)
    assert blk.inputs == {"u": ()} and blk.outputs == {"y": (2,)}


def test_block_functions_formula():
    A, B = np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[5.0], [6.0]])
    C, D = np.array([[7.0, 8.0]]), np.array([[9.0]])
    p = np.concatenate([A.ravel(), B.ravel(), C.ravel(), D.ravel()])
    x, u = np.array([0.5, -1.0]), np.array([2.0])
    dx, y = np.zeros(2), np.zeros(1)
    lti_derivative(0.0, x, p, u, dx)
    lti_output_feedthrough(0.0, x, p, u, y)
    np.testing.assert_allclose(dx, A @ x + B @ u, rtol=0, atol=1e-15)
    np.testing.assert_allclose(y, C @ x + D @ u, rtol=0, atol=1e-15)


def test_rejects_discrete_time():
    with pytest.raises(ValueError, match=r"sys\.dt = 0\.1.*continuous-time.*dt must be 0"):
        LTISystem(control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.1))
    with pytest.raises(ValueError, match=r"sys\.dt = True"):
        LTISystem(control.tf([1.0], [1.0, -0.5], True))
    with pytest.raises(ValueError, match=r"sys\.dt = 0\.01"):
        LTISystem(control.tf([1.0], [1.0, -0.5], 0.01))


def test_rejects_non_finite_and_bad_x0():
    with pytest.raises(ValueError, match=r"A = \[\[nan\]\] must be finite"):
        LTISystem(control.ss([[math.nan]], [[1.0]], [[1.0]], [[0.0]]))
    with pytest.raises(ValueError, match=r"D = \[\[inf\]\] must be finite"):
        LTISystem(control.ss([[-1.0]], [[1.0]], [[1.0]], [[math.inf]]))
    with pytest.raises(ValueError, match=r"C = .* must be finite"):
        LTISystem(([[-1.0]], [[1.0]], [[math.nan]], [[0.0]]))
    with pytest.raises(ValueError, match=r"num = \[inf\] must be finite"):
        LTISystem(control.tf([math.inf], [1.0, 1.0]))
    with pytest.raises(ValueError, match=r"x0 = \[1.0\] has 1 entries, expected n = 2"):
        LTISystem(G2, x0=[1.0])
    with pytest.raises(ValueError, match=r"x0 = .*must be finite"):
        LTISystem(G2, x0=[1.0, math.nan])
    with pytest.raises(ValueError, match="non-proper"):
        LTISystem(control.tf([1.0, 0.0, 0.0], [1.0, 1.0]))
    with pytest.raises(TypeError, match="StateSpace"):
        LTISystem("not a system")
