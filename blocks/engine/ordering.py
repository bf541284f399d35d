"""Execution order: topological sort over per-port direct-feedthrough edges.

Nodes are (block path, output port). Output ``o`` of block B depends on the
node driving each input ``i`` with (i, o) in B.feedthrough. Transport delays
and integrators declare no feedthrough, which is what breaks feedback loops.
"""
from __future__ import annotations

from ..diagram import EXT, DiagramError, Flat


def _node_deps(flat: Flat):
    deps: dict[tuple[str, str], list] = {}
    for path, blk in flat.blocks.items():
        for out in blk.outputs:
            srcs = []
            for inp in blk.feeds(out):
                src = flat.drives[(path, inp)]
                srcs.append((src, (path, inp)))
            deps[(path, out)] = srcs
    return deps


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


def exported_feedthrough(flat: Flat) -> set[tuple[str, str]]:
    """Pairs (exported input, exported output) joined by feedthrough edges."""
    deps = _node_deps(flat)
    memo: dict = {}

    def reach(src) -> frozenset:
        if src[0] == EXT:
            return frozenset([src[1]])
        if src in memo:
            return memo[src]
        memo[src] = frozenset()
        acc = set()
        for s, _ in deps.get(src, []):
            acc |= reach(s)
        memo[src] = frozenset(acc)
        return memo[src]

    pairs = set()
    for out, src in flat.outputs.items():
        for inp in reach(src):
            pairs.add((inp, out))
    return pairs
