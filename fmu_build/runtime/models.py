"""What an FMU exposes, derived from its model: a diagram builder and a declared parameter class.

A ``Model`` (the project's are declared in ``fmu_build.runtime.builtin``, a user's comes
from ``fmu_build.runtime.own``) says how to build a diagram from a parameter set; ``spec_of``
derives the rest, the same way for every model:

* the FMU parameters are the fields of the parameter class declared with
  ``systems.params.declare.param`` (only those of the model's role, when it has one; of a
  user's class, those declared with an ``fmu=`` role when it gives any, else all), then
  ``FMUOptions`` (dt, input_mode); units, descriptions and bounds come from the declarations,
  the start values from the parameter set (``--set`` values and derived ones included);
* the FMU inputs and outputs are the diagram's exposed inputs and outputs, in the order
  exposed, with the unit and description given to ``Diagram.expose_input/expose_output``
  (or, for a diagram that states none, the model's ``ports`` table);
* a parameter set is built by the class (which validates it and names the offending
  parameter), its ``check_dt`` if it has one, and the diagram builder.

FMI names follow the structured convention: vectors ``theta[1]``..``theta[n]``, matrices
``Gamma[1,1]``..``Gamma[n,m]`` (row-major, 1-based, as the engine stores them), the two
entries of a phase ``zeta0_1``, ``zeta0_2``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from blocks.suggest import did_you_mean

from systems.params.checking import check_values
from systems.params.declare import choice, declared, param
from systems.params.rules import step_checks

DT_DEFAULT = 1e-4
INPUT_MODES = ("extrapolate", "cubic", "hold")
#: master_order -> whether the controller uses its input one communication step late
SAMPLE_LAG = {"jacobi": False, "gauss-seidel": True}
FMI_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class ModelError(ValueError):
    """A model cannot become an FMU (the message names what is wrong)."""


@dataclass
class FMUOptions:
    """The settings every FMU of this project has besides its model's parameters."""
    dt: float = param(DT_DEFAULT, unit="s", fmu="fmu", bounds="> 0; resolves the dither; <= every delay",
                      doc="internal fixed step of the RK4 integrator (the communication step need not "
                          "be a multiple of it)")
    input_mode: str = param("extrapolate", kind="choice", choices=INPUT_MODES, fmu="fmu",
                            doc="how the input is continued over a communication step: 'extrapolate' "
                                "(default: quartic through the last 5 samples, reduced to the cubic "
                                "exact at the RK4 stage times), 'cubic' (Lagrange cubic through the "
                                "last 4 samples) or 'hold' (zero-order hold)")

    checks = (step_checks,)

    def __post_init__(self):
        self.input_mode = choice("input_mode", self.input_mode, INPUT_MODES)
        self.dt = float(self.dt)
        check_values(self)


@dataclass
class ControllerOptions:
    """The co-simulation settings of every controller FMU. Their variables come after all
    the others (added later: the value references before them stay as they were)."""
    master_order: str = param("jacobi", kind="choice", choices=tuple(SAMPLE_LAG), fmu="controller",
                              doc="the master's step order: 'jacobi' (default: every FMU steps from the "
                                  "outputs at t) or 'gauss-seidel' (one FMU steps first and the other "
                                  "receives its outputs at t + h, either way round, with a plant without "
                                  "direct feedthrough such as the delayed map); 'gauss-seidel' uses "
                                  "each y one communication step late, which restores the loop delay D "
                                  "(docs/theory.md section 11)")

    def __post_init__(self):
        self.master_order = choice("master_order", self.master_order, tuple(SAMPLE_LAG))


