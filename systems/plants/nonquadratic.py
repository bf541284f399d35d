"""Maps that are not quadratic, and what the KHV controller's demodulation sees of a map.

    quartic_map(y_star, theta_star, c4)       y = y* - c4 (theta - theta*)^4
    linex_map(y_star, theta_star, H_star, b)  y = y* + H*/b^2 (exp(b u) - b u - 1), u = theta - theta*

Both return a block function ``fn(theta)`` (theta a flat array, ``theta[0]`` the scalar) for
``systems.plants.custom.delayed_plant``: the scenarios ``quartic`` and ``linex``. The linex
("linear-exponential") map has the Hessian H* at theta*, a wall of growing curvature
H* exp(b u) on the side of sign(b) and a flat side of slope |H*/b| on the other; b -> 0 gives
the paper's quadratic y* + H*/2 u^2.

The averages of docs/theory.md section 1, for any map Q and a frozen theta_hat (e = theta_hat -
theta*): the gradient estimate G(e) = mean of M y and the Hessian estimate H(e) = mean of N y
over one dither period, y = Q(theta_hat + a sin), M = (2/a) sin, N = (16/a^2)(sin^2 - 1/2).

    demodulated(fn, theta_hat, a)                 (G, H) by quadrature, for any map function
    probe_gamma0(fn, theta0, a)                   Gamma0 = 1/H(theta0): the recipe's start (docs/tuning.md)
    quartic_averages(a, theta_star, c4)           the closed forms as block functions of theta_hat
    linex_averages(a, theta_star, H_star, b)      (the averaged system: systems.algorithms.averaged)
    evaluate((G, H), theta_hat)                   block functions evaluated over an array

    quartic: G = -c4 (4 e^3 + 3 a^2 e),          H = -c4 (12 e^2 + 2 a^2)
    linex:   G = H*/b (g1 exp(b e) - 1),         H = H* g2 exp(b e),
             g1 = 2 I1(ab)/(ab), g2 = 8 I2(ab)/(ab)^2 (modified Bessel functions, both 1 + O((ab)^2))

docs/tuning.md derives them and what follows for the controller.
"""
from __future__ import annotations

import math

import numpy as np

#: quadrature points of ``demodulated`` (the trapezoid rule on a period is exact for
#: trigonometric polynomials of degree < points; the maps here are smooth)
POINTS = 64


def quartic_map(y_star: float, theta_star: float, c4: float):
    """y = y* - c4 (theta - theta*)^4 (a maximum for c4 > 0), as a block function."""
    y_star, theta_star, c4 = float(y_star), float(theta_star), float(c4)

    def quartic(theta):
        u = theta[0] - theta_star
        u2 = u * u
        return y_star - c4 * u2 * u2
    return quartic


def linex_map(y_star: float, theta_star: float, H_star: float, b: float):
    """y = y* + H*/b^2 (exp(b u) - b u - 1), u = theta - theta*, as a block function (b != 0)."""
    y_star, theta_star, H_star, b = float(y_star), float(theta_star), float(H_star), float(b)
    scale = H_star / (b * b)

    def linex(theta):
        bu = b * (theta[0] - theta_star)
        return y_star + scale * (math.expm1(bu) - bu)
    return linex


def demodulated(fn, theta_hat, a: float, points: int = POINTS):
    """(G, H): the means of M y and N y over one dither period for y = fn(theta_hat + a sin),
    theta_hat a number or an array of numbers (one (G, H) each)."""
    phi = 2.0 * math.pi * np.arange(points) / points
    s = np.sin(phi)
    th = np.asarray(theta_hat, dtype=float)
    y = np.array([[fn(np.array([v + a * sk])) for sk in s] for v in th.ravel()]).reshape(th.shape + (points,))
    G = (2.0 / a) * np.mean(s * y, axis=-1)
    H = (16.0 / a ** 2) * np.mean((s * s - 0.5) * y, axis=-1)
    return G, H


