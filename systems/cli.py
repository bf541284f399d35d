"""The `ptes` command line."""
from __future__ import annotations

import argparse
import sys

from . import __version__


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ptes", description="KHV prescribed-time Newton extremum seeking")
    ap.add_argument("--version", action="version", version=f"ptes {__version__}")
    ap.add_subparsers(dest="command")
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.command is None:
        ap.print_help()
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
