"""The dither probe on native plant diagrams (systems.studies.probe) and `ptes probe` on a .py
plant: the paper's map with and without the lag G = 1/(0.5 s + 1) against the analytic gains,
gradient and Hessian; the bad inputs (exit 2 naming them, exit 3 for a diverging run, nothing
written)."""
from __future__ import annotations

import cmath
import json
import math

import numpy as np
import pytest

from blocks.engine.divergence import DivergenceError
from ptes import cli
from systems.plants.dynamics import hammerstein, lag, wiener
from systems.plants.maps import map_plant
from systems.plants.nonquadratic import quartic_map
from systems.plants.custom import delayed_plant
from systems.studies.probe import GAIN_NAMES, harmonics, probe_diagram, sampling

Y_STAR, THETA_STAR, H_STAR = 5.0, 2.0, -0.8
TAU = 0.5


def paper_map(D=0.0, theta_history=0.0):
    return map_plant(D, Y_STAR, THETA_STAR, H_STAR, theta_history, "hold" if D > 0 else None)


def lagged(theta_history):
    return hammerstein(lag(TAU), 0.0, Y_STAR, THETA_STAR, H_STAR, theta_history=theta_history)


def test_harmonics_are_exact_on_whole_periods():
    omega = 31.4
    n, h = sampling(omega, 1e-3)
    assert n * h * omega == pytest.approx(2 * math.pi, rel=1e-15) and h <= 1e-3
    t = 0.37 + np.arange(4 * n) * h
    y = 1.5 + 0.3 * np.sin(omega * t + 0.2) - 0.07 * np.cos(2 * omega * t - 0.4) + 0.01 * np.sin(3 * omega * t)
    r = harmonics(0.0, t, y, omega, n, 4)
    assert r.mean == pytest.approx(1.5, abs=1e-14)
    assert abs(r.first - 0.3 * cmath.exp(0.2j)) < 1e-14
    assert abs(r.second - 0.07 * cmath.exp(-0.4j)) < 1e-14
    assert max(r.drift) < 1e-14


@pytest.mark.parametrize("theta0", [-1.0, THETA_STAR])        # at the optimum too: f'(theta0) = 0
def test_the_paper_map_without_lag_has_gain_one_phase_zero(theta0):
    a = 0.1
    r = probe_diagram(paper_map(), theta0, a, 31.4, settle=0, periods=4)
    assert abs(r.G1_gain - 1) < 1e-9 and abs(r.G1_phase) < 1e-9
    assert abs(r.G2_gain - 1) < 1e-9 and abs(r.G2_phase) < 1e-9
    assert r.gradient == pytest.approx(H_STAR * (theta0 - THETA_STAR), abs=1e-9)
    assert r.hessian == pytest.approx(H_STAR, rel=1e-9)
    assert r.y_mean == pytest.approx(Y_STAR + 0.5 * H_STAR * (theta0 - THETA_STAR) ** 2 + H_STAR * a * a / 4, abs=1e-12)
    assert r.drift < 1e-9
    assert r.set_line().split() == sum((["--set", f"{k}={getattr(r, k)!r}"] for k in GAIN_NAMES), [])


def test_the_delay_advance_removes_the_plant_delay_from_the_phase():
    omega, D = 31.4, 2.0
    plant = paper_map(D, theta_history=-1.0)
    # the step divides the dither period, so D = 2 s falls between steps: the delay line
    # interpolates (about 1e-5 here), hence the tolerance
    advanced = probe_diagram(plant, -1.0, 0.1, omega, settle=0, periods=4, delay=D)
    assert abs(advanced.G1_gain - 1) < 1e-4 and abs(advanced.G1_phase) < 1e-4 and abs(advanced.G2_phase) < 1e-4
    plain = probe_diagram(plant, -1.0, 0.1, omega, settle=int(D * omega / (2 * math.pi)) + 1, periods=4)
    assert abs(plain.G1_gain - 1) < 1e-4
    assert abs(cmath.exp(1j * plain.G1_phase) - cmath.exp(-1j * omega * D)) < 1e-4     # the delay's phase
    assert abs(cmath.exp(1j * plain.G2_phase) - cmath.exp(-2j * omega * D)) < 1e-4


