"""The bad-input catalogue: what a user plausibly gets wrong, through every layer.

One parametrised test; each case is tried, where the layer has the notion,
  * through the Python API: a ValueError whose message names the parameter;
  * through ``ptes`` (in-process ``ptes.cli.main``, plus a few real processes in
    ``test_cli_process``): a non-zero exit, the message names the parameter, no traceback;
  * through the FMU (fmpy, raw fmi2 calls): a failing status, a logged message naming
    the parameter, and the instance can still be freed.
Known deviations of other layers are listed per case (``known``) and turn the case
into an xfail naming the deviation, so that a fix shows up (the case then passes).

FMI statuses: pythonfmu 0.7.0 maps any Python exception to fmi2Fatal and has no way
for a Python callback to return fmi2Error; so an invalid parameter found at
fmi2ExitInitializationMode gives fmi2Fatal (FMI 2.0 would prefer fmi2Error), and a
rejected doStep gives fmi2Discard. Both are accepted below; ``STATUS_SEEN`` records
what each case got (printed with -s).
"""
from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pytest

from blocks import Constant, Diagram, Simulator, TransportDelay
from blocks.engine.input_history import InputHistory
from ptes import cli
from systems.studies import scenarios
from systems.algorithms.khv_scalar import khv_controller
from systems.params.scalar import IntegratorDemo, ScalarExp, ScalarKHV
from systems.params.multivar import MultivarKHV
from systems.params.loops import MultivarKHVLoop, ScalarKHVLoop

WORKER = Path(__file__).with_name("fmi_worker.py")

NAN, INF = float("nan"), float("inf")
STATUS_SEEN: dict = {}


@dataclass
class Case:
    id: str
    names: tuple                       # every word must appear in each layer's message
    api: Callable | None = None        # raises ValueError
    cli: list | None = None            # argv of `ptes` (without --quiet)
    fmu: tuple | None = None           # (kind, model, details...) see _fmu_spec
    master: dict | None = None         # a failing call of fmu_build.host.master (fmi_worker.master)
    known: dict = field(default_factory=dict)   # layer -> deviation text (xfail when seen)


# --- helpers for the API column ----------------------------------------------------------
_CTRL = {}


def _controller():
    """A compiled scalar controller simulator (one per session)."""
    if "sim" not in _CTRL:
        _CTRL["sim"] = Simulator(khv_controller(ScalarKHV()), 1e-4)
    sim = _CTRL["sim"]
    sim.reset()
    return sim


def _advance_bad_input(value, steps=0):
    sim = _controller()
    t = 0.0
    for _ in range(steps):
        sim.advance(t, 1e-3, {"y": 1.0})
        t += 1e-3
    sim.advance(t, 1e-3, {"y": value})


def _advance_bad_step(t_offset=0.0, h=1e-3):
    sim = _controller()
    sim.advance(0.0, 1e-3, {"y": 1.0})
    sim.advance(1e-3 + t_offset, h)


def _short_delay():
    d = Diagram("short")
    d.add("c", Constant(1.0))
    d.add("delay", TransportDelay(5e-5))
    d.connect("c.y", "delay.u")
    d.expose_output("y", "delay.y")
    Simulator(d, 1e-4)


def _unknown_signal():
    _controller().signal("Gamma_filter.nope")


def _sim(dt):
    Simulator(khv_controller(ScalarKHV()), dt)


S = ["simulate", "scalar", "--t-end", "0.01"]
M = ["simulate", "multivar", "--t-end", "0.01"]
C, P, C2, P2 = "PTESController", "DelayedQuadraticMap", "PTESController_n2", "DelayedQuadraticMap_n2"
CO = ["cosim", "--controller", "{C}", "--plant", "{P}", "--t-end", "0.01"]

