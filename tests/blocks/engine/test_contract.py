"""The checked block contract: signatures against declared ports, and the engine's hooks."""
from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from blocks import Block, Constant, Diagram, DiagramError, Simulator
from blocks.base import DelayLine, Guard
from blocks.transport_delay import delay_capacity, delay_commit, delay_read


def _gain_ok(t, x, p, u, y):
    y[0] = p[0] * u[0]


def _gain_misnamed(t, x, p, v, y):
    y[0] = p[0] * v[0]


def _gain_short(t, x, p, u):
    pass


def _double(t, x, p, u, dx):
    dx[0] = u[0]


class _Gain(Block):
    def __init__(self, fn, deriv=None):
        super().__init__()
        self.output_fn = fn
        self.derivative_fn = deriv
        self.add_param("k", 2.0)
        self.add_input("u")
        self.add_output("y")
        self.direct("u", "y")
        if deriv is not None:
            self.add_state("x", 0.0)


def _loop(block):
    d = Diagram("c")
    d.add("one", Constant(1.0))
    d.add("g", block)
    d.connect("one.y", "g.u")
    d.expose_output("y", "g.y")
    return d


def test_a_well_formed_block_runs():
    res = Simulator(_loop(_Gain(_gain_ok)), 1e-2, compiled=False).simulate(0.1, record=["y"])
    assert np.all(res["y"] == 2.0)


def test_misnamed_argument_names_block_function_and_port():
    with pytest.raises(DiagramError, match=r"block _Gain 'g': argument 4 of _gain_misnamed is named "
                                           r"'v', but the engine passes the input port 'u'"):
        Simulator(_loop(_Gain(_gain_misnamed)), 1e-2, compiled=False)


def test_wrong_number_of_arguments_is_refused():
    with pytest.raises(DiagramError, match=r"_gain_short\(t, x, p, u\) takes 4 arguments, but the "
                                           r"engine passes 5: \(t, x, p, u, y\)"):
        Simulator(_loop(_Gain(_gain_short)), 1e-2, compiled=False)


def test_derivative_signature_is_checked_too():
    def bad_deriv(t, x, p, u, d):
        d[0] = u[0]
    with pytest.raises(DiagramError, match="argument 5 of .*bad_deriv is named 'd'.*'dx'"):
        Simulator(_loop(_Gain(_gain_ok, bad_deriv)), 1e-2, compiled=False)


class _Hold(Block):
    """A block of the test's own that asks the engine for a delay line through the hook."""

    def __init__(self, tau):
        super().__init__()
        self.add_param("tau", tau)
        self.add_input("u")
        self.add_output("y")

    def delay_line(self):
        tau = float(self.params["tau"])
        return DelayLine(1, "tau", delay_read, delay_commit,
                         lambda times, dt: (np.full((len(times), 1), -1.0), np.zeros((len(times), 1))),
                         lambda dt: delay_capacity(tau, dt))


def test_any_block_can_be_a_delay_through_the_hook():
    d = Diagram("h")
    d.add("one", Constant(3.0))
    d.add("h", _Hold(0.5))
    d.connect("one.y", "h.u")
    d.expose_output("y", "h.y")
    res = Simulator(d, 1e-2, compiled=False).simulate(1.0, record=["y"])
    assert np.all(res["y"][res.t < 0.49] == -1.0) and np.allclose(res["y"][res.t > 0.56], 3.0)


def test_guards_are_declared_by_blocks():
    from blocks.gamma_filter import GammaFilter
    (g,) = GammaFilter(-1.0).guards()
    assert isinstance(g, Guard) and (g.counter, g.bound) == ("clamped", "gamma_max")
    assert "gamma_max = 1000" in g.message("ctrl/Gamma_filter", 3, 1e3, 2.0)


def test_the_engine_imports_no_particular_block():
    engine = Path(__file__).resolve().parents[3] / "blocks" / "engine"
    blocks_dir = engine.parent
    block_modules = {f.stem for f in blocks_dir.glob("*.py")} - {"__init__", "base", "flat", "diagram",
                                                                   "result", "csv_layout"}
    for f in engine.glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 2:
                assert (node.module or "").split(".")[0] not in block_modules, (f.name, node.module)
