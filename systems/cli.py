"""The `ptes` command line.

    ptes simulate SCENARIO [--set NAME=VALUE]... [--t-end S] [--dt S] [--record-every S]
                  [--out FILE.csv] [--plot FILE.png] [--quiet]
    ptes figures --out DIR [--dt S] [--quiet]
    ptes scenarios

Every subcommand is a subparser with ``set_defaults(func=handler)``; main dispatches
``args.func(args)``. fmu_build.cli.register(subparsers), when that module exists,
adds the FMU subcommands the same way. Invalid input (a ValueError from the
validation) exits with status 2 and the message, without a traceback.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__

SCENARIO_NAMES = ("scalar", "scalar-exp", "multivar", "multivar-exp", "alt", "integrator",
                  "averaged", "averaged-exp")


# --- --set NAME=VALUE -------------------------------------------------------------
def parse_value(text: str, name: str):
    """'0.5' -> 0.5; '-2,-2,-2,-4' -> [-2.0, -2.0, -2.0, -4.0] (row-major for matrices)."""
    parts = [s.strip() for s in text.split(",")]
    try:
        vals = [float(s) for s in parts]
    except ValueError:
        raise ValueError(f"--set {name}={text}: {text!r} is not a number or a comma-separated "
                         "list of numbers") from None
    return vals[0] if len(vals) == 1 else vals


def parse_sets(items) -> dict:
    out = {}
    for item in items or []:
        name, eq, value = item.partition("=")
        name = name.strip()
        if not eq or not name or not value.strip():
            raise ValueError(f"--set {item!r} must read NAME=VALUE (for example --set T_star=45 "
                             "or --set H_star=-2,-2,-2,-4)")
        if name in out:
            raise ValueError(f"--set {name} is given twice")
        out[name] = parse_value(value, name)
    return out


# --- progress ---------------------------------------------------------------------
class Progress:
    """A one-line progress bar on stderr, redrawn at most 10 times a second."""

    def __init__(self, label: str, width: int = 30):
        self.label, self.width = label, width
        self.start = time.perf_counter()
        self.last = -1.0

    def __call__(self, t: float, t_end: float):
        now = time.perf_counter()
        if now - self.last < 0.1 and t < t_end:
            return
        self.last = now
        frac = min(max(t / t_end, 0.0), 1.0)
        done = int(round(frac * self.width))
        elapsed = now - self.start
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        sys.stderr.write(f"\r{self.label} [{'#' * done}{'-' * (self.width - done)}] "
                         f"{100 * frac:5.1f}%  t = {t:.4g}/{t_end:.4g} s  eta {eta:4.0f} s ")
        sys.stderr.flush()

    def close(self):
        sys.stderr.write("\n")
        sys.stderr.flush()


def check_output_path(option: str, path) -> None:
    """Fail before any work when an output file could not be written (names the option)."""
    if not path or str(path) == "-":
        return
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a folder, not a file name")
    if not folder.is_dir():
        raise ValueError(f"{option} {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"{option} {path}: the folder {folder} is not writable")


def join_negative_values(argv: list) -> list:
    """``--dt -1e-4`` -> ``--dt=-1e-4``: argparse would take -1e-4 for an option and report a
    missing value instead of letting the validation name the bad number."""
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a.startswith("--") and "=" not in a and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            try:
                float(argv[i + 1])
            except ValueError:
                pass
            else:
                out.append(f"{a}={argv[i + 1]}")
                i += 2
                continue
        out.append(a)
        i += 1
    return out


def progress_wanted(quiet: bool) -> bool:
    return not quiet and sys.stdout.isatty() and sys.stderr.isatty()


# --- handlers -----------------------------------------------------------------------
def cmd_simulate(args) -> int:
    from .output import write_csv
    from .scenarios import get, simulate

    sc = get(args.scenario)
    p = sc.make_params(**parse_sets(args.set))
    check_output_path("--out", args.out)
    check_output_path("--plot", args.plot)
    bar = Progress(f"ptes simulate {sc.name}") if progress_wanted(args.quiet) else None
    t0 = time.perf_counter()
    try:
        run = simulate(sc, p, t_end=args.t_end, dt=args.dt, record_every=args.record_every,
                       progress=bar)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    if args.out:
        write_csv(args.out, run.t, run.columns)
    if args.plot:
        from .figures import plot_run
        plot_run(sc, run, args.plot)
    if not args.quiet and args.out != "-":
        print(summary(sc, run, wall))
    return 0


def summary(sc, run, wall: float) -> str:
    p = run.params
    lines = [f"{sc.name}: {sc.description}",
             f"  t_end = {run.t[-1]:g} s, dt = {run.dt:g} s, {run.t.size} rows, {wall:.1f} s wall"]
    T = getattr(p, "T", None)
    if T is not None:
        lines.append(f"  T = {T:.6g} s" + (f", T* = {p.T_star:.6g} s" if getattr(p, "T_star", None) else ""))
    settle = getattr(p, "settle", None)
    if settle is not None:
        lines.append(f"  prescribed: Gamma, H_hat from {settle.hessian:.6g} s; theta_hat from "
                     f"{settle.theta:.6g} s; y from {settle.output:.6g} s")
    for name, v in run.columns.items():
        lines.append(f"  {name}(end) = {np.array2string(np.asarray(v[-1]), precision=6)}")
    return "\n".join(lines)


def cmd_figures(args) -> int:
    from .figures import make_figures

    log = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    paths = make_figures(args.out, dt=args.dt, log=log)
    if not args.quiet:
        for path in paths:
            print(path)
    return 0


def cmd_scenarios(args) -> int:
    from .scenarios import SCENARIOS

    for sc in SCENARIOS.values():
        print(f"{sc.name:13s} {sc.description}")
        print(f"{'':13s} t_end {sc.t_end:g} s, dt {sc.dt:g} s; parameters: "
              f"{', '.join(sc.parameter_names())}")
    return 0


# --- parser -------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ptes", description="KHV prescribed-time Newton extremum seeking")
    ap.add_argument("--version", action="version", version=f"ptes {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    sim = sub.add_parser("simulate", help="run one scenario, write CSV / PNG",
                         description="Run a scenario (defaults: the paper's examples).")
    sim.add_argument("scenario", metavar="SCENARIO", choices=SCENARIO_NAMES,
                     help="one of: " + ", ".join(SCENARIO_NAMES))
    sim.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="override a parameter (T_star, D, a, omega, zeta0, xi0, theta0, z0, "
                          "Gamma0, theta_star, H_star, y_star, c, K, w_r, T, ...); vectors and "
                          "matrices comma-separated row-major, e.g. H_star=-2,-2,-2,-4")
    sim.add_argument("--t-end", type=float, default=None, metavar="S", help="final time (s)")
    sim.add_argument("--dt", type=float, default=None, metavar="S", help="RK4 step (s)")
    sim.add_argument("--record-every", type=float, default=None, metavar="S",
                     help="time between CSV rows (s, rounded to a multiple of dt; default 0.01)")
    sim.add_argument("--out", default=None, metavar="FILE.csv", help="write the CSV ('-': stdout)")
    sim.add_argument("--plot", default=None, metavar="FILE.png", help="plot the recorded signals")
    sim.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    sim.set_defaults(func=cmd_simulate)

    fig = sub.add_parser("figures", help="regenerate the paper's Figures 1-7 as PNG files")
    fig.add_argument("--out", required=True, metavar="DIR", help="output folder")
    fig.add_argument("--dt", type=float, default=1e-4, metavar="S", help="RK4 step (s)")
    fig.add_argument("--quiet", action="store_true")
    fig.set_defaults(func=cmd_figures)

    lst = sub.add_parser("scenarios", help="list the scenarios and their parameters")
    lst.set_defaults(func=cmd_scenarios)

    try:
        from fmu_build import cli as fmu_cli
    except ImportError:
        fmu_cli = None
    if fmu_cli is not None and hasattr(fmu_cli, "register"):
        fmu_cli.register(sub)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    func = getattr(args, "func", None)
    if func is None:
        ap.print_help()
        return 0
    try:
        return int(func(args) or 0)
    except ValueError as exc:          # validation errors (DiagramError is a ValueError too)
        print(f"ptes: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"ptes: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("ptes: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
