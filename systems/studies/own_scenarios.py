"""Scenarios of your own models: a scenario's controller on your plant, or a whole diagram of yours.

    sc = own_scenario(plant="my_plant.py:plant", base="scalar")     # ptes simulate scalar --plant ...
    sc = own_scenario(diagram="loop.py:loop", params="loop.py:LoopSet")   # ptes simulate --diagram ...
    sc.name          # its key: the command line's words, e.g. "scalar --plant /abs/my_plant.py:plant"
    get(sc.name)     # the same scenario, in any process (the sweep's workers resolve it by this key)

--plant FILE.py:FUNC: FUNC() returns the plant, a blocks.Diagram (or Block) with the input theta
and the output y (the shapes of the scenario's controller); the scenario's parameters and
``--set`` are unchanged. Its optimum is unknown, so the prescribed times are checked only where
the caller declares theta_star and H_star to be the plant's (``optimum``).

--diagram FILE.py:FUNC [--params FILE.py:CLASS]: FUNC() (FUNC(params) with a class) returns a
blocks.Diagram; its exposed outputs are recorded. A class declared with
systems.params.declare.param gives the ``--set`` names; where it has ``settle``, ``theta_star``
and ``H_star`` (a loop set, or a subclass of one) and the diagram records theta_hat and Gamma,
the run's prescribed times are checked and ``ptes sweep`` measures its metrics.
"""
from __future__ import annotations

import dataclasses
import inspect
import math
from dataclasses import dataclass

from blocks.base import Block
from blocks.diagram import Diagram

from systems.params.declare import declared
from systems.studies.own_files import load_attr, split_ref

PLANT, DIAGRAM, PARAMS = " --plant ", "--diagram ", " --params "
DIAGRAM_DT = 1e-4            # the default step of a diagram of your own (s)


@dataclass
class NoParameters:
    """The parameter set of a diagram without --params: nothing to set."""


def is_own(name: str) -> bool:
    return isinstance(name, str) and (name.startswith(DIAGRAM) or PLANT in name)


def _absolute(ref: str, option: str) -> str:
    path, attr = split_ref(ref, option)
    return f"{path}:{attr}"


def own_scenario(plant: str | None = None, base: str | None = None, diagram: str | None = None,
                 params: str | None = None):
    """The Scenario of ``base --plant plant`` or of ``--diagram diagram [--params params]``."""
    if plant is not None:
        if diagram is not None or params is not None:
            raise ValueError("--plant FILE.py:FUNC replaces a SCENARIO's plant; --diagram FILE.py:FUNC "
                             "(with --params) is a whole diagram: give one of them")
        if base is None:
            raise ValueError("--plant FILE.py:FUNC needs a SCENARIO whose controller runs on it, "
                             "e.g. ptes simulate scalar --plant my_plant.py:plant")
        return get(f"{base}{PLANT}{_absolute(plant, '--plant')}")
    if diagram is None:
        raise ValueError("--params FILE.py:CLASS goes with --diagram FILE.py:FUNC")
    if base is not None:
        raise ValueError(f"give either SCENARIO ({base}) or --diagram FILE.py:FUNC (a whole diagram of "
                         "your own), not both; --plant FILE.py:FUNC runs SCENARIO's controller on your plant")
    key = DIAGRAM + _absolute(diagram, "--diagram")
    return get(key + (PARAMS + _absolute(params, "--params") if params is not None else ""))


_CACHE: dict = {}


def get(key: str):
    """The Scenario of a key made by ``own_scenario`` (built once per process)."""
    if key not in _CACHE:
        _CACHE[key] = _plant_scenario(key) if PLANT in key else _diagram_scenario(key)
    return _CACHE[key]


def _diagram_of(obj, what: str, ref: str):
    if not isinstance(obj, Block):
        raise ValueError(f"{what} {ref}: returned {type(obj).__name__}, not a blocks.Diagram")
    return obj


def _call(fn, ref: str, option: str, *args):
    try:
        return fn(*args)
    except ValueError:
        raise
    except Exception as e:
        raise ValueError(f"{option} {ref}: {getattr(fn, '__name__', 'it')}"
                         f"({'params' if args else ''}) raised {type(e).__name__}: {e}") from None


def _function(ref: str, option: str):
    fn = load_attr(ref, option)
    if not callable(fn) or isinstance(fn, type):
        what = f"the class {fn.__name__}" if isinstance(fn, type) else repr(fn)
        raise ValueError(f"{option} {ref}: {what} is not a function returning a blocks.Diagram")
    return fn


def _plant_scenario(key: str):
    from systems.studies.scenarios import SCENARIOS
    from systems.studies.scenarios import get as get_builtin

    base_name, _, ref = key.partition(PLANT)
    base = get_builtin(base_name)
    if base.loop is None:
        ok = ", ".join(n for n, s in SCENARIOS.items() if s.loop is not None)
        raise ValueError(f"--plant: scenario {base.name!r} has no plant port (its diagram is not a "
                         f"controller in a loop with a plant); one of {ok}")
    fn = _function(ref, "--plant")
    if inspect.signature(fn).parameters:
        raise ValueError(f"--plant {ref}: {fn.__name__} takes arguments; FUNC() must return the plant "
                         "(a plant with a parameter class: write FUNC() returning FUNC2(Params(...)))")
    _diagram_of(_call(fn, ref, "--plant"), "--plant", ref)      # a bad plant: an error before any run

    def build(p):
        return base.loop(p, plant=_call(fn, ref, "--plant"))
    return dataclasses.replace(base, name=key, build=build, optimum=False,
                               description=f"{base.description}, on the plant {ref.rpartition('/')[2]}")


def _diagram_scenario(key: str):
    ref, _, pref = key[len(DIAGRAM):].partition(PARAMS)
    fn = _function(ref, "--diagram")
    cls = NoParameters
    needed = [q for q in inspect.signature(fn).parameters.values() if q.default is q.empty]
    if not pref and needed:
        raise ValueError(f"--diagram {ref}: {fn.__name__}({', '.join(q.name for q in needed)}) takes its "
                         "parameter set: give its class with --params FILE.py:CLASS")
    if pref:
        cls = load_attr(pref, "--params")
        if not (isinstance(cls, type) and dataclasses.is_dataclass(cls) and declared(cls)):
            raise ValueError(f"--params {pref}: {cls!r} is not a dataclass with fields declared by "
                             "systems.params.declare.param")

    def build(p):
        return _diagram_of(_call(fn, ref, "--diagram", *(() if cls is NoParameters else (p,))),
                           "--diagram", ref)
    d = build(_call(cls, pref, "--params"))
    if not isinstance(d, Diagram) or not d.outputs:
        raise ValueError(f"--diagram {ref}: the diagram exposes no output to record "
                         "(Diagram.expose_output)")
    from systems.studies.scenarios import Scenario

    name = ref.rpartition("/")[2]
    return Scenario(key, cls, build, math.nan, DIAGRAM_DT, tuple(d.outputs),
                    f"the diagram {name}" + (f" with {pref.rpartition('/')[2]}" if pref else ""),
                    dither=False)