CASES = [
    Case("T_star_below_bound", ("T_star",), lambda: ScalarKHV(T_star=20.0),
         S + ["--set", "T_star=20"], ("param", C, {"T_star": 20.0})),
    Case("T_star_not_finite", ("T_star",), lambda: ScalarKHV(T_star=NAN),
         S + ["--set", "T_star=nan"], ("param", C, {"T_star": NAN})),
    Case("D_negative", ("D",), lambda: ScalarKHV(D=-1.0),
         S + ["--set", "D=-1"], ("param", C, {"D": -1.0})),
    Case("plant_D_negative", ("D",), lambda: ScalarExp(D=-1.0),
         ["simulate", "scalar-exp", "--t-end", "0.01", "--set", "D=-1"], ("param", P, {"D": -1.0})),
    Case("a_zero", ("a",), lambda: ScalarKHV(a=0.0), S + ["--set", "a=0"], ("param", C, {"a": 0.0})),
    Case("a_negative", ("a",), lambda: ScalarKHV(a=-0.5), S + ["--set", "a=-0.5"],
         ("param", C, {"a": -0.5})),
    Case("a_absurdly_large", ("a",), lambda: ScalarKHV(a=1e6), S + ["--set", "a=1e6"],
         ("param", C, {"a": 1e6})),
    Case("a_channel_not_positive", ("a",), lambda: MultivarKHV(a=(0.5, -0.1)),
         M + ["--set", "a=0.5,-0.1"], ("param", C2, {"a[2]": -0.1})),
    Case("omega_too_low_for_time_scales", ("omega", "time-scale"), lambda: ScalarKHV(omega=10.0),
         S + ["--set", "omega=10"], ("param", C, {"omega": 10.0})),
    Case("omega_zero", ("omega",), lambda: ScalarKHV(omega=0.0), S + ["--set", "omega=0"],
         ("param", C, {"omega": 0.0})),
    Case("dt_nan", ("dt",), lambda: _sim(NAN), S + ["--dt", "nan"], ("param", C, {"dt": NAN})),
    Case("dt_inf", ("dt",), lambda: ScalarKHV().check_dt(INF), S + ["--dt", "inf"],
         ("param", C, {"dt": INF})),
    Case("dt_zero", ("dt",), lambda: _sim(0.0), S + ["--dt", "0"], ("param", C, {"dt": 0.0})),
    Case("dt_negative", ("dt",), lambda: _sim(-1e-4), S + ["--dt=-1e-4"], ("param", C, {"dt": -1e-4})),
    Case("dt_negative_as_separate_word", ("dt = -0.0001",), None, S + ["--dt", "-1e-4"]),
    Case("out_folder_missing", ("--out", "does not exist"), None,
         S + ["--out", "/nonexistent-ptes-folder/run.csv"]),
    Case("plot_folder_missing", ("--plot", "does not exist"), None,
         S + ["--plot", "/nonexistent-ptes-folder/run.png"]),
    Case("dt_coarser_than_dither", ("dt", "dither"), lambda: ScalarKHV().check_dt(1e-3),
         S + ["--dt", "1e-3"], ("param", C, {"dt": 1e-3})),
    Case("delay_shorter_than_dt", ("dt", "delay"), _short_delay,
         ["simulate", "integrator", "--t-end", "0.01", "--set", "T=5e-5"],
         ("param", P, {"D": 5e-5})),
    Case("zeta0_off_circle", ("zeta0",), lambda: ScalarKHV(zeta0=(0.5, 0.5)),
         S + ["--set", "zeta0=0.5,0.5"], ("param", C, {"zeta0_1": 0.5, "zeta0_2": 0.5})),
    Case("xi0_off_circle", ("xi0",), lambda: ScalarKHV(xi0=(1.0, 1.0)),
         S + ["--set", "xi0=1,1"], ("param", C, {"xi0_1": 1.0})),
    Case("Gamma0_zero", ("Gamma0",), lambda: ScalarKHV(Gamma0=0.0), S + ["--set", "Gamma0=0"],
         ("param", C, {"Gamma0": 0.0})),
    Case("H_hat0_zero", ("H_hat0",), lambda: ScalarKHV(H_hat0=0.0), S + ["--set", "H_hat0=0"]),
    Case("H_hat0_singular_matrix", ("H_hat0", "singular"), lambda: MultivarKHV(H_hat0=[[1, 1], [1, 1]]),
         M + ["--set", "H_hat0=1,1,1,1"]),
    Case("Gamma0_singular_matrix", ("Gamma0", "singular"), lambda: MultivarKHV(Gamma0=[[1, 1], [1, 1]]),
         M + ["--set", "Gamma0=1,1,1,1"],
         ("param", C2, {"Gamma0[1,1]": 1.0, "Gamma0[1,2]": 1.0, "Gamma0[2,1]": 1.0,
                        "Gamma0[2,2]": 1.0})),
    Case("Gamma0_H_hat0_disagree", ("Gamma0", "H_hat0"), lambda: ScalarKHV(Gamma0=-0.9, H_hat0=-2.0),
         S + ["--set", "Gamma0=-0.9", "--set", "H_hat0=-2"]),
    Case("H_star_not_symmetric", ("H_star", "symmetric"),
         lambda: MultivarKHVLoop(H_star=[[-2, -1], [-2, -4]]), M + ["--set", "H_star=-2,-1,-2,-4"],
         ("param", P2, {"H_star[1,2]": -1.0})),
    Case("H_star_zero", ("H_star",), lambda: ScalarKHVLoop(H_star=0.0), S + ["--set", "H_star=0"]),
    Case("vector_wrong_length", ("theta0",), lambda: MultivarKHVLoop(theta0=(1, 2, 3)),
         M + ["--set", "theta0=1,2,3"]),
    Case("vector_for_scalar", ("theta0",), lambda: ScalarKHV(theta0=[1.0, 2.0]),
         S + ["--set", "theta0=1,2"]),
    Case("T_not_above_D", ("T", "D"), lambda: ScalarKHV(T=4.0), S + ["--set", "T=4"]),
    Case("baseline_K_not_below_c", ("K", "c"), lambda: ScalarExp(K=0.2),
         ["simulate", "scalar-exp", "--t-end", "0.01", "--set", "K=0.2"]),
    Case("y_nan_at_start", ("input", "y"), lambda: _advance_bad_input(NAN), None, ("input", C, "y", NAN, 0)),
    Case("y_inf_mid_run", ("input", "y"), lambda: _advance_bad_input(INF, steps=20), None,
         ("input", C, "y", INF, 20)),
    Case("plant_theta_nan", ("input", "theta"), None, None, ("input", P, "theta", NAN, 5)),
    Case("communication_step_zero", ("h =",), lambda: _advance_bad_step(h=0.0), None,
         ("step", C, 0.0, 0.0)),
    Case("communication_step_negative", ("h =",), lambda: _advance_bad_step(h=-1e-3), None,
         ("step", C, 0.0, -1e-3)),
    Case("communication_step_infinite", ("h =",), lambda: _advance_bad_step(h=INF), None,
         ("step", C, 0.0, INF)),
    Case("step_not_at_expected_time", ("t =",), lambda: _advance_bad_step(t_offset=0.5), None,
         ("step", C, 0.5, 1e-3)),
    Case("fixed_parameter_after_init", ("T_star",), None, None, ("fixed", C, "T_star", 45.0)),
    Case("unknown_parameter_name", ("nope",), lambda: scenarios.get("scalar").make_params(nope=1),
         S + ["--set", "nope=1"]),
    Case("unknown_signal_name", ("nope",), _unknown_signal),
    Case("unknown_value_reference", ("9999",), None, None, ("vr", C, 9999)),
    Case("unknown_value_reference_minus_one", ("4294967295",), None, None, ("vr", C, 2 ** 32 - 1)),
    Case("wrong_type_value_reference", ("input_mode",), None, None, ("vrtype", C, "input_mode")),
    Case("input_mode_unknown", ("input_mode",), lambda: InputHistory(1, "quintic"), None,
         ("param", C, {}, {"input_mode": "quintic"})),
    Case("master_order_unknown", ("master_order", "seidel"), None, CO + ["--set", "ctrl.master_order=seidel"],
         ("param", C, {}, {"master_order": "seidel"})),
    Case("set_without_equals", ("T_star", "NAME=VALUE"), None, S + ["--set", "T_star"]),
    Case("set_not_a_number", ("T_star", "abc"), None, S + ["--set", "T_star=abc"]),
    Case("set_empty_name", ("NAME=VALUE",), None, S + ["--set", "=5"]),
    Case("set_given_twice", ("a", "twice"), None, S + ["--set", "a=0.5", "--set", "a=0.4"]),
    Case("set_bad_vector_entry", ("theta0",), None, S + ["--set", "theta0=1,x"]),
    Case("t_end_negative", ("t_end",),
         lambda: scenarios.simulate(scenarios.get("scalar"), ScalarKHVLoop(), t_end=-1.0),
         ["simulate", "scalar", "--t-end", "-1"]),
    Case("t_end_nan", ("t_end",), None, ["simulate", "scalar", "--t-end", "nan"]),
    Case("record_every_zero", ("record_every",), lambda: scenarios.decimation(0.0, 1e-4),
         S + ["--record-every", "0"]),
    Case("unknown_scenario", ("nope",), lambda: scenarios.get("nope"), ["simulate", "nope"]),
    Case("unwritable_output", ("/proc/nope",), None, S + ["--out", "/proc/nope/x.csv"]),
    Case("unknown_method", ("method",), lambda: Simulator(khv_controller(ScalarKHV()), 1e-4,
                                                          method="rk5")),
    Case("integrator_T_not_positive", ("T",), lambda: IntegratorDemo(T=0.0),
         ["simulate", "integrator", "--set", "T=0"]),
    # --- the co-simulation master (fmu_build.host.master) and `ptes cosim` (run as a process) -------
    Case("cosim_step_zero", ("step",), cli=CO + ["--step", "0"],
         master={"kind": "run", "t_end": 1.0, "step": 0.0}),
    Case("cosim_step_negative", ("step",), cli=CO + ["--step=-1e-3"],
         master={"kind": "run", "t_end": 1.0, "step": -1e-3}),
    Case("cosim_t_end_before_start", ("t_end",), cli=CO[:-2] + ["--t-end=-1"],
         master={"kind": "run", "t_end": -1.0, "step": 1e-3}),
    Case("cosim_record_every_zero", ("record",), cli=CO + ["--record-every", "0"]),
    Case("cosim_unknown_parameter", ("nope",), cli=CO + ["--set", "ctrl.nope=1"],
         master={"kind": "run", "t_end": 0.01, "step": 1e-3, "parameters": {"ctrl.nope": 1.0}}),
    Case("cosim_invalid_parameter", ("T_star",), cli=CO + ["--set", "ctrl.T_star=1"],
         master={"kind": "run", "t_end": 0.01, "step": 1e-3, "parameters": {"ctrl.T_star": 1.0}}),
    Case("cosim_invalid_string_parameter", ("input_mode",), cli=CO + ["--set", "ctrl.input_mode=quintic"]),
    Case("cosim_unknown_step_order", ("order", "seidel"), cli=CO + ["--step-order", "seidel"],
         master={"kind": "run", "t_end": 0.01, "step": 1e-3, "order": "seidel"}),
    Case("cosim_set_without_instance", ("INSTANCE.NAME=VALUE",), cli=CO + ["--set", "T_star=1"]),
    Case("cosim_set_without_value", ("INSTANCE.NAME=VALUE",), cli=CO + ["--set", "ctrl.T_star"]),
    Case("cosim_missing_plant", ("--plant",), cli=["cosim", "--controller", "{C}", "--t-end", "0.01"]),
    Case("cosim_fmu_file_missing", ("/nonexistent/x.fmu",),
         cli=["cosim", "--controller", "/nonexistent/x.fmu", "--plant", "{P}", "--t-end", "0.01"]),
    Case("ssp_names_missing_fmu", ("DelayedQuadraticMap.fmu",),
         cli=["cosim", "--ssp", "{MISSING_SSP}", "--t-end", "0.01"],
         master={"kind": "ssp_missing_fmu", "drop": "DelayedQuadraticMap"}),
    Case("ssp_file_missing", ("nope.ssp",), cli=["cosim", "--ssp", "{TMP}/nope.ssp", "--t-end", "0.01"],
         master={"kind": "ssp_missing_file"}),
]


