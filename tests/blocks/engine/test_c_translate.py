"""The Python-subset -> C translator (blocks/engine/c_translate.py) against the Python functions.

Every primitive block function is translated, compiled into a small harness
(-Wall -Wextra -Werror) and called through ctypes on random arrays; the C
results must equal the Python ones (exactly, or to 1e-14 relative).
"""
from __future__ import annotations

import math
import shutil
from math import exp, sqrt

import numpy as np
import pytest

from blocks import (Constant, Dither, Gain, GammaFilter, HessianFilter, Integrator, LTISystem,
                    Oscillator, Product, PulseGain, PulseGainRate, StaticMap, Sum, Time, ZFilter)
from blocks.averaged_exp_gamma_filter import AveragedExpGammaFilter
from blocks.averaged_exp_z_filter import AveragedExpZFilter
from blocks.averaged_gamma_filter import AveragedGammaFilter
from blocks.averaged_z_filter import AveragedZFilter
from blocks.engine.c_compiler import compile_functions
from blocks.engine.c_translate import D, I64, Arr, CTranslationError, Func, Unit
from blocks.engine.cosim_kernel import buffer_size, cosim_prepare
from blocks.engine.runtime import eval_inputs, record_row
from blocks.exp_gamma_filter import ExpGammaFilter
from blocks.measurement_noise import MeasurementNoise
from blocks.saturating_integrator import SaturatingIntegrator
from blocks.start_gate import StartGate
from blocks.exp_z_filter import ExpZFilter
from blocks.reciprocal import Reciprocal
from blocks.step_signal import StepSignal
from blocks.transport_delay import delay_commit, delay_read
from blocks.vector_norm import VectorNorm
from blocks.washout import Washout

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="no C compiler")


def _blocks():
    m2 = [[-2.0, 0.3], [0.3, -1.5]]
    return {
        "AveragedExpGammaFilter": AveragedExpGammaFilter(0.1, 2.0, -2.0),
        "AveragedExpZFilter": AveragedExpZFilter(0.2, 1.5, 0.7, -2.0),
        "AveragedGammaFilter": AveragedGammaFilter(0.1, -2.0),
        "AveragedGammaFilter2": AveragedGammaFilter(np.eye(2) * 0.1, m2),
        "AveragedZFilter": AveragedZFilter(0.1, -2.0),
        "AveragedZFilter2": AveragedZFilter([0.1, -0.2], m2),
        "Constant": Constant(1.5), "Constant3": Constant([1.0, 2.0, 3.0]),
        "Dither": Dither(0.2, 10.0, 5.0), "Dither3": Dither([0.1, 0.2, 0.3], [50.0, 70.0, 90.0], 0.5),
        "ExpGammaFilter": ExpGammaFilter(-0.5, 1.0), "ExpGammaFilter2": ExpGammaFilter(-np.eye(2), 2.0),
        "ExpZFilter": ExpZFilter(0.1, 20.0, 1.0), "ExpZFilter2": ExpZFilter([0.1, 0.2], [20.0, 10.0], np.eye(2)),
        "Gain": Gain(-2.5), "Gain2": Gain(3.0, (2, 2)),
        "GammaFilter": GammaFilter(-0.5), "GammaFilter2": GammaFilter(-np.eye(2) * 0.5, gamma_max=2.0),
        "HessianFilter": HessianFilter(-1.0), "HessianFilter2": HessianFilter(-np.eye(2)),
        "Integrator": Integrator(0.3), "Integrator3": Integrator([1.0, 2.0, 3.0]),
        "LTISystem": LTISystem(([[-1.0, 2.0], [0.0, -3.0]], [[1.0], [1.0]], [[1.0, 0.5]], [[0.25]])),
        "LTISystemStrict": LTISystem(([[-1.0]], [[1.0, 2.0]], [[1.0], [3.0]], [[0.0, 0.0], [0.0, 0.0]])),
        "LTIStatic": LTISystem((np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[2.0]])),
        "Oscillator": Oscillator(6.25), "Product": Product(), "Product2": Product((), (3,)),
        "ProductMatrix": Product((2, 3), (3, 2), mode="matrix"),
        "PulseGain": PulseGain(6.25), "PulseGainRate": PulseGainRate(6.25),
        "Reciprocal": Reciprocal(), "Reciprocal2": Reciprocal((2, 2)), "Reciprocal3": Reciprocal((3, 3)),
        "StaticMap": StaticMap(1.0, 0.5, -2.0), "StaticMap2": StaticMap(1.0, [0.5, -1.0], m2),
        "UserMap": StaticMap.from_function(lambda th: math.exp(-th[0] * th[0]) + math.atan2(th[1], 2.0), 2),
        "StepSignal": StepSignal(0.5), "Sum1": Sum("-"), "Sum2": Sum("+-", (2,)), "Sum3": Sum("+-+"),
        "Sum4": Sum("++-+", 3), "Time": Time(), "VectorNorm2": VectorNorm(2), "VectorNorm3": VectorNorm(3),
        "Washout1": Washout(1, 10.0), "Washout2": Washout(2, 3.5),
        "ZFilter": ZFilter(0.1), "ZFilter3": ZFilter([0.1, 0.2, -0.3]),
        "StartGate": StartGate(0.5), "StartGate0": StartGate(0.0),
        "SaturatingIntegrator": SaturatingIntegrator(0.2, -0.5, 0.5),
        "SaturatingIntegrator3": SaturatingIntegrator([0.0, 0.1, -0.1], [-1.0, -np.inf, -0.2], [1.0, 0.2, np.inf]),
        "MeasurementNoise": MeasurementNoise(0.3, 12345, 1e-3), "DitherLate": Dither(0.2, 10.0, 5.0, t_start=1.5),
    }


