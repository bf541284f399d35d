"""The C FMUs' native build finds its compiler as the C backend does (blocks.engine.backends:
$CC, cc, gcc, clang, zig): with gcc only, with zig only, and with none (exit 2 before any work,
naming each way to get one, nothing written)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

import binfmt
from blocks.engine import backends, c_compiler
from fmu_build.cgen.build import build_c_fmu
from fmu_build.cgen.toolchain import PLATFORMS

ROOT = Path(__file__).resolve().parents[2]
MODEL = "DelayedQuadraticMap"
EPOCH = "1700000000"
LINUX = PLATFORMS["x86_64-linux"]
SYSTEM_PATH = os.environ.get("PATH", os.defpath)
IMPORTABLE = backends._importable


@pytest.fixture
def search(monkeypatch, tmp_path):
    """PATH is a folder of the test's own (``bin``), $CC unset, ziglang hidden unless the test
    shows it; the compiler search runs afresh."""
    folder = tmp_path / "bin"
    folder.mkdir()
    monkeypatch.setenv("PATH", str(folder))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", EPOCH)
    monkeypatch.setattr(backends, "_importable", lambda name: name != "ziglang" and IMPORTABLE(name))
    backends.c_compiler_command.cache_clear()
    c_compiler.compiler.cache_clear()
    yield folder
    backends.c_compiler_command.cache_clear()
    c_compiler.compiler.cache_clear()


def _binary(fmu: Path, fmi: int) -> bytes:
    with zipfile.ZipFile(fmu) as z:
        return z.read(f"binaries/{LINUX.folder(fmi)}/{MODEL}.so")


def _simulates(fmu: Path) -> None:
    """fmpy validates the FMU and co-simulates it for 10 ms (its binary loads and steps here)."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu)) == []
    res = simulate_fmu(str(fmu), stop_time=0.01, output_interval=1e-3)
    assert res["time"][-1] == pytest.approx(0.01) and len(res) >= 10


def _tools(folder: Path, *names: str) -> None:
    for name in names:
        (folder / name).symlink_to(shutil.which(name, path=SYSTEM_PATH))


@pytest.mark.skipif(shutil.which("gcc", path=SYSTEM_PATH) is None, reason="needs gcc")
def test_the_fmu_build_finds_gcc_without_cc(search, tmp_path):
    """Only gcc (and the assembler and linker it runs) on PATH, no cc: both FMI versions build
    with gcc, to the same bytes as the default build where cc is that gcc."""
    gcc, default_cc = shutil.which("gcc", path=SYSTEM_PATH), shutil.which("cc", path=SYSTEM_PATH)
    _tools(search, "gcc", "as", "ld")
    assert shutil.which("cc") is None
    for fmi in (2, 3):
        log = []
        fmu = build_c_fmu(MODEL, tmp_path / f"gcc{fmi}", fmi=fmi, log=log.append)
        assert any(f"binaries/{LINUX.folder(fmi)}/{MODEL}.so (native x86_64-linux, gcc)" in m for m in log), log
        assert b"GCC: (" in _binary(fmu, fmi)                  # its .comment section
        if default_cc and os.path.realpath(default_cc) == os.path.realpath(gcc):
            with pytest.MonkeyPatch.context() as mp:           # the whole PATH: the search takes cc
                mp.setenv("PATH", SYSTEM_PATH)
                backends.c_compiler_command.cache_clear()
                ref = build_c_fmu(MODEL, tmp_path / f"cc{fmi}", fmi=fmi)
            backends.c_compiler_command.cache_clear()
            assert fmu.read_bytes() == ref.read_bytes()
    _simulates(fmu)


def test_cc_names_a_compiler_under_another_name(search, monkeypatch, tmp_path):
    """$CC names the compiler (a command with its arguments) when it is under no usual name."""
    cc = shutil.which("cc", path=SYSTEM_PATH) or shutil.which("gcc", path=SYSTEM_PATH)
    if cc is None:
        pytest.skip("needs cc or gcc")
    (search / "my-cc-12").symlink_to(cc)
    _tools(search, "as", "ld")
    monkeypatch.setenv("CC", "my-cc-12 -O2")
    log = []
    fmu = build_c_fmu(MODEL, tmp_path / "mine", fmi=3, log=log.append)
    assert any("(native x86_64-linux, my-cc-12)" in m for m in log), log
    _simulates(fmu)


@pytest.mark.skipif(not backends._importable("ziglang"), reason="needs ziglang: pip install 'khv-ptes[cross]'")
def test_the_fmu_build_uses_zig_without_a_system_compiler(search, monkeypatch, tmp_path):
    """No compiler on PATH, the ziglang package installed: the native build is zig's, for the
    platform's baseline CPU and glibc 2.17, the same bytes as ``--platforms x86_64-linux``."""
    monkeypatch.setattr(backends, "_importable", IMPORTABLE)
    backends.c_compiler_command.cache_clear()
    assert backends.c_compiler_command() == backends.zig_command()
    log = []
    native = build_c_fmu(MODEL, tmp_path / "native", fmi=3, log=log.append)
    assert any(f"{MODEL}.so (native x86_64-linux, zig cc)" in m for m in log), log
    cross = build_c_fmu(MODEL, tmp_path / "cross", platforms="x86_64-linux", fmi=3)
    assert _binary(native, 3) == _binary(cross, 3)
    (tmp_path / "lib.so").write_bytes(_binary(native, 3))
    monkeypatch.setenv("PATH", SYSTEM_PATH)                     # binutils' readelf
    assert max(binfmt.elf(tmp_path / "lib.so")["glibc"]) <= (2, 17)
    _simulates(native)


