"""The C FMUs' binaries for every desktop platform (``--platforms all``, FMI 2.0 and FMI 3.0):
what each binary needs and exports (ELF, PE, Mach-O), the glibc floor, the macOS minimum
versions, and runs of the Windows binaries under wine and the aarch64-linux binaries under
qemu-user, each in the C master c_host.c built for that platform, against the x86_64 run.

The runs start together in one module fixture, each version's loop side by side with the
other's in one master process. wine runs the paper's scalar loop (0-100 s, h = 1e-4 s, the
paper's bars) of both versions; qemu-user, 20 to 40 times slower, runs the FMI 3.0 loop (FMI
2.0 names no aarch64 folder) ten times faster (c_host.FAST: T* = 4 s, D = 0.5 s) for 10 s at
h = 1e-4 s, past its prescribed times 2.5 s and 5 s. The traces are compared with the x86_64
runs at every 10th step.
"""
from __future__ import annotations

import importlib.util
import tempfile
import zipfile

import numpy as np
import pytest

import binfmt
from c_host import FAST, HOSTS, NATIVE, Loop, Run, build_master, unzip, wine_env
from fmu_build.cgen.toolchain import PLATFORMS

MODELS = ("PTESController", "DelayedQuadraticMap")
VERSIONS = (2, 3)
C_RUNTIME = {"libc.so.6", "libm.so.6"}
WINDOWS_RUNTIME = {"KERNEL32.dll", "msvcrt.dll"}     # the system and the C runtime (libm is in it)
MACHO_LINKER_SYMBOLS = {"__mh_dylib_header", "___dso_handle"}   # what zig's Mach-O linker exports itself
MACOS_MINIMUM = {"x86_64": ("LC_VERSION_MIN_MACOSX", (10, 13)), "arm64": ("LC_BUILD_VERSION", (11, 0))}
EPOCH = "1700000000"
#: what the build folders' paths contain (the temporary folders of fmu_build.cgen.build and toolchain)
BUILD_PATHS = (b"ptes_cfmu_", b"ptes_slices_", b"ptes_link_", tempfile.gettempdir().encode() + b"/")

pytestmark = pytest.mark.skipif(importlib.util.find_spec("ziglang") is None,
                                reason="the cross builds need zig: pip install 'khv-ptes[cross]'")


@pytest.fixture(scope="module")
def cross(tmp_path_factory):
    """(FMI version, model) -> the unzipped controller or plant FMU of ``--platforms all``
    (built with SOURCE_DATE_EPOCH = EPOCH; the FMU itself is ``_fmu``)."""
    from fmu_build.cgen.build import build_c_fmu

    root = tmp_path_factory.mktemp("cross")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SOURCE_DATE_EPOCH", EPOCH)
        return {(fmi, m): unzip(build_c_fmu(m, root / f"fmu{fmi}", platforms="all", fmi=fmi), root / f"{m}{fmi}")
                for fmi in VERSIONS for m in MODELS}


def _fmu(cross, fmi, model):
    return cross[fmi, model].parent / f"fmu{fmi}" / f"{model}.fmu"


def _linux(fmi):
    """The Linux platforms that FMI version ``fmi`` has folders for."""
    return [p.name for p in PLATFORMS.values() if p.system == "linux" and p.folder(fmi)]


def _binary(cross, fmi, model, platform):
    p = PLATFORMS[platform]
    return cross[fmi, model] / "binaries" / p.folder(fmi) / f"{model}{p.suffix}"


