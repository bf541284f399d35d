"""Product: elementwise y = a * b (a scalar broadcasts), or matrix y = A @ B."""
from __future__ import annotations

from .base import Block, as_shape, size_of


def product_elementwise(t, x, p, a, b, y):
    na = a.shape[0]
    nb = b.shape[0]
    for i in range(y.shape[0]):
        y[i] = a[0 if na == 1 else i] * b[0 if nb == 1 else i]


def product_matrix(t, x, p, a, b, y):
    # a is (n, m) row-major, b is (m, k); p = [n, m, k]
    n = int(p[0])
    m = int(p[1])
    k = int(p[2])
    for i in range(n):
        for j in range(k):
            acc = 0.0
            for r in range(m):
                acc += a[i * m + r] * b[r * k + j]
            y[i * k + j] = acc


class Product(Block):
    """Product of ports a and b.

    mode="elementwise": y = a * b, shapes equal or one of them scalar.
    mode="matrix": y = A @ B with A of shape (n, m) and B of shape (m,) or (m, k).
    """

    def __init__(self, a_shape=(), b_shape=(), mode: str = "elementwise"):
        super().__init__()
        a_shape, b_shape = as_shape(a_shape), as_shape(b_shape)
        if mode == "elementwise":
            if a_shape and b_shape and a_shape != b_shape:
                raise ValueError(f"Product: shapes {a_shape} and {b_shape} differ (one may be scalar)")
            out = a_shape or b_shape
            self.output_fn = product_elementwise
            self.add_param("dims", [size_of(out), 0, 0])
        elif mode == "matrix":
            if len(a_shape) != 2 or not b_shape or b_shape[0] != a_shape[1]:
                raise ValueError(f"Product(matrix): A {a_shape} @ B {b_shape} is not defined")
            k = b_shape[1] if len(b_shape) == 2 else 1
            out = (a_shape[0], k) if len(b_shape) == 2 else (a_shape[0],)
            self.output_fn = product_matrix
            self.add_param("dims", [a_shape[0], a_shape[1], k])
        else:
            raise ValueError(f"mode = {mode!r} must be 'elementwise' or 'matrix'")
        self.mode = mode
        self.add_input("a", a_shape)
        self.add_input("b", b_shape)
        self.add_output("y", out)
        self.direct("a", "y")
        self.direct("b", "y")
