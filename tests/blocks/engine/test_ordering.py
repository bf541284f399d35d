"""Execution order over per-port feedthrough; algebraic loop detection."""
from __future__ import annotations

import pytest

from blocks import (Constant, Diagram, DiagramError, Gain, Integrator, LTISystem, Simulator, Sum,
                    TransportDelay)
from blocks.engine.ordering import call_schedule, sort_outputs


def test_reverse_insertion_chain_evaluates_correctly():
    d = Diagram("chain")
    d.add("g3", Gain(5.0))
    d.add("g2", Gain(3.0))
    d.add("g1", Gain(2.0))
    d.add("c", Constant(1.5))
    d.connect("g2.y", "g3.u").connect("g1.y", "g2.u").connect("c.y", "g1.u")
    d.expose_output("y", "g3.y")
    assert call_schedule(d.flatten()) == ["c", "g1", "g2", "g3"]
    sim = Simulator(d, 0.1, compiled=False)
    assert sim.outputs()["y"] == 1.5 * 2 * 3 * 5
    assert sim.signal("g1.y")[0] == 3.0
    res = sim.simulate(0.3, record=["y"])
    assert list(res["y"]) == [45.0] * 4


def test_per_port_feedthrough_allows_loop_through_non_feedthrough_port():
    # Sum feeds an Integrator which feeds back to the Sum: no loop (integrator has no feedthrough)
    d = Diagram("ok")
    d.add("s", Sum("+-"))
    d.add("i", Integrator(1.0))
    d.add("c", Constant(0.0))
    d.connect("c.y", "s.u1").connect("i.y", "s.u2").connect("s.y", "i.u")
    order = sort_outputs(d.flatten())
    assert order.index(("i", "y")) < order.index(("s", "y"))


def test_algebraic_loop_names_blocks_and_ports():
    d = Diagram("loop")
    d.add("a", Gain(1.0))
    d.add("b", Gain(2.0))
    d.add("s", Sum("++"))
    d.add("c", Constant(1.0))
    d.connect("c.y", "s.u1").connect("s.y", "a.u").connect("a.y", "b.u").connect("b.y", "s.u2")
    with pytest.raises(DiagramError) as err:
        Simulator(d, 0.1, compiled=False)
    msg = str(err.value)
    assert "algebraic loop" in msg
    for hop in ("s.y -> a.u => a.y", "a.y -> b.u => b.y", "b.y -> s.u2 => s.y"):
        assert hop in msg, msg
    assert "c.y" not in msg                              # only the cycle is reported


def test_self_loop_and_loop_through_subsystem():
    d = Diagram("self")
    d.add("g", Gain(0.5))
    d.connect("g.y", "g.u")
    with pytest.raises(DiagramError, match=r"algebraic loop.*g\.y -> g\.u => g\.y"):
        sort_outputs(d.flatten())
    sub = Diagram("sub")
    sub.add("k", Gain(2.0))
    sub.expose_input("u", "k.u")
    sub.expose_output("y", "k.y")
    outer = Diagram("outer")
    outer.add("sub", sub)
    outer.add("neg", Gain(-1.0))
    outer.connect("sub.y", "neg.u").connect("neg.y", "sub.u")
    with pytest.raises(DiagramError, match=r"algebraic loop.*sub/k\.y -> neg\.u"):
        Simulator(outer, 0.1, compiled=False)


@pytest.mark.parametrize("breaker", ["integrator", "delay", "lti"])
def test_dynamic_blocks_break_loops(breaker):
    import control

    blk = {"integrator": Integrator(1.0), "delay": TransportDelay(0.2, history=1.0),
           "lti": LTISystem(control.tf([1.0], [1.0, 1.0]))}[breaker]
    d = Diagram("broken")
    d.add("g", Gain(-1.0))
    d.add("b", blk)
    d.connect("g.y", "b.u").connect("b.y", "g.u")
    sim = Simulator(d, 0.1, compiled=False)
    sim.simulate(0.5)
    assert sim.t == pytest.approx(0.5)
