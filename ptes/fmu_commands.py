"""The FMU commands of `ptes`: fmu build, fmu verify, cosim, ssp and demo.

    ptes fmu build [--target python|c] [--fmi 2|3] [--platforms native|all|LIST] [--out DIR] [--dim N]
                   [--model NAME ...] [--set NAME=VALUE ...] [--with-ref] [--jobs J]
    ptes fmu build --diagram FILE.py:FUNC --name NAME [--params FILE.py:CLASS] [--target python|c]
                   [--fmi 2|3] [--platforms ...] [--set NAME=VALUE ...] [--out DIR] [--with-ref]
    ptes cosim --controller F.fmu --plant F.fmu [--t-end S] [--step S] [--step-order ORDER]
               [--set INST.NAME=VALUE ...] [--out FILE.csv] [--plot FILE.png]
    ptes cosim [--controller F.fmu] [--plant F.fmu] [--fmu NAME=F.fmu ...] --connect FROM=TO ... [...]
    ptes cosim --ssp FILE.ssp [...]
    ptes ssp [--controller F.fmu] [--plant F.fmu] [--fmu NAME=F.fmu ...] [--connect FROM=TO ...]
             [--set INST.NAME=VALUE ...] [--t-end S] [--step S] [--name NAME] --out FILE.ssp
    ptes fmu verify FILE.fmu [--ref FILE_ref.csv] [--rtol R]
    ptes demo --out DIR
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from fmu_build.host.cosim import run_cosim
from blocks.engine.divergence import DivergenceError
from systems.studies.cli_tools import (check_input_path, check_output_path, parse_assignments, progress_bar,
                                       settle_status, write_diverged, write_outputs)


def cmd_fmu_build(args) -> int:
    from fmu_build.building import build, build_all, own_spec
    from fmu_build.cgen.toolchain import CBuildError, check_toolchains, parse_platforms

    log = (lambda m: None) if args.quiet else print
    if args.fmi == 3 and args.target != "c":
        raise ValueError("--fmi 3: FMI 3.0 FMUs are standalone C FMUs; add --target c (the pythonfmu FMUs are "
                         "FMI 2.0 only)")
    if args.platforms != "native" and args.target != "c":
        raise ValueError(f"--platforms {args.platforms} needs --target c (a pythonfmu FMU carries "
                         "pythonfmu's binary of this host)")
    targets = "native"
    if args.target == "c":
        targets = parse_platforms(args.platforms, args.fmi)
        try:
            check_toolchains(targets)                  # a missing compiler: exit 2 before any build
        except CBuildError as e:
            raise ValueError(e) from None
    names = [item.partition("=")[0].strip() for item in args.set]
    sets = parse_assignments(args.set, strings=names)
    if args.ref_input is not None and not args.with_ref:
        raise ValueError("--ref-input FILE.csv gives the inputs of the reference run: add --with-ref")
    if args.diagram is None:
        for option in ("name", "params", "ref_input"):
            if getattr(args, option) is not None:
                raise ValueError(f"--{option.replace('_', '-')} goes with --diagram FILE.py:FUNC "
                                 "(an FMU of your own diagram)")
        build_all(args.out, args.target, dim=args.dim, names=args.model, settings=sets, with_ref=args.with_ref,
                  jobs=args.jobs, platforms=targets, fmi=args.fmi, log=log)
        return 0
    if args.model:
        raise ValueError("give either --diagram FILE.py:FUNC (your own diagram) or --model NAME, not both")
    if args.name is None:
        raise ValueError("--diagram needs --name NAME: the FMU's model name (its file is NAME.fmu)")
    if args.ref_input is not None:
        check_input_path("--ref-input", args.ref_input)
    build([own_spec(args.diagram, args.name, args.params, sets)], args.target, args.out, args.with_ref,
          ssp=False, platforms=targets, fmi=args.fmi, log=log, ref_input=args.ref_input)
    return 0


def cmd_fmu_verify(args) -> int:
    from fmu_build.host.verify import verify

    return verify(args.fmu, args.ref, args.rtol)


def _warn(line: str):
    print(f"warning: {line}", file=sys.stderr)


def cmd_cosim(args) -> int:
    from fmu_build.host.wiring import parse_connections, parse_fmus

    check_output_path("--out", args.out)
    check_output_path("--plot", args.plot)
    fmus, conns = parse_fmus(args.fmu), parse_connections(args.connect)
    sets = parse_assignments(args.set, qualified=True)
    bar = progress_bar("cosim", args.quiet)

    def title():
        files = [f for f in (args.controller, args.plant) if f] + list(fmus.values())
        return "co-simulation " + (Path(args.ssp).name if args.ssp else " + ".join(Path(f).name for f in files))
    try:
        res = run_cosim(args.controller, args.plant, args.ssp, args.t_end, args.step, args.record_every,
                        sets, bar, args.step_order, fmus, conns, warn=_warn)
    except DivergenceError as exc:           # exit 3 (cli_tools.run), the records up to then kept
        if bar is not None:
            bar.close()
            bar = None
        exc.result.meta["title"] = title()
        write_diverged(exc, args.out, args.plot)
        raise
    finally:
        if bar is not None:
            bar.close()
    res.meta["title"] = title()
    write_outputs(res, args.out, args.plot, args.quiet)
    return settle_status(res, "cosim")


def cmd_ssp(args) -> int:
    from fmu_build.host.cosim import experiment
    from fmu_build.host.master import CoSimulation
    from fmu_build.host.ssp import write_ssp
    from fmu_build.host.wiring import disagreements, parse_connections, parse_fmus, system

    check_output_path("--out", args.out)
    fmus, conns = system(args.controller, args.plant, parse_fmus(args.fmu), parse_connections(args.connect))
    sets = parse_assignments(args.set, qualified=True)
    sim = CoSimulation(fmus, conns, sets)                    # the wiring checked, nothing instantiated
    for line in disagreements(sim):
        _warn(line)
    t0, t1, h = experiment(fmus)
    t_end = args.t_end if args.t_end is not None else (t1 if t1 is not None else 100.0)
    step = args.step if args.step is not None else (h if h is not None else 1e-4)
    for option, value in (("--t-end", t_end - t0), ("--step", step)):
        if not 0.0 < value < float("inf"):
            raise ValueError(f"{option} = {value!r} must be a finite number > 0" +
                             (f" (after the start time {t0!r})" if option == "--t-end" else ""))
    path = write_ssp(args.out, fmus, conns, {**sim.parameters, **sim.inputs}, (t0, t_end, step), args.name)
    if not args.quiet:
        print(f"wrote {path}")
    return 0


def cmd_demo(args) -> int:
    from fmu_build.building import build_all

    out = Path(args.out)
    fmu_dir = out / "fmu"
    log = (lambda m: None) if args.quiet else print
    t0 = time.perf_counter()
    build_all(fmu_dir, "python", dim=2, log=log)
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
    fmu = sub.add_parser("fmu", help="build the FMI 2.0 and FMI 3.0 co-simulation FMUs")
    fsub = fmu.add_subparsers(dest="fmu_command", metavar="FMU_COMMAND", required=True)
    b = fsub.add_parser("build", help="build the FMUs and KHVClosedLoop.ssp, or an FMU of your own diagram",
                        description="Build PTESController, PTESController_n<N>, DelayedQuadraticMap, "
                                    "DelayedQuadraticMap_n<N>, ExpNewtonController and KHVClosedLoop.ssp "
                                    "(or the --model ones); with --diagram FILE.py:FUNC --name NAME, the FMU "
                                    "of your own diagram (docs/own_models.md).")
    b.add_argument("--target", choices=("python", "c"), default="python",
                   help="python: pythonfmu FMUs (default); c: standalone C FMUs, no Python inside "
                        "(docs/fmu.md section 10)")
    b.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version: 2 (default) or 3 (FMI 3.0, with --target c; docs/fmu.md section 12)")
    b.add_argument("--platforms", default="native", metavar="native|all|LIST",
                   help="binaries of the C FMUs: native (this host, its C compiler; default), all (linux64, "
                        "win64, darwin64: cross-compiled, glibc 2.17, macOS 10.13/11.0) or a comma list "
                        "of linux64, win64, darwin64, x86_64-darwin, aarch64-darwin, native "
                        "(docs/fmu.md section 11)")
    b.add_argument("--out", default="dist/fmu", metavar="DIR", help="output folder (default dist/fmu)")
    b.add_argument("--dim", type=int, default=2, metavar="N", help="size of the multivariable FMUs (default 2)")
    b.add_argument("--with-ref", action="store_true",
                   help="also write FMI Cross-Check reference results next to each FMU (the engine's run; "
                        "a plant's theta around its theta_history or theta0, docs/fmu.md section 8)")
    b.add_argument("--ref-input", default=None, metavar="FILE.csv",
                   help="with --with-ref and --diagram: the reference run's inputs (a time column from 0 "
                        "to 4 s and one column per input)")
    b.add_argument("--model", action="append", default=[], metavar="NAME",
                   help="build only this model (repeatable); also HammersteinPlant, WienerPlant, "
                        "PTESController_n<N>, DelayedQuadraticMap_n<N>")
    b.add_argument("--diagram", default=None, metavar="FILE.py:FUNC",
                   help="build an FMU of your own diagram: FUNC() returns a blocks.Diagram (FUNC(params) "
                        "with --params); its exposed inputs and outputs become the FMU's")
    b.add_argument("--name", default=None, metavar="NAME", help="the model name of the --diagram FMU")
    b.add_argument("--params", default=None, metavar="FILE.py:CLASS",
                   help="the --diagram's parameter class (a dataclass declared with systems.params.declare."
                        "param): its fields become the FMU's parameters")
    b.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter's value for the build (repeatable): the start value of a tunable one; "
                        "a structural one (D > 0 or = 0, start_delay, theta bounds, noise, ...) is fixed at "
                        "it in a C FMU, e.g. --target c --set start_delay=5")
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

    c = sub.add_parser("cosim", help="co-simulate a controller FMU and a plant FMU, any FMUs, or an SSP",
                       description="Fixed-step co-simulation over fmpy, Jacobi or Gauss-Seidel (see "
                                   "fmu_build/host/master.py); the wiring is checked before the run "
                                   "(docs/fmu.md section 13).")
    _wiring_options(c)
    c.add_argument("--ssp", metavar="FILE.ssp", help="an SSP 1.0 archive instead of the FMUs")
    c.add_argument("--t-end", type=float, default=None, metavar="S",
                   help="final time (default: the SSP's or the controller's default experiment)")
    c.add_argument("--step", type=float, default=None, metavar="S",
                   help="communication step (default: the default experiment's, 1e-4)")
    c.add_argument("--record-every", type=float, default=0.01, metavar="S",
                   help="time between CSV rows (s, rounded to a multiple of the step; default 0.01)")
    c.add_argument("--step-order", default="jacobi", metavar="ORDER",
                   help="jacobi (default: all FMUs step from the outputs at t), gauss-seidel (one after "
                        "the other, in the order given), or the instances in Gauss-Seidel order, e.g. "
                        "plant,ctrl; with Gauss-Seidel set ctrl.master_order=gauss-seidel "
                        "(docs/theory.md section 11)")
    c.add_argument("--set", action="append", default=[], metavar="INST.NAME=VALUE",
                   help="set an FMU parameter, e.g. ctrl.input_mode=hold or plant.D=4, or give an "
                        "unconnected input a constant value")
    c.add_argument("--out", default=None, metavar="FILE.csv", help="write the CSV ('-': stdout)")
    c.add_argument("--plot", default=None, metavar="FILE.png", help="plot theta_hat, Gamma and y")
    c.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    c.set_defaults(func=cmd_cosim)

    w = sub.add_parser("ssp", help="write an SSP 1.0 archive of FMUs, their connections and parameter values",
                       description="Writes FILE.ssp: SystemStructure.ssd (components, connectors, "
                                   "connections, parameter values, default experiment) and the FMUs under "
                                   "resources/; read by ptes cosim --ssp, fmpy's simulate_ssp and libcosim "
                                   "(docs/fmu.md section 13). The wiring is checked first.")
    _wiring_options(w)
    w.add_argument("--set", action="append", default=[], metavar="INST.NAME=VALUE",
                   help="a parameter value (or an unconnected input's constant) stored in the SSP")
    w.add_argument("--t-end", type=float, default=None, metavar="S",
                   help="the default experiment's stop time (default: the controller's, else 100)")
    w.add_argument("--step", type=float, default=None, metavar="S",
                   help="the communication step, osp:FixedStepAlgorithm (default: the controller's, else 1e-4)")
    w.add_argument("--name", default=None, metavar="NAME", help="the system's name (default: the file's stem)")
    w.add_argument("--out", required=True, metavar="FILE.ssp", help="the archive to write")
    w.add_argument("--quiet", action="store_true")
    w.set_defaults(func=cmd_ssp)

    d = sub.add_parser("demo", help="build the FMUs and co-simulate the scalar paper example",
                       description="Builds the FMUs into DIR/fmu and co-simulates PTESController + "
                                   "DelayedQuadraticMap over 0-100 s; writes DIR/cosim_scalar.csv/.png.")
    d.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    d.add_argument("--t-end", type=float, default=None, metavar="S", help="final time (default 100 s)")
    d.add_argument("--step", type=float, default=None, metavar="S", help="communication step (default 1e-4 s)")
    d.add_argument("--quiet", action="store_true")
    d.set_defaults(func=cmd_demo)


def _wiring_options(p) -> None:
    p.add_argument("--controller", metavar="F.fmu", help="the instance ctrl (the project's: input y, output theta)")
    p.add_argument("--plant", metavar="F.fmu", help="the instance plant (the project's: input theta, output y)")
    p.add_argument("--fmu", action="append", default=[], metavar="NAME=F.fmu",
                   help="one more FMU instance named NAME (repeatable)")
    p.add_argument("--connect", action="append", default=[], metavar="FROM=TO",
                   help="an output to an input, INSTANCE.OUTPUT=INSTANCE.INPUT, e.g. ctrl.theta=plant.lambda_cmd "
                        "(repeatable; default with --controller and --plant only: ctrl.theta=plant.theta, "
                        "plant.y=ctrl.y)")
