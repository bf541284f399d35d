"""Execution order: topological sort over per-port direct-feedthrough edges.

Nodes are (block path, output port). Output ``o`` of block B depends on the
node driving each input ``i`` with (i, o) in B.feedthrough. Transport delays
and integrators declare no feedthrough, which is what breaks feedback loops.
"""
from __future__ import annotations

from ..flat import EXT, DiagramError, Flat, node_deps as _node_deps


def _find_cycle(deps, remaining) -> list:
    """Return one cycle as a list of ((block, out), (block, in)) hops."""
    state: dict = {}
    stack: list = []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for src, via in deps[node]:
            if src[0] == EXT or src not in remaining:
                continue
            if state.get(src) == 1:
                i = stack.index(src)
                return stack[i:] + [src]
            if src not in state:
                found = visit(src)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in remaining:
        if node not in state:
            found = visit(node)
            if found:
                return found
    return []


def sort_outputs(flat: Flat) -> list[tuple[str, str]]:
    """Output nodes in an order where every direct dependency comes first."""
    deps = _node_deps(flat)
    order, done = [], set()
    remaining = list(deps)
    progress = True
    while remaining and progress:
        progress = False
        nxt = []
        for node in remaining:
            if all(src[0] == EXT or src in done for src, _ in deps[node]):
                order.append(node)
                done.add(node)
                progress = True
            else:
                nxt.append(node)
        remaining = nxt
    if remaining:
        cycle = _find_cycle(deps, set(remaining))
        # cycle lists consumers; each depends on the next through one input
        hops = []
        for a, b in zip(cycle, cycle[1:]):
            via = next(v for s, v in deps[a] if s == b)
            hops.append(f"{b[0]}.{b[1]} -> {via[0]}.{via[1]} => {a[0]}.{a[1]}")
        raise DiagramError(
            "algebraic loop (a cycle of direct-feedthrough ports; insert a delay or an "
            "integrator): " + "; ".join(reversed(hops))
        )
    return order


def call_schedule(flat: Flat) -> list[str]:
    """Block paths to evaluate, in order; consecutive outputs of a block merge."""
    calls: list[str] = []
    for path, _ in sort_outputs(flat):
        if not calls or calls[-1] != path:
            calls.append(path)
    return calls