def test_catalogue_size():
    assert len(CASES) >= 25
    layers = sum((c.api is not None) + (c.cli is not None) + (c.fmu is not None)
                 + (c.master is not None) for c in CASES)
    assert layers >= 80


# --- the layers ------------------------------------------------------------------------------
def _check_api(case):
    with pytest.raises(ValueError) as err:
        case.api()
    msg = str(err.value)
    for n in case.names:
        assert n in msg, f"API message {msg!r} does not name {n!r}"


def _check_cosim_cli(case, fmus, env, tmp) -> list:
    """`ptes cosim` loads FMUs, so it runs as a real process (an fmi2Fatal must not hit pytest)."""
    from fmu_build.host.ssp import write_ssp
    from fmu_build.host.wiring import loop_connections
    import zipfile

    missing = tmp / "missing.ssp"
    if "{MISSING_SSP}" in case.cli:
        full = write_ssp(tmp / "full.ssp", {"ctrl": fmus[C][0], "plant": fmus[P][0]}, loop_connections(fmus[C][0]))
        with zipfile.ZipFile(full) as z, zipfile.ZipFile(missing, "w") as out:
            for n in z.namelist():
                if "DelayedQuadraticMap" not in n:
                    out.writestr(n, z.read(n))
    sub = {"{C}": fmus[C][0], "{P}": fmus[P][0], "{MISSING_SSP}": str(missing)}
    argv = [sub.get(a, a).replace("{TMP}", str(tmp)) for a in case.cli]
    proc = subprocess.run([sys.executable, "-m", "ptes"] + argv + ["--quiet"],
                          capture_output=True, text=True, env=env, timeout=180)
    text = proc.stderr + proc.stdout
    problems = []
    if proc.returncode != 2:
        problems.append(f"ptes {' '.join(case.cli)} exited {proc.returncode}, not 2")
    if "Traceback" in text:
        problems.append(f"traceback: {text[-400:]}")
    problems += [f"message {text[-300:]!r} does not name {n!r}" for n in case.names
                 if n not in text and not problems]
    if problems:
        assert case.known.get("cli"), "; ".join(problems)
        return [case.known["cli"]]
    return []