@pytest.mark.parametrize("omega, settle", [(31.4, 50), (100.0, 250)])
def test_behind_a_lag_the_probe_returns_the_analytic_gains_and_the_maps_derivatives(omega, settle):
    theta0 = -1.0
    r = probe_diagram(lagged(theta0), theta0, 0.1, omega, settle=settle)
    G1, G2 = 1 / (1j * omega * TAU + 1), 1 / (2j * omega * TAU + 1)
    assert r.G1_gain == pytest.approx(abs(G1), rel=1e-6) and r.G1_phase == pytest.approx(cmath.phase(G1), abs=1e-6)
    assert r.G2_gain == pytest.approx(abs(G2), rel=1e-6) and r.G2_phase == pytest.approx(cmath.phase(G2), abs=1e-6)
    assert r.gradient == pytest.approx(H_STAR * (theta0 - THETA_STAR), rel=1e-6)
    assert r.hessian == pytest.approx(H_STAR, rel=1e-6)
    assert r.drift < 1e-3


def test_behind_a_wiener_lag_the_second_harmonic_sees_the_first_gain_squared():
    omega = 31.4
    r = probe_diagram(wiener(lag(TAU), 0.0, Y_STAR, THETA_STAR, H_STAR, theta_history=-1.0), -1.0, 0.1, omega)
    G1 = 1 / (1j * omega * TAU + 1)
    assert abs(r.G1_gain * cmath.exp(1j * r.G1_phase) - G1) < 1e-6 * abs(G1)
    assert abs(r.G2_gain * cmath.exp(1j * r.G2_phase) - G1 * G1) < 1e-6 * abs(G1) ** 2
    assert r.hessian == pytest.approx(H_STAR, rel=1e-6)


def test_a_short_settle_shows_as_drift():
    r = probe_diagram(lagged(-1.0), -1.0, 0.1, 100.0, settle=2, periods=4)
    assert r.drift > 1e-3


def test_a_map_that_is_not_quadratic_is_estimated_to_order_a_squared():
    c4, theta0, a = 0.01, -3.0, 0.05
    r = probe_diagram(delayed_plant(quartic_map(Y_STAR, THETA_STAR, c4)), theta0, a, 31.4, settle=0, periods=4)
    e = theta0 - THETA_STAR
    assert r.gradient == pytest.approx(-4 * c4 * e ** 3, rel=5 * a * a)
    assert r.hessian == pytest.approx(-12 * c4 * e ** 2, rel=5 * a * a)
    assert abs(r.G1_gain - 1) < 5 * a * a and abs(r.G2_gain - 1) < 5 * a * a and abs(r.G1_phase) < 1e-9


def test_bad_settings_and_bounds_name_themselves():
    plant = paper_map()
    for kw, text in (({"a": 0.0}, "a = 0.0 must satisfy a > 0"), ({"omega": -1.0}, "omega = -1.0 must satisfy"),
                     ({"periods": 1}, "periods = 1 must be an integer >= 2"),
                     ({"offset": float("nan")}, "offset = nan must satisfy offset > 0")):
        args = {"a": 0.1, "omega": 31.4, **kw}
        with pytest.raises(ValueError, match=text):
            probe_diagram(plant, 0.0, args.pop("a"), args.pop("omega"), **args)
    with pytest.raises(ValueError, match=r"theta max = 0.1; move theta0"):
        probe_diagram(plant, 0.0, 0.1, 31.4, bounds=(None, 0.1))
    with pytest.raises(ValueError, match=r"no input 'thta' \(did you mean 'theta'\?\)"):
        probe_diagram(plant, 0.0, 0.1, 31.4, input_name="thta")
    with pytest.raises(ValueError, match="the map is linear over the probe"):
        probe_diagram(delayed_plant(lambda th: 1.0 + 2.0 * th[0]), 0.0, 0.1, 31.4, settle=0, periods=2)


def test_a_diverging_plant_raises_divergence():
    import control
    unstable = hammerstein(control.tf([1.0], [-0.01, 1.0]), 0.0, Y_STAR, THETA_STAR, H_STAR)   # a pole at +100
    with pytest.raises(DivergenceError, match="diverged at t = .* block plant/lti"):
        probe_diagram(unstable, 0.0, 0.1, 31.4, settle=50, periods=2)


