"""An own diagram's file may import modules next to it (both FMU kinds), the --set typos and bad
values of the FMU commands, and the prescribed-time check of ptes cosim for FMI 2.0 and 3.0 alike."""
from __future__ import annotations

import shutil
import textwrap
import zipfile
from pathlib import Path

import pytest

from ptes import cli

HUMP_MAP = Path(__file__).parents[1] / "own_files" / "hump_map.py"    # the module next to the diagram

PLANT = '''
from blocks import Diagram, TransportDelay
import hump_map


def plant():
    d = Diagram("hump")
    d.add("delay", TransportDelay(5.0, history=-5.0))
    d.add("map", hump_map.Hump())
    d.connect("delay.y", "map.theta")
    d.expose_input("theta", "delay.u")
    d.expose_output("y", "map.y")
    return d
'''


@pytest.fixture
def own(tmp_path):
    shutil.copy(HUMP_MAP, tmp_path / "hump_map.py")
    (tmp_path / "myplant.py").write_text(textwrap.dedent(PLANT))
    return tmp_path


def _ptes(capsys, *argv):
    rc = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.mark.parametrize("target", ["c", "python"])
def test_a_diagram_file_imports_the_module_next_to_it(own, capsys, target, c_fmu_dir):
    out = own / target
    rc, _, err = _ptes(capsys, "fmu", "build", "--diagram", f"{own}/myplant.py:plant", "--name", "HumpPlant",
                       "--target", target, "--out", out, "--quiet")
    assert rc == 0, err
    fmu = out / "HumpPlant.fmu"
    if target == "python":                   # bundled under own/, its import pointed there
        names = zipfile.ZipFile(fmu).namelist()
        helper = [n for n in names if n.endswith("/own/hump_map.py")]
        assert helper
        main = zipfile.ZipFile(fmu).read(helper[0].replace("hump_map.py", "myplant.py")).decode()
        assert ".own import hump_map" in main
    rc, out_text, err = _ptes(capsys, "cosim", "--controller", c_fmu_dir / "PTESController.fmu", "--plant", fmu,
                              "--t-end", "0.2", "--out", own / f"{target}.csv", "--quiet")
    assert rc == 0, err
    last = (own / f"{target}.csv").read_text().splitlines()[-1].split(",")
    assert abs(float(last[5]) - (5.0 - 0.4 * 49.0)) < 1e-9       # y = Q(theta0 = -5) in the first D


def test_set_typos_get_a_suggestion_and_bad_values_name_the_option(own, capsys, c_fmu_dir, tmp_path):
    rc, _, err = _ptes(capsys, "fmu", "build", "--model", "DelayedQuadraticMap", "--set", "thetastar=1",
                       "--out", tmp_path / "x", "--quiet")
    assert rc == 2 and "did you mean 'theta_star'?" in err and not (tmp_path / "x").exists()
    rc, _, err = _ptes(capsys, "cosim", "--controller", c_fmu_dir / "PTESController.fmu",
                       "--plant", c_fmu_dir / "DelayedQuadraticMap.fmu", "--set", "plant.theta_star=abc",
                       "--t-end", "0.1", "--out", tmp_path / "c.csv")
    assert rc == 2 and "--set plant.theta_star=abc: 'abc' is not a number" in err
    assert not (tmp_path / "c.csv").exists()


@pytest.mark.parametrize("which", ["c_fmu_dir", "c_fmu3_dir"])
def test_cosim_checks_the_prescribed_times_for_fmi2_and_fmi3(capsys, request, which):
    d = request.getfixturevalue(which)
    rc, out, err = _ptes(capsys, "cosim", "--controller", d / "PTESController.fmu",
                         "--plant", d / "DelayedQuadraticMap.fmu", "--set", "ctrl.D=1", "--set", "ctrl.T_star=10",
                         "--set", "plant.D=1", "--t-end", "13")
    assert rc == 0, err
    assert "prescribed times met (within 0.01 of theta* = 2 and 1/H*" in out
    assert "design: Gamma, H_hat from 6 s; theta_hat from 12 s" in out


RECIPROCAL = '''
from dataclasses import dataclass

from blocks import Diagram
from blocks.base import Block
from systems.params.declare import param


def inverse_output(t, x, p, theta, y):
    y[0] = 1.0 / theta[0]


class Inverse(Block):
    output_fn = staticmethod(inverse_output)

    def __init__(self):
        super().__init__()
        self.add_input("theta", ())
        self.add_output("y", ())
        self.direct("theta", "y")


def lag_output(t, x, p, u, y):
    y[0] = x[0]


def lag_derivative(t, x, p, u, dx):
    dx[0] = (u[0] - x[0]) / 0.1


class Lag(Block):
    output_fn = staticmethod(lag_output)
    derivative_fn = staticmethod(lag_derivative)

    def __init__(self):
        super().__init__()
        self.add_state("x", 0.5)
        self.add_input("u", ())
        self.add_output("y", ())


@dataclass
class InverseParams:
    theta_history: float = param(2.0, doc="the operating point")


def inverse(p):
    d = Diagram("inverse")
    d.add("map", Inverse())
    d.add("lag", Lag())
    d.connect("map.y", "lag.u")
    d.expose_input("theta", "map.theta")
    d.expose_output("y", "lag.y")
    return d
'''


def test_with_ref_drives_the_plant_around_its_operating_point_and_a_failed_one_writes_nothing(tmp_path, capsys):
    (tmp_path / "inverse.py").write_text(textwrap.dedent(RECIPROCAL))
    args = ["fmu", "build", "--diagram", f"{tmp_path}/inverse.py:inverse", "--params",
            f"{tmp_path}/inverse.py:InverseParams", "--name", "Inverse", "--target", "c", "--with-ref", "--quiet"]
    rc, _, err = _ptes(capsys, *args, "--out", tmp_path / "ok")       # theta = 2 +- 0.5: y finite
    assert rc == 0, err
    from fmpy.util import read_csv
    theta = read_csv(str(tmp_path / "ok" / "Inverse_in.csv"))["theta"]
    assert abs(theta.min() - 1.5) < 1e-3 and abs(theta.max() - 2.5) < 1e-3
    rc, _, err = _ptes(capsys, "fmu", "verify", tmp_path / "ok" / "Inverse.fmu", "--rtol", "1e-12")
    assert rc == 0, err
    rc, _, err = _ptes(capsys, *args, "--set", "theta_history=0", "--out", tmp_path / "bad")   # 1/0
    assert rc == 3 and "--with-ref: the reference run of Inverse" in err and "nothing written" in err
    assert not list((tmp_path / "bad").glob("*"))
    (tmp_path / "in.csv").write_text("time,theta\n0,1\n5,3\n")
    rc, _, err = _ptes(capsys, *args, "--ref-input", tmp_path / "in.csv", "--out", tmp_path / "csv")
    assert rc == 0, err
    assert read_csv(str(tmp_path / "csv" / "Inverse_in.csv"))["theta"].tolist() == [1.0, 3.0]
    (tmp_path / "in2.csv").write_text("time,u\n0,1\n5,3\n")
    rc, _, err = _ptes(capsys, *args, "--ref-input", tmp_path / "in2.csv", "--out", tmp_path / "csv2")
    assert rc == 2 and "no column 'theta'" in err and not list((tmp_path / "csv2").glob("*"))
