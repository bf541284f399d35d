"""The basins of convergence of docs/tuning.md: four `ptes sweep` grids (quartic and linex maps,
over (theta0, a) and (Gamma0, a)), their tables and heatmaps, and the averaged-system prediction.

    python benchmarks/tuning_basins.py [--out DIR] [--workers N] [--batch N] [--sweeps A,B] [--tables-only]

Writes DIR/tuning_<map>_<pair>.csv (default DIR: a temporary folder), the heatmaps
docs/figures/tuning_<map>_<pair>.png, and prints one markdown table per sweep: each cell
is the settle time in s (theta_hat stays within the band of theta* from then to t_end),
`-` (finished but not settled), `C` (the Gamma guard acted), `D` (diverged), and, with
the averaged system's verdict for the same point, a trailing `*` where the averaged system
ends within the band and the real loop does not settle; then the recipe runs of the page's
section 4 as one table. 324 sweep runs (C backend, batched kernels): about 45 s of wall time
with 2 workers on the 2-core machine (`--batch 1`: about three times as long).
"""
from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

A_SPEC = "a=0.1:0.9:9"
GAMMA0 = ";".join(f"{-0.0005 * 4 ** k:.6g}" for k in range(9))      # -0.0005 .. -32.768
#: name -> (scenario, first --vary, band): band covers the linex map's dither bias (a^2 b/8 <= 0.1)
SWEEPS = {
    "quartic_theta0": ("quartic", "theta0=-8:12:9", 0.05),
    "quartic_gamma0": ("quartic", f"Gamma0={GAMMA0}", 0.05),
    "linex_theta0": ("linex", "theta0=-6:10:9", 0.2),
    "linex_gamma0": ("linex", f"Gamma0={GAMMA0}", 0.2),
}


def run_sweeps(out: Path, workers: int, names, batch: int | None = None) -> None:
    for name in names:
        scenario, vary, band = SWEEPS[name]
        cmd = [sys.executable, "-m", "ptes", "sweep", scenario, "--vary", vary, "--vary", A_SPEC,
               "--band", str(band), "--backend", "c", "--workers", str(workers),
               "--out", str(out / f"tuning_{name}.csv"),
               "--plot", str(ROOT / "docs" / "figures" / f"tuning_{name}.png"), "--quiet"]
        cmd += ["--batch", str(batch)] if batch is not None else []
        print("$", " ".join(cmd[1:]), flush=True)
        wall = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, check=False)      # exit 1: some points not ok, as expected
        print(f"  {time.perf_counter() - wall:.1f} s of wall time", flush=True)


def averaged_settles(scenario: str, overrides: dict, band: float) -> bool:
    """The averaged system (no dither) of the same point ends within band of theta* at t_end."""
    from blocks import Simulator
    from blocks.engine.divergence import DivergenceError

    from systems.algorithms.map_loops import averaged_loop
    from systems.studies.scenarios import get

    sc = get(scenario)
    try:
        p = sc.make_params(**overrides)
        sim = Simulator(averaged_loop(p), 1e-3, backend="c")
        res = sim.simulate(sc.t_end, record=["theta_hat"], every=100)
    except (ValueError, DivergenceError):       # refused, or the averaged system diverges too
        return False
    return bool(abs(float(res["theta_hat"][-1]) - p.theta_star) < band)


def table(path: Path, scenario: str, band: float, predict: bool) -> str:
    rows = list(csv.DictReader(path.open()))
    first = next(k for k in rows[0] if k not in ("run", "a"))
    xs = sorted({float(r[first]) for r in rows})
    avals = sorted({float(r["a"]) for r in rows})
    cell = {}
    for r in rows:
        code = {"diverged": "D", "clamped": "C"}.get(r["status"], "")
        if not code:
            code = "-" if r["settle_time"] == "nan" else f"{float(r['settle_time']):.0f}"
        if predict and code in ("D", "C", "-") and averaged_settles(
                scenario, {first: float(r[first]), "a": float(r["a"])}, band):
            code += "*"
        cell[float(r[first]), float(r["a"])] = code
    head = f"| {first} \\ a | " + " | ".join(f"{a:g}" for a in avals) + " |"
    lines = [head, "|" + "---|" * (len(avals) + 1)]
    for x in xs:
        lines.append(f"| {x:g} | " + " | ".join(cell[x, a] for a in avals) + " |")
    return "\n".join(lines)


