"""The kernel's compiler flags mean what c_compiler says: no errno, so libm's pure functions are
pure to the compiler (sqrt one instruction, sin of one argument computed once)."""
import platform
import re
import subprocess

import pytest

from blocks.engine import c_compiler
from fmu_build.cgen import toolchain

SOURCE = """#include <math.h>
double root(double x) { return sqrt(x); }
double twice(double x) { return sin(x) + sin(x); }
"""


def _assembly(tmp_path, flags) -> str:
    try:
        cc, _ident = c_compiler.compiler()
    except c_compiler.CCompilerError:
        pytest.skip("no C compiler")
    src = tmp_path / "f.c"
    src.write_text(SOURCE)
    flags = [f for f in flags if f not in ("-shared", "-fPIC")]
    subprocess.run([*cc, *flags, "-S", "-o", str(tmp_path / "f.s"), str(src)], check=True)
    return (tmp_path / "f.s").read_text()


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="reads x86-64 assembly")
@pytest.mark.parametrize("flags", [c_compiler.CFLAGS, toolchain.CFLAGS], ids=["kernel", "fmu"])
def test_libm_functions_are_pure_under_the_flags(tmp_path, flags):
    asm = _assembly(tmp_path, flags)
    calls = re.findall(r"\b(?:call|jmp)\w*\s+(\w+)", asm)
    assert "sqrt" not in " ".join(calls), f"sqrt is called (errno is on): {calls}"
    assert sum(c.startswith("sin") for c in calls) == 1, f"sin(x) + sin(x) calls sin more than once: {calls}"


def test_the_errno_flag_follows_no_fast_math():
    """-fno-fast-math turns errno back on: the flag that turns it off must come after it."""
    for flags in (c_compiler.CFLAGS, toolchain.CFLAGS):
        assert flags.index("-fno-math-errno") > flags.index("-fno-fast-math")
