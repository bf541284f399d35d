"""The project's FMU models, each declared once: a diagram builder and a declared parameter class.

    PTESController            KHV PT-ES controller (scalar)        ScalarKHV
    ExpNewtonController       the exponential baseline             ScalarExp
    DelayedQuadraticMap       the paper's map with output delay    MapPlant
    HammersteinPlant          the map, then a lag                  LagMapPlant
    WienerPlant               a lag, then the map                  LagMapPlant
    PTESController_n<N>       the multivariable controller         MultivarKHV (n = N)
    DelayedQuadraticMap_n<N>  the map of N inputs                  MultivarMapPlant (n = N)

Everything else (variables, C unit, SSP, docs tables) is derived by
``fmu_build.runtime.models.spec_of``; nothing anywhere branches on these names.
"""
from __future__ import annotations

import dataclasses

from blocks.suggest import did_you_mean

from fmu_build.runtime.models import Model, ModelError, Values, spec_of

_OUT = {"theta": ("1", "actuation theta = theta_hat + S_D (to the plant)"),
        "theta_hat": ("1", "estimate of the optimiser theta*"),
        "z": ("1/s", "rate of theta_hat (z-filter state)"),
        "Gamma": ("1", "estimate of the inverse Hessian 1/H* (Riccati filter)"),
        "H_hat": ("1", "estimate of the Hessian H*"),
        "y": ("1", "measured map output y(t)")}
_PLANT = {"theta": ("1", "map input theta(t)"), "y": ("1", "map output y = Q(theta(t - D))")}


# --- diagram builders ----------------------------------------------------------------------
def _khv(p):
    from systems.algorithms.khv_scalar import khv_controller
    return khv_controller(p)


def _exp(p):
    from systems.algorithms.exp_scalar import exp_controller
    return exp_controller(p)


def _khv_multivar(p):
    from systems.algorithms.khv_multivar import khv_multivar_controller
    return khv_multivar_controller(p)


def _map_plant(q):
    """y = Q(theta(t - D)) (+ noise); the n-input plant has no history choice: 'hold'."""
    from blocks.delayed_map import DelayedMap
    from systems.plants.maps import measured

    history = getattr(q, "map_history", "hold")
    extra = {"a": q.a, "omega": q.omega} if history == "paper" else {}
    return measured(DelayedMap(q.D, q.y_star, q.theta_star, q.H_star, theta_history=q.theta_history,
                               history=history, **extra), q)


def _dynamic(kind):
    def build(q):
        from systems.plants.dynamics import dynamic_plant
        return dynamic_plant(kind, q, theta_history=q.theta_history)
    return build


def _history(q):
    return q.theta_history


# --- the models ----------------------------------------------------------------------------
def _classes():
    from systems.params.multivar import MultivarKHV, MultivarMapPlant
    from systems.params.plant_lag import LagMapPlant
    from systems.params.scalar import MapPlant, ScalarExp, ScalarKHV
    return ScalarKHV, ScalarExp, MapPlant, LagMapPlant, MultivarKHV, MultivarMapPlant


def _models() -> dict:
    from systems.params import derived as fv
    ScalarKHV, ScalarExp, MapPlant, LagMapPlant, _, _ = _classes()
    lag = {"hammerstein": "y = G[Q(theta(t - D))]: the paper's map, then",
           "wiener": "y = Q((G theta)(t - D)): the paper's map after"}
    out = [
        Model("PTESController", "KHV prescribed-time Newton extremum seeking controller, scalar, map delay D "
              "(Espitia, Poveda, Krstic); input y, output theta = theta_hat + S_D",
              _khv, ScalarKHV, "controller", ports=_OUT,
              values=Values(fv.khv_scalar_values, fv.KHV_SCALAR_VALUES),
              ssp="KHVClosedLoop"),
        Model("ExpNewtonController", "Exponential delay-compensated Newton extremum seeking controller "
              "(Oliveira, Krstic, Tsubakino 2017), the paper's baseline; same ports as PTESController",
              _exp, ScalarExp, "controller", values=Values(fv.exp_scalar_values, 2),
              ports=dict(_OUT, H_hat=("1", "1/Gamma (the baseline has no Hessian filter)"))),
        Model("DelayedQuadraticMap", "Quadratic map with output delay, y(t) = y* + H*/2 (theta(t - D) - "
              "theta*)^2 (the paper's scalar example)", _map_plant, MapPlant, "plant", ports=_PLANT,
              input_start=_history, ssp="KHVClosedLoop"),
    ]
    for kind, what in lag.items():
        out.append(Model(f"{kind.capitalize()}Plant", f"{kind.capitalize()} plant, {what} the lag "
                         "G = 1/(tau_lag s + 1)", _dynamic(kind), LagMapPlant, "plant", ports=_PLANT,
                         input_start=_history))
    return {m.name: m for m in out}


