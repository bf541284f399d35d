"""What each FMU exposes: variables (names, units, starts) and how its parameters build a diagram.

Bundled into every FMU with the rest of the project code. No maths here: the
parameter values go to the systems' own dataclasses (which validate them and
name the offending parameter) and the diagrams come from ``systems``/``blocks``.

FMI names follow the structured convention: vectors ``theta[1]``..``theta[n]``,
matrices ``Gamma[1,1]``..``Gamma[n,n]`` (row-major, 1-based, as the engine
stores them).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

DT_DEFAULT = 1e-4
INPUT_MODES = ("extrapolate", "cubic", "hold")


@dataclass
class Var:
    name: str
    causality: str                 # "parameter" | "input" | "output"
    start: object = None           # float (Real) or str (String); None for outputs
    unit: str | None = None
    description: str = ""
    vtype: str = "Real"
    key: str | None = None         # parameter key / diagram port the variable belongs to
    index: int = 0                 # flat index within that key


@dataclass
class ModelSpec:
    name: str
    description: str
    role: str                      # "controller" | "plant"
    input_port: str
    input_width: int
    output_ports: list             # [(diagram output name, width)]
    variables: list = field(default_factory=list)
    build: object = None           # build(values: dict key -> scalar/array/str) -> Built
    default_experiment: tuple = (0.0, 100.0, DT_DEFAULT)

    def var(self, name: str) -> Var:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    @property
    def inputs(self) -> list:
        return [v for v in self.variables if v.causality == "input"]

    @property
    def outputs(self) -> list:
        return [v for v in self.variables if v.causality == "output"]

    @property
    def parameters(self) -> list:
        return [v for v in self.variables if v.causality == "parameter"]


@dataclass
class Built:
    diagram: object
    dt: float
    input_mode: str
    feedthrough: bool              # does the output depend on the input at the same instant?
    delay_only: bool = False       # does the input feed nothing but transport delays (D >= dt)?


# --- naming helpers ------------------------------------------------------------------
def vec_names(base: str, n: int) -> list:
    return [f"{base}[{i + 1}]" for i in range(n)]


def mat_names(base: str, n: int) -> list:
    return [f"{base}[{i + 1},{j + 1}]" for i in range(n) for j in range(n)]


def _params(key, names, starts, unit, desc):
    starts = list(np.ravel(starts))
    return [Var(nm, "parameter", float(s), unit, desc, key=key, index=i)
            for i, (nm, s) in enumerate(zip(names, starts))]


def _scalar(key, start, unit, desc):
    return _params(key, [key], [start], unit, desc)


def _common_params(mode_desc: str):
    return [Var("dt", "parameter", DT_DEFAULT, "s",
                "internal fixed step of the RK4 integrator (the communication step need not be a "
                "multiple of it)", key="dt"),
            Var("input_mode", "parameter", "extrapolate", None, mode_desc, vtype="String",
                key="input_mode")]


_MODE = ("how the input {u} is continued over a communication step: 'extrapolate' (default: "
         "quartic through the last 5 samples, reduced to the cubic exact at the RK4 stage times), "
         "'cubic' (Lagrange cubic through the last 4 samples) or 'hold' (zero-order hold)")
_MODE_CTRL = _MODE.format(u="y")
_MODE_PLANT = _MODE.format(u="theta")


def _outputs(ports: list, n: int, units: dict, descs: dict) -> list:
    out = []
    for port, width in ports:
        if width == 1:
            names = [port]
        elif width == n:
            names = vec_names(port, n)
        else:
            names = mat_names(port, n)
        out += [Var(nm, "output", None, units.get(port), descs.get(port, ""), key=port, index=i)
                for i, nm in enumerate(names)]
    return out


_OUT_UNITS = {"theta": "1", "theta_hat": "1", "z": "1/s", "Gamma": "1", "H_hat": "1", "y": "1"}
_OUT_DESC = {
    "theta": "actuation theta = theta_hat + S_D (to the plant)",
    "theta_hat": "estimate of the optimiser theta*",
    "z": "rate of theta_hat (z-filter state)",
    "Gamma": "estimate of the inverse Hessian 1/H* (Riccati filter)",
    "H_hat": "estimate of the Hessian H*",
    "y": "map output y = Q(theta(t - D))",
}


def _values(vals: dict, key: str):
    return vals[key]


def _mode(vals) -> str:
    mode = str(vals["input_mode"])
    if mode not in INPUT_MODES:
        raise ValueError(f"input_mode = {mode!r} must be one of {list(INPUT_MODES)}")
    return mode


def _dt(vals) -> float:
    import math
    dt = float(vals["dt"])
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt = {dt!r} must be a finite number > 0")
    return dt


# --- scalar KHV controller -------------------------------------------------------------
def scalar_controller_spec() -> ModelSpec:
    from systems.params import ScalarKHV
    p = ScalarKHV()
    v = []
    v += _scalar("T_star", p.T_star, "s", "prescribed convergence time T* (T = (2D + T*)/(4 - delta_zeta + c))")
    v += _scalar("D", p.D, "s", "known map delay D (dither phase advance and theta_hat(t - D))")
    v += _scalar("a", p.a, "1", "dither amplitude a (0 < a < 1)")
    v += _scalar("omega", p.omega, "rad/s", "dither frequency omega")
    v += _params("zeta0", ["zeta0_1", "zeta0_2"], p.zeta0, "1",
                 "initial state of the T-oscillator zeta on the unit circle")
    v += _params("xi0", ["xi0_1", "xi0_2"], p.xi0, "1",
                 "initial state of the 2T-oscillator xi on the unit circle")
    v += _scalar("theta0", p.theta0, "1", "theta_hat on the initial interval [-2T, 0]")
    v += _scalar("z0", p.z0, "1/s", "z on the initial interval [-2T, 0]")
    v += _scalar("Gamma0", p.Gamma0, "1", "Gamma on [-2T, 0] (H_hat = 1/Gamma0 there)")
    v += _scalar("start_delay", p.start_delay, "s",
                 "start of the algorithm: 0 (the paper's loop) or >= D; with a plant whose history "
                 "is 'hold', start_delay = D keeps the prescribed times, shifted by start_delay "
                 "(the dither runs from t = 0, the states rest at their initial values until then)")
    v += _common_params(_MODE_CTRL)
    v.append(Var("y", "input", 0.0, "1", "measured map output y(t)", key="y"))
    ports = [("theta", 1), ("theta_hat", 1), ("z", 1), ("Gamma", 1), ("H_hat", 1)]
    v += _outputs(ports, 1, _OUT_UNITS, _OUT_DESC)

    def build(vals):
        from systems.khv_scalar import khv_controller
        q = ScalarKHV(T_star=vals["T_star"], D=vals["D"], a=vals["a"], omega=vals["omega"],
                      zeta0=tuple(vals["zeta0"]), xi0=tuple(vals["xi0"]), theta0=vals["theta0"],
                      z0=vals["z0"], Gamma0=vals["Gamma0"], start_delay=vals.get("start_delay", 0.0))
        dt = q.check_dt(_dt(vals))
        return Built(khv_controller(q), dt, _mode(vals), False)

    return ModelSpec("PTESController",
                     "KHV prescribed-time Newton extremum seeking controller, scalar, map delay D "
                     "(Espitia, Poveda, Krstic); input y, output theta = theta_hat + S_D",
                     "controller", "y", 1, ports, v, build, (0.0, 100.0, 1e-4))


# --- scalar exponential baseline -------------------------------------------------------
def exp_controller_spec() -> ModelSpec:
    from systems.params import ScalarExp
    p = ScalarExp()
    v = []
    v += _scalar("D", p.D, "s", "known map delay D (predictor term and dither phase advance)")
    v += _scalar("a", p.a, "1", "dither amplitude a (0 < a < 1)")
    v += _scalar("omega", p.omega, "rad/s", "dither frequency omega")
    v += _scalar("theta0", p.theta0, "1", "theta_hat on the initial interval [-D, 0]")
    v += _scalar("z0", p.z0, "1/s", "initial z")
    v += _scalar("Gamma0", p.Gamma0, "1", "initial Gamma (estimate of 1/H*)")
    v += _scalar("c", p.c, "1/s", "z-filter gain c (c > K > 0)")
    v += _scalar("K", p.K, "1/s", "Newton gain K (0 < K < c)")
    v += _scalar("w_r", p.w_r, "1/s", "Riccati filter gain w_r > 0")
    v += _common_params(_MODE_CTRL)
    v.append(Var("y", "input", 0.0, "1", "measured map output y(t)", key="y"))
    ports = [("theta", 1), ("theta_hat", 1), ("z", 1), ("Gamma", 1), ("H_hat", 1)]
    v += _outputs(ports, 1, _OUT_UNITS, dict(_OUT_DESC, H_hat="1/Gamma (the baseline has no Hessian filter)"))

    def build(vals):
        from systems.exp_scalar import exp_controller
        q = ScalarExp(D=vals["D"], a=vals["a"], omega=vals["omega"], theta0=vals["theta0"],
                      z0=vals["z0"], Gamma0=vals["Gamma0"], c=vals["c"], K=vals["K"], w_r=vals["w_r"])
        dt = q.check_dt(_dt(vals))
        return Built(exp_controller(q), dt, _mode(vals), False)

    return ModelSpec("ExpNewtonController",
                     "Exponential delay-compensated Newton extremum seeking controller (Oliveira, "
                     "Krstic, Tsubakino 2017), the paper's baseline; same ports as PTESController",
                     "controller", "y", 1, ports, v, build, (0.0, 100.0, 1e-4))


# --- multivariable KHV controller ----------------------------------------------------------
def multivar_example(n: int) -> dict:
    """The paper's multivariable example for n = 2; for other n the same pattern, blockwise."""
    n = int(n)
    if n < 1:
        raise ValueError(f"dim = {n!r} must be >= 1")
    blocks_ = [np.array([[-2.0, -2.0], [-2.0, -4.0]])] * (n // 2) + ([np.array([[-2.0]])] if n % 2 else [])
    H = np.zeros((n, n))
    k = 0
    for b in blocks_:
        m = b.shape[0]
        H[k:k + m, k:k + m] = b
        k += m
    theta_star = np.array([float(i % 2) for i in range(n)])          # (0, 1, 0, 1, ...)
    theta0 = theta_star + np.array([-1.0 if i % 2 == 0 else 1.0 for i in range(n)])
    Gamma0 = -np.diag([0.01 if i % 2 == 0 else 0.005 for i in range(n)])
    return {"theta_star": theta_star, "H_star": H, "y_star": 1.0, "theta0": theta0, "Gamma0": Gamma0}


def multivar_controller_spec(n: int) -> ModelSpec:
    from systems.params_multivar import MultivarKHV
    ex = multivar_example(n)
    p = MultivarKHV(theta_star=ex["theta_star"], H_star=ex["H_star"], y_star=ex["y_star"],
                    theta0=ex["theta0"], Gamma0=ex["Gamma0"], z0=np.zeros(n))
    v = []
    v += _scalar("T_star", p.T_star, "s", "prescribed convergence time T* (T = T*/(4 - delta_zeta + c))")
    v += _params("a", vec_names("a", n), p.a, "1", "dither amplitude of each channel")
    v += _scalar("omega", p.omega, "rad/s",
                 "base dither frequency; channel i runs at omega_i' omega (n = 2: 50 omega, 70 omega)")
    v += _params("zeta0", ["zeta0_1", "zeta0_2"], p.zeta0, "1", "initial state of the T-oscillator")
    v += _params("xi0", ["xi0_1", "xi0_2"], p.xi0, "1", "initial state of the 2T-oscillator")
    v += _params("theta0", vec_names("theta0", n), p.theta0, "1", "theta_hat on [-2T, 0]")
    v += _params("z0", vec_names("z0", n), p.z0, "1/s", "z on [-2T, 0]")
    v += _params("Gamma0", mat_names("Gamma0", n), p.Gamma0, "1",
                 "Gamma on [-2T, 0] (H_hat = inv(Gamma0) there)")
    v += _common_params(_MODE_CTRL)
    v.append(Var("y", "input", 0.0, "1", "measured map output y(t)", key="y"))
    ports = [("theta", n), ("theta_hat", n), ("z", n), ("Gamma", n * n), ("H_hat", n * n)]
    v += _outputs(ports, n, _OUT_UNITS, _OUT_DESC)

    def build(vals):
        from systems.khv_multivar import khv_multivar_controller
        q = MultivarKHV(T_star=vals["T_star"], a=vals["a"], omega=vals["omega"],
                        zeta0=tuple(vals["zeta0"]), xi0=tuple(vals["xi0"]), theta0=vals["theta0"],
                        z0=vals["z0"], Gamma0=np.reshape(vals["Gamma0"], (n, n)),
                        theta_star=ex["theta_star"], H_star=ex["H_star"], y_star=ex["y_star"])
        dt = q.check_dt(_dt(vals))
        return Built(khv_multivar_controller(q), dt, _mode(vals), False)

    return ModelSpec(f"PTESController_n{n}",
                     f"KHV prescribed-time multivariable Newton extremum seeking controller, n = {n}, "
                     "delay-free map; input y, outputs theta[i] = theta_hat[i] + S_i",
                     "controller", "y", 1, ports, v, build, (0.0, 60.0, 1e-4))


# --- plants ---------------------------------------------------------------------------
def _plant_build(n: int | None):
    def build(vals):
        from blocks.delayed_map import DelayedMap
        from systems.params import check_dt, finite, nonnegative
        D = nonnegative("D", vals["D"])
        y_star = finite("y_star", vals["y_star"])
        if n is None:
            theta_star = finite("theta_star", vals["theta_star"])
            H = finite("H_star", vals["H_star"])
            hist = finite("theta_history", vals["theta_history"])
        else:
            from systems.params_multivar import matrix, symmetric, vector
            theta_star = vector("theta_star", vals["theta_star"], n)
            H = symmetric("H_star", matrix("H_star", vals["H_star"], n))
            hist = vector("theta_history", vals["theta_history"], n)
        dt = check_dt(_dt(vals), None, {"D": D})
        history = str(vals.get("map_history", "hold"))      # the n-input plant has no choice: hold
        if history == "paper":
            a, omega = finite("a", vals["a"]), finite("omega", vals["omega"])
            plant = DelayedMap(D, y_star, theta_star, H, theta_history=hist, history="paper",
                               a=a, omega=omega)
        else:
            from blocks.delayed_map import check_map_history
            check_map_history(history)
            plant = DelayedMap(D, y_star, theta_star, H, theta_history=hist)
        return Built(plant, dt, _mode(vals), D == 0, delay_only=D > 0)
    return build


def scalar_plant_spec() -> ModelSpec:
    from systems.params import ScalarKHV
    p = ScalarKHV()
    v = []
    v += _scalar("D", p.D, "s", "output delay D: y(t) = Q(theta(t - D))")
    v += _scalar("y_star", p.y_star, "1", "extremum value y*")
    v += _scalar("theta_star", p.theta_star, "1", "optimiser theta*")
    v += _scalar("H_star", p.H_star, "1", "Hessian H* of Q(theta) = y* + H*/2 (theta - theta*)^2")
    v += _scalar("theta_history", p.theta0, "1",
                 "theta_hat assumed on [-D, 0) (the native closed loop uses theta0)")
    v.append(Var("map_history", "parameter", p.map_history, None,
                 "the map input on [-D, 0): 'paper' (default) theta_history + a sin(omega (s + D)), "
                 "the dither already running as in the paper's closed loop; 'hold' theta_history "
                 "alone (a plant that saw no dither before t = 0)", vtype="String", key="map_history"))
    v += _scalar("a", p.a, "1", "dither amplitude of the 'paper' history (the controller's a)")
    v += _scalar("omega", p.omega, "rad/s", "dither frequency of the 'paper' history (the controller's omega)")
    v += _common_params(_MODE_PLANT)
    v.append(Var("theta", "input", p.theta0, "1", "map input theta(t)", key="theta"))
    ports = [("y", 1)]
    v += _outputs(ports, 1, _OUT_UNITS, _OUT_DESC)
    return ModelSpec("DelayedQuadraticMap",
                     "Quadratic map with output delay, y(t) = y* + H*/2 (theta(t - D) - theta*)^2 "
                     "(the paper's scalar example)",
                     "plant", "theta", 1, ports, v, _plant_build(None), (0.0, 100.0, 1e-4))


def multivar_plant_spec(n: int) -> ModelSpec:
    ex = multivar_example(n)
    v = []
    v += _scalar("D", 0.0, "s", "output delay D: y(t) = Q(theta(t - D)) (the paper's example is delay-free)")
    v += _scalar("y_star", ex["y_star"], "1", "extremum value y*")
    v += _params("theta_star", vec_names("theta_star", n), ex["theta_star"], "1", "optimiser theta*")
    v += _params("H_star", mat_names("H_star", n), ex["H_star"], "1",
                 "symmetric Hessian H* of Q = y* + 1/2 (theta - theta*)^T H* (theta - theta*)")
    v += _params("theta_history", vec_names("theta_history", n), ex["theta0"], "1",
                 "input theta assumed on [-D, 0) (used when D > 0)")
    v += _common_params(_MODE_PLANT)
    v += [Var(nm, "input", float(s), "1", "map input theta(t)", key="theta", index=i)
          for i, (nm, s) in enumerate(zip(vec_names("theta", n), ex["theta0"]))]
    ports = [("y", 1)]
    v += _outputs(ports, n, _OUT_UNITS, _OUT_DESC)
    return ModelSpec(f"DelayedQuadraticMap_n{n}",
                     f"Quadratic map of {n} inputs with output delay D (default 0), "
                     "y(t) = y* + 1/2 (theta(t - D) - theta*)^T H* (theta(t - D) - theta*)",
                     "plant", "theta", n, ports, v, _plant_build(n), (0.0, 60.0, 1e-4))


# --- registry ---------------------------------------------------------------------------
def get_spec(name: str) -> ModelSpec:
    """The spec of an FMU model by its name (``PTESController_n3`` etc.)."""
    fixed = {"PTESController": scalar_controller_spec, "ExpNewtonController": exp_controller_spec,
             "DelayedQuadraticMap": scalar_plant_spec}
    if name in fixed:
        return fixed[name]()
    m = re.fullmatch(r"(PTESController|DelayedQuadraticMap)_n(\d+)", name)
    if m:
        n = int(m.group(2))
        return multivar_controller_spec(n) if m.group(1) == "PTESController" else multivar_plant_spec(n)
    raise KeyError(f"unknown FMU model {name!r}; known: {sorted(fixed)} and "
                   "PTESController_n<N>, DelayedQuadraticMap_n<N>")


def model_names(dim: int = 2) -> list:
    return ["PTESController", f"PTESController_n{dim}", "DelayedQuadraticMap",
            f"DelayedQuadraticMap_n{dim}", "ExpNewtonController"]


def collect(spec: ModelSpec, values: dict) -> dict:
    """Parameter values by FMI name -> by key (vectors as arrays, in flat order)."""
    out: dict = {}
    for v in spec.parameters:
        n = sum(1 for w in spec.parameters if w.key == v.key)
        if n == 1 and v.name == v.key:
            out[v.key] = values[v.name]
        else:
            out.setdefault(v.key, [None] * n)[v.index] = values[v.name]
    return {k: (np.array(x, dtype=float) if isinstance(x, list) else x) for k, x in out.items()}