BLOCKS = _blocks()


def _sizes(shape):
    return int(np.prod(shape)) if shape else 1


def _cases(blk, rng):
    """(role, fn, argtypes, python args, how many leading args are inputs) for each block function."""
    nx, p = blk.n_states, blk.param_vector()
    ins = [_sizes(s) for s in blk.inputs.values()]
    outs = [_sizes(s) for s in blk.outputs.values()]
    x = rng.normal(size=nx)
    if type(blk).__name__ == "Oscillator":
        x /= np.hypot(*x)
    u = [rng.normal(size=n) for n in ins]
    t = float(rng.uniform(0, 2))
    extra = list(getattr(blk, "extra_funcs", ()))
    cases = [("output", blk.output_fn, [D, Arr(D, nx), Arr(D, p.size)] + [Arr(D, n) for n in ins + outs]
              + [Func(f) for f in extra], [t, x, p] + u + [np.zeros(n) for n in outs], extra)]
    if blk.derivative_fn is not None:
        cases.append(("derivative", blk.derivative_fn, [D, Arr(D, nx), Arr(D, p.size)] + [Arr(D, n) for n in ins]
                      + [Arr(D, nx)], [t, x, p] + u + [np.zeros(nx)], []))
    if blk.project_fn is not None:
        for scale in (1.0, 1e4):
            cases.append(("project", blk.project_fn, [Arr(D, nx), Arr(D, p.size)], [x * scale, p], []))
    return cases


def _compare(py_args, c_args, label):
    for a, b in zip(py_args, c_args):
        if isinstance(a, np.ndarray):
            np.testing.assert_allclose(b, a, rtol=1e-14, atol=0, err_msg=label)
            assert np.array_equal(np.isnan(a), np.isnan(b)), label


def test_every_primitive_block_class_is_covered():
    """Each Block subclass with maths of its own in blocks/*.py has a case above."""
    import importlib
    import pkgutil

    import blocks
    from blocks.diagram import Diagram

    classes = set()
    for mod in pkgutil.iter_modules(blocks.__path__):
        m = importlib.import_module(f"blocks.{mod.name}")
        classes |= {c for c in vars(m).values() if isinstance(c, type) and issubclass(c, blocks.Block)
                    and c.__module__ == m.__name__ and not issubclass(c, Diagram)}
    functions = {c for c in classes if c.output_fn or c.derivative_fn or c.project_fn
                 or c.__name__ in ("LTISystem", "Product")}
    covered = {type(b) for b in BLOCKS.values()}
    assert functions - covered == set(), sorted(c.__name__ for c in functions - covered)


@pytest.mark.parametrize("name", sorted(BLOCKS))
def test_block_functions_in_c_equal_python(name):
    blk = BLOCKS[name]
    rng = np.random.default_rng(abs(hash(name)) % 2 ** 32)
    trials = [_cases(blk, rng) for _ in range(5)]
    items = [(fn, types, f"{type(blk).__name__}.{role}") for role, fn, types, _a, _e in trials[0]]
    cfns = compile_functions(items)
    for cases in trials:
        for (role, fn, _t, args, extra), cfn in zip(cases, cfns):
            py = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
            cc = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
            fn(*py, *extra)
            cfn(*cc)
            _compare(py, cc, f"{name}.{role}")


