"""Product: elementwise (scalar broadcast) and matrix modes."""
from __future__ import annotations

import numpy as np
import pytest

from blocks import Constant, Diagram, Product, Simulator


def _run(a, b, **kw):
    d = Diagram("prod")
    d.add("a", Constant(a))
    d.add("b", Constant(b))
    d.add("p", Product(np.shape(a), np.shape(b), **kw))
    d.connect("a.y", "p.a").connect("b.y", "p.b")
    sim = Simulator(d, 0.1, compiled=False)
    return sim.signal("p.y").reshape(d.block("p").outputs["y"])


def test_elementwise_and_broadcast():
    np.testing.assert_array_equal(_run(2.0, [1.0, -3.0]), [2.0, -6.0])
    np.testing.assert_array_equal(_run([1.0, 2.0], 3.0), [3.0, 6.0])
    np.testing.assert_array_equal(_run([1.0, 2.0], [4.0, 5.0]), [4.0, 10.0])
    assert _run(1.5, -2.0) == -3.0


def test_matrix_mode():
    A = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    B = np.array([[1.0, 0.0], [0.5, 1.0], [-1.0, 2.0]])
    np.testing.assert_allclose(_run(A, B, mode="matrix"), A @ B, rtol=0, atol=1e-15)
    v = np.array([1.0, -1.0, 2.0])
    np.testing.assert_allclose(_run(A, v, mode="matrix"), A @ v, rtol=0, atol=1e-15)
    assert Product((2, 3), (3,), mode="matrix").outputs["y"] == (2,)


def test_validation():
    with pytest.raises(ValueError, match=r"shapes \(2,\) and \(3,\) differ"):
        Product((2,), (3,))
    with pytest.raises(ValueError, match=r"A \(2, 3\) @ B \(2,\) is not defined"):
        Product((2, 3), (2,), mode="matrix")
    with pytest.raises(ValueError, match="mode = 'dot'"):
        Product(mode="dot")
