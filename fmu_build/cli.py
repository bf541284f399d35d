"""The `ptes` entry point: the systems commands (systems.cli) and the FMU ones below.

    ptes fmu build [--target python|c] [--out DIR] [--dim N] [--with-ref] [--jobs J]
    ptes cosim --controller F.fmu --plant F.fmu [--t-end S] [--step S] [--out FILE.csv] [--plot FILE.png]
    ptes cosim --ssp FILE.ssp [...]
    ptes fmu verify FILE.fmu [--ref FILE_ref.csv] [--rtol R]
    ptes demo --out DIR

It sits on top of the three packages (fmu_build imports systems, which imports
blocks); the shared pieces (NAME=VALUE parsing, the progress bar, output checks,
error handling) are in systems.cli_tools, the summary and plot in blocks.result.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from systems import __version__
from systems import cli as systems_cli
from systems.cli_tools import check_output_path, parse_assignments, progress_bar, run, write_outputs


def cmd_fmu_build(args) -> int:
    from .build import build_all

    log = (lambda m: None) if args.quiet else print
    if args.target == "c":
        from .c_build import build_all_c

        paths = build_all_c(args.out, dim=args.dim, names=args.model or None, log=log)
        if args.with_ref:
            from .crosscheck import write_reference
            for p in [q for q in paths if q.suffix == ".fmu"]:
                for f in write_reference(p):
                    log(f"wrote {f}")
        return 0
    build_all(args.out, dim=args.dim, with_ref=args.with_ref, jobs=args.jobs, names=args.model or None,
              log=log)
    return 0


def cmd_fmu_verify(args) -> int:
    from .verify import verify

    return verify(args.fmu, args.ref, args.rtol)


def _experiment(path) -> tuple:
    from fmpy import read_model_description

    ex = read_model_description(str(path)).defaultExperiment
    if ex is None:
        return 0.0, None, None
    f = lambda v: None if v is None else float(v)
    return f(ex.startTime) or 0.0, f(ex.stopTime), f(ex.stepSize)


def run_cosim(controller=None, plant=None, ssp=None, t_end=None, step=None, record_every=0.01,
              sets=None, progress=False):
    """Co-simulate controller + plant (or an SSP); returns the Result, its columns in the
    `ptes simulate` layout (theta_hat, z, Gamma, H_hat, y, theta) for a controller-plant loop."""
    from blocks.result import Result

    from .master import CoSimError, controller_plant, from_ssp, ptes_columns

    if ssp:
        if controller or plant:
            raise CoSimError("give either --ssp or --controller/--plant, not both")
        sim, (t0, t1, h) = from_ssp(ssp, sets)
    else:
        if not (controller and plant):
            raise CoSimError("give --controller F.fmu and --plant F.fmu (or --ssp FILE.ssp)")
        sim = controller_plant(controller, plant, sets)
        t0, t1, h = _experiment(controller)
    t_end = t_end if t_end is not None else (t1 if t1 is not None else 100.0)
    step = step if step is not None else (h if h is not None else 1e-4)
    if not (isinstance(step, (int, float)) and 0.0 < step < math.inf):
        raise CoSimError(f"--step = {step!r} must be a finite number > 0")
    if record_every is not None and not (0.0 < record_every < math.inf):
        raise CoSimError(f"--record-every = {record_every!r} must be a finite number > 0")
    every = max(1, int(round(record_every / step))) if record_every else 1
    res = sim.run(t_end, step, t_start=t0 or 0.0, every=every, progress=progress)
    if any(n.startswith("ctrl.") for n in res.columns):
        res = Result(res.t, ptes_columns(res), res.meta)
    res.meta.update(prescribed_times(sim))
    return res


def prescribed_times(sim) -> dict:
    """meta entries 'settle' (and 'notes') for a loop of a KHV controller FMU: the parameter set
    is rebuilt from the FMUs' parameter values (starts and the values set), so the times are
    those this run meets (start_delay included, and a caveat for a 'hold' plant)."""
    from systems.params import ScalarKHV
    from systems.scenarios import settle_marks

    from .models import collect, get_spec

    def values(inst):
        f = sim.fmus[inst]
        spec = get_spec(f.md.modelName)
        vals = {v.name: v.start for v in spec.parameters}
        vals.update({k.split(".", 1)[1]: v for k, v in sim.parameters.items() if k.startswith(inst + ".")})
        return spec, collect(spec, vals)

    ctrl = [n for n, f in sim.fmus.items() if f.md.modelName == "PTESController"]
    plants = [n for n, f in sim.fmus.items() if f.md.modelName == "DelayedQuadraticMap"]
    if len(ctrl) != 1:
        return {}
    try:
        _, c = values(ctrl[0])
        hist = values(plants[0])[1].get("map_history", "paper") if len(plants) == 1 else "paper"
        p = ScalarKHV(**{k: (tuple(v) if k in ("zeta0", "xi0") else v) for k, v in c.items()
                         if k not in ("dt", "input_mode")}, map_history=str(hist))
    except (KeyError, ValueError):
        return {}
    return {"settle": settle_marks(p), "notes": [p.settle_caveat] if p.settle_caveat else []}


def cmd_cosim(args) -> int:
    check_output_path("--out", args.out)
    check_output_path("--plot", args.plot)
    bar = progress_bar("cosim", args.quiet)
    try:
        res = run_cosim(args.controller, args.plant, args.ssp, args.t_end, args.step, args.record_every,
                        parse_assignments(args.set, qualified=True), bar)
    finally:
        if bar is not None:
            bar.close()
    res.meta["title"] = "co-simulation " + (Path(args.ssp).name if args.ssp else
                                            f"{Path(args.controller).name} + {Path(args.plant).name}")
    write_outputs(res, args.out, args.plot, args.quiet)
    return 0


def cmd_demo(args) -> int:
    from .build import build_all

    out = Path(args.out)
    fmu_dir = out / "fmu"
    log = (lambda m: None) if args.quiet else print
    t0 = time.perf_counter()
    build_all(fmu_dir, dim=2, log=log)
    bar = progress_bar("cosim", args.quiet)
    try:
        res = run_cosim(fmu_dir / "PTESController.fmu", fmu_dir / "DelayedQuadraticMap.fmu",
                        t_end=args.t_end, step=args.step, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    res.meta["title"] = "KHV PT-ES, scalar paper example, co-simulated FMUs"
    csv, png = out / "cosim_scalar.csv", out / "cosim_scalar.png"
    write_outputs(res, csv, png, args.quiet)
    if not args.quiet:
        print(f"wrote {csv}\nwrote {png}\n({time.perf_counter() - t0:.0f} s in all)")
    return 0


def register(sub) -> None:
    """Add the FMU subcommands to the `ptes` subparsers."""
    fmu = sub.add_parser("fmu", help="build the FMI 2.0 co-simulation FMUs")
    fsub = fmu.add_subparsers(dest="fmu_command", metavar="FMU_COMMAND", required=True)
    b = fsub.add_parser("build", help="build the FMUs and KHVClosedLoop.ssp",
                        description="Build PTESController, PTESController_n<N>, DelayedQuadraticMap, "
                                    "DelayedQuadraticMap_n<N>, ExpNewtonController and KHVClosedLoop.ssp.")
    b.add_argument("--target", choices=("python", "c"), default="python",
                   help="python: pythonfmu FMUs (default); c: standalone C FMUs, no Python inside "
                        "(docs/fmu.md section 10)")
    b.add_argument("--out", default="dist/fmu", metavar="DIR", help="output folder (default dist/fmu)")
    b.add_argument("--dim", type=int, default=2, metavar="N", help="size of the multivariable FMUs (default 2)")
    b.add_argument("--with-ref", action="store_true",
                   help="also write FMI Cross-Check reference results next to each FMU")
    b.add_argument("--model", action="append", default=[], metavar="NAME",
                   help="build only this model (repeatable); also HammersteinPlant, WienerPlant, "
                        "PTESController_n<N>, DelayedQuadraticMap_n<N>")
    b.add_argument("--jobs", type=int, default=2, metavar="J", help="parallel builds (default 2)")
    b.add_argument("--quiet", action="store_true")
    b.set_defaults(func=cmd_fmu_build)
    v = fsub.add_parser("verify", help="fmpy validate an FMU and compare a replay with its reference",
                        description="Runs fmpy's validation, replays the FMU as FILE_ref.opt says (inputs: "
                                    "FILE_in.csv next to it, if present) and prints the largest deviation of "
                                    "each output from FILE_ref.csv. Exit 1 on a validation problem or a "
                                    "relative deviation > rtol.")
    v.add_argument("fmu", metavar="FILE.fmu", help="the FMU (either kind)")
    v.add_argument("--ref", default=None, metavar="FILE_ref.csv",
                   help="the reference result (default: FILE_ref.csv next to the FMU)")
    v.add_argument("--rtol", type=float, default=None, metavar="R",
                   help="largest relative deviation accepted (default: RelTol of FILE_ref.opt)")
    v.set_defaults(func=cmd_fmu_verify)

    c = sub.add_parser("cosim", help="co-simulate a controller FMU and a plant FMU (or an SSP)",
                       description="Fixed-step Jacobi co-simulation over fmpy (see fmu_build/master.py).")
    c.add_argument("--controller", metavar="F.fmu", help="controller FMU (input y, output theta)")
    c.add_argument("--plant", metavar="F.fmu", help="plant FMU (input theta, output y)")
    c.add_argument("--ssp", metavar="FILE.ssp", help="an SSP 1.0 archive instead of the two FMUs")
    c.add_argument("--t-end", type=float, default=None, metavar="S",
                   help="final time (default: the SSP's or the controller's default experiment)")
    c.add_argument("--step", type=float, default=None, metavar="S",
                   help="communication step (default: the default experiment's, 1e-4)")
    c.add_argument("--record-every", type=float, default=0.01, metavar="S",
                   help="time between CSV rows (s, rounded to a multiple of the step; default 0.01)")
    c.add_argument("--set", action="append", default=[], metavar="INST.NAME=VALUE",
                   help="set an FMU parameter, e.g. ctrl.input_mode=hold or plant.D=4")
    c.add_argument("--out", default=None, metavar="FILE.csv", help="write the CSV ('-': stdout)")
    c.add_argument("--plot", default=None, metavar="FILE.png", help="plot theta_hat, Gamma and y")
    c.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    c.set_defaults(func=cmd_cosim)

    d = sub.add_parser("demo", help="build the FMUs and co-simulate the scalar paper example",
                       description="Builds the FMUs into DIR/fmu and co-simulates PTESController + "
                                   "DelayedQuadraticMap over 0-100 s; writes DIR/cosim_scalar.csv/.png.")
    d.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    d.add_argument("--t-end", type=float, default=None, metavar="S", help="final time (default 100 s)")
    d.add_argument("--step", type=float, default=None, metavar="S", help="communication step (default 1e-4 s)")
    d.add_argument("--quiet", action="store_true")
    d.set_defaults(func=cmd_demo)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ptes", description="KHV prescribed-time Newton extremum seeking")
    ap.add_argument("--version", action="version", version=f"ptes {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    systems_cli.register(sub)
    register(sub)
    return ap


def main(argv=None) -> int:
    """The `ptes` command (pyproject's console script)."""
    from .build import BuildError
    from .master import CoSimError

    return run(build_parser(), argv, errors=(BuildError, CoSimError, KeyError))


if __name__ == "__main__":
    sys.exit(main())