# a child process: PATH without any compiler, ziglang unimportable, and a record of the work done
NO_COMPILER = textwrap.dedent("""
    import sys, time
    from importlib.abc import MetaPathFinder

    class Refuse(MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] == "ziglang":
                raise ModuleNotFoundError(f"No module named {name!r}")
            return None

    sys.meta_path.insert(0, Refuse())
    from fmu_build import building
    from fmu_build.cgen import build as cbuild
    work = []
    for module, name in ((building, "analyse"), (building, "own_spec"), (cbuild, "generate")):
        def record(*a, _f=getattr(module, name), _n=name, **k):
            work.append(_n)
            return _f(*a, **k)
        setattr(module, name, record)
    from ptes.cli import main
    for argv in ARGV:
        t0 = time.perf_counter()
        code = main(argv)
        print(f"exit {code} after {time.perf_counter() - t0:.2f} s, work {work}")
    try:
        cbuild.build_c_fmu("DelayedQuadraticMap", OUT, fmi=3)
    except cbuild.CBuildError as e:
        print("api:", e)
    print("work", work)
    """)


def test_without_any_compiler_exit_2_before_any_work(tmp_path):
    """Each C build (FMI 2.0, FMI 3.0, an own diagram; the API too) stops with exit status 2
    before analysing or generating anything, writes nothing, and names each way to get a
    compiler: gcc, the `cross` extra (zig), and with it `--platforms linux64`."""
    (tmp_path / "bin").mkdir()
    own = tmp_path / "own.py"
    own.write_text("from blocks import Diagram, Gain\n\ndef plain():\n    d = Diagram('plain')\n"
                   "    d.add('g', Gain(2.0))\n    d.expose_input('u', 'g.u')\n    d.expose_output('y', 'g.y')\n"
                   "    return d\n")
    out = tmp_path / "out"
    argv = [["fmu", "build", "--target", "c", "--out", str(out)],
            ["fmu", "build", "--target", "c", "--fmi", "3", "--model", MODEL, "--out", str(out)],
            ["fmu", "build", "--target", "c", "--diagram", f"{own}:plain", "--name", "Own", "--out", str(out)]]
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env.update(PATH=str(tmp_path / "bin"), PYTHONPATH=str(ROOT), PTES_CACHE_DIR=str(tmp_path / "cache"))
    code = f"ARGV = {argv!r}\nOUT = {str(out)!r}\n" + NO_COMPILER
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    exits = [line for line in proc.stdout.splitlines() if line.startswith("exit")]
    assert len(exits) == 3 and all(line.startswith("exit 2 ") and line.endswith("work []") for line in exits), \
        proc.stdout
    errors = [line for line in proc.stderr.splitlines() if line.startswith("ptes: error:")]
    api = [line for line in proc.stdout.splitlines() if line.startswith("api:")]
    assert len(errors) == 3 and len(api) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for message in errors + api:
        assert "native x86_64-linux needs a C compiler and none was found ($CC, cc, gcc, clang" in message
        for how in ("apt-get install gcc", "xcode-select --install", "pip install 'khv-ptes[cross]'",
                    "`--platforms linux64`"):
            assert how in message, (how, message)
    assert proc.stdout.splitlines()[-1] == "work []"
    assert not out.exists()


FAKE_ZIG = """#!/bin/sh
# writes the -o file and, as zig's windows-gnu linker does, a PDB and an import library beside it
while [ $# -gt 0 ]; do
    if [ "$1" = "-o" ]; then out="$2"; fi
    shift
done
printf 'MZ' > "$out"
printf 'pdb' > "${out%.dll}.pdb"
printf 'lib' > "$(dirname "$out")/Model_model.lib"
"""


def test_only_the_library_reaches_binaries(monkeypatch, tmp_path):
    """What a linker writes beside the library (zig's windows-gnu PDB and import library) stays
    out of the FMU's binaries/ folder: each library is linked in a folder of its own."""
    from fmu_build.cgen import toolchain

    zig = tmp_path / "zig"
    zig.write_text(FAKE_ZIG)
    zig.chmod(0o755)
    monkeypatch.setattr(toolchain, "zig_command", lambda: (str(zig), "cc"))
    real = shutil.which
    monkeypatch.setattr(toolchain.shutil, "which", lambda name, **k: None if name == toolchain.MINGW else real(name, **k))
    (tmp_path / "m.c").write_text("int x;\n")
    target, = toolchain.parse_platforms("win64")
    assert target.compiler()[:4] == [str(zig), "cc", "-target", "x86_64-windows-gnu"]
    written = toolchain.write_binaries([tmp_path / "m.c"], tmp_path / "fmu", "Model", [target])
    assert written == [tmp_path / "fmu" / "binaries" / "win64" / "Model.dll"]
    assert sorted(p.name for p in (tmp_path / "fmu").rglob("*") if p.is_file()) == ["Model.dll"]
    assert written[0].read_bytes() == b"MZ"
