"""The FMI rules that masters test, on the C FMUs (FMI 2.0 and 3.0) and the pythonfmu FMU:
a step past a defined stop time, a step of more than MAX_STEPS internal steps (refused at once),
a coarse communication step (warned once, the step goes on), a byte-flipped or truncated state
(refused, the instance stays usable), and an own plant's declared bounds in its C FMU.

The C FMUs say fmi2Error/fmi3Error where pythonfmu 0.7.0 can only say fmi2Discard (its doStep
returns OK or Discard); the messages are the same text. Each message is logged with the status
that its call returns. The byte flips: every byte of the first 512 (magic, token, checksum,
scalars) and 256 bytes spread over the payload of a state with D = 0.5 s, to stay fast (the C
FMUs of both versions again under ASan and UBSan: test_fmi_fuzz_c).
"""
from __future__ import annotations

import time

import pytest

from fmi_harness import DISCARD, ERROR, OK, WARNING, FMULib
from fmi_harness3 import FMULib3

REFUSED = {"c2": ERROR, "c3": ERROR, "python": DISCARD}


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    from fmu_build.building import build_all
    from fmu_build.cgen.build import build_c_fmu

    root = tmp_path_factory.mktemp("rules")
    out = {"c2": build_c_fmu("PTESController", root / "c2", fmi=2), "c3": build_c_fmu("PTESController", root / "c3", fmi=3),
           "plant2": build_c_fmu("DelayedQuadraticMap", root / "p2", fmi=2)}
    build_all(root / "py", "python", names=["PTESController"], ssp=False, log=lambda m: None)
    out["python"] = root / "py" / "PTESController.fmu"
    return out


def _lib(builds, kind):
    return (FMULib3 if kind.endswith("3") else FMULib)(builds[kind])


def _logged_as_returned(inst, since, status):
    new = inst.log[since:]
    assert new, "nothing was logged"
    assert all(st == status for st, _, _ in new), new
    return new[-1][2]


@pytest.mark.parametrize("kind", ["c2", "c3", "python"])
def test_stop_time_huge_and_coarse_steps(builds, kind):
    lib = _lib(builds, kind)
    texts = {}
    i = lib.instantiate("stop")
    try:
        assert i.setup(0.0, stop=0.001) == OK and i.enter_init() == OK and i.exit_init() == OK
        assert i.do_step(0.0, 0.0005) == OK and i.do_step(0.0005, 0.0005) == OK
        n = len(i.log)
        assert i.do_step(0.001, 0.0005) == REFUSED[kind]
        texts["stop"] = _logged_as_returned(i, n, REFUSED[kind])
        assert i.reals("theta_hat") and i.do_step(0.001, 0.0) != OK      # still at t = 0.001
    finally:
        i.free()
    i = lib.instantiate("huge")
    try:
        assert i.init(0.0) == OK
        n, t0 = len(i.log), time.perf_counter()
        assert i.do_step(0.0, 1e300) == REFUSED[kind]
        assert time.perf_counter() - t0 < 1.0                              # at once, not after 1e304 steps
        texts["huge"] = _logged_as_returned(i, n, REFUSED[kind])
        n = len(i.log)
        coarse = i.do_step(0.0, 0.1024)                                   # fmpy's default step, 1024 dt
        assert coarse == (OK if kind == "python" else WARNING)
        texts["coarse"] = _logged_as_returned(i, n, coarse)
        assert [c for _, c, _ in i.log[n:]] == ["logStatusWarning"]
        n = len(i.log)
        assert i.do_step(0.1024, 0.1024) == OK and len(i.log) == n       # warned once, the steps go on
        assert i.do_step(0.2048, 1e-4) == OK
    finally:
        i.free()
    if kind != "c2":                                   # fmi_harness gives the FMI 2.0 C text as "%s"
        assert "past the stop time 0.001" in texts["stop"] and "t + h = 0.0015" in texts["stop"]
        assert "h = 1e+300 needs 1.0000000000000001e+304 internal steps" in texts["huge"]
        assert "at most 100000000 per doStep" in texts["huge"]
        assert "at most (2 pi/omega)/10 = 0.0006283 s (omega = 1000 rad/s)" in texts["coarse"]
        test_stop_time_huge_and_coarse_steps.texts[kind] = texts
    if len(test_stop_time_huge_and_coarse_steps.texts) == 2:                 # C and Python: the same words
        c3, py = test_stop_time_huge_and_coarse_steps.texts["c3"], test_stop_time_huge_and_coarse_steps.texts["python"]
        assert c3 == py


