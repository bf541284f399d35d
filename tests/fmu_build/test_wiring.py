"""Plants with their own variable names (issue 21): `ptes cosim --connect`, `--fmu`, `ptes ssp`,
and the wiring checked before any run.

The plant of docs/examples/power_plant.py is the paper's delayed map behind the input
lambda_cmd and the output P, built as a C FMU with `ptes fmu build --diagram`; wired to the C
PTESController with --connect, or written into an SSP by `ptes ssp`, it must give the very
CSV of the same loop with the project's DelayedQuadraticMap (default names theta and y), in
`ptes cosim`, and the same numbers in fmpy's simulate_ssp and libcosim. Three FMUs: the map split
into two generators P_a = P_b = P/2 (exact halves) and a meter FMU y = P_a + P_b with direct
feedthrough. D = 2 s in both FMUs (set on the command line or stored in the SSP), so the
run differs from the FMUs' default D = 5 s from t = 0 (theta's dither phase).
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ptes.cli import main

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "power_plant.py"
T_END = "6"                                  # s: theta_hat moves from about 2.5 s on with D = 2 s
D2 = ["--set", "ctrl.D=2", "--set", "plant.D=2"]
RENAMED = ["--connect", "ctrl.theta=plant.lambda_cmd", "--connect", "plant.P=ctrl.y"]


@pytest.fixture(scope="module")
def wired(tmp_path_factory, c_fmu_dir) -> Path:
    """C FMUs: PTESController, DelayedQuadraticMap, and PowerPlant, SplitPlant, Meter of the example."""
    d = tmp_path_factory.mktemp("wired")
    for name in ("PTESController", "DelayedQuadraticMap"):
        shutil.copy(c_fmu_dir / f"{name}.fmu", d / f"{name}.fmu")
    for func, name, params in (("power_plant", "PowerPlant", True), ("split_plant", "SplitPlant", True),
                               ("meter", "Meter", False)):
        args = ["fmu", "build", "--diagram", f"{EXAMPLE}:{func}", "--name", name, "--target", "c",
                "--out", str(d), "--quiet"] + (["--params", f"{EXAMPLE}:PowerPlant"] if params else [])
        assert main(args) == 0, name
    return d


@pytest.fixture(scope="module")
def reference(wired) -> Path:
    """The CSV of the loop with the default names (theta, y), D = 2 s."""
    out = wired / "reference.csv"
    assert main(["cosim", "--controller", str(wired / "PTESController.fmu"), "--plant",
                 str(wired / "DelayedQuadraticMap.fmu"), "--t-end", T_END, "--out", str(out), "--quiet"] + D2) == 0
    return out


def _csv(path):
    return np.genfromtxt(path, delimiter=",", names=True)


def test_connect_a_plant_of_other_names_gives_the_same_csv(wired, reference, capsys):
    out = wired / "renamed.csv"
    assert main(["cosim", "--controller", str(wired / "PTESController.fmu"), "--plant",
                 str(wired / "PowerPlant.fmu"), "--t-end", T_END, "--out", str(out), "--quiet"] + RENAMED + D2) == 0
    assert out.read_bytes() == reference.read_bytes()
    assert "warning" not in capsys.readouterr().err            # both D = 2 s: nothing to say
    default = _csv(reference)
    assert np.isfinite(default["y"]).all() and np.ptp(default["theta_hat"]) > 0.1


def test_three_fmus_a_meter_with_feedthrough(wired, reference):
    from fmu_build.host.master import CoSimulation

    fmus = ["--controller", str(wired / "PTESController.fmu"), "--fmu", f"gen={wired / 'SplitPlant.fmu'}",
            "--fmu", f"meter={wired / 'Meter.fmu'}"]
    conns = ["--connect", "ctrl.theta=gen.lambda_cmd", "--connect", "gen.P_a=meter.P_a",
             "--connect", "gen.P_b=meter.P_b", "--connect", "meter.y=ctrl.y"]
    sets = ["--set", "ctrl.D=2", "--set", "gen.D=2"]
    out = wired / "three.csv"
    assert main(["cosim"] + fmus + conns + sets + ["--t-end", T_END, "--out", str(out), "--quiet"]) == 0
    assert out.read_bytes() == reference.read_bytes()          # y = P/2 + P/2 = P, at the same instant
    sim = CoSimulation({"ctrl": wired / "PTESController.fmu", "gen": wired / "SplitPlant.fmu",
                        "meter": wired / "Meter.fmu"},
                       [("ctrl.theta", "gen.lambda_cmd"), ("gen.P_a", "meter.P_a"), ("gen.P_b", "meter.P_b"),
                        ("meter.y", "ctrl.y")])
    assert sim.ft_order == ["meter"] and sim.free_order == ["ctrl", "gen"]
    ssp = wired / "three.ssp"                                   # the same system through ptes ssp
    assert main(["ssp"] + fmus + conns + sets + ["--t-end", T_END, "--out", str(ssp), "--quiet"]) == 0
    out_ssp = wired / "three_ssp.csv"
    assert main(["cosim", "--ssp", str(ssp), "--out", str(out_ssp), "--quiet"]) == 0
    assert out_ssp.read_bytes() == reference.read_bytes()


@pytest.fixture(scope="module")
def renamed_ssp(wired) -> Path:
    path = wired / "PowerLoop.ssp"
    assert main(["ssp", "--controller", str(wired / "PTESController.fmu"), "--plant", str(wired / "PowerPlant.fmu"),
                 "--t-end", T_END, "--name", "PowerLoop", "--out", str(path), "--quiet"] + RENAMED + D2) == 0
    return path


def test_ptes_ssp_writes_a_valid_ssp_with_the_connections_and_values(renamed_ssp, wired, reference):
    from fmpy.ssp.ssd import read_ssd

    from fmu_build.host.ssp import read_ssp

    with zipfile.ZipFile(renamed_ssp) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd", "resources/PTESController.fmu",
                                        "resources/PowerPlant.fmu"]
    ssd = read_ssd(str(renamed_ssp))                            # validates against the SSP 1.0 schemas
    assert ssd.system.name == "PowerLoop"
    bound = {c.name: {p.name: p.value for b in c.parameterBindings for s in b.parameterValues for p in s.parameters}
             for c in ssd.system.elements}
    assert bound == {"ctrl": {"D": "2.0"}, "plant": {"D": "2.0"}}
    system = read_ssp(renamed_ssp)
    assert system["connections"] == [("ctrl.theta", "plant.lambda_cmd"), ("plant.P", "ctrl.y")]
    assert system["parameters"] == {"ctrl.D": 2.0, "plant.D": 2.0}
    assert system["experiment"] == (0.0, 6.0, 1e-4)
    out = wired / "from_ssp.csv"
    assert main(["cosim", "--ssp", str(renamed_ssp), "--out", str(out), "--quiet"]) == 0
    assert out.read_bytes() == reference.read_bytes()


def test_fmpy_simulate_ssp_runs_the_written_ssp(renamed_ssp, reference):
    from fmpy.ssp.simulation import simulate_ssp

    from fmu_build.host.ssp import fmpy_parameter_set, read_ssp
    from fmu_helpers import same_times

    system = read_ssp(renamed_ssp)
    h, stop = 1e-4, 3.0
    res = simulate_ssp(str(renamed_ssp), start_time=0.0, stop_time=stop, step_size=h,
                       parameter_set=fmpy_parameter_set(system["parameters"]))
    rows = np.arange(99, res.size, 100)                        # row k: the outputs at t_k + h
    t = (rows + 1) * h
    ref = _csv(reference)
    idx = same_times(t, ref["time"])
    for fmpy_name, name in (("ctrl.theta_hat", "theta_hat"), ("ctrl.Gamma", "Gamma"), ("ctrl.theta", "theta")):
        assert np.abs(res[fmpy_name][rows] - ref[name][idx]).max() < 1e-9, fmpy_name
    # fmpy's first step gives the plant lambda_cmd = 0 (its connectors start at 0.0); the delay
    # line hands that sample back at t = D = 2 s, so P is compared before
    early = t < 2.0
    assert np.abs(res["plant.P"][rows][early] - ref["y"][idx][early]).max() < 1e-9


def test_libcosim_runs_the_written_ssp_with_its_parameter_values(renamed_ssp, wired, reference):
    pytest.importorskip("libcosimpy")
    out = wired / "libcosim.npz"
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name("libcosim_run.py")), str(renamed_ssp),
                           T_END, str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    run = np.load(out)
    ref = _csv(reference)
    idx = np.searchsorted(ref["time"], run["t"] - 1e-9)
    assert np.abs(run["theta_hat"] - ref["theta_hat"][idx]).max() < 1e-9
    assert np.abs(run["Gamma"] - ref["Gamma"][idx]).max() < 1e-9
    d5 = wired / "d5.csv"                                      # the FMUs' own D = 5 s: other numbers
    assert main(["cosim", "--controller", str(wired / "PTESController.fmu"), "--plant",
                 str(wired / "DelayedQuadraticMap.fmu"), "--t-end", T_END, "--out", str(d5), "--quiet"]) == 0
    assert np.abs(run["theta_hat"] - _csv(d5)["theta_hat"][idx]).max() > 1e-2


def test_disagreeing_D_is_said_before_the_run(wired, capsys):
    for cmd in (["cosim", "--t-end", "0.01", "--quiet"], ["ssp", "--out", str(wired / "disagree.ssp"), "--quiet"]):
        assert main(cmd + ["--controller", str(wired / "PTESController.fmu"), "--plant",
                           str(wired / "PowerPlant.fmu"), "--set", "plant.D=2"] + RENAMED) == 0
        err = capsys.readouterr().err
        assert "warning: ctrl.D = 5.0 s, plant.D = 2.0 s: the FMUs disagree on D" in err, err
        assert err.count("warning") == 1, err                   # a, omega, theta_history agree


def test_an_unconnected_input_given_a_constant_runs(wired, capsys):
    out = wired / "const.csv"
    assert main(["cosim", "--controller", str(wired / "PTESController.fmu"), "--plant", str(wired / "PowerPlant.fmu"),
                 "--connect", "ctrl.theta=plant.lambda_cmd", "--set", "ctrl.y=3.5", "--t-end", "0.5",
                 "--out", str(out), "--quiet"]) == 0
    cols = _csv(out)
    assert "y" not in cols.dtype.names and np.isfinite(cols["theta_hat"]).all()


def _integer_input(src: Path, dst: Path) -> Path:
    """A copy of PowerPlant.fmu whose input lambda_cmd is declared an Integer."""
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for n in z.namelist():
            data = z.read(n)
            if n == "modelDescription.xml":
                text = data.decode()
                i = text.index('name="lambda_cmd"')
                j = text.index("</ScalarVariable>", i)
                part = text[i:j].replace('variability="continuous"', 'variability="discrete"')
                data = (text[:i] + part.replace("<Real ", "<Integer ").replace('start="0.0"', 'start="0"')
                        .replace(' unit="1"', "") + text[j:]).encode()
            out.writestr(n, data)
    return dst


BAD = {          # case: (FMUs, connections and options; what the error says)
    "unknown instance": (["--connect", "ctrl.theta=plnt.lambda_cmd", "--connect", "plant.P=ctrl.y"],
                         "unknown instance 'plnt' in plnt.lambda_cmd (did you mean 'plant'?)"),
    "unknown variable": (["--connect", "ctrl.theta=plant.lamda_cmd", "--connect", "plant.P=ctrl.y"],
                         "has no variable 'lamda_cmd' (did you mean 'lambda_cmd'?)"),
    "output to output": (["--connect", "ctrl.theta=plant.P", "--connect", "plant.P=ctrl.y"],
                         "plant.P is an output, not an input"),
    "input to input": (["--connect", "ctrl.theta=plant.lambda_cmd", "--connect", "ctrl.y=plant.lambda_cmd"],
                       "ctrl.y is an input, not an output"),
    "driven twice": (RENAMED + ["--connect", "ctrl.theta_hat=plant.lambda_cmd"],
                     "input plant.lambda_cmd is connected twice (from ctrl.theta and ctrl.theta_hat)"),
    "unconnected": (["--connect", "ctrl.theta=plant.lambda_cmd"], "unconnected input(s): ctrl.y (start "),
    "no default names": ([], "the default connections need its input theta and output y, but its inputs "
                             "are lambda_cmd and its outputs P"),
    "connect syntax": (["--connect", "ctrl.theta"], "--connect 'ctrl.theta' must read INSTANCE.OUTPUT=INSTANCE.INPUT"),
    "fmu syntax": (["--fmu", "meter.fmu"] + RENAMED, "--fmu 'meter.fmu' must read NAME=FILE.fmu"),
    "fmu named ctrl": (["--fmu", "ctrl={C}"] + RENAMED, "the instance 'ctrl' is already the --controller"),
    "fmu missing": (["--fmu", "meter={D}/Nope.fmu"] + RENAMED, "Nope.fmu"),
    "set unknown instance": (RENAMED + ["--set", "plnt.D=2"], "unknown instance 'plnt' in parameter plnt.D"),
    "input set and connected": (RENAMED + ["--set", "plant.lambda_cmd=1"],
                                "input plant.lambda_cmd is both connected (from ctrl.theta) and given a value"),
    "type mismatch": (["--fmu", "int={INT}", "--connect", "ctrl.theta=int.lambda_cmd", "--connect",
                       "int.P=ctrl.y"], "type mismatch: ctrl.theta is Real but int.lambda_cmd is Integer"),
}


@pytest.mark.parametrize("command", ["cosim", "ssp"])
@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_wiring_is_exit_2_naming_it_and_writes_nothing(case, command, wired, tmp_path, capsys):
    args, needle = BAD[case]
    fill = {"{C}": str(wired / "PTESController.fmu"), "{D}": str(wired),
            "{INT}": str(_integer_input(wired / "PowerPlant.fmu", tmp_path / "IntPlant.fmu"))}
    args = [next((a.replace(k, v) for k, v in fill.items() if k in a), a) for a in args]
    plant = [] if case == "type mismatch" else ["--plant", str(wired / "PowerPlant.fmu")]
    out = tmp_path / ("run.csv" if command == "cosim" else "loop.ssp")
    assert main([command, "--controller", str(wired / "PTESController.fmu")] + plant + args +
                ["--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert needle in err, err
    assert not out.exists()


def test_an_array_size_mismatch_is_named(c_fmu3_dir, tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["cosim", "--controller", str(c_fmu3_dir / "PTESController_n2.fmu"), "--plant",
                 str(c_fmu3_dir / "DelayedQuadraticMap.fmu"), "--connect", "ctrl.theta=plant.theta",
                 "--connect", "plant.y=ctrl.y", "--out", str(out), "--quiet"]) == 2
    assert "ctrl.theta has 2 values but plant.theta has 1" in capsys.readouterr().err
    assert not out.exists()


def test_ptes_ssp_refuses_two_fmus_of_one_file_name(wired, tmp_path, capsys):
    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(wired / "PowerPlant.fmu", other / "PTESController.fmu")      # another file, the same name
    out = tmp_path / "loop.ssp"
    assert main(["ssp", "--controller", str(wired / "PTESController.fmu"), "--plant", str(other / "PTESController.fmu"),
                 "--out", str(out), "--quiet"] + RENAMED) == 2
    assert "have the same file name; an SSP keeps one resources/PTESController.fmu" in capsys.readouterr().err
    assert not out.exists()
