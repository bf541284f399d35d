"""The scalar loop under one step order of the master (test_master_order), also as a child process.

    python order_runs.py FMU_DIR OUT.npz      # the RUNS, saved as "ORDER/MASTER_ORDER/COLUMN"

test_master_order runs the pythonfmu kind's RUNS in this child (the second core) while it
runs the C kind in its own process.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

H = 1e-4                                   # the communication step (= the FMUs' dt)
T_END = 60.0
#: (order, master_order, t_end): both to 60 s. Without the correction the bias shows in Gamma on
#: [25, 37] s and in theta_hat from 50 s on; with it the paper's bars hold on [25, 37] s and from
#: 50 s on (measured, C FMUs: max |theta_hat - 2| is 2.79e-4 on [50, 60] s as on [50, 100] s)
RUNS = [(order, mo, T_END) for mo in ("jacobi", "gauss-seidel") for order in ("ctrl-first", "plant-first")]


def run(d, order: str, master_order: str, t_end: float, plant_D: float | None = None):
    """controller_plant of the folder d's scalar FMUs, recorded every 100 steps."""
    from fmu_build.host.loops import controller_plant
    from fmu_build.host.step_study import ORDERS

    params = {"ctrl.master_order": master_order}
    if plant_D is not None:
        params["plant.D"] = plant_D
    sim = controller_plant(Path(d) / "PTESController.fmu", Path(d) / "DelayedQuadraticMap.fmu", params,
                           order=ORDERS[order])
    return sim.run(t_end, H, every=100)


def load(path) -> dict:
    """{(order, master_order): Result} from a file this script wrote."""
    from blocks.result import Result

    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    out = {}
    for order, mo, _ in RUNS:
        key = f"{order}/{mo}/"
        cols = {k[len(key):]: v for k, v in data.items() if k.startswith(key) and k != key + "t"}
        out[(order, mo)] = Result(data[key + "t"], cols, {})
    return out


def main(fmu_dir: str, out: str) -> int:
    from fmu_build.runtime import hostfix

    hostfix.install()                      # pythonfmu 0.7.0 corrupts the heap at exit otherwise
    arrays = {}
    for order, mo, t_end in RUNS:
        res = run(fmu_dir, order, mo, t_end)
        arrays[f"{order}/{mo}/t"] = res.t
        arrays.update({f"{order}/{mo}/{k}": v for k, v in res.columns.items()})
    np.savez(out, **arrays)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