test_stop_time_huge_and_coarse_steps.texts = {}


def _flips(n: int) -> list:
    head = list(range(min(512, n)))
    return head + [512 + k * (n - 513) // 255 for k in range(256)] if n > 1024 else list(range(n))


@pytest.mark.parametrize("kind", ["plant2", "python"])   # both C versions under ASan: test_fmi_fuzz_c
def test_a_byte_flipped_or_truncated_state_is_refused_and_the_instance_stays_usable(builds, kind):
    lib = _lib(builds, kind)
    i = lib.instantiate("flip")
    try:
        reals = {"D": 0.5} if kind != "python" else {"D": 0.5, "T_star": 4.0}
        assert i.init(0.0, reals=reals) == OK
        for k in range(20):
            assert i.do_step(k * 1e-3, 1e-3) in (OK, WARNING)
        st, s = i.get_state()
        st, blob = i.serialize(s)
        assert st == OK
        before = i.reals(*lib.names("output"))
        cases = [bytes(blob[:k]) for k in (0, 1, 16, len(blob) // 2, len(blob) - 1)]
        for pos in _flips(len(blob)):
            bad = bytearray(blob)
            bad[pos] ^= 0x5A
            cases.append(bytes(bad))
        if kind == "python":         # deserialized on the class (a marker), refused when set: fatal
            from fmu_build.runtime.state_codec import state_from_bytes

            for data in cases:
                with pytest.raises(ValueError):
                    state_from_bytes(data)
            st, s2 = i.deserialize(cases[-1])
            assert st == OK and i.set_state(s2) == 4
            assert any("checksum does not match" in m and st_ == 4 for st_, _, m in i.log)
            return
        for data in cases:
            st, s2 = i.deserialize(data)
            assert st == ERROR and i.log[-1][0] == ERROR
        assert i.reals(*lib.names("output")) == before
        st, s3 = i.deserialize(blob)
        assert st == OK and i.set_state(s3) == OK
        assert i.do_step(0.02, 1e-3) in (OK, WARNING)
    finally:
        i.free()


def test_an_own_plants_declared_bounds_are_checked_by_its_c_fmu(tmp_path):
    """BowlPlant declares D "> 0" but no translated checks: its C FMU refuses D = 0 and D = -1 at
    exit from initialization (fmi3Error, the bound named), not "out of memory" or a run without
    the delay."""
    import importlib.util
    from pathlib import Path

    from fmu_build.building import own_spec
    from fmu_build.cgen.build import build_c_fmu

    src = Path(__file__).resolve().parents[2] / "docs" / "examples" / "bowl_plant.py"
    mod_spec = importlib.util.spec_from_file_location("bowl_plant_rules", src)
    mod = importlib.util.module_from_spec(mod_spec)
    mod_spec.loader.exec_module(mod)
    fmu = build_c_fmu(own_spec(mod.bowl_plant, "BowlRules", mod.BowlPlant), tmp_path, fmi=3)
    lib = FMULib3(fmu)
    for D, text in ((0.0, "invalid parameter: D = 0.0 must be > 0 (its declared bounds)"),
                    (-1.0, "invalid parameter: D = -1.0 must be > 0 (its declared bounds)")):
        i = lib.instantiate("own")
        try:
            assert i.init(0.0, reals={"D": D}) == ERROR
            assert text in i.log[-1][2] and i.log[-1][0] == ERROR
        finally:
            i.free()
    i = lib.instantiate("own")
    try:
        assert i.init(0.0, reals={"D": 0.5}) == OK and i.do_step(0.0, 1e-3) == OK
    finally:
        i.free()
