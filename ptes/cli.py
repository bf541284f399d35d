"""The `ptes` entry point: the study commands (ptes.simulate_commands) and the FMU ones
(ptes.fmu_commands), on top of blocks, systems and fmu_build.

The shared pieces (NAME=VALUE parsing, the progress bar, output checks, error handling) are
in systems.studies.cli_tools, the summary and plot in blocks.result.
"""
from __future__ import annotations

import argparse
import sys

from ptes import fmu_commands, probe_command, simulate_commands
from systems import __version__
from systems.studies.cli_tools import run


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ptes", description="KHV prescribed-time Newton extremum seeking")
    ap.add_argument("--version", action="version", version=f"ptes {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    simulate_commands.register(sub)
    fmu_commands.register(sub)
    probe_command.register(sub)
    return ap


def main(argv=None) -> int:
    """The `ptes` command (pyproject's console script)."""
    from blocks.engine.backends import BackendUnavailable
    from fmu_build.cgen.probing import CModelError
    from fmu_build.cgen.toolchain import CBuildError
    from fmu_build.python_build import BuildError
    from fmu_build.host.master import CoSimError

    return run(build_parser(), argv,
               errors=(BuildError, CModelError, CBuildError, CoSimError, KeyError, BackendUnavailable))


if __name__ == "__main__":
    sys.exit(main())
