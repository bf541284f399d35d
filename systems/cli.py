"""The `ptes` commands of the systems layer (the entry point, fmu_build.cli, adds the FMU ones).

    ptes simulate SCENARIO [--set NAME=VALUE]... [--t-end S] [--dt S] [--record-every S]
                  [--backend numba|c|python] [--out FILE.csv] [--plot FILE.png] [--quiet]
    ptes figures --out DIR [--dt S] [--quiet]
    ptes scenarios [--markdown]

The scenario names, their parameters and the --set help all come from the
scenario registry and the parameter declarations (systems.declare).
"""
from __future__ import annotations

import sys

from .cli_tools import check_output_path, parse_assignments, progress_bar, write_outputs
from .scenarios import SCENARIOS, get, simulate


def _set_help() -> str:
    names = []
    for sc in SCENARIOS.values():
        names += [n for n in sc.parameter_names() if n not in names]
    return ("override a parameter of SCENARIO (see `ptes scenarios` for each scenario's parameters, "
            "units, bounds and defaults): " + ", ".join(names) + "; vectors and matrices "
            "comma-separated row-major, e.g. H_star=-2,-2,-2,-4")


def cmd_simulate(args) -> int:
    sc = get(args.scenario)
    strings = {d.name for d in sc.parameters() if d.kind == "choice"}
    p = sc.make_params(**parse_assignments(args.set, strings=strings))
    check_output_path("--out", args.out)
    check_output_path("--plot", args.plot)
    bar = progress_bar(f"ptes simulate {sc.name}", args.quiet)
    try:
        res = simulate(sc, p, t_end=args.t_end, dt=args.dt, record_every=args.record_every,
                       progress=bar, backend=args.backend)
    finally:
        if bar is not None:
            bar.close()
    write_outputs(res, args.out, args.plot, args.quiet)
    return 0


def cmd_figures(args) -> int:
    from .figures import make_figures

    log = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    paths = make_figures(args.out, dt=args.dt, log=log)
    if not args.quiet:
        for path in paths:
            print(path)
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
        from .param_docs import scenario_tables
        print(scenario_tables())
    else:
        print(scenario_listing())
    return 0


def register(sub) -> None:
    """Add simulate, figures and scenarios to the `ptes` subparsers."""
    names = list(SCENARIOS)
    sim = sub.add_parser("simulate", help="run one scenario, write CSV / PNG",
                         description="Run a scenario (defaults: the paper's examples).")
    sim.add_argument("scenario", metavar="SCENARIO", choices=names, help="one of: " + ", ".join(names))
    sim.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help=_set_help())
    sim.add_argument("--t-end", type=float, default=None, metavar="S", help="final time (s)")
    sim.add_argument("--dt", type=float, default=None, metavar="S", help="RK4 step (s)")
    sim.add_argument("--record-every", type=float, default=None, metavar="S",
                     help="time between CSV rows (s, rounded to a multiple of dt; default 0.01)")
    sim.add_argument("--out", default=None, metavar="FILE.csv", help="write the CSV ('-': stdout)")
    sim.add_argument("--plot", default=None, metavar="FILE.png", help="plot the recorded signals")
    sim.add_argument("--backend", default="numba", choices=("numba", "c", "python"),
                     help="kernel: numba (default), c (generated C, system compiler; compiles in "
                          "about a second) or python (interpreted, slow; for debugging)")
    sim.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    sim.set_defaults(func=cmd_simulate)

    fig = sub.add_parser("figures", help="regenerate the paper's Figures 1-7 as PNG files")
    fig.add_argument("--out", required=True, metavar="DIR", help="output folder")
    fig.add_argument("--dt", type=float, default=1e-4, metavar="S", help="RK4 step (s)")
    fig.add_argument("--quiet", action="store_true")
    fig.set_defaults(func=cmd_figures)

    lst = sub.add_parser("scenarios", help="list the scenarios and their parameters")
    lst.add_argument("--markdown", action="store_true", help="as the tables of docs/parameters.md")
    lst.set_defaults(func=cmd_scenarios)
