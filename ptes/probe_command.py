"""`ptes probe`: a plant's complex gains at omega and 2 omega, and its map's local gradient and
Hessian, measured with the dither (systems.studies.probe; docs/tuning.md section 7).

    ptes probe --plant FILE.fmu|FILE.py:FUNC --theta0 X --a A --omega W [--params FILE.py:CLASS]
               [--set NAME=VALUE ...] [--input NAME] [--output NAME] [--offset DELTA] [--delay S]
               [--settle N] [--periods N] [--step S] [--json] [--out FILE.json]

A .py plant is loaded as `ptes fmu build --diagram` loads a diagram (fmu_build.runtime.own);
an FMU is stepped by the master's instance layer (fmu_build.host.probe_fmu). Nothing is
written unless the probe succeeds.
"""
from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from blocks.suggest import unknown_name
from systems.studies.cli_tools import check_output_path, parse_assignments
from systems.studies.probe import DRIFT_WARN, MEASURE_PERIODS, SETTLE_PERIODS, probe_diagram


def _native(args, sets):
    from fmu_build.runtime.models import diagram_of
    from fmu_build.runtime.own import load_attr, own_model

    fn = load_attr(args.plant, "--plant")
    if not callable(fn):
        raise ValueError(f"--plant {args.plant}: {fn!r} is not a function (FUNC() returns a blocks.Diagram)")
    model = own_model("plant", fn, args.params)
    p = None
    if model.params is not None:
        names = [f.name for f in dataclasses.fields(model.params)]
        for k in sets:
            if k not in names:
                raise ValueError(f"--set {k}: " + unknown_name("parameter", k, names, f" of {model.params.__name__}"))
        p = model.params(**sets)
    elif sets:
        raise ValueError(f"--set {next(iter(sets))}: the plant {args.plant} has no parameter class; "
                         "give it with --params FILE.py:CLASS")
    d = diagram_of(model, p)
    bounds = tuple(getattr(p, k, None) for k in ("theta_min", "theta_max"))
    return probe_diagram(d, args.theta0, args.a, args.omega, input_name=args.input, output_name=args.output,
                         offset=args.offset, settle=args.settle, periods=args.periods, delay=args.delay,
                         dt=1e-4 if args.step is None else args.step, bounds=bounds)


def _fmu(args, sets):
    from fmu_build.host.archive import read_description
    from fmu_build.host.probe_fmu import probe_fmu

    if args.params is not None:
        raise ValueError("--params goes with a .py plant (FILE.py:FUNC); an FMU's parameters are set "
                         "with --set NAME=VALUE")
    read_description("--plant", args.plant)            # exit 2 naming the option
    return probe_fmu(args.plant, args.theta0, args.a, args.omega, input_name=args.input, output_name=args.output,
                     parameters=sets, offset=args.offset, settle=args.settle, periods=args.periods,
                     delay=args.delay, step=args.step)


def cmd_probe(args) -> int:
    check_output_path("--out", args.out)
    is_fmu = Path(args.plant).suffix.lower() == ".fmu"
    if is_fmu:
        names = [item.partition("=")[0].strip() for item in args.set]
        r = _fmu(args, parse_assignments(args.set, strings=names))
    else:
        r = _native(args, parse_assignments(args.set))
    if r.drift > DRIFT_WARN:
        print(f"ptes probe: warning: the harmonics changed by {r.drift:.3g} (relative) between the two halves of "
              f"the measuring window: the transient has not died out (raise --settle, now {args.settle}) or "
              "the plant is noisy", file=sys.stderr)
    text = json.dumps(r.as_dict(), indent=2)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if args.json:
        print(text)
        return 0
    print(f"probe of {Path(args.plant.rpartition(':')[0] if not is_fmu else args.plant).name} at theta0 = "
          f"{r.theta0:g}, a = {r.a:g}, omega = {r.omega:g} rad/s (offset {r.offset:g}, delay {r.delay:g} s)")
    for label, value in (("G(j omega)", f"gain {r.G1_gain:.6g}, phase {r.G1_phase:.6g} rad"),
                         ("G(2j omega)", f"gain {r.G2_gain:.6g}, phase {r.G2_phase:.6g} rad"),
                         ("gradient", f"{r.gradient:.6g}"), ("Hessian", f"{r.hessian:.6g}"),
                         ("mean of y", f"{r.y_mean:.6g}"), ("drift", f"{r.drift:.3g}")):
        print(f"  {label:<12} {value}")
    print(r.set_line())
    if args.out:
        print(f"wrote {args.out}")
    return 0


def register(sub) -> None:
    """Add `ptes probe` to the `ptes` subparsers."""
    p = sub.add_parser("probe", help="measure a plant's gains at omega and 2 omega, its gradient and Hessian",
                       description="Runs theta = c + a sin(omega (t + delay)) through the plant at c = theta0 - "
                                   "offset, theta0, theta0 + offset and projects y over whole dither periods "
                                   "onto the harmonics: the gains G1 = G(j omega), G2 = G(2j omega) of the "
                                   "plant's linear part (a Hammerstein plant, G(0) = 1), the map's gradient "
                                   "and Hessian at theta0, the mean of y (docs/tuning.md section 7).")
    p.add_argument("--plant", required=True, metavar="FILE.fmu|FILE.py:FUNC",
                   help="a plant FMU (FMI 2.0 or 3.0 co-simulation, any tool) or a diagram builder: FUNC() "
                        "returns a blocks.Diagram (FUNC(params) with --params)")
    p.add_argument("--theta0", required=True, type=float, metavar="X", help="the operating point")
    p.add_argument("--a", required=True, type=float, metavar="A", help="the dither amplitude")
    p.add_argument("--omega", required=True, type=float, metavar="W", help="the dither frequency (rad/s)")
    p.add_argument("--params", default=None, metavar="FILE.py:CLASS",
                   help="the .py plant's parameter class (as for ptes fmu build --diagram)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter of the plant (repeatable): a field of --params, or an FMU parameter")
    p.add_argument("--input", default="theta", metavar="NAME", help="the plant's input (default theta)")
    p.add_argument("--output", default="y", metavar="NAME", help="the plant's output (default y)")
    p.add_argument("--offset", type=float, default=None, metavar="DELTA",
                   help="the centres' distance from theta0 (default a)")
    p.add_argument("--delay", type=float, default=0.0, metavar="S",
                   help="advance the dither by this delay, as the controller does with its D: the gains "
                        "then exclude it (default 0: they include every delay)")
    p.add_argument("--settle", type=int, default=SETTLE_PERIODS, metavar="N",
                   help=f"dither periods run after the delay before measuring (default {SETTLE_PERIODS}); "
                        "make N 2 pi/omega at least 20 time constants of the plant")
    p.add_argument("--periods", type=int, default=MEASURE_PERIODS, metavar="N",
                   help=f"dither periods measured (default {MEASURE_PERIODS}, at least 2)")
    p.add_argument("--step", type=float, default=None, metavar="S",
                   help="the largest step (the engine's dt; an FMU's communication step, default its default "
                        "experiment's or 1e-4); the step used divides the dither period")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", default=None, metavar="FILE.json", help="also write the JSON result to this file")
    p.set_defaults(func=cmd_probe)
