"""FMU state to bytes and back: magic, the 64-bit BLAKE2b checksum of the payload, then the
payload: a JSON header and the raw array bytes (no pickle). A payload whose checksum does not
match (a flipped byte, a truncated state) is refused before anything of it is read."""
from __future__ import annotations

import hashlib
import json

import numpy as np

STATE_MAGIC = b"PTES-FMU-STATE\x02"
SUM = 8


def _checksum(payload) -> bytes:
    return hashlib.blake2b(payload, digest_size=SUM).digest()


def state_to_bytes(state: dict) -> bytes:
    """Serialise an FMU state (a dict of JSON values and float64/int64 arrays)."""
    arrays = [(k, np.ascontiguousarray(v)) for k, v in state.items() if isinstance(v, np.ndarray)]
    meta = {k: v for k, v in state.items() if not isinstance(v, np.ndarray)}
    header = json.dumps({"meta": meta,
                         "arrays": [[k, a.dtype.str, list(a.shape)] for k, a in arrays]}).encode()
    payload = b"".join([len(header).to_bytes(8, "little"), header] + [a.tobytes() for _, a in arrays])
    return STATE_MAGIC + _checksum(payload) + payload


def state_from_bytes(data: bytes) -> dict:
    data = bytes(data)
    if not data.startswith(STATE_MAGIC):
        raise ValueError("not a serialized state of this project's FMUs")
    pos = len(STATE_MAGIC) + SUM
    if len(data) < pos + 8 or data[pos - SUM:pos] != _checksum(memoryview(data)[pos:]):
        raise ValueError("the checksum does not match: corrupt or truncated")
    n = int.from_bytes(data[pos:pos + 8], "little")
    header = json.loads(data[pos + 8:pos + 8 + n].decode())
    pos += 8 + n
    state = dict(header["meta"])
    for key, dtype, shape in header["arrays"]:
        if dtype not in ("<f8", "<i8"):
            raise ValueError(f"serialized state array {key!r} has unsupported dtype {dtype}")
        count = int(np.prod(shape)) if shape else 1
        nbytes = count * 8
        if pos + nbytes > len(data):
            raise ValueError("serialized state is truncated")
        state[key] = np.frombuffer(data, dtype=dtype, count=count, offset=pos).reshape(shape).copy()
        pos += nbytes
    if pos != len(data):
        raise ValueError("serialized state has trailing bytes")
    return state
