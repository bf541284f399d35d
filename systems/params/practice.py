"""The declarations of the practical extensions (docs/practice.md), each made once here.

Every parameter set that offers a feature takes its field from these factories
(the FMU role is the only thing a class chooses), so the unit, the description
and the bounds exist once:

    theta_min: float = theta_min(fmu="controller")        # actuator bounds
    noise: float = noise(fmu="plant"); seed, noise_dt    # measurement noise on y
    D_plant: float | None = d_plant()                    # the plant's own delay
    tau_lag: float = tau_lag()                           # Hammerstein / Wiener lag
    washout: int = washout(fmu=...); omega_h              # high-pass on y before demodulation
    G1_gain: float = plant_gain(1, fmu=...); G1_phase ... # the plant's gains for the demodulation

``coerce_bounds`` and ``coerce_noise`` give them their types and shapes; their values are
checked by the sets' checks (``systems.params.rules``, ``blocks.saturating_integrator``),
which name the parameter, the value and the bound. The defaults (no bounds, no noise,
D_plant = D) build exactly the paper's diagrams.
"""
from __future__ import annotations

import math

import numpy as np

from blocks.measurement_noise import check_seed
from blocks.saturating_integrator import actuator_bounds

from systems.params.declare import param
from systems.params.rules import washout_corner
from systems.params.validate import number, optional_number


def theta_min(kind: str = "real", fmu=()):
    return param(-math.inf, kind=kind, fmu=fmu, bounds="< theta_max - 2 a; -inf: none", structural=True,
                 doc="lower actuator bound on theta (one per channel, or one for all): theta_hat "
                     "is kept >= theta_min + a by anti-windup")


def theta_max(kind: str = "real", fmu=()):
    return param(math.inf, kind=kind, fmu=fmu, bounds="> theta_min + 2 a; inf: none", structural=True,
                 doc="upper actuator bound on theta (one per channel, or one for all): theta_hat "
                     "is kept <= theta_max - a by anti-windup")


def noise(fmu=()):
    return param(0.0, fmu=fmu, bounds=">= 0 (0: no noise block)", structural=True,
                 doc="measurement noise on y: standard deviation of the band-limited white noise "
                     "(per noise sample, interpolated linearly)")


def seed(fmu=()):
    return param(0, fmu=fmu, bounds="integer in [0, 2^32 - 1]", structural=True,
                 doc="seed of the measurement noise (the same seed, the same noise, whatever dt)")


def noise_dt(fmu=()):
    return param(1e-3, unit="s", fmu=fmu, bounds=">= dt", structural=True,
                 doc="noise sample time h: Gaussian samples every h, interpolated linearly "
                     "(band-limited to about 1/(2h))")


def d_plant(fmu=()):
    return param(None, unit="s", fmu=fmu, optional=True, bounds=">= 0", default_doc="D",
                 doc="the plant's actual delay (the controller assumes D); None: D_plant = D")


def tau_lag(fmu=()):
    return param(2e-4, unit="s", fmu=fmu, bounds="> 0 (omega tau_lag < 1/sqrt(2) to converge)",
                 doc="time constant of the first-order lag 1/(tau_lag s + 1) of the Hammerstein "
                     "and Wiener plants")


def washout(fmu=()):
    return param(0, fmu=fmu, bounds="0, 1 or 2", structural=True, appended=True,
                 doc="order of the washout (high-pass (s/(s + omega_h))^order) on y before demodulation: "
                     "0 (none, the paper's loop), 1 or 2; needed when M and N are corrected for a plant "
                     "whose gain at 2 omega is small (docs/theory.md section 12)")


def omega_h(fmu=()):
    return param(None, unit="rad/s", fmu=fmu, optional=True, appended=True,
                 default_doc="omega/3 (lowest dither frequency)",
                 bounds="> 0 and <= omega/2 (lowest dither frequency)",
                 doc="corner frequency of the washout (not used when washout = 0)")