@dataclass(frozen=True)
class Values:
    """The derived values a C FMU computes at initialization: ``fn(args..., V)`` in the
    translatable subset (``systems.params.derived``); each argument is an FMU parameter (by
    its name) or one of the constant arrays ``consts``; V has ``size`` entries."""
    fn: object
    size: int
    consts: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Model:
    """One FMU model, declared once: its diagram builder and its declared parameter class.

    Everything an FMU needs is derived from these two (``spec_of``); the other fields say
    only what they cannot: the role, values fixed by the model, port documentation for
    diagrams that carry none, derived values for the C FMUs, the SSP the model belongs to.
    """
    name: str
    description: str
    diagram: object                   # diagram(p) -> Diagram; p is None when params is None
    params: type | None = None        # a dataclass declared with systems.params.declare.param
    role: str | None = None           # "controller" | "plant": only fields of this FMU role (None: all)
    defaults: dict = field(default_factory=dict)  # constructor values: starts of FMU parameters, else fixed
    ports: dict = field(default_factory=dict)   # port -> (unit, description), where the diagram has none
    input_start: object = None        # p -> flat start values of the inputs (None: zeros)
    values: Values | None = None
    ssp: str | None = None            # the SSP system it is one component of (its role names the component)
    experiment: tuple = (0.0, 100.0, DT_DEFAULT)
    source: dict = field(default_factory=dict)  # how to find the model again (the FMU's build record)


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
    choices: tuple = ()            # the values a String parameter may take


@dataclass
class Built:
    diagram: object
    dt: float
    input_mode: str
    feedthrough: bool              # does an output depend on an input at the same instant?
    delay_only: bool = False       # does every input feed nothing but transport delays?
    sample_lag: bool = False       # is each input sample used one communication step late?
    params: object = None          # the parameter set it was built from (its class names the comm_checks)


@dataclass
class ModelSpec:
    name: str
    description: str
    model: Model
    input_ports: list              # [(diagram input name, width)], in layout order
    output_ports: list             # [(diagram output name, width)]
    variables: list
    build: object                  # build(values: dict key -> scalar/array/str) -> Built
    settings: dict                 # the build-time values (``--set``)
    kinds: dict                    # parameter key -> declared kind
    shapes: dict                   # parameter key -> shape of its value
    feedthrough: bool              # may an output depend on an input at the same instant?
    default_experiment: tuple = (0.0, 100.0, DT_DEFAULT)
    params: object = None          # the parameter set of the build-time values: its class names the checks

    def var(self, name: str) -> Var:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    @property
    def role(self):
        return self.model.role

    @property
    def inputs(self) -> list:
        return [v for v in self.variables if v.causality == "input"]

    @property
    def outputs(self) -> list:
        return [v for v in self.variables if v.causality == "output"]

    @property
    def parameters(self) -> list:
        return [v for v in self.variables if v.causality == "parameter"]

    @property
    def input_names(self) -> list:
        return [p for p, _ in self.input_ports]

    def starts(self) -> dict:
        """The start value of every parameter, by FMI name."""
        return {v.name: v.start for v in self.parameters}


# --- names ------------------------------------------------------------------------------
def fmi_names(base: str, shape, phase: bool = False) -> list:
    """FMI names of a value of this shape (structured naming, 1-based, row-major)."""
    shape = tuple(shape)
    if phase:
        return [f"{base}_1", f"{base}_2"]
    if shape == ():
        return [base]
    if len(shape) == 1:
        return [f"{base}[{i + 1}]" for i in range(shape[0])]
    if len(shape) == 2:
        return [f"{base}[{i + 1},{j + 1}]" for i in range(shape[0]) for j in range(shape[1])]
    raise ModelError(f"{base} has shape {shape}: an FMU variable is a scalar, a vector or a matrix")


def _value_shape(d, value) -> tuple:
    if d.kind == "phase":
        return (2,)
    if d.kind in ("vector", "matrix"):
        return np.shape(value)
    return ()


# --- settings ------------------------------------------------------------------------------
def declarations(model: Model) -> tuple:
    """(FMU parameter declarations of the class, all its declarations, FMUOptions' ones)."""
    cls = model.params
    every = declared(cls) if cls is not None else []
    if model.role:
        own = declared(cls, model.role)
    else:                 # a class that gives some fields an FMU role exposes those, else all of them
        own = [d for d in every if d.fmu] if any(d.fmu for d in every) else every
    return own, every, declared(FMUOptions)