def _check_cli(case, capsys):
    try:
        rc = cli.main(case.cli + ["--quiet"])
    except SystemExit as e:                 # argparse usage errors
        rc = e.code
    out = capsys.readouterr()
    text = out.err + out.out
    assert rc not in (0, None), f"ptes {' '.join(case.cli)} exited 0"
    assert "Traceback" not in text
    for n in case.names:
        assert n in text, f"ptes message {text!r} does not name {n!r}"


def _fmu_spec(case, fmus):
    kind, model = case.fmu[0], case.fmu[1]
    path, unzip = fmus[model]
    spec = {"fmu": str(path), "unzip": unzip, "kind": kind, "name": case.id,
            "input": "y" if model.startswith("PTES") else "theta"}
    if kind == "param":
        spec["reals"] = case.fmu[2]
        spec["strings"] = case.fmu[3] if len(case.fmu) > 3 else None
    elif kind == "input":
        spec.update(name_in=case.fmu[2], value=case.fmu[3], steps=case.fmu[4])
    elif kind == "step":
        spec.update(t_offset=case.fmu[2], h=case.fmu[3])
    elif kind == "fixed":
        spec.update(param=case.fmu[2], value=case.fmu[3])
    elif kind == "vr":
        spec["vr"] = case.fmu[2]
    elif kind == "vrtype":
        spec["var"] = case.fmu[2]
    return spec


