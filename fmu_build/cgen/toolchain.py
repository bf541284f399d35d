"""Targets, compilers and flags of the C FMUs' binaries (``ptes fmu build --target c --platforms``).

Five desktop platforms, each with its FMI 3.0 folder (``binaries/x86_64-linux``) and its
FMI 2.0 folder (``binaries/linux64``; FMI 2.0 names no aarch64-linux folder, and its darwin64
binary is universal: the x86_64 and arm64 slices in one fat Mach-O file). ``native`` is the
host's platform built with the host's C compiler, found as the C backend finds it
(``blocks.engine.backends.c_compiler_command``: $CC, cc, gcc, clang, zig): fast, and the binary
needs the host's C library version (zig builds it for the platform's minimum below). Every
other platform is cross-compiled with ``zig cc`` (the PyPI package ziglang, extra ``cross``)
at the minimum OS versions below, or for win64 with Debian's mingw where it is installed
(faster: zig builds the MinGW C runtime on its first windows build, minutes).

Every binary is a release build, the same bytes from the same sources (``release_flags``): no
debug information, no build folder in it (``-ffile-prefix-map``), stripped symbol tables, no
PE timestamp, a fixed DLL image base, the Mach-O install name ``@rpath/<Model>.dylib``; zig's
windows-gnu import library and PDB are not kept. Sanitizer or ``-g`` builds (``extra``) keep
their symbols.
"""
from __future__ import annotations

import os
import platform as _host
import shutil
import struct
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from blocks.engine.backends import GET_C, c_compiler_command, is_zig, zig_command

CFLAGS = ["-std=c99", "-O2", "-fno-fast-math", "-fno-math-errno", "-ffp-contract=off", "-fvisibility=hidden"]
WARN = ["-pedantic", "-Wall", "-Wextra", "-Werror"]
MINGW = "x86_64-w64-mingw32-gcc"
ZIG_HINT = "pip install 'khv-ptes[cross]' (the PyPI package ziglang)"


class CBuildError(RuntimeError):
    pass


@dataclass(frozen=True)
class Platform:
    name: str              # the FMI 3.0 platform tuple: binaries/<name>
    fmi2: str | None       # the FMI 2.0 folder (None: FMI 2.0 names none)
    zig_target: str        # zig cc -target, with the minimum OS version
    min_os: str            # what the binary needs at least
    debian_cc: str | None = None   # a Debian cross compiler used instead of zig where installed

    @property
    def system(self) -> str:
        return self.name.split("-")[1]

    @property
    def suffix(self) -> str:
        return {"linux": ".so", "windows": ".dll", "darwin": ".dylib"}[self.system]

    def folder(self, fmi: int) -> str | None:
        """binaries/<folder> of this platform in an FMI ``fmi`` FMU."""
        return self.name if fmi == 3 else self.fmi2


PLATFORMS = {p.name: p for p in (
    Platform("x86_64-linux", "linux64", "x86_64-linux-gnu.2.17", "glibc >= 2.17"),
    Platform("aarch64-linux", None, "aarch64-linux-gnu.2.17", "glibc >= 2.17"),
    Platform("x86_64-windows", "win64", "x86_64-windows-gnu", "msvcrt.dll", debian_cc=MINGW),
    Platform("x86_64-darwin", "darwin64", "x86_64-macos.10.13", "macOS >= 10.13"),
    Platform("aarch64-darwin", "darwin64", "aarch64-macos.11.0", "macOS >= 11.0"),
)}


def host_platform() -> Platform:
    """The platform this process runs on (what ``native`` builds)."""
    arch = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(
        _host.machine().lower())
    system = {"linux": "linux", "darwin": "darwin", "win32": "windows"}.get(sys.platform)
    p = PLATFORMS.get(f"{arch}-{system}")
    if p is None:
        raise CBuildError(f"native: this host ({_host.machine()}, {sys.platform}) is none of the platforms "
                          f"{', '.join(PLATFORMS)}")
    return p


