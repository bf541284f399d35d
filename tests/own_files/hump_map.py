"""A map block in a module of its own: the module an own diagram file imports from next to it
(tests/fmu_build/test_own_files.py, tests/systems/test_own_cli.py copy it beside their diagram files)."""
from blocks.base import Block


def hump_output(t, x, p, theta, y):
    e = theta[0] - p[1]
    y[0] = p[0] - p[2] * e * e


class Hump(Block):
    output_fn = staticmethod(hump_output)

    def __init__(self, top=5.0, opt=2.0, k=0.4):
        super().__init__()
        for name, value in (("top", top), ("opt", opt), ("k", k)):
            self.add_param(name, value)
        self.add_input("theta", ())
        self.add_output("y", ())
        self.direct("theta", "y")
