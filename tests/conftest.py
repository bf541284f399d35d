"""Shared test fixtures (keep small)."""
from __future__ import annotations

import numpy as np
import pytest


def _observed_order(dts, errors) -> float:
    """Least-squares slope of log(error) against log(dt)."""
    dts, errors = np.asarray(dts, float), np.asarray(errors, float)
    if np.any(errors <= 0):
        raise AssertionError(f"errors {errors.tolist()} must be > 0 to fit an order")
    return float(np.polyfit(np.log(dts), np.log(errors), 1)[0])


@pytest.fixture
def observed_order():
    """observed_order(dts, errors) -> fitted convergence order p in error ~ dt^p."""
    return _observed_order