PLANT_PY = '''
from dataclasses import dataclass

import control

from blocks import Diagram
from systems.params.declare import param
from systems.plants.dynamics import hammerstein, lag, wiener


@dataclass
class LagParams:
    tau: float = param(0.5, unit="s", bounds="> 0", doc="the lag")
    theta_min: float = param(-4.0, doc="the lowest input")
    theta_max: float = param(4.0, doc="the highest input")


def lagged(p):
    """The paper's map behind 1/(tau s + 1); input lambda_cmd, output P."""
    d = Diagram("lagged")
    d.add("plant", hammerstein(lag(p.tau), 0.0, 5.0, 2.0, -0.8, theta_history=-1.0))
    d.expose_input("lambda_cmd", "plant.theta")
    d.expose_output("P", "plant.y")
    return d


def not_a_diagram():
    return 42


def unstable():
    d = Diagram("unstable")
    d.add("plant", hammerstein(control.tf([1.0], [-0.01, 1.0]), 0.0, 5.0, 2.0, -0.8))   # a pole at +100
    d.expose_input("theta", "plant.theta")
    d.expose_output("y", "plant.y")
    return d
'''


@pytest.fixture
def plant_file(tmp_path):
    f = tmp_path / "lag_plant.py"
    f.write_text(PLANT_PY)
    return f


def test_ptes_probe_on_a_py_plant_prints_the_gains_and_writes_json(plant_file, tmp_path, capsys):
    out = tmp_path / "probe.json"
    argv = ["probe", "--plant", f"{plant_file}:lagged", "--params", f"{plant_file}:LagParams", "--set", "tau=0.25",
            "--input", "lambda_cmd", "--output", "P", "--theta0", "-1", "--a", "0.1", "--omega", "31.4", "--out", str(out)]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    data = json.loads(out.read_text())
    G1 = 1 / (1j * 31.4 * 0.25 + 1)
    assert data["G1_gain"] == pytest.approx(abs(G1), rel=1e-6) and data["G1_phase"] == pytest.approx(cmath.phase(G1), abs=1e-6)
    assert data["hessian"] == pytest.approx(H_STAR, rel=1e-6)
    assert f"--set G1_gain={data['G1_gain']!r} --set G1_phase={data['G1_phase']!r}" in text
    assert cli.main(argv[:-2] + ["--json"]) == 0
    assert json.loads(capsys.readouterr().out)["G2_gain"] == data["G2_gain"]


@pytest.mark.parametrize("args, code, text", [
    (["--plant", "{f}:nope"], 2, "lag_plant.py has no 'nope'"),
    (["--plant", "{d}/missing.py:f"], 2, "no such file"),
    (["--plant", "{f}:not_a_diagram"], 2, "not a blocks.Diagram"),
    (["--plant", "{f}:lagged", "--params", "{f}:LagParams", "--input", "lambda", "--output", "P"], 2,
     "no input 'lambda' (did you mean 'lambda_cmd'?)"),
    (["--plant", "{f}:lagged", "--params", "{f}:LagParams", "--input", "lambda_cmd", "--output", "p"], 2,
     "no output 'p' (did you mean 'P'?)"),
    (["--plant", "{f}:lagged", "--params", "{f}:LagParams", "--set", "tua=0.3", "--input", "lambda_cmd",
      "--output", "P"], 2, "unknown parameter 'tua' of LagParams (did you mean 'tau'?)"),
    (["--plant", "{f}:lagged", "--params", "{f}:LagParams", "--input", "lambda_cmd", "--output", "P",
      "--theta0", "3.9"], 2, "lambda_cmd max = 4.0"),
    (["--plant", "{f}:unstable", "--settle", "50"], 3, "diverged at t ="),
])
def test_ptes_probe_bad_inputs(plant_file, tmp_path, capsys, args, code, text):
    out = tmp_path / "out" / "probe.json"
    out.parent.mkdir()
    argv = ["probe"] + [a.format(f=plant_file, d=tmp_path) for a in args]
    for opt, value in (("--theta0", "-1"), ("--a", "0.1"), ("--omega", "31.4")):
        if opt not in argv:
            argv += [opt, value]
    assert cli.main(argv + ["--out", str(out)]) == code
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err
    assert list(out.parent.iterdir()) == []
