"""The flattened form of a diagram and the dependency facts read off it.

A ``Flat`` holds primitive blocks under hierarchical paths ('ctrl/z_filter'),
which input is driven by which output, and the diagram's exported ports. Both
the Diagram (its own feedthrough as a subsystem) and the engine (call order)
read the per-port dependencies from here, so neither imports the other.
"""
from __future__ import annotations

from dataclasses import dataclass


class DiagramError(ValueError):
    """A wiring error; the message names the blocks and ports involved."""


EXT = "@in"  # marker for "driven by an exported input of the diagram"


@dataclass
class Flat:
    """A diagram flattened to primitive blocks with hierarchical names."""
    blocks: dict            # path -> primitive Block (insertion order)
    drives: dict            # (path, input) -> (path, output) or (EXT, name)
    outputs: dict           # exported output -> (path, output) or (EXT, name)
    inputs: dict            # exported input -> shape


def node_deps(flat: Flat):
    deps: dict[tuple[str, str], list] = {}
    for path, blk in flat.blocks.items():
        for out in blk.outputs:
            srcs = []
            for inp in blk.feeds(out):
                src = flat.drives[(path, inp)]
                srcs.append((src, (path, inp)))
            deps[(path, out)] = srcs
    return deps


def exported_feedthrough(flat: Flat) -> set[tuple[str, str]]:
    """Pairs (exported input, exported output) joined by feedthrough edges."""
    deps = node_deps(flat)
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
