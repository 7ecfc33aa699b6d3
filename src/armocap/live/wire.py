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
import math
import re
import struct
from typing import TypeGuard

import numpy as np

from ..errors import ArmocapError, ProtocolError  # ProtocolError: its home is errors, imported from here too
from ..skeleton import validate_tree
from ..take import plausible

MAX_MESSAGE = 64 * 1024  # bytes; larger messages close the connection
MAX_JOINTS = 256
MAX_DEPTH = 16  # nesting of the JSON part: the protocols' messages need 3 (tyrax's hands 2)
MAX_NUMBER = 2.0**53  # magnitude of a JSON number: every integer up to it is exact in float64 (and JavaScript)
_OPENERS = re.compile(rb"[\[{]")
_STRINGS = re.compile(rb'"(?:[^"\\]|\\.)*"')
_HEAD = struct.Struct("<II")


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
    message = loads(data[8 : 8 + n_json])
    if not isinstance(message, dict) or not isinstance(message.get("t"), str):
        raise ProtocolError("the JSON part must be an object with a string 't'")
    return message, data[8 + n_json :]


def loads(body: bytes | str):
    """JSON text -> its value, or ProtocolError: for text that does not parse, nests
    deeper than MAX_DEPTH, or holds a number beyond MAX_NUMBER, NaN or an infinity -
    each refused before it can reach a conversion that would raise something else."""
    if isinstance(body, str):
        body = body.encode("utf-8", "surrogatepass")
    _check_depth(body)
    try:
        return json.loads(body, parse_int=_int, parse_float=_float, parse_constant=_constant)
    except (ValueError, UnicodeDecodeError) as e:  # ProtocolError is a ValueError: kept as it is
        if isinstance(e, ProtocolError):
            raise
        raise ProtocolError(f"the JSON part does not parse ({e})") from None


def _check_depth(body: bytes) -> None:
    """ProtocolError for JSON nested deeper than MAX_DEPTH, found before parsing (the
    parser recurses once a level: 20,000 levels raise RecursionError). Most messages
    open fewer brackets than MAX_DEPTH in all and are not scanned."""
    if body.count(b"[") + body.count(b"{") <= MAX_DEPTH:
        return
    bare = _STRINGS.sub(b'""', body)  # brackets inside strings do not nest
    steps = np.frombuffer(bare, np.uint8)
    steps = (np.isin(steps, (0x5B, 0x7B)).astype(np.int64) - np.isin(steps, (0x5D, 0x7D))).cumsum()
    if len(steps) and steps.max() > MAX_DEPTH:
        raise ProtocolError(f"the JSON part nests deeper than {MAX_DEPTH} levels")


def _int(text: str) -> int:
    """A JSON integer, refused beyond MAX_NUMBER (a 400-digit one is no timestamp)."""
    if len(text) > 17 and abs(int(text)) > MAX_NUMBER:
        raise ProtocolError(f"a JSON integer of {len(text)} digits (at most {MAX_NUMBER:.0f} in magnitude)")
    return int(text)


def _float(text: str) -> float:
    """A JSON number with a fraction or exponent, refused when it overflows to infinity."""
    value = float(text)
    if not abs(value) <= MAX_NUMBER:
        raise ProtocolError(f"a JSON number beyond {MAX_NUMBER:g} in magnitude: {text[:20]}")
    return value


def _constant(text: str):
    """NaN, Infinity and -Infinity, which Python's parser accepts and JSON does not."""
    raise ProtocolError(f"{text} in the JSON part (not a JSON number)")


def floats(trailer: bytes, count: int, where: str) -> np.ndarray:
    """The first ``count`` little-endian float32 of ``trailer`` as float64, or
    ProtocolError (also for a number that is not finite or beyond take.MAX_ABS_VALUE)."""
    if len(trailer) < 4 * count:
        raise ProtocolError(f"{where}: the trailer holds {len(trailer)} bytes, {4 * count} needed")
    with np.errstate(invalid="ignore"):  # a signalling NaN warns on its way to float64 (then refused)
        values = np.frombuffer(trailer, "<f4", count).astype(np.float64)
    if not plausible(values).all():
        raise ProtocolError(f"{where}: a number in the trailer is not finite or implausibly large")
    return values


def _real(value) -> TypeGuard[int | float]:
    """Whether ``value`` is a number within MAX_NUMBER (not a bool, NaN or infinity; a
    huge int is refused before any conversion to float could overflow)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return abs(value) <= MAX_NUMBER if isinstance(value, int) else math.isfinite(value) and abs(value) <= MAX_NUMBER


def number(message: dict, key: str, default: float | None = None) -> float:
    """``message[key]`` as a float within MAX_NUMBER (``default`` when absent), or ProtocolError."""
    value = message.get(key, default)
    if not _real(value):
        raise ProtocolError(f"'{key}' must be a finite number, not {str(value)[:40]}")
    return float(value)


def vector(message: dict, key: str, n: int, default=None) -> np.ndarray:
    """``message[key]`` as (n,) floats within MAX_NUMBER (``default`` when absent), or ProtocolError."""
    value = message.get(key, default)
    if not isinstance(value, (list, tuple)) or len(value) != n or not all(_real(v) for v in value):
        raise ProtocolError(f"'{key}' must be {n} finite numbers")
    return np.array(value, dtype=np.float64)


def skeleton(message: dict, where: str) -> tuple[list[str], np.ndarray]:
    """The ``joints`` names and ``parents`` of a hello or bodyrest, checked to form one
    tree of 1 to MAX_JOINTS joints, or ProtocolError."""
    names, parents = message.get("joints"), message.get("parents")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ProtocolError(f"{where}: 'joints' must be a list of names")
    if (
        not isinstance(parents, list)
        or len(parents) != len(names)
        or not all(isinstance(p, int) and not isinstance(p, bool) and -1 <= p < len(names) for p in parents)
    ):
        raise ProtocolError(f"{where}: 'parents' must be one integer per joint, -1 or a joint's index")
    if not 0 < len(names) <= MAX_JOINTS:
        raise ProtocolError(f"{where}: {len(names)} joints (1 to {MAX_JOINTS} allowed)")
    try:
        validate_tree(names, np.array(parents), where)
    except ArmocapError as e:
        raise ProtocolError(str(e)) from None
    return list(names), np.array(parents, np.int64)