def _multivar_controller(n: int) -> Model:
    from systems.params import derived as fv
    from systems.params.design import dither_multipliers
    from systems.params.multivar import example
    import numpy as np

    ex = example(n)
    return Model(f"PTESController_n{n}", f"KHV prescribed-time multivariable Newton extremum seeking "
                 f"controller, n = {n}, delay-free map; input y, outputs theta[i] = theta_hat[i] + S_i",
                 _khv_multivar, _classes()[4], "controller", ports=_OUT,
                 defaults={"theta0": ex["theta0"]},               # n
                 values=Values(fv.khv_multivar_values, fv.khv_multivar_values_size(n),
                               {"mult": np.asarray(dither_multipliers(n), dtype=float)}),
                 experiment=(0.0, 60.0, 1e-4), source={"builtin": f"PTESController_n{n}"})


def _multivar_plant(n: int) -> Model:
    from systems.params.multivar import example

    return Model(f"DelayedQuadraticMap_n{n}", f"Quadratic map of {n} inputs with output delay D (default 0), "
                 "y(t) = y* + 1/2 (theta(t - D) - theta*)^T H* (theta(t - D) - theta*)",
                 _map_plant, _classes()[5], "plant", ports=_PLANT, input_start=_history,
                 defaults={"theta_star": example(n)["theta_star"]}, experiment=(0.0, 60.0, 1e-4),
                 source={"builtin": f"DelayedQuadraticMap_n{n}"})


#: model families: name prefix -> the model of dimension N (the name is prefix + N)
FAMILIES = {"PTESController_n": _multivar_controller, "DelayedQuadraticMap_n": _multivar_plant}
#: what ``ptes fmu build`` builds without --model ({n}: --dim)
DEFAULT_BUILD = ("PTESController", "PTESController_n{n}", "DelayedQuadraticMap", "DelayedQuadraticMap_n{n}",
                 "ExpNewtonController")


class UnknownModel(KeyError):
    """An FMU model name that is not known (its message is printed as it is, unquoted)."""

    def __str__(self) -> str:
        return str(self.args[0])


def model(name: str) -> Model:
    """The project's model of this name (an UnknownModel listing the known ones otherwise)."""
    fixed = _models()
    if name in fixed:
        return dataclasses.replace(fixed[name], source={"builtin": name})
    for prefix, make in FAMILIES.items():
        rest = name[len(prefix):] if name.startswith(prefix) else ""
        if rest.isdigit() and str(int(rest)) == rest and int(rest) >= 1:
            return make(int(rest))
    raise UnknownModel(f"unknown FMU model {name!r}{did_you_mean(name, [*fixed, *model_names()])}; "
                       f"known: {', '.join(fixed)}, {', '.join(p + '<N>' for p in FAMILIES)}")


def is_builtin(name: str) -> bool:
    try:
        model(name)
    except KeyError:
        return False
    return True


def get_spec(name: str, settings: dict | None = None):
    """The spec of a project model by its name, built with ``settings`` (``--set``)."""
    return spec_of(model(name), settings)


def model_names(dim: int = 2) -> list:
    """The models ``ptes fmu build`` builds by default (``dim``: the size of the _n models)."""
    if not (isinstance(dim, int) and dim >= 1):
        raise ModelError(f"--dim = {dim!r} must be an integer >= 1")
    return [n.format(n=dim) for n in DEFAULT_BUILD]
