"""Plants with dynamics: the washout block, the plant-aware demodulation, issue 21's acceptance.

The scalar map of the paper (y* = 5, theta* = 2, H* = -0.8) with D = 2 s, T* = 16 s behind the
lag G = 1/(0.5 s + 1): without the remedy no dither frequency that the time scales allow
converges; with the washout of order 2 at omega_h = omega/3 and M, N corrected for G and the
washout (docs/theory.md section 12), theta_hat and Gamma settle by T* + 2D.
"""
from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.dither import Dither
from blocks.lti_system import LTISystem
from blocks.washout import Washout, washout_gain, washout_phase
from systems.algorithms.khv_scalar import closed_loop, khv_controller
from systems.algorithms.plant_loops import hammerstein_loop
from systems.params.nonquadratic import LinexKHVLoop
from systems.params.plant_gains import multivar_plant_gains, plant_gains, scalar_demodulation_of
from systems.params.plant_lag import LagKHV
from systems.params.scalar import ScalarKHV
from systems.plants.custom import delayed_plant
from systems.plants.dynamics import behind
from systems.plants.nonquadratic import linex_bias, map_function

TAU = 0.5
LAG = control.tf([1.0], [TAU, 1.0])
#: the acceptance's dither frequencies (31.42: the lowest that 2 pi/omega <= 0.1 D allows at D = 2 s)
OMEGAS = (31.42, 100.0, 1000.0)


def remedy(omega: float, model=LAG) -> dict:
    """The controller settings of the remedy: washout 2 at omega/3, M and N corrected for model."""
    return dict(washout=2, **plant_gains(model, omega))          # omega_h: omega/3 by default


def lagged_loop(omega: float, model=LAG, **extra):
    p = LagKHV(D=2.0, T_star=16.0, omega=omega, tau_lag=TAU, **remedy(omega, model), **extra)
    return p, hammerstein_loop(p)


def step_of(omega: float) -> float:
    """The largest step the checks allow (20 per dither period), at most 2 ms."""
    return min(2e-3, 2 * math.pi / omega / 20)


def run(diagram, omega, t_end=60.0):
    dt = step_of(omega)
    res = Simulator(diagram, dt, backend="c").simulate(t_end, record=["theta_hat", "Gamma"],
                                                      every=max(1, round(0.01 / dt)))
    return res.t, res["theta_hat"], res["Gamma"]


# --- the washout ---------------------------------------------------------------------------------
@pytest.mark.parametrize("order", [1, 2])
def test_washout_is_the_high_pass_it_says_and_its_response_is_the_correction_s(order):
    w, wh = 20.0, 5.0
    hp = control.tf([1.0, 0.0], [1.0, wh]) ** order
    z = complex(hp(1j * w))
    assert washout_gain(order, wh, w) == pytest.approx(abs(z), rel=1e-12)
    assert washout_phase(order, wh, w) == pytest.approx(np.angle(z), rel=1e-12)
    d = Diagram("wo")
    d.add("src", Dither(0.5, w))
    d.add("wo", Washout(order, wh))
    d.add("ref", LTISystem(hp))
    d.connect("src.S", "wo.u")
    d.connect("src.S", "ref.u")
    d.expose_output("y", "wo.y")
    d.expose_output("ref", "ref.y")
    res = Simulator(d, 1e-3, backend="python").simulate(3.0, record=["y", "ref"])
    # the same input, the same filter at rest: the realisations agree to the integration error
    assert np.abs(res["y"] - res["ref"]).max() < 1e-9
    late = res.t > 2.0                      # 10 time constants: the steady sine of that gain
    assert np.abs(res["y"][late]).max() == pytest.approx(0.5 * abs(z), rel=2e-3)


def test_washout_refuses_other_orders_and_corners():
    with pytest.raises(ValueError, match=r"washout order = 3 must be one of \[1, 2\]"):
        Washout(3, 1.0)
    with pytest.raises(ValueError, match=r"omega_h = 0.0 must be > 0"):
        Washout(1, 0.0)


# --- the parameters --------------------------------------------------------------------------------
def test_the_defaults_build_the_papers_diagram():
    p = ScalarKHV()
    assert scalar_demodulation_of(p)[0] == 1.0                 # plain: the paper's M and N
    names = khv_controller(p).children
    assert "washout" not in names
    assert "washout" in khv_controller(ScalarKHV(washout=1, omega_h=10.0)).children
    assert ScalarKHV(washout=2).omega_h == 1000.0 / 3                # a third of omega unless given