def _run_worker(spec, env):
    proc = subprocess.run([sys.executable, str(WORKER), "catalogue", json.dumps(spec)],
                          capture_output=True, text=True, env=env, timeout=180)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert lines, f"the FMU worker died before reporting (rc {proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads(lines[-1][7:]), proc.returncode


def _check_fmu(case, fmus, env) -> list:
    """Run the case in a child process; return the deviations seen (known ones only)."""
    res, rc = _run_worker(_fmu_spec(case, fmus), env)
    STATUS_SEEN[case.id] = res["statuses"]
    kind, dev = case.fmu[0], []
    st = res["statuses"]
    if kind == "param":
        assert st["fmi2SetupExperiment"] == st["fmi2EnterInitializationMode"] == "OK"
        assert all(st.get(k, "OK") == "OK" for k in ("fmi2SetReal", "fmi2SetString"))
        assert st["fmi2ExitInitializationMode"] in ("Error", "Fatal")
    elif kind in ("input", "step"):
        assert st["fmi2DoStep"] in ("Discard", "Error")
        assert res["outputs_unchanged"], "a rejected doStep changed the outputs"
        assert res["retry"] == "OK", "the master could not go on after fixing the input/step"
    elif kind == "fixed":
        assert res["value_unchanged"], "a fixed parameter changed after initialisation"
        if st["fmi2SetReal"] == "OK":
            assert case.known.get("fmu-status"), "fmi2SetReal of a fixed parameter returned OK"
            dev.append(case.known["fmu-status"])
        else:
            assert st["fmi2SetReal"] in ("Error", "Fatal")
    else:
        assert st["fmi2GetReal"] in ("Error", "Fatal")
    assert res["errors"], "the FMU logged no error"
    text = "\n".join(res["errors"])
    for n in case.names:
        if n not in text:
            assert case.known.get("fmu-message"), f"FMU log {text!r} does not name {n!r}"
            dev.append(case.known["fmu-message"])
            break
    assert rc == 0, f"the FMU worker crashed (rc {rc}); fmi2FreeInstance after a refusal must be clean"
    return dev