def coerce(d, value):
    """A --set value in the form the parameter class takes (phase: a pair; matrix: rows)."""
    if d.kind == "choice":
        return str(value)
    if d.kind == "phase":
        return tuple(float(x) for x in np.ravel(value))
    if d.kind == "matrix":
        arr = np.asarray(value, dtype=float)
        n = math.isqrt(arr.size)
        return arr.reshape(n, n) if arr.ndim <= 1 and n * n == arr.size else arr
    if d.kind == "vector":
        return np.asarray(value, dtype=float)
    return value


def split_settings(model: Model, settings: dict) -> tuple:
    """(FMU parameter starts, values of the class's other fields, FMUOptions starts); an unknown
    name is a ModelError listing the known ones."""
    own, every, options = declarations(model)
    by_name = {d.name: d for d in every + options}
    unknown = [k for k in settings if k not in by_name]
    if unknown:
        raise ModelError(f"--set {unknown[0]}: {model.name} has no parameter {unknown[0]!r}"
                         f"{did_you_mean(unknown[0], by_name)}; its parameters: {', '.join(sorted(by_name))}")
    fmu = {d.name for d in own}
    opt = {d.name for d in options}
    pick = lambda keep: {k: coerce(by_name[k], v) for k, v in settings.items() if keep(k)}
    return pick(lambda k: k in fmu), pick(lambda k: k not in fmu and k not in opt), pick(lambda k: k in opt)


# --- the spec ------------------------------------------------------------------------------
def spec_of(model: Model, settings: dict | None = None, feedthrough: bool | None = None) -> ModelSpec:
    """The FMU of ``model`` built with ``settings`` (name -> value, any declared parameter).

    feedthrough: whether to declare the outputs dependent on the inputs (default: whether the
    diagram of these settings has such a path; the build may know of other configurations)."""
    settings = dict(settings or {})
    own, _every, options = declarations(model)
    late = declared(ControllerOptions) if model.role == "controller" else []     # after all others
    late0 = ControllerOptions(**{d.name: settings[d.name] for d in late if d.name in settings}) if late else None
    starts, others, opt_starts = split_settings(model, {k: v for k, v in settings.items()
                                                        if k not in {d.name for d in late}})
    fmu_keys = {d.name for d in own}
    fixed = {k: v for k, v in dict(model.defaults, **others).items() if k not in fmu_keys}
    cls = model.params
    p0 = cls(**fixed, **{k: v for k, v in model.defaults.items() if k in fmu_keys}, **starts) \
        if cls is not None else None
    opts0 = FMUOptions(**opt_starts)
    d0 = diagram_of(model, p0)
    added = [d for d in own if d.appended]          # after every earlier variable: value references stay
    variables, kinds, shapes = parameter_vars([(d, p0) for d in own if not d.appended]
                                              + [(d, opts0) for d in options], model.name)
    ins, outs = _ports(model, d0, p0, variables)
    input_ports = [(v.key, sum(1 for w in ins if w.key == v.key)) for v in ins if v.index == 0]
    output_ports = [(v.key, sum(1 for w in outs if w.key == v.key)) for v in outs if v.index == 0]
    variables += ins + outs
    late_vars, late_kinds, _ = parameter_vars([(d, late0) for d in late], model.name)
    added_vars, added_kinds, added_shapes = parameter_vars([(d, p0) for d in added], model.name)
    variables += late_vars + added_vars
    kinds.update(late_kinds, **added_kinds)
    shapes.update(added_shapes)
    _check_names(model.name, variables)

    def build(vals: dict) -> Built:
        kw = {d.name: _shaped(d, vals[d.name], shapes.get(d.name)) for d in own}
        q = cls(**fixed, **kw) if cls is not None else None
        opts = FMUOptions(vals["dt"], str(vals["input_mode"]))
        dt = q.check_dt(opts.dt) if hasattr(q, "check_dt") else opts.dt
        built = built_of(diagram_of(model, q), dt, opts.input_mode)
        built.params = q
        if late:
            built.sample_lag = SAMPLE_LAG[ControllerOptions(str(vals["master_order"])).master_order]
        return built

    if feedthrough is None:
        feedthrough = built_of(d0, opts0.dt, opts0.input_mode).feedthrough
    return ModelSpec(model.name, model.description, model, input_ports, output_ports, variables, build,
                     settings, kinds, shapes, bool(feedthrough), model.experiment, p0)