@pytest.fixture(scope="module")
def runs(cross, c_fmu_dir, c_fmu3_dir, tmp_path_factory):
    """All the master runs, started at once: name -> Run (None where the host's tools are missing);
    a run of both versions has the FMI 2.0 loop first."""
    tmp = tmp_path_factory.mktemp("masters")
    masters = {h: build_master(HOSTS[h], tmp) for h in HOSTS if not HOSTS[h].missing()}

    def loop(name, fmi, platform="x86_64-linux", params=None):
        return Loop(cross[fmi, MODELS[0]], cross[fmi, MODELS[1]], platform, params or {}, tmp / f"{name}.bin", 10)

    native = [Loop.of_fmus(d / f"{MODELS[0]}.fmu", d / f"{MODELS[1]}.fmu", tmp, trace=tmp / f"native{fmi}.bin",
                           every=10) for fmi, d in ((2, c_fmu_dir), (3, c_fmu3_dir))]
    started = {
        "paper native cc": Run(NATIVE, masters[NATIVE.name], 100.0, 1e-4, native),
        "paper x86_64": Run(NATIVE, masters[NATIVE.name], 100.0, 1e-4, [loop(f"x86_{fmi}", fmi) for fmi in VERSIONS]),
        "fast x86_64": Run(NATIVE, masters[NATIVE.name], 10.0, 1e-4, [loop("fast_x86", 3, params=FAST)]),
        "paper wine": None, "fast qemu": None}
    if "x86_64-windows" in masters:
        win = HOSTS["x86_64-windows"]
        started["paper wine"] = Run(win, masters[win.name], 100.0, 1e-4,
                                    [loop(f"wine_{fmi}", fmi, win.name) for fmi in VERSIONS],
                                    env=wine_env(tmp / "wineprefix"))
    if "aarch64-linux" in masters:
        arm = HOSTS["aarch64-linux"]
        started["fast qemu"] = Run(arm, masters[arm.name], 10.0, 1e-4, [loop("fast_qemu", 3, arm.name, FAST)])
    return started


def _result(runs, name, host):
    if runs[name] is None:
        pytest.skip(f"the {host} master needs {HOSTS[host].missing()} (make debs installs them)")
    return runs[name].result()


def test_glibc_floor(cross):
    """Every Linux binary of the cross builds references GLIBC_2.17 at most (RHEL 7, Debian 8,
    Ubuntu 14.04 and later); the native build of this host may not (hypot@GLIBC_2.35)."""
    for fmi, m in cross:
        for platform in _linux(fmi):
            info = binfmt.elf(_binary(cross, fmi, m, platform))
            assert info["glibc"] and max(info["glibc"]) <= (2, 17), (fmi, m, platform, info["glibc"])


@pytest.fixture(scope="module")
def functions(c_fmu_dir, c_fmu3_dir, tmp_path_factory):
    """FMI version -> the functions its native build exports: the 34 of the FMI 2.0 co-simulation
    API; every function of the FMI 3.0 API (test_c_fmu3.py)."""
    names = {}
    for fmi, d in ((2, c_fmu_dir), (3, c_fmu3_dir)):
        u = unzip(d / "PTESController.fmu", tmp_path_factory.mktemp(f"native{fmi}"))
        names[fmi] = binfmt.elf(u / "binaries" / PLATFORMS["x86_64-linux"].folder(fmi) / "PTESController.so")["exports"]
        assert all(f.startswith(f"fmi{fmi}") for f in names[fmi])
    assert len(names[2]) == 34
    return names


@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("model", MODELS)
def test_linux_binaries_need_libc_libm_and_export_fmi_only(cross, functions, model, fmi):
    for platform in _linux(fmi):
        info = binfmt.elf(_binary(cross, fmi, model, platform))
        machine = {"x86_64": "X86-64", "aarch64": "AArch64"}[platform.split("-")[0]]
        assert info["type"] == "DYN" and machine in info["machine"], info
        assert set(info["needed"]) <= C_RUNTIME, info["needed"]
        assert info["exports"] == functions[fmi]


@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("model", MODELS)
def test_windows_dll_needs_the_c_runtime_and_exports_fmi_only(cross, functions, model, fmi):
    info = binfmt.pe(_binary(cross, fmi, model, "x86_64-windows"))
    assert info["format"] == "pei-x86-64" and info["dll"]
    assert set(info["imports"]) <= WINDOWS_RUNTIME, info["imports"]
    assert info["exports"] == functions[fmi]


def _macos_slice(s, cpu, functions):
    """An MH_DYLIB for ``cpu`` at its macOS minimum, linked to libSystem only, exporting the fmi
    functions (and the two header symbols zig's linker always exports); arm64 code is signed
    (Apple silicon loads signed code only)."""
    assert s["cpu"] == cpu and s["filetype"] == binfmt.MH_DYLIB
    assert s["min_os"] == [MACOS_MINIMUM[cpu]]
    assert s["dylibs"] == ["/usr/lib/libSystem.B.dylib"]
    assert set(s["exports"]) == {"_" + f for f in functions} | MACHO_LINKER_SYMBOLS
    if cpu == "arm64":
        assert s["signed"]


