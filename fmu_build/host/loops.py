"""The project's loops for the master: the controller-plant loop of two FMUs, an SSP's system,
and the `ptes simulate` column layout of a loop's result (``ptes cosim``, ``ptes demo``)."""
from __future__ import annotations

import numpy as np

from blocks.result import Result

from fmu_build.host.master import CoSimulation


def controller_plant(controller, plant, parameters=None, order="jacobi") -> CoSimulation:
    """The closed loop ctrl.theta -> plant.theta, plant.y -> ctrl.y (scalar or n-vector theta);
    order: as CoSimulation's (instances "ctrl" and "plant")."""
    from fmu_build.host.wiring import loop_connections

    return CoSimulation({"ctrl": controller, "plant": plant}, loop_connections(controller), parameters,
                        order=order)


def from_ssp(path, parameters=None, label: str = "SSP", order="jacobi") -> tuple:
    """A CoSimulation from an SSP archive; returns (sim, default experiment (t0, t1, step)).
    ``label`` names the archive in errors (``ptes cosim``: "--ssp"); order: as CoSimulation's."""
    from fmu_build.host.ssp import read_ssp

    system = read_ssp(path, label)
    sim = CoSimulation(system["fmus"], system["connections"], dict(system["parameters"], **(parameters or {})),
                       order=order)
    sim._ssp_tmp = system["tmp"]             # keeps the extracted archive alive
    return sim, system["experiment"]


def _ptes_layout(names, ctrl: str, y_from: str):
    """(base, [the recorded names of its entries]) per column of the `ptes simulate` layout."""
    for base, ref in (("theta_hat", f"{ctrl}.theta_hat"), ("z", f"{ctrl}.z"), ("Gamma", f"{ctrl}.Gamma"),
                      ("H_hat", f"{ctrl}.H_hat"), ("y", y_from), ("theta", f"{ctrl}.theta")):
        yield base, [k for k in names if k == ref or k.startswith(f"{ref}[")]


def ptes_units(res: Result, ctrl: str = "ctrl", plant: str = "plant", y_from: str | None = None) -> dict:
    """The units of the ``ptes_columns`` (the FMUs' declared units of their first entries)."""
    units = res.meta.get("units", {})
    return {base: units[found[0]] for base, found in _ptes_layout(list(units), ctrl, y_from or f"{plant}.y")
            if found}


def ptes_columns(res: Result, ctrl: str = "ctrl", plant: str = "plant", y_from: str | None = None) -> dict:
    """The `ptes simulate` layout: theta_hat, z, Gamma, H_hat, y, theta (vectors/matrices shaped);
    y is ``y_from`` (default plant.y: the output that drives ctrl.y)."""
    cols = {}
    for base, names in _ptes_layout(list(res.columns), ctrl, y_from or f"{plant}.y"):
        if not names:
            continue
        if "[" not in names[0]:
            cols[base] = res.columns[names[0]]
            continue
        idx = [tuple(int(s) for s in k[k.index("[") + 1:-1].split(",")) for k in names]
        shape = tuple(max(i[d] for i in idx) for d in range(len(idx[0])))
        arr = np.empty((res.t.size,) + shape)
        for k, i in zip(names, idx):
            arr[(slice(None),) + tuple(j - 1 for j in i)] = res.columns[k]
        cols[base] = arr
    return cols
