"""Byte-flipped and truncated FMU states against a C FMU (run in the sanitized child process of
test_fmi_fuzz_c): every byte of the first ``head`` (magic, token, checksum, scalars) and
``sample`` bytes spread evenly over the payload are flipped in turn, each blob deserialized and,
where the FMU were to accept it, set; then the good state is restored and a normal step taken."""
from __future__ import annotations

from fmi_harness import ERROR, OK, WARNING, FMULib


def positions(n: int, head: int, sample: int) -> list:
    if n <= head + sample:
        return list(range(n))
    return list(range(head)) + [head + k * (n - head - 1) // (sample - 1) for k in range(sample)]


def flips(spec: dict) -> dict:
    if spec.get("fmi", 2) == 3:
        from fmi_harness3 import FMULib3
        lib = FMULib3(spec["fmu"], spec.get("unzip"))
    else:
        lib = FMULib(spec["fmu"], spec.get("unzip"))
    i = lib.instantiate("flips")
    res = {"accepted": [], "refused": 0, "statuses": set()}
    try:
        assert i.init(0.0, reals=spec["reals"]) == OK, i.log[-2:]
        for k in range(10):
            assert i.do_step(k * 1e-3, 1e-3) in (OK, WARNING)
        st, s = i.get_state()
        st, blob = i.serialize(s)
        assert st == OK
        before = i.reals(*lib.names("output"))
        cases = [("truncated", k, bytes(blob[:k])) for k in (0, 1, 16, 95, len(blob) // 2, len(blob) - 1)]
        for pos in positions(len(blob), spec["head"], spec["sample"]):
            bad = bytearray(blob)
            bad[pos] ^= 0xA5
            cases.append(("flipped", pos, bytes(bad)))
        for what, pos, data in cases:
            st, s2 = i.deserialize(data)
            if st == OK:
                res["accepted"].append([what, pos])
                i.set_state(s2)
                i.free_state(s2)
            else:
                res["refused"] += 1
                res["statuses"].add(st)
        res["outputs_unchanged"] = i.reals(*lib.names("output")) == before
        st, s3 = i.deserialize(blob)
        res["good_restored"] = st == OK and i.set_state(s3) == OK
        res["step_after"] = i.do_step(0.01, 1e-3)
        res["size"] = len(blob)
        res["cases"] = len(cases)
    finally:
        i.free()
    res["statuses"] = sorted(res["statuses"])
    res["error"] = ERROR
    return res
