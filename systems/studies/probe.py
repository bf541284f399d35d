"""The dither probe: a plant's complex gains at omega and 2 omega and its map's local gradient
and Hessian, measured by running the dither through the plant at an operating point.

    from systems.studies.probe import probe_diagram
    r = probe_diagram(plant, theta0=-1.0, a=0.1, omega=31.4)   # plant: a Diagram, theta in, y out
    r.G1_gain, r.G1_phase, r.G2_gain, r.G2_phase               # G(j w) = G1_gain exp(1j G1_phase)
    r.gradient, r.hessian, r.y_mean, r.set_line()               # "--set G1_gain=... ..."

The model (Hammerstein): y = G[f(theta)], f a smooth static map, G a stable linear system
with G(0) = 1 (a DC gain other than 1 is the map's: the gradient and Hessian reported are
those of G(0) f, and the gains G(j w)/G(0)), and an optional pure delay ``delay`` before it
that the probe advances its dither by, as the controller does with its D (the gains then
exclude that delay; with delay = 0 they include every delay of the plant).

Three runs, at the centres c = theta0 - delta, theta0, theta0 + delta (delta = ``offset``,
default a): theta(t) = c + a sin(omega (t + delay)). After the transient (``delay`` plus
``settle`` dither periods) y is projected over ``periods`` whole periods onto sin and cos
of omega t and 2 omega t, on a step that divides the period (so the sums are exact for the
harmonics). With f quadratic over the dithered range each run gives

    mean    Y0(c) = f(c) + f'' a^2/4
    first   Y1(c) = G(j w) f'(c) a                    (the sin component + 1j the cos one)
    second  Y2(c) = G(2j w) f'' a^2/4                 (the -cos component + 1j the sin one)

so the mean over the three centres gives f''(theta0) = (Y0(+) - 2 Y0(0) + Y0(-))/delta^2 and
f'(theta0) = (Y0(+) - Y0(-))/(2 delta) (the DC path: G(0) = 1), and then
G(j w) = sum Y1(c) f'(c) / (a sum f'(c)^2) (least squares over the three centres: defined
at the optimum too, where f'(theta0) = 0) and G(2j w) = mean Y2(c) / (f'' a^2/4). These are
exact for a quadratic map; for other maps the third and fourth derivatives bias them by
O(a^2 + delta^2) relative to f' and f''. ``drift`` is the largest change of a harmonic between
the first and the second half of the measuring window, relative to its size: a transient
that has not died out (or noise) shows there.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from blocks import Constant, Diagram, Simulator
from blocks.dither import Dither
from blocks.engine.divergence import DivergenceError
from blocks.sum_block import Sum
from blocks.suggest import did_you_mean

#: dither periods run before measuring (after ``delay``), and periods measured
SETTLE_PERIODS = 50
MEASURE_PERIODS = 20
GAIN_NAMES = ("G1_gain", "G1_phase", "G2_gain", "G2_phase")
DRIFT_WARN = 1e-3


@dataclass(frozen=True)
class Harmonics:
    """One run's mean and complex harmonics (see the module doc), and their drift."""
    center: float
    mean: float
    first: complex
    second: complex
    drift: tuple = (0.0, 0.0, 0.0)     # |change| of mean, first, second between the window's halves


@dataclass
class ProbeResult:
    theta0: float
    a: float
    omega: float
    offset: float
    delay: float
    G1_gain: float
    G1_phase: float
    G2_gain: float
    G2_phase: float
    gradient: float
    hessian: float
    y_mean: float
    drift: float
    runs: list = field(default_factory=list)

    def gains(self) -> dict:
        return {k: getattr(self, k) for k in GAIN_NAMES}

    def set_line(self) -> str:
        """The gains as controller settings: '--set G1_gain=... --set G1_phase=... ...'."""
        return " ".join(f"--set {k}={v!r}" for k, v in self.gains().items())

    def as_dict(self) -> dict:
        d = asdict(self)
        d["runs"] = [{"center": r.center, "mean": r.mean, "first": [r.first.real, r.first.imag],
                      "second": [r.second.real, r.second.imag], "drift": list(r.drift)} for r in self.runs]
        return d


def _number(name: str, value, bound: str, ok) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"probe: {name} = {value!r} must be a number ({bound})") from None
    if not (math.isfinite(v) and ok(v)):
        raise ValueError(f"probe: {name} = {value!r} must satisfy {bound}")
    return v


