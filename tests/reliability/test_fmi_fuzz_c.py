"""The FMI call-sequence fuzzer (fmi_fuzz.py) against the standalone C PTESController of both FMI
versions (FMI 3.0 through fmi_harness3, the same rules), whose library is rebuilt with -fsanitize=address,undefined and loaded in a child Python process with
gcc's libasan preloaded (LD_PRELOAD; ASAN_OPTIONS=detect_leaks=0, since the leak checker would
report the Python interpreter's own allocations at exit). Zero sanitizer reports allowed.

The reference model is the pythonfmu one adapted to the C FMU (``kind`` "c"): a refusal is
fmi2Error and leaves the instance in its state; a non-finite input is refused with fmi2Discard;
D = 0 is structural in the C controller. The same sanitized build also loads byte-flipped and
truncated states (fmi_flips.py).
PTES_FUZZ_C_EXAMPLES overrides the number of examples (default 300, a few seconds).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from fmi_harness import FMULib, small_state_blob
from fmi_harness3 import FMULib3

WORKER = Path(__file__).with_name("fmi_worker.py")
SEED = int(os.environ.get("PTES_FUZZ_SEED", "20261214"))
EXAMPLES = int(os.environ.get("PTES_FUZZ_C_EXAMPLES", "300"))
SANITIZE = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g"]
REPORTS = ("ERROR: AddressSanitizer", "runtime error:", "ERROR: LeakSanitizer")


def _runtime(name: str) -> str:
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("gcc is not installed (the sanitizer runtimes come with it)")
    path = subprocess.run([cc, f"-print-file-name={name}"], capture_output=True, text=True).stdout.strip()
    if not os.path.isabs(path) or not os.path.exists(path):
        pytest.skip(f"gcc has no {name} (install libasan/libubsan)")
    return os.path.realpath(path)


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def sanitized(request, tmp_path_factory):
    """(FMI version, fmu path, extracted folder whose library has the sanitizers, env for the child)."""
    from fmu_build.cgen.build import build_c_fmu

    asan, ubsan = _runtime("libasan.so"), _runtime("libubsan.so")
    root = tmp_path_factory.mktemp("cfuzz")
    fmu = build_c_fmu("PTESController", root / "asan", extra_flags=SANITIZE, fmi=request.param)
    unzip = root / "unzip"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unzip)
    env = dict(os.environ, LD_PRELOAD=f"{asan}:{ubsan}", ASAN_OPTIONS="detect_leaks=0:abort_on_error=0",
               UBSAN_OPTIONS="print_stacktrace=1")
    here = str(Path(__file__).resolve().parent)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(here).parent.parent), here]
                                        + [p for p in [os.environ.get("PYTHONPATH")] if p])
    return request.param, str(fmu), str(unzip), env


def _foreign_state(tmp_path, fmi: int) -> str:
    """A serialized state of the C plant, fed to the controller's fuzzer as a foreign state."""
    from fmu_build.cgen.build import build_c_fmu

    fmu = build_c_fmu("DelayedQuadraticMap", tmp_path / "plant", fmi=fmi)
    lib = FMULib(fmu) if fmi == 2 else FMULib3(fmu)
    return small_state_blob(lib, tmp_path / "plant.state")


def test_fuzz_the_c_controller_under_asan_and_ubsan(sanitized, tmp_path):
    fmi, fmu, unzip, env = sanitized
    probe = subprocess.run([sys.executable, "-c", "import ctypes; print(hasattr(ctypes.CDLL(None), '__asan_init'))"],
                           capture_output=True, text=True, env=env, timeout=60)
    assert probe.stdout.strip() == "True", f"the ASan runtime is not active in the child: {probe.stderr[-2000:]}"
    spec = {"fmu": fmu, "unzip": unzip, "model": "PTESController", "examples": EXAMPLES, "steps": 40,
            "seed": SEED, "foreign": _foreign_state(tmp_path, fmi), "kind": "c", "fmi": fmi}
    proc = subprocess.run([sys.executable, str(WORKER), "fuzz", json.dumps(spec)], capture_output=True,
                          text=True, env=env, timeout=420)
    reports = [ln for ln in proc.stderr.splitlines() if any(r in ln for r in REPORTS)]
    assert not reports, "sanitizer reports:\n" + proc.stderr[-6000:]
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, f"worker exited with {proc.returncode}\n{proc.stderr[-4000:]}"
    res = json.loads(lines[-1][7:])
    assert not res["failure"], res["failure"]
    assert res["sequences"] >= EXAMPLES and res["good_steps"] > 0
    assert "AddressSanitizer" not in proc.stderr
    assert res["logged"], "no message was logged"     # each logged with its call's status (fmi_fuzz)
    print("\nstatus returned | status logged | category: count\n" + "\n".join(f"  {k}: {v}" for k, v in res["logged"].items()))
    print(f"\nC FMU (FMI {fmi}.0) fuzzing under ASan+UBSan: {res['sequences']} sequences, {res['calls']} calls, "
          f"{res['good_steps']} accepted doSteps, {res['seconds']:.1f} s, 0 sanitizer reports")


def test_byte_flipped_and_truncated_states_under_asan_and_ubsan(sanitized):
    """Each flipped (the 600 bytes of the header and scalars, 400 across the payload) or truncated
    state is refused with an error, no sanitizer report, and the instance goes on normally."""
    fmi, fmu, unzip, env = sanitized
    spec = {"fmu": fmu, "unzip": unzip, "fmi": fmi, "reals": {"D": 0.5, "T_star": 4.0}, "head": 600,
            "sample": 400}
    proc = subprocess.run([sys.executable, str(WORKER), "flips", json.dumps(spec)], capture_output=True,
                          text=True, env=env, timeout=300)
    reports = [ln for ln in proc.stderr.splitlines() if any(r in ln for r in REPORTS)]
    assert not reports, "sanitizer reports:\n" + proc.stderr[-6000:]
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, f"worker exited with {proc.returncode}\n{proc.stderr[-4000:]}"
    res = json.loads(lines[-1][7:])
    assert res["accepted"] == [] and res["refused"] == res["cases"] and res["statuses"] == [res["error"]]
    assert res["outputs_unchanged"] and res["good_restored"] and res["step_after"] in (0, 1)
    print(f"\nC FMU (FMI {fmi}.0): {res['cases']} damaged states of {res['size']} bytes refused, 0 sanitizer reports")