def probe_gamma0(fn, theta0: float, a: float, points: int = POINTS) -> float:
    """Gamma0 = 1/H(theta0), H the mean of N y over one dither period with theta_hat held at
    theta0: what the Hessian filter would measure there (docs/tuning.md, section 4). fn is a
    block function of the map; an H that is not finite, or zero up to the rounding of the
    quadrature (|H| <= 1e-9 (16/a^2) |y(theta0)|), is refused with its value."""
    a = float(a)
    if not (0.0 < a < 1.0):
        raise ValueError(f"probe_gamma0: a = {a!r} must satisfy 0 < a < 1 (the dither amplitude)")
    H = float(demodulated(fn, float(theta0), a, points)[1])
    rounding = 1e-9 * 16.0 / (a * a) * abs(float(fn(np.array([float(theta0)]))))
    if not math.isfinite(H) or abs(H) <= rounding:
        raise ValueError(f"probe_gamma0: the Hessian estimate at theta0 = {float(theta0)!r} is H = {H!r}: "
                         "it must be finite and nonzero (move theta0 or enlarge a)")
    return 1.0 / H


def linex_factors(a: float, b: float) -> tuple:
    """(g1, g2) = (2 I1(x)/x, 8 I2(x)/x^2), x = a |b|: both 1 + O(x^2)."""
    from scipy.special import iv         # here: importing scipy.special costs every ptes command 0.2 s

    x = abs(a * b)
    return float(2.0 * iv(1, x) / x), float(8.0 * iv(2, x) / (x * x))


def linex_bias(a: float, b: float) -> float:
    """Where the linex map's averaged gradient vanishes: e = -ln(g1)/b (about -a^2 b/8)."""
    return -math.log(linex_factors(a, b)[0]) / b


def quartic_averages(a: float, theta_star: float, c4: float):
    """(G, H) of the quartic map as block functions of theta_hat (closed forms)."""
    theta_star = float(theta_star)
    k3, k1, h2, h0 = -4.0 * c4, -3.0 * c4 * a * a, -12.0 * c4, -2.0 * c4 * a * a

    def quartic_gradient(theta):
        e = theta[0] - theta_star
        return k3 * e * e * e + k1 * e

    def quartic_hessian(theta):
        e = theta[0] - theta_star
        return h2 * e * e + h0
    return quartic_gradient, quartic_hessian


def linex_averages(a: float, theta_star: float, H_star: float, b: float):
    """(G, H) of the linex map as block functions of theta_hat (closed forms)."""
    theta_star, b = float(theta_star), float(b)
    g1, g2 = linex_factors(a, b)
    slope, curvature = H_star / b, H_star * g2

    def linex_gradient(theta):
        return slope * (g1 * math.exp(b * (theta[0] - theta_star)) - 1.0)

    def linex_hessian(theta):
        return curvature * math.exp(b * (theta[0] - theta_star))
    return linex_gradient, linex_hessian


def evaluate(functions, theta_hat):
    """The block functions ``functions`` (e.g. (G, H)) at each entry of theta_hat: one array each."""
    th = np.asarray(theta_hat, dtype=float)
    return tuple(np.array([f(np.array([v])) for v in th.ravel()]).reshape(th.shape) for f in functions)


#: map_kind of a loop set (systems.params.nonquadratic) -> (its map, its dither averages)
MAPS = {"quartic": (lambda p: quartic_map(p.y_star, p.theta_star, p.c4),
                    lambda p: quartic_averages(p.a, p.theta_star, p.c4)),
        "linex": (lambda p: linex_map(p.y_star, p.theta_star, p.H_star, p.b),
                  lambda p: linex_averages(p.a, p.theta_star, p.H_star, p.b))}


def map_function(p):
    """y = Q(theta) of the loop set p as a block function."""
    return MAPS[p.map_kind][0](p)


def averages(p):
    """(G, H) of the loop set p: the means of M y and N y as block functions of theta_hat."""
    return MAPS[p.map_kind][1](p)
