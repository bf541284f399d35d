"""MeasurementNoise: deterministic for a seed, the same in every backend, statistics free of dt."""
import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.measurement_noise import MeasurementNoise, check_seed


def _noise(sigma, seed, h, dt, t_end, backend="c", every=None):
    d = Diagram("n")
    d.add("noise", MeasurementNoise(sigma, seed, h))
    d.expose_output("n", "noise.n")
    every = every or int(round(1e-3 / dt))
    return Simulator(d, dt, backend=backend).simulate(t_end, record=["n"], every=every)


def test_backends_agree_bit_for_bit_and_seeds_differ():
    a = _noise(0.1, 7, 1e-3, 1e-4, 0.05, "python")["n"]
    b = _noise(0.1, 7, 1e-3, 1e-4, 0.05, "c")["n"]
    assert np.array_equal(a, b)
    assert not np.array_equal(b, _noise(0.1, 8, 1e-3, 1e-4, 0.05, "c")["n"])


def test_statistics_do_not_depend_on_dt():
    # recorded every 1e-3 s = at the noise sample times: the samples sigma g_k themselves
    runs = [_noise(0.2, 3, 1e-3, dt, 20.0)["n"] for dt in (1e-4, 2.5e-4, 5e-4)]
    # (the same function of t; the grid times k dt differ in their last bits only)
    assert np.allclose(runs[0], runs[1], rtol=0, atol=1e-9)
    assert np.allclose(runs[0], runs[2], rtol=0, atol=1e-9)
    g = runs[0] / 0.2
    assert abs(g.mean()) < 0.03 and abs(g.std() - 1.0) < 0.02
    assert abs(np.corrcoef(g[:-1], g[1:])[0, 1]) < 0.03          # white at the sample rate
    # between the samples: linear interpolation, time-averaged variance 2/3 sigma^2
    fine = _noise(0.2, 3, 1e-3, 1e-4, 20.0, every=3)["n"] / 0.2
    assert abs(fine.var() - 2 / 3) < 0.04


def test_bad_parameters_name_themselves():
    with pytest.raises(ValueError, match="noise = -1"):
        MeasurementNoise(-1.0)
    with pytest.raises(ValueError, match="noise_dt = 0"):
        MeasurementNoise(0.1, 0, 0.0)
    with pytest.raises(ValueError, match=r"seed = 1.5 must be an integer in \[0, 4294967295\]"):
        check_seed(1.5)