@pytest.mark.parametrize("kw, match", [
    ({"washout": 3}, r"washout = 3.0 must be 0 \(none\), 1 or 2"),
    ({"washout": 0.5}, r"washout = 0.5 must be 0"),
    ({"omega_h": 0.0}, r"omega_h = 0.0 must be > 0"),
    ({"washout": 2, "omega_h": 600.0}, r"omega_h = 600.0 must be well below the dither frequency: "
                                       r"omega_h <= 0.5 \* 1000 = 500 rad/s"),
    ({"G1_gain": 0.0}, r"G1_gain = 0.0 must be > 0"),
    ({"G2_gain": math.inf}, r"G2_gain = inf must be finite"),
    ({"G2_phase": math.nan}, r"G2_phase = nan must be finite"),
])
def test_bad_settings_are_refused_naming_the_parameter(kw, match):
    with pytest.raises(ValueError, match=match):
        ScalarKHV(**kw)


def test_plant_gains_of_a_lag():
    g = plant_gains(LAG, 100.0)
    assert g["G1_gain"] == pytest.approx(1 / math.hypot(1, 50), rel=1e-12)
    assert g["G1_phase"] == pytest.approx(-math.atan(50), rel=1e-12)
    assert g["G2_gain"] == pytest.approx(1 / math.hypot(1, 100), rel=1e-12)
    assert g["G2_phase"] == pytest.approx(-math.atan(100), rel=1e-12)
    w = plant_gains(control.ss(LAG), 100.0, structure="wiener")
    assert w["G2_gain"] == pytest.approx(g["G1_gain"] ** 2) and w["G2_phase"] == pytest.approx(2 * g["G1_phase"])
    # a third-order lag: the phase is unwrapped beyond -pi
    g3 = plant_gains(LAG ** 3, 100.0)
    assert g3["G2_phase"] == pytest.approx(-3 * math.atan(100), rel=1e-9) and g3["G2_phase"] < -math.pi


def test_multivar_plant_gains_at_the_sum_and_difference_frequencies():
    g = multivar_plant_gains(LAG, [500.0, 700.0])
    at = lambda w: complex(LAG(1j * w))
    assert g["G1_gain"] == pytest.approx([abs(at(500.0)), abs(at(700.0))])
    assert g["G2_gain"][0, 1] == pytest.approx(abs(at(1200.0))) and g["G2_gain"][1, 1] == pytest.approx(abs(at(1400.0)))
    assert g["Gd_phase"][1, 0] == pytest.approx(np.angle(at(200.0))) and g["Gd_gain"][0, 0] == 1.0


@pytest.mark.parametrize("sys, match", [
    (control.tf([[[1.0]], [[1.0]]], [[[1.0, 1.0]], [[1.0, 2.0]]]),
     r"2 output\(s\): the plant's linear part must be SISO"),
    (control.tf([1.0], [1.0, -1.0]), r"pole\(s\) \[1\] with Re >= 0: the plant's linear part must be stable"),
    (control.tf([1.0, 0.0, 1.0], [1.0, 1.0]), r"improper \(numerator degree 2 > denominator degree 1\)"),
    (control.tf([1.0], [1.0, 1.0], 0.1), r"sys.dt = 0.1: the plant's linear part must be continuous-time"),
    ("1/(s+1)", r"must be a control.TransferFunction or a control.StateSpace"),
])
def test_plant_gains_refuses_what_has_no_gains(sys, match):
    with pytest.raises((ValueError, TypeError), match=match):
        plant_gains(sys, 100.0)


# --- issue 21's acceptance, natively -----------------------------------------------------------------
@pytest.mark.filterwarnings("ignore::blocks.engine.guards.NumericalGuardWarning")
def test_the_lagged_loop_fails_without_the_remedy():
    p = LagKHV(D=2.0, T_star=16.0, omega=100.0, tau_lag=TAU)
    try:
        t, th, _ = run(hammerstein_loop(p), 100.0, t_end=30.0)
    except Exception as e:                       # a DivergenceError, or a finite run far off
        assert "diverged" in str(e)
    else:
        assert np.abs(th[t >= 20.0] - 2.0).max() > 0.1


@pytest.mark.parametrize("omega", OMEGAS)
def test_the_lagged_quadratic_map_settles_in_the_prescribed_time(omega):
    p, loop = lagged_loop(omega)
    t, th, gamma = run(loop, omega)
    settled = t >= p.T_star + 2 * p.D
    assert np.abs(th[settled] - 2.0).max() <= 1e-2
    assert np.abs(gamma[settled] + 1.25).max() <= (2e-3 if omega >= 100 else 1e-2)
    if omega >= 100:
        assert np.abs(th[t >= 40.0] - 2.0).max() <= 1e-4