@pytest.mark.parametrize("model", MODELS)
def test_darwin64_is_universal_with_the_macos_minimums(cross, functions, model):
    """FMI 2.0's darwin64 holds one fat file: an x86_64 dylib for macOS 10.13
    (LC_VERSION_MIN_MACOSX) and an arm64 dylib for macOS 11.0 (LC_BUILD_VERSION, code-signed)."""
    data = _binary(cross, 2, model, "x86_64-darwin").read_bytes()
    assert data[:4] == b"\xca\xfe\xba\xbe"
    slices = sorted((binfmt.macho(s) for s in binfmt.macho_slices(data)), key=lambda s: s["cpu"])
    assert [s["cpu"] for s in slices] == ["arm64", "x86_64"]
    for s in slices:
        _macos_slice(s, s["cpu"], functions[2])


@pytest.mark.parametrize("model", MODELS)
def test_fmi3_darwin_binaries_are_thin_with_the_macos_minimums(cross, functions, model):
    """FMI 3.0 has a folder per macOS platform: binaries/x86_64-darwin and aarch64-darwin, one thin dylib each."""
    for platform, cpu in (("x86_64-darwin", "x86_64"), ("aarch64-darwin", "arm64")):
        _macos_slice(binfmt.macho(_binary(cross, 3, model, platform).read_bytes()), cpu, functions[3])


@pytest.mark.parametrize("fmi", VERSIONS)
def test_two_builds_give_the_same_bytes(cross, fmi, tmp_path, monkeypatch):
    """``--platforms all`` again, from other build folders, with the same SOURCE_DATE_EPOCH:
    the same FMU, byte for byte (every binary, the model description, the zip entries)."""
    from fmu_build.cgen.build import build_c_fmu

    monkeypatch.setenv("SOURCE_DATE_EPOCH", EPOCH)
    model = MODELS[1]
    again, first = build_c_fmu(model, tmp_path, platforms="all", fmi=fmi), _fmu(cross, fmi, model)
    with zipfile.ZipFile(again) as z2, zipfile.ZipFile(first) as z1:
        assert z2.namelist() == z1.namelist()
        differ = [n for n in z1.namelist() if z1.read(n) != z2.read(n)]
    assert differ == [] and again.read_bytes() == first.read_bytes(), differ


def test_binaries_carry_no_debug_information_and_no_build_folder(cross):
    """Each binaries/ folder holds the one library (no .pdb, no import library); no binary
    holds a build folder's path; ELF: no DWARF and no symbol table (stripped: the dynamic
    symbols stay); PE: no debug sections, no timestamp; Mach-O: no __DWARF segment, the
    install name @rpath/<Model>.dylib."""
    for (fmi, model), root in cross.items():
        libs = sorted(f.relative_to(root / "binaries").as_posix() for f in (root / "binaries").rglob("*") if f.is_file())
        folders = sorted({PLATFORMS[p].folder(fmi) for p in PLATFORMS if PLATFORMS[p].folder(fmi)})
        suffix = {p.folder(fmi): p.suffix for p in PLATFORMS.values()}
        assert libs == [f"{f}/{model}{suffix[f]}" for f in folders], libs
        for lib in libs:
            path, data = root / "binaries" / lib, (root / "binaries" / lib).read_bytes()
            assert not [p for p in BUILD_PATHS if p in data], (lib, [p for p in BUILD_PATHS if p in data])
            if lib.endswith(".so"):
                sections = binfmt.elf(path)["sections"]
                assert not [n for n in sections if n.startswith(".debug") or n == ".symtab"], (lib, sections)
            elif lib.endswith(".dll"):
                info = binfmt.pe(path)
                assert not [n for n in info["sections"] if n.startswith(".debug")] and info["timestamp"] == 0, info
            else:
                for image in binfmt.macho_slices(data):
                    s = binfmt.macho(image)
                    assert "__DWARF" not in s["segments"] and s["install_name"] == f"@rpath/{model}.dylib", (lib, s)


def _agree(a, b, what):
    assert a.shape == b.shape and a.shape[0] > 1000, (a.shape, b.shape)
    assert np.array_equal(a[:, 0], b[:, 0])
    dev = np.abs(a[:, 1:] - b[:, 1:]).max(axis=0)
    assert np.all(dev <= 1e-9), f"{what}: largest deviation of theta, y, theta_hat, Gamma {dev}"


def test_cross_built_linux_binaries_agree_with_the_native_build(runs):
    rc_native, _, native = runs["paper native cc"].result()
    rc, out, cross = runs["paper x86_64"].result()
    assert rc_native == 0 and rc == 0, out                 # the paper's bars in both versions, in c_host.c
    for fmi, a, b in zip(VERSIONS, cross, native):
        _agree(a, b, f"FMI {fmi}.0: zig x86_64-linux against the host's cc")


