"""What the FMUs answer to calls the FMI 2.0 standard forbids, and that they free cleanly after.

pythonfmu 0.7.0 turns a refusal into fmi2Fatal (there is no fmi2Error from Python); the
slave logs the reason and keeps the instance intact, so fmi2FreeInstance frees it cleanly
(fmu_build/runtime/slave.py). The standalone C FMUs (``kind`` "c") give fmi2Error with the same
messages instead, and the instance stays usable. Each case: a fresh instance, the refused
call, the logged reason, then free; at the end a normal instance still runs.
"""
from __future__ import annotations

import gc

import pytest
from fmpy.fmi1 import FMICallException

from fmu_helpers import Fmu

H = 1e-4
#: the status of a refused call: pythonfmu 0.7.0 can only say fmi2Fatal, the C FMUs say fmi2Error
REFUSED = {"python": 4, "c": 3}


@pytest.fixture(params=["python", "c"])
def kind(request):
    return request.param


@pytest.fixture
def controller(kind, request):
    folder = request.getfixturevalue("fmu_dir" if kind == "python" else "c_fmu_dir")
    return folder / "PTESController.fmu"


def _setup(c):
    c.slave.setupExperiment(startTime=0.0)


def _setup_enter(c):
    _setup(c)
    c.slave.enterInitializationMode()


def _stepping(c):
    c.init(D=0.1, T_star=1.0)
    c.slave.doStep(0.0, H)


def _terminated(c):
    _stepping(c)
    c.slave.terminate()


CASES = [
    ("get_before_init", None, lambda c: c.get("theta"), "fmi2GetReal before fmi2EnterInitializationMode"),
    ("setup_twice", _setup_enter, lambda c: c.slave.setupExperiment(startTime=0.0),
     "fmi2SetupExperiment is not allowed in initialization mode"),
    ("enter_while_stepping", _stepping, lambda c: c.slave.enterInitializationMode(),
     "fmi2EnterInitializationMode is not allowed in stepping mode"),
    ("exit_without_enter", _setup, lambda c: c.slave.exitInitializationMode(),
     "fmi2ExitInitializationMode is not allowed in instantiated mode"),
    ("terminate_before_init", _setup_enter, lambda c: c.slave.terminate(),
     "fmi2Terminate is not allowed in initialization mode"),
    ("input_after_terminate", _terminated, lambda c: c.set("y", 1.0), "input y cannot be set after fmi2Terminate"),
    ("set_output", _stepping, lambda c: c.set("theta", 1.0), "output theta cannot be set"),
    ("fixed_parameter", _stepping, lambda c: c.set("T_star", 50.0), "parameter T_star is fixed"),
    ("unknown_vr", _stepping, lambda c: c.slave.getReal([9999]), "unknown value reference 9999"),
    ("vr_minus_one", _stepping, lambda c: c.slave.setReal([0xFFFFFFFF], [1.0]),
     "unknown value reference 4294967295"),
    ("string_as_real", _stepping, lambda c: c.slave.getReal([c.vr["input_mode"]]),
     "input_mode (value reference"),
    ("real_as_string", _setup_enter, lambda c: c.slave.setString([c.vr["a"]], ["x"]),
     "a (value reference"),
    ("integer", _stepping, lambda c: c.slave.getInteger([0]), "this FMU has no Integer variables"),
]


@pytest.mark.parametrize("before, call, needle", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_forbidden_call_is_refused_logged_and_the_instance_frees(kind, controller, before, call, needle):
    c = Fmu(controller)
    try:
        if before is not None:
            before(c)
        with pytest.raises(FMICallException) as e:
            call(c)
        assert e.value.status == REFUSED[kind], c.text()   # pythonfmu: every refusal is fmi2Fatal
        c.f.fatal = True                                 # freed below: close() leaves it alone
        assert needle in c.text()
        assert [m[0] for m in c.messages if needle in m[1]][0] == REFUSED[kind]   # logged as returned
        c.slave.freeInstance()
    finally:
        c.close()
    gc.collect()


def test_do_step_after_terminate_is_refused_and_outputs_stay_readable(kind, controller):
    c = Fmu(controller)
    try:
        _terminated(c)
        before = c.get("theta_hat", "Gamma")
        with pytest.raises(FMICallException) as e:
            c.slave.doStep(H, H)
        # pythonfmu's doStep can only say fmi2Discard; the C FMU says fmi2Error (a call out of sequence)
        assert e.value.status == {"python": 2, "c": 3}[kind] and "doStep after fmi2Terminate" in c.text()
        assert c.messages[-1][0] == e.value.status       # each FMU logs with the status it returns
        assert c.get("theta_hat", "Gamma") == before      # reading is allowed when terminated
    finally:
        c.close()


def test_a_corrupt_serialized_state_is_refused_when_set_and_changes_nothing(fmu_dir):
    c = Fmu(fmu_dir / "PTESController.fmu")
    try:
        _stepping(c)
        good = c.slave.serializeFMUstate(c.slave.getFMUstate())
        before = c.get("theta", "theta_hat", "Gamma")
        # the class deserialises without an instance to blame: accepted, refused when used
        state = c.slave.deSerializeFMUstate(b"\x00garbage" + bytes(good[8:]))
        with pytest.raises(FMICallException) as e:
            c.slave.setFMUstate(state)
        assert e.value.status == 4
        c.f.fatal = True
        assert "the serialized state is invalid" in c.text()
        assert c.get("theta", "theta_hat", "Gamma") == before
        c.slave.freeInstance()
    finally:
        c.close()


def test_after_many_refusals_a_new_instance_runs_normally(kind, controller):
    for k in range(10):
        c = Fmu(controller, f"r{k}")
        with pytest.raises(FMICallException) as e:
            c.get("theta")
        assert e.value.status == REFUSED[kind]
        c.f.fatal = True                                 # freed below: close() leaves it alone
        c.slave.freeInstance()
        c.close()
    gc.collect()
    c = Fmu(controller).init()
    try:
        c.slave.doStep(0.0, H)
        assert c.get("theta_hat")[0] == pytest.approx(-5.0 + 0.1 * H)
    finally:
        c.close()
