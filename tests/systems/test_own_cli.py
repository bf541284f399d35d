"""Your own plant and diagram on the command line (ptes simulate/sweep --plant, --diagram), and the
settle check behind "prescribed times met / missed" (systems.studies.settling)."""
from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from blocks import Result
from ptes import cli
from systems.params.design import SettleTimes
from systems.studies.settling import MISSED_EXIT, settle_check

SHORT = ["--set", "D=1", "--set", "T_star=10"]          # theta_hat's prescribed time: 12 s

HUMP_MAP = Path(__file__).parents[1] / "own_files" / "hump_map.py"    # the module next to the diagram

PLANT = '''
from dataclasses import dataclass

from blocks import Diagram, TransportDelay
from hump_map import Hump                      # a module next to this file
from systems.algorithms.khv_scalar import closed_loop
from systems.params.loops import ScalarKHVLoop


def plant():
    d = Diagram("hump")
    d.add("delay", TransportDelay(1.0, history=-5.0))
    d.add("map", Hump())
    d.connect("delay.y", "map.theta")
    d.expose_input("theta", "delay.u")
    d.expose_output("y", "map.y")
    return d


@dataclass
class HumpLoop(ScalarKHVLoop):
    """The paper's controller on the hump: its optimum theta* = 2, H* = -0.8 is the map's."""


def hump_loop(p):
    return closed_loop(p, plant=plant())


NOT_A_DIAGRAM = 3.0


def not_a_diagram():
    return 3.0
'''


@pytest.fixture
def own(tmp_path, monkeypatch):
    shutil.copy(HUMP_MAP, tmp_path / "hump_map.py")
    (tmp_path / "myplant.py").write_text(textwrap.dedent(PLANT))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _ptes(capsys, *argv):
    rc = cli.main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_plant_runs_the_scenarios_controller_checked_only_with_a_declared_optimum(own, capsys):
    rc, out, _ = _ptes(capsys, "simulate", "scalar", "--plant", "myplant.py:plant", *SHORT, "--t-end", "14",
                       "--out", "p.csv")
    assert rc == 0 and "not checked: the plant's optimum" in out and "prescribed times met" not in out
    res = Result.from_csv(own / "p.csv")
    assert abs(res["theta_hat"][-1] - 2.0) < 1e-2                 # the hump's optimum
    rc, out, _ = _ptes(capsys, "simulate", "scalar", "--plant", "myplant.py:plant", *SHORT, "--t-end", "14",
                       "--set", "theta_star=2", "--set", "H_star=-0.8")
    assert rc == 0 and "prescribed times met (within 0.01 of theta* = 2" in out


def test_a_run_that_ends_outside_the_band_says_how_far_and_exits_4(own, capsys):
    rc, out, err = _ptes(capsys, "simulate", "scalar", "--plant", "myplant.py:plant", *SHORT, "--t-end", "14",
                         "--set", "theta_star=3", "--set", "H_star=-0.8", "--quiet")
    assert rc == MISSED_EXIT == 4
    assert "prescribed times missed: theta_hat(end) = 2" in err and "from theta* = 3 (band 0.01)" in err
    assert out == ""


def test_own_diagram_records_its_outputs_and_its_prescribed_times(own, capsys):
    rc, out, _ = _ptes(capsys, "simulate", "--diagram", "myplant.py:hump_loop", "--params", "myplant.py:HumpLoop",
                       *SHORT, "--t-end", "14", "--record-every", "0.1", "--out", "d.csv")
    assert rc == 0 and "prescribed times met" in out
    res = Result.from_csv(own / "d.csv")
    assert list(res.columns) == ["theta_hat", "z", "Gamma", "H_hat", "theta", "y"]
    rc, out, _ = _ptes(capsys, "simulate", "--diagram", "myplant.py:plant", "--t-end", "0.5", "--out", "o.csv")
    assert rc == 0 and "prescribed times" not in out
    assert list(Result.from_csv(own / "o.csv").columns) == ["y"]


