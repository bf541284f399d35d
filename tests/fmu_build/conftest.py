"""Session fixtures: the FMUs are built once per test session (with Cross-Check references).

Set PTES_TEST_FMU_DIR to keep the built FMUs between sessions (they are rebuilt
whenever the bundled code changed).
"""
from __future__ import annotations

import json
import os
import sys
import zipfile
from pathlib import Path

import pytest

from fmu_build.runtime import hostfix

sys.path.insert(0, str(Path(__file__).resolve().parent))   # fmu_helpers (--import-mode=importlib)

hostfix.install()       # pythonfmu 0.7.0 corrupts the heap at process exit otherwise


def _current(d: Path) -> bool:
    from fmu_build.python_build import bundle_hash, bundle_sources, source_root

    f = d / "PTESController.fmu"
    ref = d / "PTESController_ref.csv"
    if not f.is_file() or not ref.is_file() or ref.stat().st_mtime < f.stat().st_mtime:
        return False
    with zipfile.ZipFile(f) as z:
        names = [n for n in z.namelist() if n.endswith("/MANIFEST.json")]
        manifest = json.loads(z.read(names[0]))
    return manifest["hash"] == bundle_hash(bundle_sources(source_root()))


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    from fmu_build.building import build_all

    keep = os.environ.get("PTES_TEST_FMU_DIR")
    d = Path(keep) if keep else tmp_path_factory.mktemp("fmu")
    if not (keep and _current(d)):
        build_all(d, "python", dim=2, with_ref=True, log=lambda m: None)
    return d


#: libcosim runs the SSP's experiment (start, step) to 60 s: the paper's bars on [25, 37] s and
#: from 50 s on (the largest |theta_hat - 2| of [50, 100] s comes before 60 s)
SSP_STOP = 60.0


#: the test that collects libcosim's run, and the xdist group of the files that use fmu_dir
#: (tests/conftest.py); the run starts with the group's first test when that test is collected
_LIBCOSIM_TEST = "fmu_build/test_ssp.py::test_libcosim_from_ssp_file"
_PYTHON_FMU_GROUP = "fmu_build"


@pytest.fixture(autouse=True)
def _libcosim_early(request):
    """libcosim's SSP run (85 s of one core) starts with the first test of the Python FMUs' group
    (one worker), so that it runs next to that group's other tests, not alone at test_ssp. Only in
    a session that collected test_ssp's libcosim test: a run of other files does not start it."""
    session = request.session
    if not hasattr(session, "_ptes_libcosim"):
        session._ptes_libcosim = any(item.nodeid.endswith(_LIBCOSIM_TEST) for item in session.items)
    mark = request.node.get_closest_marker("xdist_group")
    if session._ptes_libcosim and mark is not None and mark.args[0] == _PYTHON_FMU_GROUP:
        request.getfixturevalue("libcosim_background")


@pytest.fixture(scope="session")
def libcosim_background(fmu_dir, tmp_path_factory):
    """Start the libcosim run of KHVClosedLoop.ssp (with the Python FMUs' first test, else as
    test_ssp begins); test_ssp collects it. A run of other files starts neither it nor the build."""
    import subprocess

    out = tmp_path_factory.mktemp("libcosim") / "run.npz"
    proc = None
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        pass
    else:
        proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("libcosim_run.py")),
                                 str(fmu_dir / "KHVClosedLoop.ssp"), str(SSP_STOP), str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    handle = {"proc": proc, "out": out, "stop": SSP_STOP}
    yield handle
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="session")
def native_scalar():
    """The native scalar closed loop (dt = 1e-4 s), recorded every 0.01 s."""
    from blocks import Simulator
    from systems.algorithms.khv_scalar import closed_loop
    from systems.params.loops import ScalarKHVLoop

    res = Simulator(closed_loop(ScalarKHVLoop()), 1e-4).simulate(
        100.0, record=["theta_hat", "z", "Gamma", "H_hat", "y", "theta"], every=100)
    return res


@pytest.fixture(scope="session")
def scalar_cosim(fmu_dir):
    """PTESController.fmu + DelayedQuadraticMap.fmu through the master: 0-100 s, step 1e-4 s."""
    from fmu_build.host.loops import controller_plant

    sim = controller_plant(fmu_dir / "PTESController.fmu", fmu_dir / "DelayedQuadraticMap.fmu")
    return sim.run(100.0, 1e-4, every=100)


@pytest.fixture(scope="session")
def c_fmu_dir(tmp_path_factory) -> Path:
    """The standalone C FMUs (``ptes fmu build --target c``), built once per session (~10 s)."""
    from fmu_build.building import build_all

    d = tmp_path_factory.mktemp("cfmu")
    build_all(d, "c", dim=2, log=lambda m: None)
    return d


@pytest.fixture(scope="session")
def c_fmu3_dir(tmp_path_factory) -> Path:
    """The FMI 3.0 C FMUs (``ptes fmu build --target c --fmi 3``), built once per session."""
    from fmu_build.building import build_all

    d = tmp_path_factory.mktemp("cfmu3")
    build_all(d, "c", dim=2, fmi=3, log=lambda m: None)
    return d