def parameter_vars(fields: list, name: str = "model") -> tuple:
    """(FMU parameter variables, key -> kind, key -> shape) of the declared fields ``[(declaration,
    the parameter set holding its value)]``."""
    kinds, shapes, variables = {}, {}, []
    for d, holder in fields:
        value = getattr(holder, d.name)
        if value is None:
            raise ModelError(f"{name}: parameter {d.name} has no value (None): give it a default, "
                             "or derive it in __post_init__")
        desc = d.doc + (f" ({d.bounds})" if d.bounds and d.kind != "choice" else "")
        kinds[d.name] = d.kind
        if d.kind == "choice":
            variables.append(Var(d.name, "parameter", str(value), None, desc, vtype="String", key=d.name,
                                 choices=d.choices))
            continue
        shapes[d.name] = _value_shape(d, value)
        names = fmi_names(d.name, shapes[d.name], d.kind == "phase")
        flat = np.ravel(np.asarray(value, dtype=float))
        variables += [Var(nm, "parameter", float(x), d.unit, desc, key=d.name, index=i)
                      for i, (nm, x) in enumerate(zip(names, flat))]
    return variables, kinds, shapes


def diagram_of(model: Model, p):
    """The model's diagram of the parameter set p (a ModelError when the builder fails)."""
    from blocks import Diagram

    try:
        d = model.diagram(p)
    except ValueError:
        raise
    except Exception as e:
        raise ModelError(f"{model.name}: building the diagram raised {type(e).__name__}: {e}") from None
    if not isinstance(d, Diagram):
        raise ModelError(f"{model.name}: the diagram builder returned {type(d).__name__} {d!r:.60}, "
                         "not a blocks.Diagram")
    return d


def _ports(model: Model, d, p, params: list) -> tuple:
    if not d.inputs or not d.outputs:
        missing = "input" if not d.inputs else "output"
        raise ModelError(f"{model.name}: the diagram {d.name!r} has no exposed {missing}; an FMU needs at "
                         f"least one input and one output (Diagram.expose_input / expose_output)")
    starts = np.ravel(np.asarray(model.input_start(p), dtype=float)) if model.input_start else None
    ins, outs, k = [], [], 0
    for causality, ports, out in (("input", d.inputs, ins), ("output", d.outputs, outs)):
        for port, shape in ports.items():
            if not FMI_NAME.fullmatch(port):
                raise ModelError(f"{model.name}: the exposed {causality} {port!r} is not a valid FMI "
                                 "variable name (letters, digits and '_', not starting with a digit)")
            unit, desc = d.port_doc.get(port) or model.ports.get(port) or (None, "")
            for i, nm in enumerate(fmi_names(port, shape)):
                start = None
                if causality == "input":
                    start = float(starts[k]) if starts is not None else 0.0
                    k += 1
                out.append(Var(nm, causality, start, unit, desc, key=port, index=i))
    return ins, outs


def _check_names(model: str, variables: list):
    seen = {}
    for v in variables:
        if v.name in seen:
            a = seen[v.name]
            raise ModelError(f"{model}: two FMU variables would be named {v.name!r}: the {a.causality} "
                             f"{a.key!r} and the {v.causality} {v.key!r}; rename one of them")
        seen[v.name] = v


def _shaped(d, v, shape):
    if d.kind == "phase":
        return tuple(np.ravel(v))
    if d.kind == "matrix":
        return np.reshape(v, shape)
    return v


def built_of(diagram, dt: float, input_mode: str) -> Built:
    """The diagram with its co-simulation facts: feedthrough, and whether the inputs feed only
    transport delays (then a step of at most dt may hold them, see blocks.engine.cosim_port)."""
    from blocks.flat import EXT, exported_feedthrough
    from blocks.transport_delay import TransportDelay

    flat = diagram.flatten()
    fed = [flat.blocks[b] for (b, _port), src in flat.drives.items() if src[0] == EXT]
    return Built(diagram, dt, input_mode, bool(exported_feedthrough(flat)),
                 delay_only=bool(fed) and all(isinstance(b, TransportDelay) for b in fed))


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