def test_windows_binaries_under_wine_meet_the_paper_and_agree_with_x86_64(runs):
    rc, out, wine = _result(runs, "paper wine", "x86_64-windows")
    assert rc == 0, out                                     # |theta_hat - 2| and |Gamma + 1.25| <= 1e-3, both versions
    assert max(out["theta_hat_err"], out["theta_hat_err_1"], out["Gamma_err"], out["Gamma_err_1"]) <= 1e-3
    for fmi, a, b in zip(VERSIONS, wine, runs["paper x86_64"].result()[2]):
        _agree(a, b, f"FMI {fmi}.0: x86_64-windows under wine against x86_64-linux")


def test_aarch64_under_qemu_agrees_with_x86_64(runs):
    _, _, (arm,) = _result(runs, "fast qemu", "aarch64-linux")
    rc, _, (x86,) = runs["fast x86_64"].result()
    t, theta_hat, gamma = x86[:, 0], x86[:, 3], x86[:, 4]
    assert np.abs(gamma[(t >= 2.5) & (t <= 3.7)] + 1.25).max() <= 1e-3     # past the prescribed times
    assert np.abs(theta_hat[t >= 5.0] - 2.0).max() <= 3e-2 and np.abs(theta_hat[0] + 5.0) < 1e-12
    _agree(arm, x86, "FMI 3.0: aarch64-linux under qemu against x86_64-linux")


def test_platforms_option_names_and_errors(tmp_path):
    from fmu_build.cgen.toolchain import parse_platforms
    from ptes.cli import main

    assert [t.platform.name for t in parse_platforms("all")] == \
        ["x86_64-linux", "x86_64-windows", "x86_64-darwin", "aarch64-darwin"]
    assert [t.platform.name for t in parse_platforms("all", fmi=3)] == list(PLATFORMS)
    assert [t.platform.name for t in parse_platforms("darwin64,linux64")] == \
        ["x86_64-darwin", "aarch64-darwin", "x86_64-linux"]
    assert parse_platforms("native")[0].native
    for bad, msg in (("aarch64-linux", "aarch64-linux has no FMI 2.0 binaries folder"),
                     ("linux64,x86_64-linux", "x86_64-linux is named twice"),
                     ("native,linux64", "x86_64-linux is named twice"),
                     ("sparc", "unknown platform 'sparc'")):
        with pytest.raises(ValueError, match=msg):
            parse_platforms(bad)
        assert main(["fmu", "build", "--target", "c", "--platforms", bad, "--out", str(tmp_path)]) == 2
    assert main(["fmu", "build", "--platforms", "win64", "--out", str(tmp_path)]) == 2
    assert not any(tmp_path.iterdir())                     # nothing built


def test_cli_builds_the_named_platforms(tmp_path):
    from ptes.cli import main

    assert main(["fmu", "build", "--target", "c", "--platforms", "win64,aarch64-darwin", "--model",
                 "DelayedQuadraticMap", "--out", str(tmp_path), "--quiet"]) == 0
    with zipfile.ZipFile(tmp_path / "DelayedQuadraticMap.fmu") as z:
        names = sorted(n for n in z.namelist() if n.startswith("binaries/"))
        thin = z.read("binaries/darwin64/DelayedQuadraticMap.dylib")
    assert names == ["binaries/darwin64/DelayedQuadraticMap.dylib", "binaries/win64/DelayedQuadraticMap.dll"]
    assert binfmt.macho(thin)["cpu"] == "arm64"               # one slice: a thin file


def test_missing_toolchain_is_named(monkeypatch, tmp_path):
    from blocks.engine import backends
    from fmu_build.cgen import toolchain
    from ptes.cli import main

    monkeypatch.setattr(toolchain.shutil, "which", lambda name, **k: None)
    real = backends._importable
    monkeypatch.setattr(backends, "_importable", lambda n: n != "ziglang" and real(n))
    with pytest.raises(toolchain.CBuildError, match=r"x86_64-windows needs zig: pip install 'khv-ptes\[cross\]'"
                       r".*or Debian's x86_64-w64-mingw32-gcc"):
        toolchain.check_toolchains(toolchain.parse_platforms("win64"))
    assert main(["fmu", "build", "--target", "c", "--platforms", "linux64", "--out", str(tmp_path)]) == 2
    assert not any(tmp_path.iterdir())