def _count(name: str, value, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise ValueError(f"probe: {name} = {value!r} must be an integer >= {least} (dither periods)")
    return int(value)


def check_probe(theta0, a, omega, offset=None, settle=SETTLE_PERIODS, periods=MEASURE_PERIODS, delay=0.0,
                bounds=(None, None), input_name: str = "theta") -> dict:
    """The probe's settings as numbers; a ValueError names a bad one, its value and its bound,
    and an operating point whose dithered range leaves the plant's bounds (lo, hi)."""
    s = {"theta0": _number("theta0", theta0, "finite", lambda v: True),
         "a": _number("a", a, "a > 0", lambda v: v > 0),
         "omega": _number("omega", omega, "omega > 0", lambda v: v > 0)}
    s["offset"] = s["a"] if offset is None else _number("offset", offset, "offset > 0", lambda v: v > 0)
    s["delay"] = _number("delay", delay, "delay >= 0", lambda v: v >= 0)
    s["settle"] = _count("settle", settle, 0)
    s["periods"] = _count("periods", periods, 2)
    lo, hi = s["theta0"] - s["offset"] - s["a"], s["theta0"] + s["offset"] + s["a"]
    low, high = bounds
    for bound, name, bad in ((low, "min", low is not None and lo < low), (high, "max", high is not None and hi > high)):
        if bad:
            raise ValueError(f"probe: theta0 = {s['theta0']!r}: the probe drives {input_name} over [{lo!r}, {hi!r}] "
                             f"(theta0 -/+ (offset + a)), outside the plant's bounds: {input_name} {name} = "
                             f"{float(bound)!r}; move theta0 or shrink a and offset")
    return s


def sampling(omega: float, step: float) -> tuple:
    """(n, h): n >= 8 samples per dither period, h = 2 pi/(omega n) <= step."""
    n = max(8, int(math.ceil(2.0 * math.pi / (omega * step) - 1e-9)))
    return n, 2.0 * math.pi / (omega * n)


def harmonics(center: float, t, y, omega: float, n: int, periods: int) -> Harmonics:
    """The mean and harmonics of the last ``periods`` n samples of y (at times t, uniform, n per
    dither period), and their drift between the window's halves."""
    t, y = np.asarray(t, float)[-periods * n:], np.asarray(y, float)[-periods * n:]
    if t.size != periods * n:
        raise RuntimeError(f"probe: {t.size} samples recorded, expected {periods * n}")

    def project(tt, yy):
        s1, c1 = np.sin(omega * tt), np.cos(omega * tt)
        s2, c2 = 2.0 * s1 * c1, c1 * c1 - s1 * s1
        return (float(np.mean(yy)), complex(2.0 * np.mean(yy * s1), 2.0 * np.mean(yy * c1)),
                complex(-2.0 * np.mean(yy * c2), 2.0 * np.mean(yy * s2)))
    m, h1, h2 = project(t, y)
    half = (periods // 2) * n
    a, b = project(t[:half], y[:half]), project(t[-half:], y[-half:])
    drift = tuple(float(abs(u - v)) for u, v in zip(a, b))
    return Harmonics(float(center), m, h1, h2, drift)


def estimate(runs: list, s: dict) -> ProbeResult:
    """The gains, gradient and Hessian from the three runs (centres theta0 - delta, theta0,
    theta0 + delta), as the module doc derives them."""
    minus, mid, plus = runs
    a, delta = s["a"], s["offset"]
    hessian = (plus.mean - 2.0 * mid.mean + minus.mean) / (delta * delta)
    gradient = (plus.mean - minus.mean) / (2.0 * delta)
    slopes = [gradient - hessian * delta, gradient, gradient + hessian * delta]
    scale = max(abs(r.mean) for r in runs) + abs(hessian) * delta * delta
    norm = sum(g * g for g in slopes)
    if not math.sqrt(norm) * a > 1e-9 * scale:             # the first harmonic above rounding
        raise ValueError(f"probe: the map is flat at theta0 = {s['theta0']!r} (gradient {gradient!r}, Hessian "
                         f"{hessian!r}): G(j omega) cannot be measured; move theta0 or enlarge a and offset")
    if not abs(hessian) * a * a > 1e-9 * scale:
        raise ValueError(f"probe: the Hessian at theta0 = {s['theta0']!r} is {hessian!r} (the map is linear over "
                         "the probe): G(2j omega) cannot be measured; move theta0 or enlarge a")
    G1 = sum(r.first * g for r, g in zip(runs, slopes)) / (a * norm)
    G2 = sum(r.second for r in runs) / (3.0 * hessian * a * a / 4.0)
    sizes = (max(abs(hessian) * delta * delta, 1e-300), max(max(abs(r.first) for r in runs), 1e-300),
             max(max(abs(r.second) for r in runs), 1e-300))
    drift = max(d / z for r in runs for d, z in zip(r.drift, sizes))
    if not all(math.isfinite(abs(v)) for v in (G1, G2, gradient, hessian, drift)):
        raise ValueError(f"probe: the estimates at theta0 = {s['theta0']!r} are not finite (G1 = {G1!r}, G2 = {G2!r}, "
                         f"gradient {gradient!r}, Hessian {hessian!r}; the means of y {[r.mean for r in runs]}): "
                         "is the plant stable?")
    return ProbeResult(s["theta0"], a, s["omega"], delta, s["delay"], float(abs(G1)), float(np.angle(G1)),
                       float(abs(G2)), float(np.angle(G2)), float(gradient), float(hessian), float(mid.mean),
                       float(drift), list(runs))


def probe(measure, s: dict) -> ProbeResult:
    """Run ``measure(center) -> Harmonics`` at the three centres of the checked settings s."""
    d = s["offset"]
    return estimate([measure(s["theta0"] + k * d) for k in (-1, 0, 1)], s)


def check_ports(plant: Diagram, input_name: str, output_name: str) -> None:
    """The plant must be a Diagram whose only input is the scalar ``input_name`` and which has
    the scalar output ``output_name`` (errors name the port and suggest a close one)."""
    if not isinstance(plant, Diagram):
        raise ValueError(f"probe: the plant is a {type(plant).__name__}, not a blocks.Diagram")
    for kind, name, ports in (("input", input_name, plant.inputs), ("output", output_name, plant.outputs)):
        if name not in ports:
            raise ValueError(f"probe: the plant {plant.name!r} has no {kind} {name!r}{did_you_mean(name, ports)}; "
                             f"its {kind}s: {', '.join(ports) or 'none'} (choose with --{kind} NAME)")
        if ports[name] != ():
            raise ValueError(f"probe: the plant's {kind} {name!r} has shape {ports[name]}: the probe takes a "
                             "scalar input and output")
    others = [n for n in plant.inputs if n != input_name]
    if others:
        raise ValueError(f"probe: the plant {plant.name!r} has other inputs ({', '.join(others)}) besides "
                         f"{input_name!r}: the probe drives one input only")


def probe_diagram(plant: Diagram, theta0, a, omega, *, input_name: str = "theta", output_name: str = "y",
                  offset=None, settle: int = SETTLE_PERIODS, periods: int = MEASURE_PERIODS, delay=0.0,
                  dt: float = 1e-4, backend: str | None = None, bounds=(None, None)) -> ProbeResult:
    """Probe a native plant diagram (see the module doc); dt: the largest step (the step used
    divides the dither period). A run whose state or output goes non-finite raises
    DivergenceError."""
    check_ports(plant, input_name, output_name)
    s = check_probe(theta0, a, omega, offset, settle, periods, delay, bounds, input_name)
    dt = _number("dt", dt, "dt > 0", lambda v: v > 0)
    n, h = sampling(s["omega"], dt)
    steps = int(round(s["delay"] / h)) + (s["settle"] + s["periods"]) * n

    def measure(center):
        d = Diagram("probe")
        d.add("dither", Dither(s["a"], s["omega"], D=s["delay"]))
        d.add("center", Constant(float(center)))
        d.add("sum", Sum("++"))
        d.add("plant", plant)
        d.connect("dither.S", "sum.u1")
        d.connect("center.y", "sum.u2")
        d.connect("sum.y", f"plant.{input_name}")
        d.expose_output("y", f"plant.{output_name}")
        res = Simulator(d, dt=h, backend=backend).simulate(steps * h, record=["y"])
        t, y = res.t[: steps + 1], res["y"][: steps + 1]
        bad = np.flatnonzero(~np.isfinite(y))
        if bad.size:
            raise DivergenceError(t[bad[0]], "plant", output_name, y[bad[0]], res)
        return harmonics(center, t[:-1], y[:-1], s["omega"], n, s["periods"])
    return probe(measure, s)