_AT = {1: "omega (multivariable: omega_i, one per channel)", 2: "2 omega (multivariable: omega_i + omega_j, "
       "an n x n symmetric matrix, the diagonal at 2 omega_i)",
       "d": "|omega_i - omega_j| (an n x n symmetric matrix; the diagonal is not used)"}


def plant_gain(at, kind="real", fmu=()):
    return param(1.0, kind=kind, fmu=fmu, bounds="> 0, finite", appended=True,
                 doc=f"gain |G| of the plant's linear part at {_AT[at]}: M and N are divided by it "
                     "(1: the paper's static map; systems.params.plant_gains computes it)")


def plant_phase(at, kind="real", fmu=()):
    return param(0.0, kind=kind, unit="rad", fmu=fmu, bounds="finite", appended=True,
                 doc=f"phase arg G of the plant's linear part at {_AT[at]}: M and N are shifted by it "
                     "(0: the paper's static map)")


def coerce_washout(p, gains=("G1_gain", "G1_phase", "G2_gain", "G2_phase")) -> None:
    """washout as a number (checked by rules.washout_rule), omega_h (or None) and the named scalar
    gains as floats."""
    p.washout = number("washout", p.washout)
    p.omega_h = optional_number("omega_h", p.omega_h)
    for name in gains:
        setattr(p, name, number(name, getattr(p, name)))


def derive_washout(p, omega_min: float) -> None:
    """omega_h, when not given: rules.washout_corner of the lowest dither frequency."""
    if p.omega_h is None:
        p.omega_h = washout_corner(omega_min)


def coerce_gains(p, n: int) -> None:
    """The multivariable gains shaped to n: G1_* as n numbers (one: all), G2_*, Gd_* as n x n
    (one number: every entry; n*n numbers: row-major)."""
    for name in ("G1_gain", "G1_phase"):
        setattr(p, name, per_channel(name, getattr(p, name), n))
    for name in ("G2_gain", "G2_phase", "Gd_gain", "Gd_phase"):
        arr = np.asarray(getattr(p, name), dtype=float)
        if arr.size == 1:
            arr = np.full((n, n), float(arr.ravel()[0]))
        if arr.size != n * n:
            raise ValueError(f"{name} = {arr.tolist()} has {arr.size} entries, expected {n} x {n} (row-major, "
                             "or one number for all)")
        setattr(p, name, arr.reshape(n, n))


def coerce_bounds(p, n=None) -> None:
    """theta_min / theta_max as floats (n None) or arrays of length n, in place (their values
    are checked with a and theta0 by blocks.saturating_integrator.scalar_bounds / vector_bounds)."""
    if n is None:
        p.theta_min, p.theta_max = number("theta_min", p.theta_min), number("theta_max", p.theta_max)
        return
    for name in ("theta_min", "theta_max"):
        setattr(p, name, per_channel(name, getattr(p, name), n))


def per_channel(name: str, value, n: int) -> np.ndarray:
    """``value`` as n floats, one per channel (one number: the same for all)."""
    arr = np.asarray(value, dtype=float).ravel()
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.size != n:
        raise ValueError(f"{name} = {np.asarray(value).tolist()} has {arr.size} entries, expected {n} "
                         "(one per channel, or one number for all)")
    return arr


def has_bounds(p) -> bool:
    return bool(np.any(np.isfinite(p.theta_min)) or np.any(np.isfinite(p.theta_max)))


def bounds_of_theta_hat(p, n=None):
    """(lo, hi) of theta_hat, or None when theta has no bounds (the paper's Integrator)."""
    return actuator_bounds(p.theta_min, p.theta_max, p.a, n) if has_bounds(p) else None


def coerce_noise(p) -> None:
    """noise and noise_dt as floats (checked by rules.noise_rule), the seed as an integer."""
    p.noise = number("noise", p.noise)
    p.seed = check_seed(p.seed)
    p.noise_dt = number("noise_dt", p.noise_dt)