def test_gamma_filter_clamp_in_c_including_inf_and_nan():
    blk = GammaFilter(-np.eye(2) * 0.5, gamma_max=2.0)
    (proj,) = compile_functions([(blk.project_fn, [Arr(D, 5), Arr(D, 1)], "GammaFilter.project")])
    p = blk.param_vector()
    for x in ([3.0, -1.0, 0.5, 2.5, 0.0], [math.inf, 1.0, -math.inf, 0.1, 2.0], [math.nan, 1.0, 0.0, 0.0, 0.0],
              [1.0, 0.5, -0.5, 1.9, 0.0]):
        a, b = np.array(x), np.array(x)
        blk.project_fn(a, p)
        proj(b, p.copy())
        assert np.array_equal(a, b, equal_nan=True), x


def test_engine_helpers_in_c_equal_python():
    rng = np.random.default_rng(7)
    cap, width, off = 9, 2, 3
    read, commit, evin, rec, prep = compile_functions([
        (delay_read, [Arr(D), I64, I64, I64, I64, D, D, D, Arr(D, width)], "delay_read"),
        (delay_commit, [Arr(D), I64, I64, I64, I64, D, Arr(D, width)], "delay_commit"),
        (eval_inputs, [Arr(D), I64, I64, I64, D, D], "eval_inputs"),
        (record_row, [Arr(D), Arr(I64), Arr(D), I64, I64, I64, D], "record_row"),
        (cosim_prepare, [Arr(D), Arr(D), D, D, D, D, I64], "cosim_prepare")])
    DB = rng.normal(size=off + 2 * cap * width + 4)
    for k in range(-3, 25):
        a, b = DB.copy(), DB.copy()
        delay_commit(a, off, cap, width, k, 0.01, np.array([0.3, -k * 0.1]))
        commit(b, off, cap, width, k, 0.01, np.array([0.3, -k * 0.1]))
        assert np.array_equal(a, b)
        for q in (k * 0.01 - 0.043, k * 0.01 + 0.002, k * 0.01 + 0.5):
            ya, yb = np.zeros(width), np.zeros(width)
            delay_read(DB, off, cap, width, k, q, 0.0, 0.01, ya)
            read(DB, off, cap, width, k, q, 0.0, 0.01, yb)
            assert np.array_equal(ya, yb)
    F = rng.normal(size=30)
    a, b = F.copy(), F.copy()
    eval_inputs(a, 4, 3, 20, 0.7, 0.2)
    evin(b, 4, 3, 20, 0.7, 0.2)
    assert np.array_equal(a, b)
    I = np.array([0, 0, 1, 0, 3, 5, 2, 0, -1, 9, 4, 6], dtype=np.int64)   # one recorder of 2 signals
    Ra, Rb = np.zeros(15), np.zeros(15)
    Ia, Ib = I.copy(), I.copy()
    for kg in range(12):
        record_row(F, Ia, Ra, 2, 1, kg, 0.1 * kg)
        rec(F, Ib, Rb, 2, 1, kg, 0.1 * kg)
    assert np.array_equal(Ia, Ib) and np.array_equal(Ra, Rb) and Ia[7] == 5
    for w, order, lag in ((1, 4, 0.0), (2, 3, 0.0), (1, 0, 0.0), (2, 4, 1.0)):
        Ca = np.zeros(buffer_size(w))
        Ca[0], Ca[1], Ca[4], Ca[5], Ca[3], Ca[6] = w, order, 1e-6, 2, -1.0, lag
        Cb, Fa, Fb = Ca.copy(), np.zeros(2 + 4 * w), np.zeros(2 + 4 * w)
        t = 0.0
        for k, h in enumerate([1e-3, 2e-3, 1e-3, 0.5e-3, 3e-3, 1e-3, 1e-3]):
            Ca[8:8 + w] = Cb[8:8 + w] = np.sin(50 * t + np.arange(w))
            ra = cosim_prepare(Fa, Ca, t, h, t, 0.0, 1)
            rb = prep(Fb, Cb, t, h, t, 0.0, 1)
            assert ra == rb == 0
            assert np.array_equal(Ca, Cb) and np.array_equal(Fa, Fb)
            t += h
        assert prep(Fb, Cb, t + 1.0, 1e-3, t, 0.0, 1) == cosim_prepare(Fa, Ca, t + 1.0, 1e-3, t, 0.0, 1) == 1