@dataclass(frozen=True)
class Target:
    """One binary to build: a platform, with the host's cc (native) or the cross toolchain."""
    platform: Platform
    native: bool = False

    @property
    def label(self) -> str:
        return f"native {self.platform.name}" if self.native else f"{self.platform.name}: {self.platform.min_os}"

    def describe(self) -> str:
        """The label and the compiler, as the build log names them."""
        cmd = self.compiler()
        return f"{self.label}, {'zig cc' if is_zig(cmd) else os.path.basename(cmd[0])}"

    def compiler(self) -> list:
        """The compiler command (CBuildError naming what to install when it is missing). zig
        always gets the platform's target: its own default is this machine's CPU."""
        if self.native:
            cmd = c_compiler_command()
            if cmd is None:
                raise CBuildError(f"{self.label} needs a C compiler and none was found ($CC, cc, gcc, clang "
                                  f"or the ziglang package): install {GET_C}. With the `cross` extra, zig "
                                  "also builds the other platforms, e.g. `--platforms linux64` (glibc 2.17)")
        else:
            cmd = (self.platform.debian_cc,) if self.platform.debian_cc and shutil.which(self.platform.debian_cc) \
                else zig_command()
            if cmd is None:
                raise CBuildError(f"building {self.platform.name} needs zig: {ZIG_HINT}"
                                  + (f", or Debian's {self.platform.debian_cc}" if self.platform.debian_cc else ""))
        return [*cmd, "-target", self.platform.zig_target] if is_zig(cmd) else list(cmd)

    def flags(self, name: str, source_dirs, extra=()) -> tuple:
        """(flags before the sources, libraries and linker flags after them) of the library
        ``name``: position-independent code and libm on Linux and macOS; on Windows, libm is in
        the C runtime and mingw's libgcc is linked statically (no libgcc DLL to ship). Then
        ``release_flags``, and ``extra`` last (a ``-g`` there wins over ``-g0``)."""
        cc = self.compiler()
        before, after = release_flags(self.platform.system, cc, name, source_dirs, extra)
        if self.platform.system == "windows":
            gnu_ld = not is_zig(cc)
            return CFLAGS + WARN + before + list(extra) + ["-shared"], (["-static-libgcc"] if gnu_ld else []) + after
        return CFLAGS + WARN + before + list(extra) + ["-fPIC", "-shared"], ["-lm"] + after


def release_flags(system: str, cc, name: str, source_dirs, extra=()) -> tuple:
    """(compile flags, link flags) that make a library the same bytes wherever it is built:
    no debug information (zig's default has it) and no build folder (``-ffile-prefix-map``:
    ``__FILE__``, and debug information that ``extra`` asks for); symbol tables stripped
    (``-s``) unless ``extra`` asks for debugging (``-g``, sanitizers); the Mach-O install name
    ``@rpath/NAME`` (not the path it was linked at); GNU ld's PE timestamp left out and its DLL
    image base fixed (by default it hashes the output path)."""
    before = ["-g0", *(f"-ffile-prefix-map={d}=." for d in source_dirs)]
    debug = any(f.startswith(("-g", "-fsanitize")) and f != "-g0" for f in extra)
    if system == "darwin":
        return before, [f"-Wl,-install_name,@rpath/{name}"]
    after = [] if debug else ["-s"]
    if system == "windows" and not is_zig(cc):
        after += ["-Wl,--no-insert-timestamp", "-Wl,--disable-auto-image-base"]
    return before, after


def parse_platforms(spec: str, fmi: int = 2) -> list:
    """The targets of ``--platforms``: ``native``, ``all`` or a comma-separated list of
    platform names in either naming (x86_64-linux or linux64; darwin64 is both macOS
    platforms) and ``native``. ValueError names an unknown or unsupported entry."""
    fmi2_names = {}
    for p in PLATFORMS.values():
        if p.fmi2:
            fmi2_names.setdefault(p.fmi2, []).append(p)
    if spec.strip() == "all":
        return [Target(p) for p in PLATFORMS.values() if p.folder(fmi)]
    targets = []
    for word in (w.strip() for w in spec.split(",")):
        if word == "native":
            found = [Target(host_platform(), native=True)]
        elif word in PLATFORMS:
            found = [Target(PLATFORMS[word])]
        elif word in fmi2_names:
            found = [Target(p) for p in fmi2_names[word]]
        else:
            names = ", ".join(["native", "all", *(n for n, p in PLATFORMS.items() if p.folder(fmi)),
                               *(fmi2_names if fmi == 2 else ())])
            raise ValueError(f"--platforms: unknown platform {word!r} (choose from {names})")
        for t in found:
            if t.platform.folder(fmi) is None:
                raise ValueError(f"--platforms: {t.platform.name} has no FMI {fmi}.0 binaries folder "
                                 f"(FMI 2.0 names {', '.join(fmi2_names)}; FMI 3.0 names {', '.join(PLATFORMS)})")
            if any(u.platform == t.platform for u in targets):
                raise ValueError(f"--platforms: {t.platform.name} is named twice in {spec!r}")
            targets.append(t)
    return targets


