"""The dither probe through plant FMUs (fmu_build.host.probe_fmu, `ptes probe --plant F.fmu`):
C FMUs (FMI 2.0 and 3.0) of the paper's map behind G = 1/(0.5 s + 1) with the variables
lambda_cmd and P, against the analytic gains and the native probe; a third-party-like FMU
whose input declares min and max; the bad inputs (exit 2 naming them, exit 3 for a diverging
plant, nothing written)."""
from __future__ import annotations

import cmath
import json
import shutil
import zipfile

import pytest

from blocks.engine.divergence import DivergenceError
from fmu_build.building import build, own_spec
from fmu_build.host.probe_fmu import probe_fmu
from ptes import cli

TAU = 0.5
PLANTS_PY = '''
import control

from blocks import Diagram
from systems.plants.dynamics import hammerstein


def lagged_power():
    """The paper's map behind 1/(0.5 s + 1): input lambda_cmd, output P."""
    d = Diagram("lagged_power")
    d.add("plant", hammerstein(control.tf([1.0], [0.5, 1.0]), 0.0, 5.0, 2.0, -0.8, theta_history=-1.0))
    d.expose_input("lambda_cmd", "plant.theta")
    d.expose_output("P", "plant.y")
    return d


def unstable():
    """The paper's map behind 1/(1 - 0.01 s): a pole at +100."""
    d = Diagram("unstable")
    d.add("plant", hammerstein(control.tf([1.0], [-0.01, 1.0]), 0.0, 5.0, 2.0, -0.8))
    d.expose_input("theta", "plant.theta")
    d.expose_output("y", "plant.y")
    return d
'''


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("probe_fmu")
    src = d / "probe_plants.py"
    src.write_text(PLANTS_PY)
    quiet = dict(log=lambda m: None)
    build([own_spec(f"{src}:lagged_power", "LaggedPower"), own_spec(f"{src}:unstable", "Unstable")], "c",
          d / "fmi2", ssp=False, **quiet)
    build([own_spec(f"{src}:lagged_power", "LaggedPower")], "c", d / "fmi3", ssp=False, fmi=3, **quiet)
    bounded = d / "Bounded.fmu"                 # the same FMU, its input declaring min and max
    with zipfile.ZipFile(d / "fmi2" / "LaggedPower.fmu") as zin, zipfile.ZipFile(bounded, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                i = text.index('name="lambda_cmd"')
                j = text.index("<Real start", i)
                data = (text[:j] + '<Real min="-4" max="4" start' + text[j + len("<Real start"):]).encode()
            zout.writestr(item, data)
    return {"fmi2": d / "fmi2" / "LaggedPower.fmu", "fmi3": d / "fmi3" / "LaggedPower.fmu",
            "unstable": d / "fmi2" / "Unstable.fmu", "bounded": bounded}


@pytest.mark.parametrize("kind, omega, settle, step", [("fmi2", 31.4, 50, 1e-3), ("fmi2", 100.0, 250, 5e-4),
                                                       ("fmi3", 100.0, 250, 5e-4)])
def test_a_plant_fmu_with_other_names_gives_the_analytic_gains(fmus, kind, omega, settle, step):
    r = probe_fmu(fmus[kind], -1.0, 0.1, omega, input_name="lambda_cmd", output_name="P", settle=settle, step=step)
    G1, G2 = 1 / (1j * omega * TAU + 1), 1 / (2j * omega * TAU + 1)
    assert r.G1_gain == pytest.approx(abs(G1), rel=1e-5) and r.G1_phase == pytest.approx(cmath.phase(G1), abs=1e-5)
    assert r.G2_gain == pytest.approx(abs(G2), rel=1e-5) and r.G2_phase == pytest.approx(cmath.phase(G2), abs=1e-5)
    assert r.gradient == pytest.approx(-0.8 * (-1.0 - 2.0), rel=1e-6) and r.hessian == pytest.approx(-0.8, rel=1e-6)
    assert r.drift < 1e-3


def test_ptes_probe_on_an_fmu_prints_the_set_line(fmus, tmp_path, capsys):
    out = tmp_path / "probe.json"
    argv = ["probe", "--plant", str(fmus["bounded"]), "--input", "lambda_cmd", "--output", "P", "--theta0", "-1",
            "--a", "0.1", "--omega", "31.4", "--step", "1e-3", "--set", "input_mode=cubic", "--out", str(out)]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["G1_gain"] == pytest.approx(abs(1 / (1j * 31.4 * TAU + 1)), rel=1e-5)
    assert (f"--set G1_gain={data['G1_gain']!r} --set G1_phase={data['G1_phase']!r} "
            f"--set G2_gain={data['G2_gain']!r} --set G2_phase={data['G2_phase']!r}") in text


def test_a_diverging_plant_fmu_is_a_divergence(fmus):
    with pytest.raises(DivergenceError, match="output y"):
        probe_fmu(fmus["unstable"], 0.0, 0.1, 31.4, settle=50, step=1e-3)


@pytest.mark.parametrize("args, code, text", [
    (["--plant", "{bounded}", "--input", "lambda", "--output", "P"], 2,
     "has no variable 'lambda' (did you mean 'lambda_cmd'?)"),
    (["--plant", "{bounded}", "--input", "lambda_cmd", "--output", "lambda_cmd"], 2,
     "'lambda_cmd' is an input, not an output"),
    (["--plant", "{bounded}", "--input", "lambda_cmd", "--output", "P", "--theta0", "3.9"], 2,
     "lambda_cmd max = 4.0"),
    (["--plant", "{bounded}", "--input", "lambda_cmd", "--output", "P", "--set", "input_mod=hold"], 2,
     "no variable 'input_mod' (did you mean 'input_mode'?)"),
    (["--plant", "{bounded}", "--input", "lambda_cmd", "--output", "P", "--set", "input_mode=2"], 2,
     "plant.input_mode is a String parameter and takes one word"),
    (["--plant", "{bounded}", "--input", "lambda_cmd", "--output", "P", "--set", "dt=1,2"], 2,
     "plant.dt is a Real parameter and takes one number"),
    (["--plant", "{bounded}", "--input", "lambda_cmd", "--output", "P", "--params", "x.py:C"], 2,
     "--params goes with a .py plant"),
    (["--plant", "{missing}"], 2, "Missing.fmu: no such file"),
    (["--plant", "{unstable}", "--step", "1e-3"], 3, "diverged at t ="),
])
def test_ptes_probe_fmu_bad_inputs(fmus, tmp_path, capsys, args, code, text):
    out = tmp_path / "out" / "probe.json"
    out.parent.mkdir()
    names = dict(fmus, missing=tmp_path / "Missing.fmu")
    argv = ["probe"] + [a.format(**names) for a in args]
    for opt, value in (("--theta0", "-1"), ("--a", "0.1"), ("--omega", "31.4")):
        if opt not in argv:
            argv += [opt, value]
    assert cli.main(argv + ["--out", str(out)]) == code
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err
    assert list(out.parent.iterdir()) == []
    shutil.rmtree(out.parent)
