"""The framing of the live protocols (tyrax-mocap's and armocap's v1 share it).

One WebSocket binary message is ``[u32 jsonLen][u32 binLen][JSON][trailer]``, both
lengths little-endian; the JSON object's ``t`` names the message, the trailer
carries the bulk (float32 arrays). docs/live-protocol.md has the whole contract.

>>> data = pack({"t": "bye"}, b"\\x01\\x02")
>>> unpack(data)
({'t': 'bye'}, b'\\x01\\x02')
"""

from __future__ import annotations

import json
import struct

import numpy as np

from ..errors import ArmocapError
from ..skeleton import validate_tree
from ..take import plausible

MAX_MESSAGE = 64 * 1024  # bytes; larger messages close the connection
MAX_JOINTS = 256
_HEAD = struct.Struct("<II")


class ProtocolError(ValueError):
    """A message that does not follow the protocol (it is dropped and counted)."""


def pack(message: dict, trailer: bytes = b"") -> bytes:
    """A message dict (with ``t``) and its trailer bytes -> one binary message."""
    body = json.dumps(message, separators=(",", ":")).encode()
    return _HEAD.pack(len(body), len(trailer)) + body + bytes(trailer)


def unpack(data: bytes | bytearray | memoryview) -> tuple[dict, bytes]:
    """One binary message -> (its JSON object, its trailer bytes).

    Raises ProtocolError for a text message, lengths that do not add up, JSON that is
    not an object with a string ``t``."""
    if isinstance(data, str):
        raise ProtocolError("a text message (the protocol sends binary messages)")
    data = bytes(data)
    if len(data) < 8:
        raise ProtocolError(f"{len(data)} bytes: shorter than the 8-byte header")
    n_json, n_bin = _HEAD.unpack_from(data)
    if 8 + n_json + n_bin != len(data):
        raise ProtocolError(f"lengths {n_json} + {n_bin} do not match the message's {len(data) - 8} bytes")
    try:
        message = json.loads(data[8 : 8 + n_json])
    except (ValueError, UnicodeDecodeError) as e:
        raise ProtocolError(f"the JSON part does not parse ({e})") from None
    if not isinstance(message, dict) or not isinstance(message.get("t"), str):
        raise ProtocolError("the JSON part must be an object with a string 't'")
    return message, data[8 + n_json :]


def floats(trailer: bytes, count: int, where: str) -> np.ndarray:
    """The first ``count`` little-endian float32 of ``trailer`` as float64, or
    ProtocolError (also for a number that is not finite or beyond take.MAX_ABS_VALUE)."""
    if len(trailer) < 4 * count:
        raise ProtocolError(f"{where}: the trailer holds {len(trailer)} bytes, {4 * count} needed")
    values = np.frombuffer(trailer, "<f4", count).astype(np.float64)
    if not plausible(values).all():
        raise ProtocolError(f"{where}: a number in the trailer is not finite or implausibly large")
    return values


def number(message: dict, key: str, default: float | None = None) -> float:
    """``message[key]`` as a finite float (``default`` when absent), or ProtocolError."""
    value = message.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ProtocolError(f"'{key}' must be a finite number, not {value!r}")
    return float(value)


def vector(message: dict, key: str, n: int, default=None) -> np.ndarray:
    """``message[key]`` as (n,) finite floats (``default`` when absent), or ProtocolError."""
    value = message.get(key, default)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (n,) or not np.isfinite(arr).all():
        raise ProtocolError(f"'{key}' must be {n} finite numbers")
    return arr


def skeleton(message: dict, where: str) -> tuple[list[str], np.ndarray]:
    """The ``joints`` names and ``parents`` of a hello or bodyrest, checked to form one
    tree of 1 to MAX_JOINTS joints, or ProtocolError."""
    names, parents = message.get("joints"), message.get("parents")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ProtocolError(f"{where}: 'joints' must be a list of names")
    if (
        not isinstance(parents, list)
        or len(parents) != len(names)
        or not all(isinstance(p, int) and not isinstance(p, bool) for p in parents)
    ):
        raise ProtocolError(f"{where}: 'parents' must be one integer per joint")
    if not 0 < len(names) <= MAX_JOINTS:
        raise ProtocolError(f"{where}: {len(names)} joints (1 to {MAX_JOINTS} allowed)")
    try:
        validate_tree(names, np.array(parents), where)
    except ArmocapError as e:
        raise ProtocolError(str(e)) from None
    return list(names), np.array(parents, np.int64)
