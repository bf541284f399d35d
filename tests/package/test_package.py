"""The package as a user gets it: .ci/package-smoke builds the sdist and, from it, the wheel,
installs the wheel into a fresh virtual environment and runs ptes from a folder outside the
checkout (simulate, the C FMUs of FMI 2.0 and 3.0, an own diagram as both FMU kinds verified,
cosim), then a selection of the sdist's tests. Here: that it passes, and what the two archives
hold: the wheel every file of the package folders and nothing else (no development tool, no
test), the sdist the whole checkout (what git tracks), both the LICENSE; the metadata."""
from __future__ import annotations

import email
import re
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / ".ci" / "package-smoke"
PACKAGES = ("blocks", "systems", "fmu_build", "ptes")
STEPS = ("build the sdist and the wheel from it", "install the wheel into a fresh venv",
         "ptes simulate scalar", "ptes fmu build --target c (FMI 2.0)", "ptes fmu build --target c --fmi 3",
         "ptes cosim of the FMI 2.0 C FMUs", "ptes cosim of the FMI 3.0 C FMUs",
         "own diagram: C FMU, verified", "own diagram: C FMU in ptes cosim",
         "own diagram: pythonfmu FMU, verified", "the sdist's tests (a selection)")
_PYPROJECT = (ROOT / "pyproject.toml").read_text()       # no tomllib on Python 3.10
NAME, VERSION, SCRIPT = (re.search(rf'^{key} = "([^"]+)"', _PYPROJECT, re.M).group(1)
                         for key in ("name", "version", "ptes"))
STEM = f"{NAME.replace('-', '_')}-{VERSION}"


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    work = tmp_path_factory.mktemp("package") / "work"
    proc = subprocess.run([str(SMOKE), str(work), sys.executable], capture_output=True, text=True,
                          timeout=900)
    return SimpleNamespace(proc=proc, wheel=work / "dist" / f"{STEM}-py3-none-any.whl",
                           sdist=work / "dist" / f"{STEM}.tar.gz")


def checkout_files() -> set | None:
    """The checkout's files as git sees them (tracked, and untracked but not ignored); None
    without git (an extracted sdist)."""
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        return None
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         capture_output=True, text=True, check=True).stdout
    return {f for f in out.split("\0") if f and (ROOT / f).is_file()}


def package_files() -> set:
    """The files of the package folders (from git where it is there)."""
    files = checkout_files()
    if files is None:
        files = {p.relative_to(ROOT).as_posix() for pkg in PACKAGES for p in (ROOT / pkg).rglob("*")
                 if p.is_file() and "__pycache__" not in p.parts}
    return {f for f in files if f.split("/")[0] in PACKAGES}


def test_the_installed_wheel_runs_outside_the_checkout(smoke):
    out = smoke.proc.stdout + smoke.proc.stderr
    assert smoke.proc.returncode == 0, out[-6000:]
    for step in STEPS:
        assert f"package-smoke: {step}" in smoke.proc.stdout, f"step {step!r} missing:\n{out[-3000:]}"
    assert "FAILED" not in smoke.proc.stdout
    assert "passed" in smoke.proc.stdout and "failed" not in smoke.proc.stdout


def test_the_wheel_holds_the_package_and_no_development_tool(smoke):
    names = set(zipfile.ZipFile(smoke.wheel).namelist())
    meta = f"{STEM}.dist-info/"
    shipped = {n for n in names if not n.startswith(meta)}
    expected = package_files()
    assert expected - shipped == set(), "files of the package the wheel lacks"
    assert shipped - expected == set(), "files in the wheel that are not the package's"
    assert {f"{meta}{n}" for n in ("METADATA", "WHEEL", "RECORD", "entry_points.txt", "licenses/LICENSE")} <= names
    assert not any(n.startswith(("tools/", "tests/", "benchmarks/", "docs/")) for n in names)
    assert "fmu_build/doc_tables.py" not in names
    assert {f"fmu_build/cgen/c/{n}" for n in ("fmi2Functions.c", "fmi3Functions.c", "ptes_core.h")} <= names
    with zipfile.ZipFile(smoke.wheel) as whl:
        assert whl.read(f"{meta}licenses/LICENSE") == (ROOT / "LICENSE").read_bytes()
        assert whl.read(f"{meta}entry_points.txt").decode().split() == ["[console_scripts]", "ptes", "=",
                                                                        SCRIPT]


def test_the_sdist_holds_the_checkout(smoke):
    with tarfile.open(smoke.sdist) as tar:
        members = {m.name.split("/", 1)[1] for m in tar.getmembers() if m.isfile()}
        assert tar.extractfile(f"{STEM}/LICENSE").read() == (ROOT / "LICENSE").read_bytes()
    made = {"PKG-INFO", "setup.cfg"} | {m for m in members if m.startswith(f"{NAME.replace('-', '_')}.egg-info/")}
    for f in ("LICENSE", "README.md", "CHANGELOG.md", "Makefile", "system-packages.txt", "pyproject.toml",
              ".ci/run", ".ci/package-smoke", ".ci/system-packages", "docs/cli.md", "tools/doc_tables.py",
              "tests/conftest.py", "tests/fmu_build/c_host.c"):
        assert f in members, f
    assert {p.relative_to(ROOT).as_posix() for p in (ROOT / "docs" / "examples").glob("*.py")} <= members
    files = checkout_files()
    if files is None:
        pytest.skip("no git checkout: the sdist's file list is compared with git's")
    assert files - members == set(), "files of the checkout the sdist lacks (MANIFEST.in)"
    assert members - made - files == set(), "files in the sdist that git does not track"


def test_the_metadata(smoke):
    with zipfile.ZipFile(smoke.wheel) as whl:
        meta = email.message_from_bytes(whl.read(f"{STEM}.dist-info/METADATA"))
    assert meta["License-Expression"] == "MIT" and meta["License-File"] == "LICENSE"
    assert "MIT License" in (ROOT / "LICENSE").read_text().splitlines()[0]
    assert meta["Author"] == "the khv-ptes authors"
    summary = meta["Summary"]
    assert "FMI 2.0" in summary and "FMI 3.0" in summary
    classifiers = meta.get_all("Classifier")
    versions = sorted(c.rsplit(" ", 1)[1] for c in classifiers
                      if c.startswith("Programming Language :: Python :: 3.")
                      and c != "Programming Language :: Python :: 3 :: Only")
    assert versions == ["3.10", "3.11", "3.12", "3.13"]
    assert meta["Requires-Python"] == f">={versions[0]}"
    assert "Topic :: Scientific/Engineering" in classifiers
    assert not any(c.startswith("License ::") for c in classifiers)      # PEP 639: the expression only
    assert set(meta.get_all("Provides-Extra")) >= {"numba", "cross", "dask"}
    assert meta.get("Project-URL") is None and meta.get("Home-page") is None   # none invented


def test_a_work_folder_inside_the_checkout_is_refused(tmp_path):
    proc = subprocess.run([str(SMOKE), str(ROOT / "out" / "package-smoke"), sys.executable],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "must be outside the checkout" in proc.stderr