@pytest.mark.parametrize("tau_model", [0.4, 0.6])
def test_a_lag_twenty_percent_off_still_converges(tau_model):
    omega = 100.0
    model = control.tf([1.0], [tau_model, 1.0])
    _, loop = lagged_loop(omega, model=model)
    t, th, gamma = run(loop, omega)
    # a wrong model scales the Hessian estimate by Re(G/G_model) at 2 omega, the gradient by the
    # same at omega (docs/theory.md section 12): Gamma settles at 1/(H* r2), theta_hat at theta*
    r2 = (complex(LAG(2j * omega)) / complex(model(2j * omega))).real
    late = t >= 40.0
    assert np.abs(gamma[late] - 1 / (-0.8 * r2)).max() <= 1e-2
    assert np.abs(th[late] - 2.0).max() <= 1e-3


def test_a_linex_map_behind_the_lag_converges_to_its_averaged_optimum():
    omega = 100.0
    p = LinexKHVLoop(D=2.0, T_star=16.0, omega=omega, theta0=3.0, **remedy(omega))
    static = delayed_plant(map_function(p), p.D, history=p.map_history, theta_history=p.theta0, a=p.a,
                           omega=p.omega)
    y0 = map_function(p)(np.array([p.theta0]))
    t, th, _ = run(closed_loop(p, plant=behind(static, LAG, y0)), omega)
    target = p.theta_star + linex_bias(p.a, p.b)
    err = np.abs(th - target)
    # not dead-beat (the Newton step of a map that is not quadratic), but converging
    assert err[t >= 55.0].max() <= 2e-3 and err[-1] <= 1e-4


# --- the multivariable loop ------------------------------------------------------------------------
@pytest.mark.filterwarnings("ignore::blocks.engine.guards.NumericalGuardWarning")
def test_the_multivariable_loop_behind_a_lag_converges_with_its_own_correction_per_frequency():
    from systems.algorithms.khv_multivar import multivar_closed_loop
    from systems.params.loops import MultivarKHVLoop
    from systems.plants.maps import paper_plant_n

    lag = control.tf([1.0], [0.01, 1.0])           # omega_i tau = 5 and 7: the paper's loop diverges
    base = MultivarKHVLoop()
    dt = 2 * math.pi / base.frequencies.max() / 20

    def final_errors(p):
        u = p.theta0 - p.theta_star
        loop = multivar_closed_loop(p, plant=behind(paper_plant_n(p), lag, p.y_star + 0.5 * u @ p.H_star @ u))
        res = Simulator(loop, dt, backend="c").simulate(40.0, record=["theta_hat", "Gamma"], every=20)
        t = res.t
        return (np.abs(res["theta_hat"][t >= 30] - p.theta_star).max(),
                np.abs(res["Gamma"][(t >= 15) & (t <= 30)] - np.linalg.inv(p.H_star)).max())

    with pytest.raises(Exception, match="diverged"):
        final_errors(base)
    p = MultivarKHVLoop(washout=2, **multivar_plant_gains(lag, base.frequencies))
    assert p.omega_h == base.frequencies.min() / 3
    th_err, gamma_err = final_errors(p)
    assert th_err <= 5e-2 and gamma_err <= 5e-2       # measured 2.1e-2 and 3.1e-2 (docs/practice.md)


def test_multivariable_gains_are_checked_per_entry():
    from systems.params.multivar import MultivarKHV

    with pytest.raises(ValueError, match=r"G1_gain = \[1.0, 0.0\] must be > 0 \(channel 2 is 0.0\)"):
        MultivarKHV(G1_gain=[1.0, 0.0])
    with pytest.raises(ValueError, match=r"G2_phase = .* must be symmetric"):
        MultivarKHV(G2_phase=[[0.0, 0.1], [0.2, 0.0]])
    with pytest.raises(ValueError, match=r"Gd_gain = .* has 3 entries, expected 2 x 2"):
        MultivarKHV(Gd_gain=[1.0, 1.0, 1.0])


def test_a_wiener_plant_takes_the_gains_of_its_structure():
    from systems.algorithms.plant_loops import wiener_loop

    omega, tau = 100.0, 0.05                 # omega tau = 5: far beyond the paper's 1/sqrt(3)
    lag = control.tf([1.0], [tau, 1.0])
    p = LagKHV(D=2.0, T_star=16.0, omega=omega, tau_lag=tau, washout=2,
               **plant_gains(lag, omega, structure="wiener"))
    t, th, gamma = run(wiener_loop(p), omega)
    assert np.abs(th[t >= 20.0] - 2.0).max() <= 1e-2 and np.abs(th[t >= 40.0] - 2.0).max() <= 1e-4
    assert np.abs(gamma[t >= 20.0] + 1.25).max() <= 1e-2