def _check_master(case, fmus, env, tmp) -> list:
    spec = dict(case.master, controller=fmus["PTESController"][0], plant=fmus["DelayedQuadraticMap"][0],
                tmp=str(tmp))
    proc = subprocess.run([sys.executable, str(WORKER), "master", json.dumps(spec)],
                          capture_output=True, text=True, env=env, timeout=180)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert lines, f"the master worker died (rc {proc.returncode}):\n{proc.stderr[-3000:]}"
    res = json.loads(lines[-1][7:])
    assert res["raised"], "the master accepted the bad input"
    assert res["is_value_or_runtime"], f"the master raised {res['raised']}"
    for n in case.names:
        if n not in res["message"]:
            assert case.known.get("master-message"), f"master message {res['message']!r} lacks {n!r}"
            return [case.known["master-message"]]
    return []


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case, capsys, request):
    deviations = []
    if case.api is not None:
        _check_api(case)
    if case.cli is not None and case.cli[0] == "cosim":
        deviations += _check_cosim_cli(case, request.getfixturevalue("fmu_unzipped"),
                                       request.getfixturevalue("worker_env"),
                                       request.getfixturevalue("tmp_path"))
    elif case.cli is not None:
        _check_cli(case, capsys)
    if case.fmu is not None:
        deviations += _check_fmu(case, request.getfixturevalue("fmu_unzipped"),
                                 request.getfixturevalue("worker_env"))
    if case.master is not None:
        deviations += _check_master(case, request.getfixturevalue("fmu_unzipped"),
                                    request.getfixturevalue("worker_env"),
                                    request.getfixturevalue("tmp_path"))
    if deviations:
        pytest.xfail("; ".join(deviations))


@pytest.mark.parametrize("argv, name", [
    (["simulate", "scalar", "--set", "T_star=20"], "T_star"),
    (["simulate", "multivar", "--set", "H_star=-2,-1,-2,-4"], "H_star"),
    (["simulate", "scalar", "--set", "T_star"], "NAME=VALUE"),
    (["simulate", "scalar", "--dt", "1e-3"], "dt"),
], ids=["T_star", "H_star", "malformed_set", "dt"])
def test_cli_process(argv, name, worker_env):
    """The real console entry point: exit status 2, one 'ptes: error:' line, no traceback."""
    proc = subprocess.run([sys.executable, "-m", "ptes"] + argv + ["--quiet"],
                          capture_output=True, text=True, env=worker_env, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.startswith("ptes: error: ")
    assert name in proc.stderr


def test_zz_print_fmi_statuses():
    """Not a check: prints the FMI statuses each FMU case got (run with -s)."""
    for cid, st in STATUS_SEEN.items():
        print(f"{cid:32s} {st}")