def as_targets(platforms, fmi: int = 2) -> list:
    """The targets of a ``--platforms`` value, or ``platforms`` itself when it is a list of them."""
    return parse_platforms(platforms, fmi) if isinstance(platforms, str) else list(platforms)


def check_toolchains(targets) -> None:
    """CBuildError before any build when a target's compiler is missing."""
    for t in targets:
        t.compiler()


def compile_library(sources: list, out: Path, target: Target | None = None, extra=()) -> Path:
    """Compile the FMU sources (the .c files; the headers next to them) into one shared library
    for ``target`` (None: native); ``extra``: more flags, e.g. sanitizers. It is linked in a
    folder of its own and moved to ``out``: what else the linker writes (zig's windows-gnu
    import library and PDB) stays out of the FMU."""
    target = target or Target(host_platform(), native=True)
    cfiles = [str(s) for s in sources if str(s).endswith(".c")]
    folders = sorted({str(Path(s).parent) for s in cfiles})
    flags, libs = target.flags(out.name, folders, extra)
    with tempfile.TemporaryDirectory(prefix="ptes_link_") as tmp:
        linked = Path(tmp) / out.name
        cmd = [*target.compiler(), *flags, *(f"-I{d}" for d in folders), "-o", str(linked), *cfiles, *libs]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise CBuildError(f"{target.label}: {' '.join(cmd)} failed:\n{res.stderr[-4000:]}")
        shutil.move(linked, out)
    return out


def fat_macho(slices: list) -> bytes:
    """A universal (fat) Mach-O file of thin Mach-O images, as lipo writes it."""
    align = 14                                        # 16 KiB: the arm64 page
    header = struct.pack(">II", 0xCAFEBABE, len(slices))
    offset, entries, body = 1 << align, [], b""
    for image in slices:
        cputype, cpusubtype = struct.unpack_from("<ii", image, 4)
        entries.append(struct.pack(">iiIII", cputype, cpusubtype, offset, len(image), align))
        pad = (-len(image)) % (1 << align)
        body += image + b"\0" * pad
        offset += len(image) + pad
    head = header + b"".join(entries)
    return head + b"\0" * ((1 << align) - len(head)) + body


def write_binaries(sources: list, root: Path, model: str, targets: list, fmi: int = 2, extra=(),
                   log=lambda m: None) -> list:
    """Build ``root/binaries/<folder>/<model><suffix>`` for each target, the compilers side by
    side; the two macOS platforms of FMI 2.0's darwin64 go into one fat file. Returns the
    files written."""
    folders = {}
    for t in targets:
        folders.setdefault(t.platform.folder(fmi), []).append(t)
    with tempfile.TemporaryDirectory(prefix="ptes_slices_") as tmp:
        jobs = []
        for folder, group in folders.items():
            name = f"{model}{group[0].platform.suffix}"
            dest = root / "binaries" / folder / name
            dest.parent.mkdir(parents=True, exist_ok=True)
            for t in group:                          # a slice of a fat file: its own dylib id <model>.dylib
                out = dest if len(group) == 1 else Path(tmp) / t.platform.name / name
                out.parent.mkdir(exist_ok=True)
                jobs.append((t, out))
        with ThreadPoolExecutor(max_workers=max(1, min(len(jobs), os.cpu_count() or 1))) as pool:
            list(pool.map(lambda job: compile_library(sources, job[1], job[0], extra), jobs))
        written = []
        for folder, group in folders.items():
            dest = root / "binaries" / folder / f"{model}{group[0].platform.suffix}"
            if len(group) > 1:
                dest.write_bytes(fat_macho([(Path(tmp) / t.platform.name / dest.name).read_bytes() for t in group]))
            log(f"{model}: binaries/{folder}/{dest.name} ({'; '.join(t.describe() for t in group)})")
            written.append(dest)
    return written