def _semantics(a, b, out):
    """Python operators whose C spelling differs: %, //, **, round, min/max, chains, loops, tuples."""
    i = 0
    n = int(a * 7)
    m = -3
    out[0] = n % 4 + m % 5 + (n // 3) * 10 + m // 2
    out[1] = a % -0.75 + b // 0.3
    out[2] = a ** 3 + a ** -2 + 2 ** 10 + abs(m) + round(2.5) + round(-3.5) + round(a * 10)
    out[3] = min(a, b, 0.25) + max(n, 2) + (1.0 if 0.0 < a <= 1.0 < b else -1.0)
    acc = 0.0
    for j in range(n, -1, -2):
        if j == 4:
            continue
        acc += j
    while True:
        i += 1
        if i * i > 50:
            break
    a, b = b, a
    out[4] = acc + i * 100.0 + a - b
    w = out[0:6].reshape((2, 3))
    w[1, 1] += w[0, 1] * 2.0 + math.floor(-2.5) + math.isfinite(a)
    out[5] = exp(-a * a) + sqrt(abs(a))
    out[6] = np.sqrt(abs(b)) + np.floor(-0.5) + math.hypot(a, b) + math.pi + (not (a > b) and b > 0)


def test_python_semantics_of_translated_operators():
    (cfn,) = compile_functions([(_semantics, [D, D, Arr(D, 7)], "semantics")])
    rng = np.random.default_rng(3)
    for _ in range(50):
        a, b = float(rng.uniform(-2, 3)), float(rng.uniform(-2, 3))
        o1, o2 = np.zeros(7), np.zeros(7)
        _semantics(a, b, o1)
        cfn(a, b, o2)
        np.testing.assert_allclose(o2, o1, rtol=1e-15, atol=0, err_msg=f"a={a} b={b}")


def _uses_comprehension(t, x, p, y):
    y[0] = [x[i] for i in range(2)][0]


def _uses_try(t, x, p, y):
    try:
        y[0] = 1.0
    except ValueError:
        pass


def test_unsupported_constructs_name_block_function_and_line():
    import inspect

    line = inspect.getsourcelines(_uses_comprehension)[1] + 1
    with pytest.raises(CTranslationError, match=rf"^MyBlock\.output \(tests/blocks/engine/test_c_translate\.py:"
                                                rf"{line}\): list comprehension is not supported$"):
        Unit().function(_uses_comprehension, [D, Arr(D, 2), Arr(D, 0), Arr(D, 1)], "MyBlock.output")
    with pytest.raises(CTranslationError, match=r"Other\.output \(.*test_c_translate\.py:\d+\): try is not"):
        Unit().function(_uses_try, [D, Arr(D, 2), Arr(D, 0), Arr(D, 1)], "Other.output")
    with pytest.raises(CTranslationError, match=r"^UserMap\.fn \(.*:\d+\): numpy\.sum is not supported$"):
        Unit().function(lambda th: np.sum(th), [Arr(D, 2)], "UserMap.fn")


def _bound(x, n, VV):
    """SCALE and _twice are bound by the translator's env (as the step loop's layout names)."""
    acc = 0.0
    for k in range(n):
        acc += SCALE[k % 3] * x[k]  # noqa: F821
    x[0] = acc
    return _twice(x, VV)  # noqa: F821


def test_names_bound_to_constants_tuples_and_c_functions_of_the_unit():
    """Unit.function(..., env): a tuple of numbers becomes a static const array, an Extern a call of a
    C function of the unit, and an OPAQUE argument (numba's views) disappears from C."""
    import ctypes

    from blocks.engine.c_compiler import build_library
    from blocks.engine.c_translate import OPAQUE, Extern

    unit = Unit()
    name, ret = unit.function(_bound, [Arr(D), I64, OPAQUE], "bound",
                              {"SCALE": (0.5, 2, -1.0), "_twice": Extern("twice", I64)})
    src = (unit.source("static int64_t twice(double *x);\n")
           + "static int64_t twice(double *x) { x[1] = 2.0 * x[0]; return 7; }\n"
           + f"int64_t ptes_export(double *x, int64_t n);\nint64_t ptes_export(double *x, int64_t n) "
           f"{{ return {name}(x, n); }}\n")
    assert ret == I64 and "static const double ptes_c0[3] = {0.5, 2.0, -1.0};" in src
    assert f"{name}(double *x, int64_t n)" in src and "twice(x)" in src
    fn = ctypes.CDLL(str(build_library(src, name="ptes_fn"))).ptes_export
    fn.argtypes, fn.restype = [ctypes.c_void_p, ctypes.c_int64], ctypes.c_int64
    x = np.array([1.0, 2.0, 3.0, 4.0])
    assert fn(x.ctypes.data, 4) == 7
    assert x.tolist() == [0.5 * 1 + 2 * 2 - 1 * 3 + 0.5 * 4, 7.0, 3.0, 4.0]


# --- checks: fail(template, *values), strings, scratch arrays --------------------------------
from blocks.engine.c_translate import STR  # noqa: E402
from blocks.engine.messages import fail  # noqa: E402

LIMIT = 2.5


def _inner_check(name, x):
    if not x < LIMIT:
        fail("{} = {!r} must be < {:g} (the limit {})", name, x, LIMIT, "LIMIT")


def _outer_check(x, v, m, flag):
    _inner_check("x", x)
    which = "first" if flag else "second"
    for i in range(v.shape[0]):
        if v[i] < 0:
            fail("v = {!l} has a negative {} entry: v[{}] = {:.3e}; m = {!m}; 100% {{sure}}", v, which, i, v[i], m)
    w = np.zeros(m.size)
    for k in range(m.size):
        w[k] = m[k] * 2.0
    if w[0] > 10 * math.isqrt(m.size):
        fail("m[0] = {!r} is too large: 2 m[0] = {:.2f} > {}", m[0], w[0], 10 * math.isqrt(m.size))
    if x == 1.0:
        return
    if x > 2.0:
        fail("x = {:.4g} is between 2 and {}", x, LIMIT)


def _python_message(fn, *args):
    try:
        fn(*args)
    except ValueError as e:
        return str(e)
    return None


def test_checks_translate_with_the_python_messages():
    (c,) = compile_functions([(_outer_check, [D, Arr(D, 3), Arr(D, 4), D], "outer")])
    m = np.array([1.0, 2.0, 3.0, 4.0])
    cases = [(0.5, np.array([1.0, 2.0, 3.0]), m, 1.0), (3.0, np.array([1.0, 2.0, 3.0]), m, 1.0),
             (0.5, np.array([1.0, -2.5e-7, 3.0]), m, 0.0), (0.5, np.array([1.0, -2.0, 3.0]), m, 1.0),
             (0.5, np.zeros(3), np.array([25.0, 0.0, 0.0, 0.0]), 1.0), (2.2, np.zeros(3), m, 1.0),
             (1.0, np.zeros(3), m, 1.0), (math.nan, np.zeros(3), m, 1.0), (-math.inf, np.zeros(3), m, 1.0)]
    seen = set()
    for x, v, mm, flag in cases:
        want = _python_message(_outer_check, x, v, mm, bool(flag))
        assert c(x, v, mm, flag) == want
        seen.add(want.split(" ")[0] if want else None)
    assert seen == {None, "x", "v", "m[0]"}
    assert _python_message(_outer_check, 0.5, np.array([1.0, -2.0, 3.0]), m, False) == (
        "v = [1.0, -2.0, 3.0] has a negative second entry: v[1] = -2.000e+00; m = [[1.0, 2.0], [3.0, 4.0]]; "
        "100% {sure}")


def _returns_a_value(x):
    if x < 0:
        fail("x = {!r} is negative", x)
    return x


def _uses_a_check_as_a_value(x):
    return _inner_check("x", x) + 1.0


def _template_not_literal(x):
    t = "x = {}"
    fail(t, x)


def _wrong_field_count(x):
    fail("x = {} and {}", x)


def _unknown_scratch_length(x, n):
    w = np.zeros(n)
    w[0] = x


def _string_in_arithmetic(x):
    s = "a"
    return s + x


@pytest.mark.parametrize("fn, types, words", [
    (_returns_a_value, [D], "a check (it calls fail()) returns no value"),
    (_uses_a_check_as_a_value, [D], "can be called only as a statement"),
    (_template_not_literal, [D], "string literal template"),
    (_wrong_field_count, [D], "more fields than fail() has values"),
    (_unknown_scratch_length, [D, I64], "np.zeros needs a length known at generation time"),
    (_string_in_arithmetic, [D], "a number is expected here"),
])
def test_bad_checks_are_refused_with_the_line(fn, types, words):
    with pytest.raises(CTranslationError) as e:
        Unit().function(fn, types)
    assert words in str(e.value) and "test_c_translate.py:" in str(e.value)


def test_string_arguments_and_locals():
    (c,) = compile_functions([(_inner_check, [STR, D], "inner")])
    assert c("theta", 3.0) == "theta = 3.0 must be < 2.5 (the limit LIMIT)"
    assert c("theta", 1.0) is None