@pytest.mark.parametrize("argv, words", [
    (["--diagram", "nope.py:f", "--t-end", "1"], "--diagram 'nope.py:f': no such file nope.py"),
    (["--diagram", "myplant.py:hump_lop", "--t-end", "1"], "has no 'hump_lop' (did you mean 'hump_loop'?)"),
    (["--diagram", "myplant.py:not_a_diagram", "--t-end", "1"], "returned float, not a blocks.Diagram"),
    (["--diagram", "myplant.py:NOT_A_DIAGRAM", "--t-end", "1"], "3.0 is not a function"),
    (["--diagram", "myplant.py:hump_loop", "--t-end", "1"], "takes its parameter set: give its class with --params"),
    (["--diagram", "myplant.py:hump_loop", "--params", "myplant.py:HumpLoop"], "--t-end: the diagram"),
    (["integrator", "--plant", "myplant.py:plant"], "scenario 'integrator' has no plant port"),
    (["scalar", "--plant", "myplant.py:HumpLoop"], "the class HumpLoop is not a function"),
    (["--plant", "myplant.py:plant"], "--plant FILE.py:FUNC needs a SCENARIO"),
    (["scalar", "--diagram", "myplant.py:plant"], "give either SCENARIO (scalar) or --diagram"),
])
def test_bad_own_inputs_exit_2_naming_them_and_write_nothing(own, capsys, argv, words):
    rc, _, err = _ptes(capsys, "simulate", *argv, "--out", "bad.csv")
    assert rc == 2 and words in err, err
    assert not (own / "bad.csv").exists()


def test_sweep_takes_plant_and_diagram(own, capsys):
    rc, _, err = _ptes(capsys, "sweep", "scalar", "--plant", "myplant.py:plant", "--vary", "a=0.4;0.5", *SHORT,
                       "--t-end", "14", "--workers", "1", "--out", "s.csv")
    assert rc == 2 and "give your plant's optimum" in err and not (own / "s.csv").exists()
    rc, out, _ = _ptes(capsys, "sweep", "scalar", "--plant", "myplant.py:plant", "--vary", "a=0.4;0.5", *SHORT,
                       "--set", "theta_star=3", "--set", "H_star=-0.8", "--t-end", "14", "--workers", "1",
                       "--out", "s.csv")
    assert rc == 0 and "prescribed times missed: 2 runs end outside the band 0.01" in out
    rc, out, _ = _ptes(capsys, "sweep", "--diagram", "myplant.py:hump_loop", "--params", "myplant.py:HumpLoop",
                       "--vary", "a=0.5;0.6", *SHORT, "--t-end", "14", "--workers", "1", "--out", "s2.csv")
    assert rc == 0 and "2 runs: 2 ok" in out and "prescribed times missed" not in out
    err = np.loadtxt(own / "s2.csv", delimiter=",", skiprows=1, usecols=2)
    assert np.all(err < 1e-2)


def _run(theta_hat, gamma, t_end=20.0):
    t = np.linspace(0.0, t_end, 201)
    return Result(t, {"theta_hat": theta_hat(t), "Gamma": gamma(t)})


SETTLE = SettleTimes(hessian=5.0, theta=10.0, output=11.0)


def test_settle_check_statuses():
    on = lambda t: 2.0 + 0 * t
    g = lambda t: -1.25 + 0 * t
    assert settle_check(_run(on, g), SETTLE, 2.0, -0.8)["status"] == "met"
    late = settle_check(_run(lambda t: np.where(t < 15, 0.0, 2.0), g), SETTLE, 2.0, -0.8)
    assert late["status"] == "late" and "only from 15 s" in late["text"]
    missed = settle_check(_run(lambda t: 1.5 + 0 * t, g), SETTLE, 2.0, -0.8)
    assert missed["status"] == "missed" and "is 0.5 from theta* = 2" in missed["text"]
    assert settle_check(_run(on, g, t_end=9.0), SETTLE, 2.0, -0.8)["status"] == "unchecked"
    assert settle_check(_run(on, g), SETTLE)["status"] == "unchecked"
    bad_gamma = settle_check(_run(on, lambda t: -1.0 + 0 * t), SETTLE, 2.0, -0.8)
    assert bad_gamma["status"] == "late" and "max |Gamma - 1/H*| = 0.25" in bad_gamma["text"]
