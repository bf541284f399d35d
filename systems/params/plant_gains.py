"""The plant's complex gains for the plant-aware demodulation, from a python-control model.

    plant_gains(sys, omega)            -> {"G1_gain", "G1_phase", "G2_gain", "G2_phase"}
    multivar_plant_gains(sys, omegas)  -> {"G1_*": (n,), "G2_*": (n, n), "Gd_*": (n, n)}

``sys`` is the linear part G of the plant, a SISO ``control.TransferFunction`` or
``control.StateSpace`` (continuous, stable, proper); G(j w) = gain exp(j phase), phase in
radians, unwrapped along the frequency axis from w = 0 (a first-order lag gives -atan(w tau)).
``structure`` says where G sits: "hammerstein" (y = G[Q(theta)]: the 2 omega harmonic sees
G(2j omega)) or "wiener" (y = Q(G theta): the harmonics are made after G, so the gradient sees
G(j omega) and the Hessian G(j omega)^2). The results are the controller parameters of that
name (ScalarKHV, MultivarKHV): ``ScalarKHV(**plant_gains(G, 100.0), washout=2, ...)``.
"""
from __future__ import annotations

import numpy as np

from systems.params.demodulation import multivar_demodulation, scalar_demodulation

STRUCTURES = ("hammerstein", "wiener")


def _siso(sys):
    """sys as a continuous, stable, proper SISO StateSpace (ValueError naming the problem otherwise)."""
    import control

    if not isinstance(sys, (control.TransferFunction, control.StateSpace)):
        raise TypeError(f"sys = {sys!r} must be a control.TransferFunction or a control.StateSpace")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"sys has {sys.ninputs} input(s) and {sys.noutputs} output(s): the plant's linear "
                         "part must be SISO (one input, one output)")
    if not (sys.dt is None or (sys.dt is not True and float(sys.dt) == 0.0)):
        raise ValueError(f"sys.dt = {sys.dt!r}: the plant's linear part must be continuous-time (dt = 0)")
    if isinstance(sys, control.TransferFunction):
        num, den = np.trim_zeros(np.atleast_1d(sys.num[0][0]), "f"), np.trim_zeros(np.atleast_1d(sys.den[0][0]), "f")
        if num.size > den.size:
            raise ValueError(f"sys = {sys} is improper (numerator degree {num.size - 1} > denominator degree "
                             f"{den.size - 1}): its gain grows without bound with frequency")
        if not np.all(np.isfinite(num)) or not np.all(np.isfinite(den)):
            raise ValueError(f"sys = {sys} has coefficients that are not finite")
    poles = np.atleast_1d(sys.poles())
    unstable = poles[np.real(poles) >= 0]
    if unstable.size:
        shown = ", ".join(f"{z.real:.6g}" if z.imag == 0 else f"{z.real:.6g}{z.imag:+.6g}j" for z in unstable)
        raise ValueError(f"sys has the pole(s) [{shown}] with Re >= 0: the plant's "
                         "linear part must be stable (its response to the dither must settle)")
    return sys


def _response(sys, w: float) -> tuple:
    """(gain, phase) of G(j w), the phase unwrapped from w = 0 (w >= 0)."""
    grid = np.concatenate(([0.0], np.geomspace(max(w, 1e-9) * 1e-6, w, 400))) if w > 0 else np.array([0.0])
    resp = np.array([complex(sys(1j * x)) for x in grid])
    if not np.all(np.isfinite(resp)):
        raise ValueError(f"G(j w) is not finite on [0, {w:g}] rad/s")
    g = abs(resp[-1])
    if not g > 0:
        raise ValueError(f"|G(j {w:g})| = 0: the plant's linear part blocks the dither harmonic at {w:g} rad/s")
    return float(g), float(np.unwrap(np.angle(resp))[-1])


def _check_structure(structure):
    if structure not in STRUCTURES:
        raise ValueError(f"structure = {structure!r} must be one of {list(STRUCTURES)}")


def plant_gains(sys, omega: float, structure: str = "hammerstein") -> dict:
    """G1_gain, G1_phase (at omega), G2_gain, G2_phase (at 2 omega) of the scalar controller."""
    _check_structure(structure)
    sys = _siso(sys)
    omega = float(omega)
    if not (np.isfinite(omega) and omega > 0):
        raise ValueError(f"omega = {omega!r} must be finite and > 0")
    g1, p1 = _response(sys, omega)
    g2, p2 = (g1 * g1, 2 * p1) if structure == "wiener" else _response(sys, 2 * omega)
    return {"G1_gain": g1, "G1_phase": p1, "G2_gain": g2, "G2_phase": p2}


def multivar_plant_gains(sys, omegas, structure: str = "hammerstein") -> dict:
    """G1_* at omega_i (n), G2_* at omega_i + omega_j, Gd_* at |omega_i - omega_j| (n x n) of the
    multivariable controller (Wiener: products of the G(j omega_i), the difference with the conjugate)."""
    _check_structure(structure)
    sys = _siso(sys)
    w = np.asarray(omegas, dtype=float).ravel()
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ValueError(f"omegas = {w.tolist()} must be finite and > 0")
    n = w.size
    one = [_response(sys, x) for x in w]
    out = {"G1_gain": np.array([g for g, _ in one]), "G1_phase": np.array([p for _, p in one])}
    for key, sign in (("G2", 1.0), ("Gd", -1.0)):
        gain, phase = np.ones((n, n)), np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                if key == "Gd" and i == j:
                    continue
                if structure == "wiener":
                    z = (one[i][0] * np.exp(1j * one[i][1])) * (one[j][0] * np.exp(1j * sign * one[j][1]))
                    if key == "Gd" and w[i] < w[j]:
                        z = np.conj(z)
                    gain[i, j], phase[i, j] = abs(z), float(np.angle(z))
                else:
                    gain[i, j], phase[i, j] = _response(sys, abs(w[i] + sign * w[j]))
        out[f"{key}_gain"], out[f"{key}_phase"] = gain, phase
    return out


# --- what the controller builders take ---------------------------------------------------------
def washout_of(p):
    """The washout block of the parameter set p (blocks.washout.Washout), None when p.washout = 0."""
    from blocks.washout import Washout

    return Washout(int(p.washout), p.omega_h) if p.washout > 0 else None


def scalar_demodulation_of(p) -> np.ndarray:
    """The Dither's ``demodulation`` vector of a scalar set (the function the C FMUs run too)."""
    V = np.zeros(9)
    scalar_demodulation(p.omega, p.washout, p.omega_h, p.G1_gain, p.G1_phase, p.G2_gain, p.G2_phase, V, 0)
    return V


def multivar_demodulation_of(p) -> np.ndarray:
    """The Dither's ``demodulation`` vector of a multivariable set."""
    n = p.n
    V = np.zeros(1 + 4 * n + 4 * n * n)
    flat = lambda v: np.ascontiguousarray(np.ravel(v), dtype=float)
    multivar_demodulation(flat(p.multipliers), p.omega, p.washout, p.omega_h, flat(p.G1_gain), flat(p.G1_phase),
                          flat(p.G2_gain), flat(p.G2_phase), flat(p.Gd_gain), flat(p.Gd_phase), V, 0)
    return V