PAPER = {"D": 5.0, "T_star": 40.0, "a": 0.5, "Gamma0": -0.9, "z0": 0.1}
#: (scenario, settings, t_end, theta0 for the probe or None: the default Gamma0): the recipe,
#: the paper's tuning and the checks of the predicted edges (docs/tuning.md sections 2-4)
RECIPE = [
    ("quartic", {**PAPER, "theta0": -5.0}, 100.0, None),
    ("quartic", {"theta0": -5.0}, 60.0, -5.0),
    ("quartic", {"theta0": 10.0}, 60.0, 10.0),
    ("quartic", {"theta0": -14.0}, 60.0, -14.0),
    ("quartic", {"theta0": -5.0, "y_star": 0.0, "a": 0.3}, 60.0, -5.0),
    ("quartic", {"theta0": -5.0, "y_star": 0.0, "a": 0.2}, 60.0, -5.0),
    ("quartic", {"theta0": -14.0}, 60.0, None),       # the fixed Gamma0's theta0 edge, |e0| = 17.7
    ("quartic", {"theta0": -18.0}, 60.0, None),
    ("linex", {**PAPER, "theta0": 5.0}, 100.0, None),
    ("linex", {"theta0": 5.0}, 40.0, 5.0),
    ("linex", {"theta0": 8.0}, 40.0, 8.0),
    ("linex", {"theta0": 3.0}, 40.0, 3.0),
    ("linex", {"theta0": -4.0}, 40.0, -4.0),
    ("linex", {"theta0": -4.0, "theta_min": -10.0, "theta_max": 4.0}, 40.0, -4.0),
]


def recipe_table() -> str:
    """One run per RECIPE row: status, settle time (band 0.05 / 0.2), theta_hat and Gamma at t_end."""
    from systems.plants.nonquadratic import map_function, probe_gamma0
    from systems.studies import sweep_status
    from systems.studies.scenarios import get
    from systems.studies.sweep_run import metrics, record_run

    lines = ["| scenario | settings | Gamma0 | t_end | status | settle time | theta_hat(t_end) | Gamma(t_end) |",
             "|---|---|---|---|---|---|---|---|"]
    for scenario, settings, t_end, probe_at in RECIPE:
        sc = get(scenario)
        settings = dict(settings)
        if probe_at is not None:
            base = sc.make_params(**{k: v for k, v in settings.items() if k != "Gamma0"})
            settings["Gamma0"] = probe_gamma0(map_function(base), probe_at, base.a)
        p = sc.make_params(**settings)
        try:
            res, code, _ = record_run(sc, p, t_end, backend="c")
            settle = metrics(res, p, 0.05 if scenario == "quartic" else 0.2)["settle_time"]
            th, G = float(res["theta_hat"][-1]), float(res["Gamma"][-1])
        except Exception as exc:                  # a run that raises is a row too
            code, settle, th, G = sweep_status.of_error(exc)[0], float("nan"), float("nan"), float("nan")
        if code == "diverged":
            th = G = float("nan")
        shown = ", ".join(f"{k} = {v:g}" for k, v in settings.items() if k != "Gamma0")
        lines.append(f"| `{scenario}` | {shown} | {p.Gamma0:.4g}{' (probe)' if probe_at is not None else ''} "
                     f"| {t_end:g} s | {code} | {settle:.1f} s | {th:.4f} | {G:.4g} |".replace("nan s", "-"))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--batch", type=int, default=None, help="ptes sweep --batch (default: its default)")
    ap.add_argument("--sweeps", default=",".join(SWEEPS), help=f"some of {','.join(SWEEPS)}")
    ap.add_argument("--tables-only", action="store_true", help="tables of the CSVs already in --out")
    ap.add_argument("--no-predict", action="store_true", help="skip the averaged-system verdicts")
    ap.add_argument("--no-recipe", action="store_true", help="skip the recipe runs")
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="tuning_"))
    out.mkdir(parents=True, exist_ok=True)
    names = args.sweeps.split(",")
    unknown = sorted(set(names) - set(SWEEPS))
    if unknown:
        ap.error(f"--sweeps {unknown} are not among {list(SWEEPS)}")
    if not args.tables_only:
        run_sweeps(out, args.workers, names, args.batch)
    for name in names:
        scenario, _vary, band = SWEEPS[name]
        print(f"\n{name} (band {band}):\n")
        print(table(out / f"tuning_{name}.csv", scenario, band, not args.no_predict))
    if not args.no_recipe:
        print("\nrecipe runs:\n")
        print(recipe_table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
