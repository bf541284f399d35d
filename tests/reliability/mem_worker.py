"""Long runs for the bounded-memory test, one per child process.

    python mem_worker.py native '{"steps": 1e7}'
    python mem_worker.py fmu '{"controller": ..., "plant": ..., "steps": 1e6}'

Each prints ``RESULT {json}``: the resident set size (RSS, /proc/self/statm) after the
warm-up and at the end, its growth and its maximum over the run (sampled), and the
tracemalloc current/peak of Python allocations made after the warm-up.
"""
from __future__ import annotations

import gc
import json
import os
import sys
import time
import tracemalloc

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

PAGE = os.sysconf("SC_PAGE_SIZE")


def rss() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * PAGE


class Probe:
    def __init__(self):
        self.samples = []

    def warm(self, trace=True):
        gc.collect()
        if trace:
            tracemalloc.start()
        self.base = rss()
        self.t0 = time.perf_counter()
        self.traced = None

    def stop_trace(self):
        """End a tracemalloc window early (it costs ~10x on allocation-heavy Python code)."""
        gc.collect()
        cur, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        self.traced = (cur, peak)

    def sample(self):
        self.samples.append(rss())

    def result(self, **extra) -> dict:
        gc.collect()
        cur, peak = self.traced or tracemalloc.get_traced_memory()
        end = rss()
        self.samples.append(end)
        out = {"rss_warm_mb": self.base / 2 ** 20, "rss_end_mb": end / 2 ** 20,
               "rss_growth_mb": (end - self.base) / 2 ** 20,
               "rss_max_growth_mb": (max(self.samples) - self.base) / 2 ** 20,
               "tracemalloc_current_mb": cur / 2 ** 20, "tracemalloc_peak_mb": peak / 2 ** 20,
               "seconds": time.perf_counter() - self.t0}
        out.update(extra)
        return out


def native(spec: dict) -> dict:
    """The scalar KHV closed loop (paper example, dt = 1e-4): warm-up 1e6 steps, then
    steps - 1e6 more, half in simulate() chunks, half in advance() calls."""
    from blocks import Simulator
    from systems.algorithms.khv_scalar import closed_loop
    from systems.params.loops import ScalarKHVLoop

    dt = 1e-4
    steps = int(spec["steps"])
    sim = Simulator(closed_loop(ScalarKHVLoop()), dt)
    warm = 10 ** 6
    sim.simulate(warm * dt, record=["theta_hat"], every=1000)
    sim.advance(sim.t, 0.1)
    probe = Probe()
    probe.warm()
    k0 = sim.grid_index
    half = (steps - warm) // 2
    chunk = 10 ** 5
    while sim.grid_index - k0 < half:
        sim.simulate(sim.t + chunk * dt)
        probe.sample()
    h = 1000 * dt
    while sim.grid_index - k0 < steps - warm:
        sim.advance(sim.t, h)
        if (sim.grid_index - k0) % chunk == 0:
            probe.sample()
    return probe.result(steps=warm + sim.grid_index - k0 + 1000, warm_steps=warm + 1000, t=sim.t,
                        theta_hat=float(sim.signal("theta_hat")[0]))


def fmu(spec: dict) -> dict:
    """Controller and plant FMU co-simulated by a minimal fixed-step master (raw fmi2 calls,
    buffers made once): h = dt = 1e-4, warm-up 1e5 communication steps, then the rest.
    tracemalloc covers the ``trace_steps`` steps after the warm-up, RSS the whole run."""
    import ctypes

    import fmpy.fmi2 as f2

    from fmi_harness import OK, FMULib

    ctrl_lib, plant_lib = FMULib(spec["controller"]), FMULib(spec["plant"])
    c, p = ctrl_lib.instantiate("ctrl"), plant_lib.instantiate("plant")
    assert c.init(0.0) == OK and p.init(0.0) == OK
    steps, h = int(spec["steps"]), 1e-4
    vr = lambda lib, n: (f2.fmi2ValueReference * 1)(lib.vr[n])
    c_theta, c_y, p_theta, p_y = vr(ctrl_lib, "theta"), vr(ctrl_lib, "y"), vr(plant_lib, "theta"), \
        vr(plant_lib, "y")
    val = (f2.fmi2Real * 1)()
    c_get, c_set, c_step = (ctrl_lib.fn[n] for n in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"))
    p_get, p_set, p_step = (plant_lib.fn[n] for n in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"))
    cc, pc = c.component, p.component
    one = ctypes.c_size_t(1)
    warm = min(10 ** 5, steps // 10)
    trace_end = warm + int(spec.get("trace_steps", 20000))
    probe = Probe()
    t = 0.0
    for k in range(steps):
        if k == warm:
            probe.warm()
        elif k == trace_end:
            probe.stop_trace()
        # Jacobi: outputs at t_k, then both step over [t_k, t_k + h]
        if c_get(cc, c_theta, one, val) != OK or p_set(pc, p_theta, one, val) != OK:
            raise RuntimeError(f"exchange failed at step {k}")
        if p_get(pc, p_y, one, val) != OK or c_set(cc, c_y, one, val) != OK:
            raise RuntimeError(f"exchange failed at step {k}")
        t = k * h
        if c_step(cc, t, h, f2.fmi2True) != OK or p_step(pc, t, h, f2.fmi2True) != OK:
            raise RuntimeError(f"doStep failed at step {k}: {c.messages()[-2:]} {p.messages()[-2:]}")
        if k > warm and k % 50000 == 0:
            probe.sample()
    out = probe.result(steps=steps, warm_steps=warm, t=t + h, theta_hat=c.reals("theta_hat")[0],
                       log_messages=len(c.log) + len(p.log), traced_steps=trace_end - warm)
    c.free()
    p.free()
    return out


def main(argv):
    mode, spec = argv[1], json.loads(argv[2])
    res = native(spec) if mode == "native" else fmu(spec)
    print("RESULT " + json.dumps(res), flush=True)
    os._exit(0)


if __name__ == "__main__":
    main(sys.argv)
