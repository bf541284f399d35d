"""Recorder: a sink that records its inputs every ``every``-th grid step."""
from __future__ import annotations

from .base import Block


class Recorder(Block):
    """Records the signals wired to its inputs; Simulator.simulate returns them.

    signals: dict port name -> shape (or a list of scalar port names).
    every: decimation in grid steps (record t0 + k every dt).
    Columns are named by port (or 'path.port' with prefix=True).
    """

    def __init__(self, signals, every: int = 1, prefix: bool = False):
        super().__init__()
        every = int(every)
        if every < 1:
            raise ValueError(f"every = {every!r} must be an integer >= 1")
        self.every = every
        self.prefix = prefix
        items = signals.items() if isinstance(signals, dict) else ((s, ()) for s in signals)
        for name, shape in items:
            self.add_input(name, shape)

    def recording(self, path: str) -> tuple[list, int]:
        """Column names of the inputs (prefixed with the block path when asked) and the decimation."""
        return [f"{path}.{p}" if self.prefix else p for p in self.inputs], self.every
