"""Child-process side of the FMU reliability tests (so that a crash cannot take pytest down).

    python fmi_worker.py catalogue '<json spec>'   -> one JSON line: what the FMU did
    python fmi_worker.py fuzz '<json spec>'        -> hypothesis stateful fuzzing (fmi_fuzz.py)
    python fmi_worker.py flips '<json spec>'       -> byte-flipped and truncated states (fmi_flips.py)

The process prints its result as one JSON line starting with ``RESULT `` and then
frees what it holds; it ends with ``os._exit`` so that the exit status says whether
the clean-up itself (fmi2FreeInstance, garbage collection) crashed.
"""
from __future__ import annotations

import gc
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from fmi_harness import DISCARD, FATAL, OK, STATUS, WARNING, FMULib  # noqa: E402


def _errors(inst, since):
    """The refusals logged (discard, error or fatal: each with the status of its call)."""
    return [m for st, _, m in inst.log[since:] if st >= DISCARD]


def catalogue(spec: dict) -> dict:
    """Run one bad-input case against a fresh instance; report statuses and logged errors."""
    lib = FMULib(spec["fmu"], spec.get("unzip"))
    kind = spec["kind"]
    res = {"statuses": {}, "errors": [], "fatal": False}
    inst = lib.instantiate(spec.get("name", "case"))
    if inst is None:
        res["instantiate_failed"] = True
        return res
    st_of = res["statuses"]

    def note(call, st):
        st_of[call] = STATUS[st]
        res["fatal"] |= st == FATAL
        return st

    try:
        if kind == "param":
            note("fmi2SetupExperiment", inst.setup(0.0))
            note("fmi2EnterInitializationMode", inst.enter_init())
            reals, strings = spec.get("reals") or {}, spec.get("strings") or {}
            if reals:
                note("fmi2SetReal", inst.set_real([lib.vr[k] for k in reals], list(reals.values())))
            if strings:
                note("fmi2SetString", inst.set_string([lib.vr[k] for k in strings],
                                                      list(strings.values())))
            n = len(inst.log)
            note("fmi2ExitInitializationMode", inst.exit_init())
            res["errors"] = _errors(inst, n)
            return res
        st = inst.init(0.0)
        if st != OK:
            res["init_failed"] = STATUS[st]
            res["errors"] = _errors(inst, 0)
            return res
        t, h = 0.0, 1e-3
        inp = spec["input"]
        if kind in ("input", "step"):
            for _ in range(spec.get("steps", 2)):
                inst.set_real([lib.vr[inp]], [1.0])
                assert inst.do_step(t, h) in (OK, WARNING), inst.messages()    # 1e-3: a coarse step
                t += h
            outs = [v.valueReference for v in lib.md.modelVariables if v.causality == "output"]
            before = inst.get_real(outs)
            n = len(inst.log)
            if kind == "input":
                note("fmi2SetReal", inst.set_real([lib.vr[spec["name_in"]]], [spec["value"]]))
                note("fmi2DoStep", inst.do_step(t, h))
            else:
                note("fmi2DoStep", inst.do_step(t + spec["t_offset"], spec["h"]))
            res["errors"] = _errors(inst, n)
            res["outputs_unchanged"] = inst.get_real(outs) == before
            inst.set_real([lib.vr[inp]], [1.0])
            res["retry"] = STATUS[inst.do_step(t, h)]
            return res
        if kind == "fixed":
            name = spec["param"]
            old = inst.get_real([lib.vr[name]])
            n = len(inst.log)
            note("fmi2SetReal", inst.set_real([lib.vr[name]], [spec["value"]]))
            res["errors"] = _errors(inst, n)
            res["value_unchanged"] = inst.get_real([lib.vr[name]]) == old
            return res
        if kind in ("vr", "vrtype"):
            vr = spec["vr"] if kind == "vr" else lib.vr[spec["var"]]
            n = len(inst.log)
            note("fmi2GetReal", inst.get_real([vr])[0])
            res["errors"] = _errors(inst, n)
            return res
        raise ValueError(f"unknown kind {kind!r}")
    finally:
        print("RESULT " + json.dumps(res), flush=True)
        inst.free()
        gc.collect()


def fatals(spec: dict) -> dict:
    """``count`` instances in turn: an invalid parameter makes exitInitializationMode fail
    (fmi2Fatal), then the instance is freed and the garbage collector runs. No workaround."""
    lib = FMULib(spec["fmu"], spec.get("unzip"))
    seen = []
    for k in range(spec["count"]):
        inst = lib.instantiate(f"fatal{k}")
        inst.setup(0.0)
        inst.enter_init()
        inst.set_real([lib.vr[spec["param"]]], [spec["value"]])
        seen.append(STATUS[inst.exit_init()])
        print(f"PROGRESS {k} {seen[-1]}", flush=True)
        inst.free()
        gc.collect()
    ok = lib.instantiate("after")            # and a normal life afterwards
    st = [STATUS[ok.init(0.0)], STATUS[ok.do_step(0.0, 1e-3)]]
    ok.free()
    gc.collect()
    return {"statuses": seen, "after": st}


def master(spec: dict) -> dict:
    """One call of the project's co-simulation master that must fail; report the error."""
    import zipfile

    from fmu_build.host.loops import controller_plant, from_ssp
    from fmu_build.host.ssp import write_ssp
    from fmu_build.host.wiring import loop_connections

    C, P, kind = spec["controller"], spec["plant"], spec["kind"]
    try:
        if kind == "run":
            controller_plant(C, P, spec.get("parameters"), spec.get("order", "jacobi")).run(spec["t_end"], spec["step"])
        elif kind == "ssp_missing_fmu":
            full = write_ssp(os.path.join(spec["tmp"], "full.ssp"), {"ctrl": C, "plant": P}, loop_connections(C))
            bad = os.path.join(spec["tmp"], "missing.ssp")
            with zipfile.ZipFile(full) as z, zipfile.ZipFile(bad, "w") as out:
                for n in z.namelist():
                    if spec["drop"] not in n:
                        out.writestr(n, z.read(n))
            sim, ex = from_ssp(bad)
            sim.run(0.01, 1e-3)
        elif kind == "ssp_missing_file":
            from_ssp(os.path.join(spec["tmp"], "nope.ssp"))
        else:
            raise ValueError(f"unknown master case {kind!r}")
    except Exception as e:            # what a caller of the API sees
        return {"raised": type(e).__name__, "message": str(e),
                "is_value_or_runtime": isinstance(e, (ValueError, RuntimeError, OSError))}
    return {"raised": None}


def main(argv):
    mode, arg = argv[1], argv[2]
    if mode == "catalogue":
        catalogue(json.loads(arg))
    elif mode == "master":
        print("RESULT " + json.dumps(master(json.loads(arg))), flush=True)
    elif mode == "fatals":
        print("RESULT " + json.dumps(fatals(json.loads(arg))), flush=True)
    elif mode == "flips":
        from fmi_flips import flips
        print("RESULT " + json.dumps(flips(json.loads(arg))), flush=True)
    elif mode == "fuzz":
        from fmi_fuzz import fuzz
        print("RESULT " + json.dumps(fuzz(json.loads(arg))), flush=True)
    else:
        raise SystemExit(f"unknown mode {mode!r}")
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main(sys.argv)
