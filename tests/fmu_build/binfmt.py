"""What a shared library needs and exports: ELF (binutils' readelf), PE (binutils' objdump -p)
and Mach-O, thin or fat (read here: the header, the load commands and the export trie)."""
from __future__ import annotations

import re
import struct
import subprocess
from pathlib import Path


def _run(*cmd) -> str:
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


def elf(path: Path) -> dict:
    """machine, needed libraries, exported symbols, the GLIBC versions it references, and the
    section names."""
    header = _run("readelf", "-h", "-W", str(path))
    sections = _run("readelf", "-S", "-W", str(path))
    dynamic = _run("readelf", "-d", "-W", str(path))
    syms = _run("readelf", "--dyn-syms", "-W", str(path))
    versions = _run("readelf", "-V", "-W", str(path))
    exports = []
    for line in syms.splitlines():
        f = line.split()
        if len(f) >= 8 and f[0].endswith(":") and f[6] != "UND" and f[4] in ("GLOBAL", "WEAK") and f[5] == "DEFAULT":
            exports.append(f[7].split("@")[0])
    return {"type": re.search(r"Type:\s+(\w+)", header).group(1),
            "machine": re.search(r"Machine:\s+(.+)", header).group(1).strip(),
            "needed": re.findall(r"\(NEEDED\).*\[(.*)\]", dynamic),
            "exports": sorted(exports),
            "glibc": sorted({tuple(map(int, v.split("."))) for v in re.findall(r"Name: GLIBC_([\d.]+)", versions)}),
            "sections": re.findall(r"^\s*\[\s*\d+\]\s+(\S+)", sections, re.M)}


def pe(path: Path) -> dict:
    """format, whether it is a DLL, imported DLLs, exported names, the section names and the
    header's timestamp."""
    text = _run("objdump", "-p", str(path))
    headers = _run("objdump", "-h", str(path))
    data = Path(path).read_bytes()
    table = text.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0] if "[Ordinal/Name Pointer] Table" in text else ""
    chars = re.search(r"^Characteristics\s+0x([0-9a-f]+)", text, re.M)
    return {"format": re.search(r"file format (\S+)", text).group(1),
            "dll": bool(int(chars.group(1), 16) & 0x2000),
            "imports": re.findall(r"DLL Name: (\S+)", text),
            "exports": sorted(re.findall(r"^\s*\[\s*\d+\]\s+(\S+)", table, re.M)),
            "sections": re.findall(r"^\s*\d+\s+(\S+)\s+[0-9a-f]{8}", headers, re.M),
            "timestamp": struct.unpack_from("<I", data, struct.unpack_from("<I", data, 0x3C)[0] + 8)[0]}


CPU = {0x01000007: "x86_64", 0x0100000C: "arm64"}
MH_DYLIB = 6
LC_LOAD_DYLIB, LC_LOAD_WEAK_DYLIB, LC_REEXPORT_DYLIB = 0xC, 0x80000018, 0x8000001F
LC_VERSION_MIN_MACOSX, LC_BUILD_VERSION, PLATFORM_MACOS = 0x24, 0x32, 1
LC_DYLD_INFO, LC_DYLD_INFO_ONLY, LC_DYLD_EXPORTS_TRIE = 0x22, 0x80000022, 0x80000033
LC_CODE_SIGNATURE = 0x1D
LC_ID_DYLIB, LC_SEGMENT_64 = 0xD, 0x19


def macho_slices(data: bytes) -> list:
    """The thin images of a Mach-O file: itself, or the slices of a fat (universal) file."""
    if struct.unpack_from(">I", data)[0] == 0xCAFEBABE:
        n = struct.unpack_from(">I", data, 4)[0]
        return [data[off:off + size] for _, _, off, size, _ in
                (struct.unpack_from(">iiIII", data, 8 + 20 * k) for k in range(n))]
    return [data]


def _uleb(data: bytes, p: int) -> tuple:
    value = shift = 0
    while True:
        b = data[p]
        p += 1
        value |= (b & 0x7F) << shift
        shift += 7
        if b < 0x80:
            return value, p


def _export_trie(data: bytes) -> list:
    names = []

    def walk(node: int, prefix: str):
        size, p = _uleb(data, node)
        if size:
            names.append(prefix)
        p += size
        count = data[p]
        p += 1
        for _ in range(count):
            end = data.index(b"\0", p)
            edge = data[p:end].decode()
            child, p = _uleb(data, end + 1)
            walk(child, prefix + edge)

    if data:
        walk(0, "")
    return sorted(names)


def macho(image: bytes) -> dict:
    """cpu, file type, minimum macOS (the load command's name and (major, minor)), its install
    name, linked dylibs, exported symbols, its segments and whether it carries a code
    signature, of one thin 64-bit little-endian Mach-O image."""
    magic, cputype, _, filetype, ncmds = struct.unpack_from("<IiiII", image)
    if magic != 0xFEEDFACF:
        raise ValueError(f"not a 64-bit Mach-O image (magic {magic:#x})")
    info = {"cpu": CPU.get(cputype, hex(cputype)), "filetype": filetype, "min_os": [], "dylibs": [],
            "exports": [], "signed": False, "install_name": None, "segments": []}
    p = 32
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", image, p)
        if cmd in (LC_LOAD_DYLIB, LC_LOAD_WEAK_DYLIB, LC_REEXPORT_DYLIB):
            off = struct.unpack_from("<I", image, p + 8)[0]
            info["dylibs"].append(image[p + off:p + size].split(b"\0", 1)[0].decode())
        elif cmd == LC_ID_DYLIB:
            off = struct.unpack_from("<I", image, p + 8)[0]
            info["install_name"] = image[p + off:p + size].split(b"\0", 1)[0].decode()
        elif cmd == LC_SEGMENT_64:
            info["segments"].append(image[p + 8:p + 24].rstrip(b"\0").decode())
        elif cmd == LC_VERSION_MIN_MACOSX:
            v = struct.unpack_from("<I", image, p + 8)[0]
            info["min_os"].append(("LC_VERSION_MIN_MACOSX", (v >> 16, (v >> 8) & 0xFF)))
        elif cmd == LC_BUILD_VERSION:
            plat, v = struct.unpack_from("<II", image, p + 8)
            if plat == PLATFORM_MACOS:
                info["min_os"].append(("LC_BUILD_VERSION", (v >> 16, (v >> 8) & 0xFF)))
        elif cmd in (LC_DYLD_INFO, LC_DYLD_INFO_ONLY):
            off, n = struct.unpack_from("<II", image, p + 40)
            info["exports"] = _export_trie(image[off:off + n])
        elif cmd == LC_CODE_SIGNATURE:
            info["signed"] = True
        elif cmd == LC_DYLD_EXPORTS_TRIE:
            off, n = struct.unpack_from("<II", image, p + 8)
            info["exports"] = _export_trie(image[off:off + n])
        p += size
    return info
