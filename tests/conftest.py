"""Shared test fixtures (keep small)."""
from __future__ import annotations

import os
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pytest

from blocks.engine.messages import fail
from systems.params.checking import Checked
from systems.params.declare import param
from systems.params.rules import dt_rule, finite


def _bytecode_outside_the_checkout():
    """The suite's processes (xdist workers, CLI runs, FMU hosts and fuzzers, children of
    children) compile each source once, not once a process: their byte code goes to one folder
    outside the checkout ($PYTHONPYCACHEPREFIX, else one in the temporary folder), also where
    PYTHONDONTWRITEBYTECODE is set, so nothing is written next to a source either way (a .pyc is
    checked against its source's size and mtime)."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    prefix = os.environ.get("PYTHONPYCACHEPREFIX") or os.path.join(tempfile.gettempdir(), f"ptes-pycache-{uid}")
    os.environ["PYTHONPYCACHEPREFIX"] = prefix
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    sys.pycache_prefix, sys.dont_write_bytecode = prefix, False


_bytecode_outside_the_checkout()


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


# --- a user's parameter class: nothing in the package knows it (the check protocol) -----------
def tank_checks(level0, gain, rates, spill, spill_given):
    finite("level0", level0)
    if not gain > 0:
        fail("gain = {!r} must be > 0 (the pump pushes water in)", gain)
    for i in range(rates.shape[0]):
        if not rates[i] >= 0:
            fail("rates = {!l} must be >= 0 (entry {} is {:.3g})", rates, i + 1, rates[i])
    if spill_given and not spill > level0:
        fail("spill = {!r} must be above level0 = {!r}", spill, level0)


def tank_dt(dt, dither, gain):
    dt_rule(dt, 0.0)
    if dt * gain > 0.5:
        fail("dt = {!r} is too long for gain = {!r}: dt * gain = {:.3g} must be <= 0.5", dt, gain, dt * gain)


@dataclass
class Tank(Checked):
    """A parameter class of a user's, defined in the tests: checks, dt_checks, a vector, an
    optional field that is no FMU parameter, a structural one."""
    level0: float = param(1.0, doc="initial level", fmu="plant")
    gain: float = param(2.0, unit="1/s", doc="pump gain", fmu="plant")
    rates: object = param((0.1, 0.2), kind="vector", doc="outflow rates", fmu="plant")
    spill: float | None = param(None, optional=True, doc="spill level (no FMU parameter)")
    boost: float = param(0.0, doc="boost (a build-time setting)", fmu="plant", structural=True)

    checks = (tank_checks,)
    dt_checks = (tank_dt,)

    def _coerce(self):
        self.n = 2
        self.rates = np.asarray(self.rates, dtype=float)


@pytest.fixture(scope="session")
def tank_class():
    return Tank


# --- parallel runs (pytest-xdist, ``make test`` runs ``-n 2 --dist loadgroup``) ----------------
#: folders whose session fixtures build FMUs (and start libcosim's background run): one worker each
_ONE_WORKER = ("fmu_build", "reliability")
#: the session fixture that builds the Python FMUs of tests/fmu_build (with their references)
_PYTHON_FMUS = "fmu_dir"
#: files whose tests share no fixture and each compile their own kernels (numba: 10-50 s a
#: scenario): each test is a group of its own, so that both workers share them
_EACH_TEST = ("blocks/engine/test_c_backend.py",)
#: the groups that take longest (measured: minutes, or a minute for tests/package), started first
#: in this order; then the groups of _EACH_TEST; then the others, the most tests first
_LONGEST = ("fmu_build", "fmu_build/no-python-fmus", "reliability", "package/test_package.py",
            "systems/test_phase_grid.py", "test_docs.py")


@lru_cache(maxsize=None)
def _text(path) -> str:
    return path.read_text(encoding="utf-8")


def pytest_configure(config):
    """Under ``--dist loadgroup`` xdist hands out the groups in collection order (see
    pytest_collection_modifyitems), not sorted by their number of tests."""
    if getattr(config.option, "dist", "no") == "loadgroup":
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(config, items):
    """Each test joins an xdist group: its folder for the FMU folders (their FMUs are built once),
    else its file (module fixtures are computed once), or itself in the files of _EACH_TEST.
    tests/fmu_build/ is two groups: the files that use its Python FMUs, and the others (C FMUs and
    own builds only), so that each worker builds only the FMUs its group needs. In an xdist worker
    the groups are put in the order the workers get them: the longest first, so that no long one
    is left for the end. Without xdist the marks do nothing and the tests stay in file order."""
    root = config.rootpath / "tests"
    python_files = {item.path for item in items if _PYTHON_FMUS in getattr(item, "fixturenames", ())
                    or f'"{_PYTHON_FMUS}"' in _text(item.path)}     # request.getfixturevalue("fmu_dir")
    groups = {}
    for item in items:
        try:
            rel = item.path.relative_to(root)
        except ValueError:              # a test file outside tests/
            continue
        group = rel.parts[0] if rel.parts[0] in _ONE_WORKER else rel.as_posix()
        if group == "fmu_build" and item.path not in python_files:
            group = "fmu_build/no-python-fmus"
        if group in _EACH_TEST:
            group = f"{group}::{item.name}"
        item.add_marker(pytest.mark.xdist_group(group))
        groups[item] = group
    if hasattr(config, "workerinput"):
        size = Counter(groups.values())

        def rank(group):
            if group in _LONGEST:
                return (0, _LONGEST.index(group))
            if group.split("::")[0] in _EACH_TEST:
                return (1, 0)
            return (2, -size[group])

        order = {item: (rank(groups[item]) if item in groups else (3, 0), k) for k, item in enumerate(items)}
        items.sort(key=order.__getitem__)
