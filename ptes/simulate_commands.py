"""The study commands of `ptes`: simulate, sweep, figures and scenarios.

    ptes simulate SCENARIO [--plant FILE.py:FUNC] [--set NAME=VALUE]... [--t-end S] [--dt S]
                  [--record-every S] [--backend c|numba|python] [--out FILE.csv] [--plot FILE.png] [--quiet]
    ptes simulate --diagram FILE.py:FUNC [--params FILE.py:CLASS] --t-end S [...]
    ptes figures --out DIR [--dt S] [--quiet]
    ptes scenarios [--markdown]
    ptes sweep SCENARIO [--plant FILE.py:FUNC] | --diagram FILE.py:FUNC [--params FILE.py:CLASS]
               --vary NAME=SPEC [--vary ...] [--set NAME=VALUE]... [--samples N --seed S]
               [--t-end S] [--dt S] [--record-every S] [--band B] [--workers N | --dask ADDRESS]
               [--backend c|numba|python] [--batch N] [--vector-math] --out FILE.csv [--plot FILE.png] [--resume] [--quiet]

The scenario names, their parameters and the --set help all come from the
scenario registry and the parameter declarations (systems.params.declare); --plant and
--diagram make scenarios of your own (systems.studies.own_scenarios). A run that ends outside
its settling band exits 4 (systems.studies.settling).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from blocks.engine.backends import BACKENDS
from blocks.engine.divergence import DivergenceError
from blocks.suggest import unknown_name
from systems.studies.cli_tools import (check_output_path, parse_assignments, progress_bar, settle_status,
                                       write_diverged, write_outputs)
from systems.studies.scenarios import SCENARIOS, get, simulate
from systems.studies.settling import check_run


BACKEND_HELP = ("kernel: c (generated C, compiled in about a second; the default where a C compiler "
                "is found: $CC, cc, gcc, clang or ziglang), numba (the default otherwise; "
                "pip install 'khv-ptes[numba]') or python (interpreted, slow; for debugging); "
                "the summary names the one used")


def _set_help() -> str:
    names = []
    for sc in SCENARIOS.values():
        names += [n for n in sc.parameter_names() if n not in names]
    return ("override a parameter of SCENARIO (see `ptes scenarios` for each scenario's parameters, "
            "units, bounds and defaults): " + ", ".join(names) + "; vectors and matrices "
            "comma-separated row-major, e.g. H_star=-2,-2,-2,-4")


def scenario_name(text: str) -> str:
    """The SCENARIO argument: a registered name (argparse's usage error with a suggestion)."""
    if text not in SCENARIOS:
        raise argparse.ArgumentTypeError(unknown_name("scenario", text, SCENARIOS, listing="one of"))
    return text


def chosen_scenario(args):
    """SCENARIO, SCENARIO --plant FILE.py:FUNC, or --diagram FILE.py:FUNC [--params FILE.py:CLASS]."""
    if args.plant is None and args.diagram is None:
        if args.params is not None:
            raise ValueError("--params FILE.py:CLASS goes with --diagram FILE.py:FUNC")
        if args.scenario is None:
            raise ValueError("give a SCENARIO (one of: " + ", ".join(SCENARIOS) + "), or --diagram "
                             "FILE.py:FUNC for a diagram of your own")
        return get(args.scenario)
    from systems.studies.own_scenarios import own_key
    return get(own_key(args.plant, args.scenario, args.diagram, args.params))


def cmd_simulate(args) -> int:
    sc = chosen_scenario(args)
    strings = {d.name for d in sc.parameters() if d.kind == "choice"}
    sets = parse_assignments(args.set, strings=strings)
    p = sc.make_params(**sets)
    check_output_path("--out", args.out)
    check_output_path("--plot", args.plot)
    label = args.scenario or Path(args.diagram).name
    bar = progress_bar(f"ptes simulate {label}", args.quiet)
    optimum = None if args.plant is None else {"theta_star", "H_star"} <= set(sets)
    try:
        res = simulate(sc, p, t_end=args.t_end, dt=args.dt, record_every=args.record_every,
                       progress=bar, backend=args.backend, optimum=optimum)
    except DivergenceError as exc:           # exit 3 (cli_tools.run), the records up to then kept
        if bar is not None:
            bar.close()
            bar = None
        write_diverged(exc, args.out, args.plot)
        raise
    finally:
        if bar is not None:
            bar.close()
    write_outputs(check_run(res), args.out, args.plot, args.quiet)
    return settle_status(res, "simulate")


def cmd_figures(args) -> int:
    from systems.studies.figures import make_figures

    log = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    paths = make_figures(args.out, dt=args.dt, log=log)
    if not args.quiet:
        for path in paths:
            print(path)
    return 0


def cmd_sweep(args) -> int:
    from systems.studies.sweep import sweep

    sc = chosen_scenario(args)
    check_output_path("--out", args.out)
    check_output_path("--plot", args.plot)
    bar = progress_bar(f"ptes sweep {args.scenario or Path(args.diagram).name}", args.quiet, unit="runs")
    try:
        res = sweep(sc.name, args.vary, args.set, samples=args.samples, seed=args.seed,
                    t_end=args.t_end, dt=args.dt, record_every=args.record_every, band=args.band,
                    workers=args.workers, dask=args.dask, out=args.out, resume=args.resume,
                    progress=bar, backend=args.backend, plot=args.plot, batch=args.batch,
                    vector_math=args.vector_math)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet and args.out != "-":
        print(res.summary())
    note = res.not_ok_note()
    if note:                          # also with --quiet: a script must not miss it
        print(f"ptes sweep: {note}", file=sys.stderr)
    return 0


def scenario_listing() -> str:
    """Every scenario with its defaults and declared parameters (name, default, unit, bounds)."""
    lines = []
    for sc in SCENARIOS.values():
        lines.append(f"{sc.name}: {sc.description}")
        lines.append(f"  t_end {sc.t_end:g} s, dt {sc.dt:g} s, record every {sc.record_every:g} s; "
                     f"parameters ({sc.params.__name__}):")
        for d in sc.parameters():
            bounds = f"  [{d.bounds}]" if d.bounds else ""
            lines.append(f"    {d.name:10s} = {d.default_text():22s} {d.unit:6s} {d.doc}{bounds}")
    return "\n".join(lines)


def cmd_scenarios(args) -> int:
    if args.markdown:
        from systems.studies.param_docs import scenario_tables
        print(scenario_tables())
    else:
        print(scenario_listing())
    return 0


def own_options(ap) -> None:
    """--plant, --diagram and --params of simulate and sweep (systems.studies.own_scenarios)."""
    ap.add_argument("--plant", default=None, metavar="FILE.py:FUNC",
                    help="run SCENARIO's controller on your plant: FUNC() returns a blocks.Diagram with "
                         "the input theta and the output y (docs/own_models.md); the prescribed times are "
                         "checked against --set theta_star and H_star when both are given")
    ap.add_argument("--diagram", default=None, metavar="FILE.py:FUNC",
                    help="run a whole diagram of your own instead of a SCENARIO: FUNC() (FUNC(params) "
                         "with --params) returns a blocks.Diagram; its exposed outputs are recorded")
    ap.add_argument("--params", default=None, metavar="FILE.py:CLASS",
                    help="the --diagram's parameter class (declared with systems.params.declare.param): "
                         "its fields are the --set names")


def register(sub) -> None:
    """Add simulate, sweep, figures and scenarios to the `ptes` subparsers."""
    names = list(SCENARIOS)
    sim = sub.add_parser("simulate", help="run one scenario, write CSV / PNG",
                         description="Run a scenario (defaults: the paper's examples).")
    sim.add_argument("scenario", metavar="SCENARIO", choices=names, type=scenario_name, nargs="?",
                     help="one of: " + ", ".join(names) + " (none with --diagram)")
    own_options(sim)
    sim.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help=_set_help())
    sim.add_argument("--t-end", type=float, default=None, metavar="S", help="final time (s)")
    sim.add_argument("--dt", type=float, default=None, metavar="S", help="RK4 step (s)")
    sim.add_argument("--record-every", type=float, default=None, metavar="S",
                     help="time between CSV rows (s, rounded to a multiple of dt; default 0.01)")
    sim.add_argument("--out", default=None, metavar="FILE.csv", help="write the CSV ('-': stdout)")
    sim.add_argument("--plot", default=None, metavar="FILE.png", help="plot the recorded signals")
    sim.add_argument("--backend", default=None, choices=BACKENDS, help=BACKEND_HELP)
    sim.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    sim.set_defaults(func=cmd_simulate)

    sw = sub.add_parser("sweep", help="run a scenario over a grid or samples of parameters, "
                        "one CSV row of metrics per run", description="Sweep SCENARIO's parameters "
                        "(docs/sweeps.md): one row per run with theta_err, Gamma_err, settle_time, "
                        "status and wall_s.")
    sw.add_argument("scenario", metavar="SCENARIO", choices=names, type=scenario_name, nargs="?",
                    help="scalar, multivar or alt (none with --diagram)")
    own_options(sw)
    sw.add_argument("--vary", action="append", default=[], metavar="NAME=SPEC", required=True,
                    help="lo:hi:count (even), lo:hi:count:log (geometric) or 'v1;v2;...' (a list, "
                         "values as in --set); several form the grid; delta_zeta, delta_xi vary "
                         "zeta0, xi0 = (sin(pi d), cos(pi d)) by their phase d")
    sw.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="a fixed parameter for every run, as in ptes simulate")
    sw.add_argument("--samples", type=int, default=None, metavar="N",
                    help="N runs drawn uniformly on each --vary range lo:hi (lo:hi:log: log-uniform)")
    sw.add_argument("--seed", type=int, default=None, metavar="S", help="seed of --samples (default 0)")
    sw.add_argument("--t-end", type=float, default=None, metavar="S", help="final time (s)")
    sw.add_argument("--dt", type=float, default=None, metavar="S", help="RK4 step (s)")
    sw.add_argument("--record-every", type=float, default=None, metavar="S",
                    help="time between the records the metrics use (s; default 0.01)")
    sw.add_argument("--band", type=float, default=1e-2, metavar="B",
                    help="settle_time: |theta_hat - theta*| stays below B (default 1e-2)")
    where = sw.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="local worker processes (default: all cores; 1: in this process)")
    where.add_argument("--dask", default=None, metavar="ADDRESS",
                       help="run on a dask.distributed scheduler, e.g. tcp://127.0.0.1:8786")
    sw.add_argument("--backend", default=None, choices=BACKENDS, help="kernel, as in ptes simulate")
    sw.add_argument("--batch", type=int, default=None, metavar="N",
                    help="points advanced together in one C kernel (default: as many as fit the CPU's "
                         "L1 data cache, 2 to 64; 1: one run at a time)")
    sw.add_argument("--vector-math", action="store_true",
                    help="opt-in: glibc's vector sin and cos in the batched kernels (x86-64 Linux, gcc): "
                         "faster with a frequency per point, records within 1e-12, not bit-identical")
    sw.add_argument("--out", required=True, metavar="FILE.csv",
                    help="the table, a row appended as each run finishes ('-': stdout at the end)")
    sw.add_argument("--plot", default=None, metavar="FILE.png",
                    help="1-D: metrics against the parameter; 2-D: theta_err heatmap")
    sw.add_argument("--resume", action="store_true", help="keep the rows already in --out, run the rest")
    sw.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    sw.set_defaults(func=cmd_sweep)

    fig = sub.add_parser("figures", help="regenerate the paper's Figures 1-7 as PNG files")
    fig.add_argument("--out", required=True, metavar="DIR", help="output folder")
    fig.add_argument("--dt", type=float, default=1e-4, metavar="S", help="RK4 step (s)")
    fig.add_argument("--quiet", action="store_true")
    fig.set_defaults(func=cmd_figures)

    lst = sub.add_parser("scenarios", help="list the scenarios and their parameters")
    lst.add_argument("--markdown", action="store_true", help="as the tables of docs/parameters.md")
    lst.set_defaults(func=cmd_scenarios)
